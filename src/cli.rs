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
    /// Validate a sweep spec and show its plan and an estimated wall time.
    Plan(PlanArgs),
    /// Execute a sweep spec into a Parquet dataset.
    Run(RunArgs),
    /// Report runs planned, done, failed and missing in a dataset, per shard.
    Status(StatusArgs),
    /// Sensitivity indices of a Sobol', Morris, local or PCE dataset, and the outputs'
    /// distribution, into DIR/sensitivity/.
    Analyze(AnalyzeArgs),
    /// The design envelope of a grid dataset: per design the worst of each criterion over the
    /// operating conditions, which designs are feasible and the nearest misses, into
    /// DIR/envelope/envelope.parquet.
    Envelope(EnvelopeArgs),
}

#[derive(Debug, Args)]
pub struct EnvelopeArgs {
    /// The dataset directory (the --out of `run` on a grid spec).
    pub dir: PathBuf,
    /// Design keys, comma-separated, over the spec's `[envelope] design` (each a varying key of
    /// the plan; the other varying keys are the operating conditions).
    #[arg(long, value_delimiter = ',', value_name = "KEY,KEY")]
    pub design: Option<Vec<String>>,
    /// Take [criteria] and [envelope] from this spec instead of the dataset's (it must plan the
    /// same runs: change the criteria without running again).
    #[arg(long, value_name = "SPEC.toml")]
    pub spec: Option<PathBuf>,
    /// Print JSON instead of the text answer.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// The dataset directory (the --out of `run` on a spec with [sensitivity]).
    pub dir: PathBuf,
    /// Bootstrap resamples for the confidence intervals (0: none).
    #[arg(long, default_value_t = 1000)]
    pub resamples: usize,
    /// Confidence level of the intervals, in (0, 1).
    #[arg(long, default_value_t = 0.95)]
    pub conf: f64,
    /// Bootstrap seed (default: the design's seed).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output columns to analyse, comma-separated (default: every measured and linear column,
    /// or `y` for the test functions).
    #[arg(long, value_delimiter = ',', value_name = "A,B")]
    pub outputs: Option<Vec<String>>,
    /// Print JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Memory budget of the bootstrap (a --resamples that would not fit is refused), e.g. 2GiB.
    #[arg(long, value_name = "SIZE")]
    pub memory_budget: Option<String>,
    /// Also fit a sparse polynomial chaos expansion on all the dataset's points (Sobol' or PCE
    /// datasets; always done for `method = "pce"`): indices with `method = "pce"`, the fit in
    /// DIR/sensitivity/pce.parquet.
    #[arg(long)]
    pub pce: bool,
}

#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The sweep spec (TOML).
    pub spec: PathBuf,
    /// Accept a plan of more than 100,000,000 runs.
    #[arg(long)]
    pub yes: bool,
    /// Accept values outside a key's plausible range (e.g. bore = 300 m), as
    /// `allow_implausible = true` in the spec does.
    #[arg(long)]
    pub allow_implausible: bool,
    /// Threads assumed for the wall-time estimate (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,    /// Memory budget of the time series in flight (chunks shrink to fit it; a run that cannot
    /// fit is refused), e.g. 2GiB, 512MiB.
    #[arg(long, value_name = "SIZE")]
    pub memory_budget: Option<String>,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// The sweep spec (TOML).
    pub spec: PathBuf,
    /// Output directory of the dataset.
    #[arg(long)]
    pub out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress display.
    #[arg(long)]
    pub quiet: bool,
    /// Continue an interrupted run in --out: completed part files are kept, the rest is run.
    #[arg(long)]
    pub resume: bool,
    /// Discard a dataset of a different spec in --out.
    #[arg(long)]
    pub force: bool,
    /// Run one slice of the plan: I/N (0-based), or `auto` from SLURM_ARRAY_TASK_ID and
    /// SLURM_ARRAY_TASK_COUNT, or JOB_COMPLETION_INDEX with --shards N.
    #[arg(long, value_name = "I/N|auto")]
    pub shard: Option<String>,
    /// Number of shards for `--shard auto`: required under Kubernetes Indexed Jobs; under Slurm it
    /// overrides SLURM_ARRAY_TASK_COUNT (for a task resubmitted alone).
    #[arg(long, value_name = "N")]
    pub shards: Option<usize>,
    /// Accept a plan of more than 100,000,000 runs, and a dataset estimated larger than the
    /// free space of --out's filesystem.
    #[arg(long)]
    pub yes: bool,
    /// Accept values outside a key's plausible range (e.g. bore = 300 m), as
    /// `allow_implausible = true` in the spec does.
    #[arg(long)]
    pub allow_implausible: bool,
    /// Memory budget of the time series in flight (chunks shrink to fit it; a run that cannot
    /// fit is refused), e.g. 2GiB, 512MiB.
    #[arg(long, value_name = "SIZE")]
    pub memory_budget: Option<String>,
}

#[derive(Debug, Args)]
pub struct StatusArgs {
    /// The dataset directory (the --out of `run`).
    pub dir: PathBuf,
    /// Also hash every part file and compare it with its checksum record (reads every byte);
    /// exit 1 naming each damaged part.
    #[arg(long)]
    pub verify: bool,
}

/// Solver settings shared by every command that simulates.
#[derive(Debug, Clone, Args)]
pub struct SolverArgs {
    /// Method: taylor (the default: the Taylor series of order 22; DOP853 for cases with extension terms), dop853 or dopri5.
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
    /// Accept values outside a key's plausible range (e.g. bore = 300 m), as
    /// `allow_implausible = true` in the spec does.
    #[arg(long)]
    pub allow_implausible: bool,

    /// Units of the table: si (m, m/s, Pa) or eng (mm, mm/s, MPa). JSON is always SI.
    #[arg(long, default_value = "si", value_name = "si|eng")]
    pub units: String,
    /// A band of the structure's natural frequencies, Hz, as LO:HI (repeatable): adds
    /// resonance_margin, resonance_band and resonant.
    #[arg(long = "band", value_name = "LO:HI")]
    pub band: Vec<String>,
    /// Write the sampled time series (t, x, v, p_lower, p_upper) to this Parquet file.
    #[arg(long, value_name = "FILE.parquet")]
    pub timeseries: Option<PathBuf>,
    /// Sampling step of the time series (s).
    #[arg(long, default_value_t = 0.001)]
    pub sample_dt: f64,
    /// Also run the case at the accuracy audit's reference settings and print each output's
    /// error in units of its docs/MODEL.md bound (exit 4 when one exceeds it).
    #[arg(long)]
    pub audit: bool,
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
    /// Override a model parameter in every case of the workload: --set key=value (repeatable),
    /// e.g. --set friction_coulomb=5000 --set air_fraction=0.005.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub set: Vec<String>,
    #[command(flatten)]
    pub solver: SolverArgs,
}
