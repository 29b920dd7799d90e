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
}

fn main() -> ExitCode {
    let args = Args::parse();
    let result = match args.command {
        Command::Demo => cli::demo::run(),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
