//! Subcommands of the `vsrehab` CLI, one module each; `args` holds the closed sets of values.

pub mod args;
pub mod demo;
pub mod kinematics;
pub mod plan;
pub mod vsm;

/// The error every subcommand returns: a message for the user (the library errors carry the details).
pub type CliResult = Result<(), Box<dyn std::error::Error>>;

/// One section of the output: the text for a terminal and the same numbers as JSON.
pub struct Section {
    /// Human text.
    pub text: String,
    /// The same content as a JSON value (field names in `docs/cli.md`).
    pub json: serde_json::Value,
}

/// Prints a JSON value on standard output (pretty, one document).
///
/// # Errors
/// Serialisation cannot fail for a `Value`; a closed pipe ends the process (SIGPIPE).
pub fn print_json(v: &serde_json::Value) -> CliResult {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}
