//! Limits that refuse a request instead of taking the machine down: each is checked before
//! anything is written and is a bad-input error (exit 2) that names the flag or key, the reason
//! and the allowed range.
//!
//! - **Threads** ([`max_threads`]): at most 4 × the available parallelism, and never fewer
//!   than 64 allowed. The work is CPU-bound, so more threads than about 4 per core only cost
//!   memory and start-up time (each rayon worker has its own stack); the floor of 64 leaves room
//!   on small machines and in containers whose CPU quota hides the real core count.
//! - **Shards**: at most one shard per run of the plan (a larger count only makes empty shards).
//! - **Memory budget** ([`DEFAULT_MEMORY_BUDGET`], `--memory-budget`): the time series of the
//!   chunks in flight must fit. A chunk is sized so that [`BYTES_PER_SAMPLE`] × its samples stays
//!   under the budget; a single run that does not fit is refused with the `sample_dt` that would.
//!   The same budget bounds `analyze`'s bootstrap ([`bootstrap_bytes`]).
//! - **Disk** ([`free_bytes`]): a dataset whose estimate ([`dataset_bytes`]) exceeds the free
//!   space of `--out`'s filesystem is refused unless `--yes`.
//!
//! The estimates are upper bounds measured on this code, not guarantees about the allocator.

use std::path::Path;

/// Threads allowed per available core.
pub const THREADS_PER_CORE: usize = 4;
/// Threads always allowed, whatever the core count.
pub const MIN_THREAD_LIMIT: usize = 64;

/// The largest `--threads` accepted on this machine.
pub fn max_threads() -> usize {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    (THREADS_PER_CORE * cores).max(MIN_THREAD_LIMIT)
}

/// `--threads N`: `Err(message)` when N is 0 or above [`max_threads`].
pub fn check_threads(n: usize) -> Result<(), String> {
    let max = max_threads();
    if n == 0 || n > max {
        return Err(format!(
            "{n} is outside the allowed range [1, {max}] ({THREADS_PER_CORE} per available core, at least {MIN_THREAD_LIMIT}: \
             the work is CPU-bound, more threads only cost memory)"
        ));
    }
    Ok(())
}

/// `bench --runs`: at most this many transients per measurement (each case of the workload is
/// held in memory; a million is minutes of work on one core).
pub const MAX_BENCH_RUNS: usize = 1_000_000;
/// `bench --repeat`: at most this many repetitions of each measurement.
pub const MAX_BENCH_REPEAT: usize = 100;
/// `analyze --resamples`: at most this many bootstrap resamples (the intervals' Monte Carlo
/// error is far below their width long before; the memory budget may refuse fewer).
pub const MAX_RESAMPLES: usize = 1_000_000;

/// A count flag: `Err(message)` with the allowed range when `n` is outside `[lo, hi]`.
pub fn check_count(n: usize, lo: usize, hi: usize, why: &str) -> Result<(), String> {
    if n < lo || n > hi {
        return Err(format!("{n} is outside the allowed range [{lo}, {hi}]{why}"));
    }
    Ok(())
}

/// The default memory budget of the time-series buffers in flight (and of `analyze`'s
/// bootstrap): 2 GiB.
pub const DEFAULT_MEMORY_BUDGET: u64 = 2 << 30;

/// Bytes one time-series sample of a chunk costs while the chunk is in flight: the per-run
/// buffers and the chunk's own (6 columns of 8 bytes each, with growth slack), the Arrow batch
/// and the Parquet writer's pages, for the chunk being computed, the one queued and the one being
/// written. Measured: peak RSS 246 / 432 / 635 MB for chunks of 1 / 2 / 4 runs of 10^6 samples
/// (`--threads 2`), i.e. at most 246 bytes per sample of a chunk; 256 keeps a margin.
pub const BYTES_PER_SAMPLE: u64 = 256;

/// A byte count with an optional unit: `2GiB`, `512MiB`, `1.5GB`, `800kB`, `1000000` (bytes).
pub fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let scale: f64 = match unit.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 1.0,
        "k" | "kb" => 1e3,
        "m" | "mb" => 1e6,
        "g" | "gb" => 1e9,
        "t" | "tb" => 1e12,
        "kib" => 1024.0,
        "mib" => 1024f64.powi(2),
        "gib" => 1024f64.powi(3),
        "p" | "pb" => 1e15,
        "e" | "eb" => 1e18,
        "tib" => 1024f64.powi(4),
        "pib" => 1024f64.powi(5),
        "eib" => 1024f64.powi(6),
        _ => return Err(format!("{text:?}: unknown unit; give bytes with an optional unit B, kB, MB, GB, TB, PB, EB, KiB, MiB, GiB, TiB, PiB or EiB (e.g. 2GiB)")),
    };
    let x: f64 = num.parse().map_err(|_| format!("{text:?} is not a size (e.g. 2GiB, 512MiB, 1000000)"))?;
    let bytes = x * scale;
    // At least 1 MiB: below that not even one short record fits.
    // Below 16 EiB = 2^64 bytes, so that the count fits a u64.
    if !(bytes.is_finite() && (1024.0 * 1024.0..18_446_744_073_709_551_616.0).contains(&bytes)) {
        return Err(format!("{text} is outside the allowed range [1MiB, 16EiB)"));
    }
    Ok(bytes as u64)
}

/// A byte count for messages: `2.0 GiB (2147483648 bytes)`.
pub fn show_bytes(b: u64) -> String {
    let (v, u) = match b {
        b if b >= 1 << 40 => (b as f64 / (1u64 << 40) as f64, "TiB"),
        b if b >= 1 << 30 => (b as f64 / (1u64 << 30) as f64, "GiB"),
        b if b >= 1 << 20 => (b as f64 / (1u64 << 20) as f64, "MiB"),
        b => (b as f64 / 1024.0, "KiB"),
    };
    format!("{v:.1} {u} ({b} bytes)")
}

/// A byte estimate for messages, in decimal units: `820 kB`, `12.3 MB`, `4.5 GB`.
pub fn human_bytes(b: f64) -> String {
    match b {
        b if b < 1e6 => format!("{:.0} kB", b / 1e3),
        b if b < 1e9 => format!("{:.1} MB", b / 1e6),
        b => format!("{:.1} GB", b / 1e9),
    }
}

/// A duration estimate for messages: seconds below 2 min, minutes below 2 h, else hours.
pub fn human_seconds(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// The threads a command uses: `threads` checked by [`check_threads`] (an `Err` names
/// `--threads`), or all available cores.
pub fn threads_or_all(threads: Option<usize>) -> Result<usize, crate::error::Error> {
    match threads {
        Some(n) => {
            check_threads(n).map_err(|m| crate::error::Error::flag("--threads", m))?;
            Ok(n)
        }
        None => Ok(std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)),
    }
}

/// Samples of one run: t_end / sample_dt + 1 (the start and every full step).
pub fn samples_per_run(t_end: f64, sample_dt: f64) -> f64 {
    t_end / sample_dt + 1.0
}

/// Why a time-series chunk cannot be sized.
#[derive(Debug, Clone, PartialEq)]
pub enum ChunkRefusal {
    /// One run alone is over the budget.
    RunTooLarge {
        /// The bytes one run would hold in flight.
        bytes: u64,
        /// The smallest sampling step that fits (rounded up to 2 significant digits).
        min_dt: f64,
    },
    /// The spec's explicit `chunk_runs` is over the budget.
    ChunkTooLarge {
        /// The bytes the chunk would hold in flight.
        bytes: u64,
        /// The most runs per chunk that fit.
        max_runs: u64,
    },
}

/// The largest `samples` count whose chunk of one run fits `budget`.
pub fn max_samples(budget: u64) -> u64 {
    budget / BYTES_PER_SAMPLE
}

/// The smallest sampling step, rounded up to 2 significant digits, whose record of `t_end`
/// seconds has at most `max` samples (`samples_per_run(t_end, dt) <= max`). Never a refused value.
pub fn min_sample_dt(t_end: f64, max: f64) -> f64 {
    let exact = t_end / (max - 1.0).max(1.0);
    let e = exact.log10().floor() as i32 - 1;
    let unit = 10f64.powi(e);
    let mut dt = (exact / unit).ceil() * unit;
    // Rounding in the decimal text must not land below the limit.
    dt = format!("{dt:e}").parse().unwrap_or(dt);
    while samples_per_run(t_end, dt) > max {
        dt = format!("{:e}", dt + unit).parse().unwrap_or(dt + unit);
    }
    dt
}

/// Runs per time-series chunk: `default` (the chunk the plan would use without the budget) or
/// the spec's `explicit` `chunk_runs`, for runs of at most `samples` samples, within `budget`.
pub fn timeseries_chunk_runs(samples: f64, t_end: f64, budget: u64, default: usize, explicit: Option<usize>) -> Result<usize, ChunkRefusal> {
    let per_run = (samples.ceil() as u64).saturating_mul(BYTES_PER_SAMPLE);
    let fit = (budget / per_run.max(1)) as usize;
    if fit == 0 {
        return Err(ChunkRefusal::RunTooLarge { bytes: per_run, min_dt: min_sample_dt(t_end, max_samples(budget) as f64) });
    }
    match explicit {
        Some(n) if n > fit => Err(ChunkRefusal::ChunkTooLarge { bytes: per_run.saturating_mul(n as u64), max_runs: fit as u64 }),
        Some(n) => Ok(n),
        None => Ok(default.min(fit)),
    }
}

/// Bytes a bootstrap of `resamples` holds at once: per resample `per_resample` numbers
/// (Sobol': 2d + d(d-1)/2, Morris: d) with their vector headers, for `parallel` outputs at once.
pub fn bootstrap_bytes(resamples: u64, per_resample: u64, vectors: u64, parallel: u64) -> u64 {
    // Each vector: 24 bytes of header plus about 16 of allocator overhead; each number 8 bytes,
    // and 8 more for the sorted copy of one index's bootstrap values.
    let one = per_resample * 8 + vectors * 40 + 8;
    resamples.saturating_mul(one).saturating_mul(parallel.max(1))
}

/// The dataset's estimated size on disk, from measured part files: about 125 bytes per run in
/// the runs table (zstd), about 35 bytes per time-series sample (sweeps/paper.toml: 0.52 MB per
/// run of 15,001 samples).
pub fn dataset_bytes(runs: u64, samples_per_run: Option<f64>) -> f64 {
    let n = runs as f64;
    125.0 * n + samples_per_run.map_or(0.0, |s| 35.0 * s * n)
}

/// Free bytes for an unprivileged writer on the filesystem of `path` (or of its nearest
/// existing ancestor, for a directory yet to be made), by `statvfs`. `None` when it cannot be told.
pub fn free_bytes(path: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let abs = std::path::absolute(path).ok()?;
    let existing = abs.ancestors().find(|p| p.exists())?;
    let c = std::ffi::CString::new(existing.as_os_str().as_bytes()).ok()?;
    // SAFETY: `c` is a valid NUL-terminated path and `st` a properly sized out-parameter.
    unsafe {
        let mut st: libc::statvfs = std::mem::zeroed();
        if libc::statvfs(c.as_ptr(), &mut st) != 0 {
            return None;
        }
        Some((st.f_bavail as u64).saturating_mul(st.f_frsize as u64))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_units_and_refuse_nonsense() {
        assert_eq!(parse_bytes("2GiB").unwrap(), 2 << 30);
        assert_eq!(parse_bytes("512 MiB").unwrap(), 512 << 20);
        assert_eq!(parse_bytes("1.5GB").unwrap(), 1_500_000_000);
        assert_eq!(parse_bytes("2000000").unwrap(), 2_000_000);
        // Every unit the range message names, up to (not including) 16 EiB = 2^64 bytes.
        assert_eq!(parse_bytes("1EiB").unwrap(), 1 << 60);
        assert_eq!(parse_bytes("15EiB").unwrap(), 15 << 60);
        assert_eq!(parse_bytes("2PiB").unwrap(), 2 << 50);
        assert_eq!(parse_bytes("3PB").unwrap(), 3_000_000_000_000_000);
        assert_eq!(parse_bytes("1EB").unwrap(), 1_000_000_000_000_000_000);
        for bad in ["", "GiB", "2 parsecs", "-1GiB", "1kB", "1e30", "16EiB", "100EB"] {
            assert!(parse_bytes(bad).is_err(), "{bad:?} was accepted");
        }
    }

    #[test]
    fn the_suggested_sample_dt_fits_and_is_close_to_the_limit() {
        for (t_end, max) in [(15.0, 1e7), (15.0, 8_388_608.0), (45.0, 1e7), (0.3, 1e5), (7.0, 3.0)] {
            let dt = min_sample_dt(t_end, max);
            assert!(samples_per_run(t_end, dt) <= max, "t_end {t_end}, max {max}: {dt} gives {}", samples_per_run(t_end, dt));
            // Within 2 significant digits of the exact bound t_end/(max - 1).
            let exact = t_end / (max - 1.0);
            assert!(dt >= exact && dt <= exact * 1.11, "t_end {t_end}, max {max}: {dt} vs {exact}");
        }
    }

    #[test]
    fn chunks_shrink_to_the_budget_and_a_run_too_large_is_refused() {
        let budget = 1 << 30;
        // 15,001 samples: the default 32 runs fit easily.
        assert_eq!(timeseries_chunk_runs(15_001.0, 15.0, budget, 32, None), Ok(32));
        // 10^6 samples: 256 MB a run, 4 fit into 1 GiB.
        assert_eq!(timeseries_chunk_runs(1_000_001.0, 15.0, budget, 20, None), Ok(4));
        assert!(matches!(timeseries_chunk_runs(1_000_001.0, 15.0, budget, 20, Some(5)), Err(ChunkRefusal::ChunkTooLarge { max_runs: 4, .. })));
        // 9.4e6 samples (sample_dt = 1.6e-6 over 15 s) do not fit at all; the hint does.
        match timeseries_chunk_runs(15.0 / 1.6e-6 + 1.0, 15.0, budget, 2, None) {
            Err(ChunkRefusal::RunTooLarge { min_dt, .. }) => {
                assert!(min_dt > 1.6e-6);
                let s = samples_per_run(15.0, min_dt);
                assert_eq!(timeseries_chunk_runs(s, 15.0, budget, 2, None), Ok(1), "{min_dt}");
            }
            other => panic!("{other:?}"),
        }
    }
}
