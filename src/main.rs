//! The `vsrehab` command-line tool: the papers' tables from the project's own models.
//!
//! Each subcommand lives in its own module under `src/cli/`; `main` only parses and dispatches.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "vsrehab", version, about = "Variable-stiffness rehabilitation robotics")]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the papers' tables: line tracking (Nelson Figs 12-13) and everything the other models add.
    Demo,
    /// The belt-idler-beam VSM per carriage position dl beside the paper's claims (Nelson Figs 8-9).
    Vsm {
        /// Preset: fig8 or fig9.
        #[arg(long, default_value = "fig8")]
        preset: String,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    let result = match args.command {
        Command::Demo => cli::demo::run(),
        Command::Vsm { preset } => cli::vsm::run(&preset),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
