//! The `vsrehab` command-line tool: the papers' tables from the project's own models.
//!
//! Each subcommand lives in its own module under `src/cli/`; `main` only parses and dispatches.

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "vsrehab",
    version,
    about = "Variable-stiffness rehabilitation robotics"
)]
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
    /// Task -> IK -> stiffness shaping -> VSM carriage positions per waypoint (Nelson Figs 12-18).
    Plan {
        /// Task path: line or helix.
        #[arg(long, default_value = "line")]
        path: String,
        /// isotropy, alignment, assistive, resistive, corrective or passive.
        #[arg(long, default_value = "isotropy")]
        objective: String,
        /// Elbow placement: z0, pinv or free.
        #[arg(long, default_value = "z0")]
        elbow: String,
        /// VSM preset on every actuator input: fig8 or fig9.
        #[arg(long, default_value = "fig9")]
        preset: String,
        /// Joint spring: antagonistic (two mechanisms in opposition) or one-sided (one idler span).
        #[arg(long, default_value = "antagonistic")]
        joint: String,
        /// The patient's arm kept clear of the robot: synthetic (the Fig. 16 stand-in) or none.
        #[arg(long, default_value = "synthetic")]
        arm: String,
        /// Also write the table as CSV to this file.
        #[arg(long)]
        csv: Option<std::path::PathBuf>,
    },
}

fn main() -> ExitCode {
    quiet_on_closed_pipe();
    let args = Args::parse();
    let result = match args.command {
        Command::Demo => cli::demo::run(),
        Command::Vsm { preset } => cli::vsm::run(&preset),
        Command::Plan {
            path,
            objective,
            elbow,
            preset,
            joint,
            arm,
            csv,
        } => cli::plan::run(
            &path,
            &objective,
            &elbow,
            &preset,
            &joint,
            &arm,
            csv.as_deref(),
        ),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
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
