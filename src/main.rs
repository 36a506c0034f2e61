//! `hydrosweep`: parse arguments, call the library, map errors to exit codes.

mod cli;
mod commands;

use clap::Parser;
use cli::{Cli, Command};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Ctrl-C and SIGTERM ask `run`, `analyze` and `envelope` to stop cleanly (exit 130 with a message) from
    // here on: during validation and thread-pool start too, not only while chunks are computed.
    if matches!(cli.command, Command::Run(_) | Command::Analyze(_) | Command::Envelope(_)) {
        hydrosweep::runner::interrupt::install();
    }
    let result: Result<(), hydrosweep::error::Error> = match &cli.command {
        Command::Case(args) => commands::case(args).map(|text| print!("{text}")),
        Command::Bench(args) => commands::bench(args, std::io::stdout()),
        Command::Plan(args) => commands::plan(args).map(|text| print!("{text}")),
        Command::Run(args) => commands::run(args).and_then(|summary| {
            if !args.quiet {
                eprintln!("{summary}");
            }
            match &summary.audit {
                // Complete, but not vouched for: the misses were printed above (or are here).
                Some(a) if !a.passed() => {
                    if args.quiet {
                        eprintln!("{a}");
                    }
                    Err(hydrosweep::error::Error::AuditMissed { runs: a.runs, worst: a.worst, path: a.path.clone() })
                }
                _ => Ok(()),
            }
        }),
        Command::Status(args) => commands::status(args).and_then(|(report, text)| {
            print!("{text}");
            report.check(&args.dir)
        }),
        Command::Analyze(args) => commands::analyze(args).and_then(|report| {
            print!("{}", if args.json { report.json() } else { report.text() });
            report.check().map_err(Into::into)
        }),
        Command::Envelope(args) => commands::envelope(args).map(|env| print!("{}", if args.json { env.json() } else { env.text() })),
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
