//! `simbench`: a physics-simulation testbed for the variable-speed, contact-rich
//! imitation learning of Sakaino et al. See README.md and ARCHITECTURE.md.

use std::process::ExitCode;

use clap::Parser;

mod bench;
mod bode;
mod cli;
mod plot;
mod rigloop;
mod teleop;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::FAILURE
        }
    }
}
