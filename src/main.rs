//! The `vsrehab` command-line tool: the papers' tables from the project's own models.
//!
//! Each subcommand lives in its own module under `src/cli/`; `main` only parses and dispatches.
//! Conventions (`docs/cli.md`): every closed set is a fixed list of values shown by `--help`; `-`
//! as a file name means standard output; `--json` prints one JSON document on standard output
//! instead of the tables (field names documented in `docs/cli.md`).
//!
//! Exit codes: 0 success; 1 an error while running (a model or I/O error, with a message on
//! standard error); 2 a usage error (an unknown subcommand, option or value: clap's message lists
//! the possible values); 128 + signal when killed by a signal, e.g. 141 when standard output is a
//! closed pipe (`vsrehab demo | head -c1`).

mod cli;

use clap::{Parser, Subcommand};
use cli::args::{Output, PresetArg};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "vsrehab",
    version,
    about = "Variable-stiffness rehabilitation robotics",
    after_help = "Exit status: 0 success, 1 error, 2 usage error, 128+signal when killed (141: closed pipe)."
)]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the papers' tables: line tracking (Nelson Figs 12-13) and everything the other models add.
    Demo {
        /// Print one JSON document instead of the tables.
        #[arg(long)]
        json: bool,
    },
    /// The belt-idler-beam VSM per carriage position dl beside the paper's claims (Nelson Figs 8-9).
    Vsm {
        /// VSM preset.
        #[arg(long, value_enum, default_value_t = PresetArg::Fig8)]
        preset: PresetArg,
        /// Print one JSON document instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// Task -> IK -> stiffness shaping -> VSM carriage positions per waypoint (Nelson Figs 12-18).
    Plan {
        #[command(flatten)]
        choice: cli::plan::PlanArgs,
        /// Also write the table as CSV to this file; `-` writes only the CSV to standard output.
        #[arg(long, value_name = "FILE|-")]
        csv: Option<Output>,
        /// Print one JSON document instead of the table.
        #[arg(long, conflicts_with = "csv")]
        json: bool,
    },
}

fn main() -> ExitCode {
    quiet_on_closed_pipe();
    let args = Args::parse();
    let result = match args.command {
        Command::Demo { json } => cli::demo::run(json),
        Command::Vsm { preset, json } => cli::vsm::run(preset, json),
        Command::Plan { choice, csv, json } => cli::plan::run(&choice, csv.as_ref(), json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("vsrehab: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `vsrehab demo | head -c1`: a closed standard output ends the program quietly with the usual
/// status (128 + SIGPIPE = 141), as for any Unix tool, instead of a panic on the next print.
fn quiet_on_closed_pipe() {
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of SIGPIPE before any thread starts; this program
    // drives no device, so dying of SIGPIPE mid-output loses nothing.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
