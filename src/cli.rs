//! Command-line arguments (clap derive). `main.rs` parses these and calls [`crate::commands`].

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(name = "hydrosweep", version, about = "Design-space studies of hydraulic hoist cylinders: the oscillation after the stop")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one case and print every output column with its unit.
    Case(CaseArgs),
    /// Run the standard benchmark workload on 1 thread and on all threads.
    Bench(BenchArgs),
}

/// Solver settings shared by every command that simulates.
#[derive(Debug, Clone, Args)]
pub struct SolverArgs {
    /// Runge–Kutta pair: dopri5 or dop853.
    #[arg(long)]
    pub method: Option<String>,
    /// Relative tolerance.
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance on x (m).
    #[arg(long)]
    pub atol_x: Option<f64>,
    /// Absolute tolerance on v (m/s).
    #[arg(long)]
    pub atol_v: Option<f64>,
    /// Absolute tolerance on the pressures (Pa).
    #[arg(long)]
    pub atol_p: Option<f64>,
}

#[derive(Debug, Args)]
pub struct CaseArgs {
    /// Start position H (m): piston distance from the lower bottom.
    #[arg(long = "H", value_name = "METRES", allow_negative_numbers = true)]
    pub h: f64,
    /// hoist or lower.
    #[arg(long)]
    pub direction: String,
    /// Oil name (built in: "ISO VG32", "Skydrol LD-4", "Skydrol 500B-4").
    #[arg(long)]
    pub oil: Option<String>,
    /// Override any model parameter: --set key=value (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the sampled time series (t, x, v, p_lower, p_upper) to this Parquet file.
    #[arg(long, value_name = "FILE.parquet")]
    pub timeseries: Option<PathBuf>,
    /// Sampling step of the time series (s).
    #[arg(long, default_value_t = 0.001)]
    pub sample_dt: f64,
    #[command(flatten)]
    pub solver: SolverArgs,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Threads for the parallel measurement (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Transients per measurement: the 7,938-case workload repeated or cut to this.
    #[arg(long)]
    pub runs: Option<usize>,
    /// Repeat each measurement this many times and report the median.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    #[command(flatten)]
    pub solver: SolverArgs,
}
