//! `abins`: accelerometric (gyro-free) strapdown INS. This file only parses
//! the command line; each command lives in `cli/`.

mod cli;
mod pipeline;
mod simulate;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("abins: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
