//! `hydrosweep`: parse arguments, call the library, map errors to exit codes.

use clap::Parser;
use hydrosweep::cli::{Cli, Command};
use hydrosweep::commands;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result: Result<(), hydrosweep::error::Error> = match &cli.command {
        Command::Case(args) => commands::case(args).map(|text| print!("{text}")),
        Command::Bench(args) => commands::bench(args, std::io::stdout()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = e.exit_code();
            eprintln!("error: {:#}", anyhow::Error::from(e));
            ExitCode::from(code as u8)
        }
    }
}
