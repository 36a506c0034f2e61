//! [`Study`]: the library's one entry point for running a study. It takes a [`Plan`] (a spec and
//! its design) and the options of a run, derives everything the runner needs from them (the
//! chunking rules, the time-series limits, the free-space check, an extension of the dataset in
//! the output directory) and runs it into a dataset directory. `hydrosweep run` is this and
//! nothing else: flags to options, [`Study::run`], and the summary printed.
//!
//! ```no_run
//! use hydrosweep::runner::{Progress, Study};
//!
//! let summary = Study::from_spec_file("sweeps/paper.toml")?
//!     .threads(2)
//!     .resume(true)
//!     .progress(Progress::Quiet)
//!     .run("out/paper")?;
//! println!("{summary}");
//! # Ok::<(), hydrosweep::Error>(())
//! ```

use super::{extend, limits, Job, Progress, RunOptions, Shard, Summary, CHUNK_RUNS, CHUNK_RUNS_TIMESERIES};
use crate::error::Error;
use crate::model::{Params, Value};
use crate::study::design::RowTag;
use crate::study::sensitivity::SaDesign;
use crate::study::spec::ModelKind;
use crate::study::{Plan, Spec};
use std::path::{Path, PathBuf};

/// Base points per part of a Sobol' study: its chunks hold whole base points, the same number for
/// every n, so that extending n with `--resume` keeps every earlier part.
pub const SOBOL_BASE_POINTS_PER_CHUNK: usize = 256;

/// The most samples one run's time series may have (t_end/sample_dt).
pub const MAX_SAMPLES_PER_RUN: f64 = 1e7;

/// A study ready to run: its plan and the options of the run. Build it with [`Study::new`],
/// [`Study::from_spec_file`] or [`Study::from_spec_text`], set options with the builder methods,
/// and [`Study::run`] it into a dataset directory.
#[derive(Debug)]
pub struct Study {
    plan: Plan,
    threads: Option<usize>,
    resume: bool,
    force: bool,
    shard: Shard,
    memory_budget: u64,
    progress: Progress,
    check_free_space: bool,
}

impl Study {
    /// The study of `plan`, with the defaults: all cores, no resume, no force, the whole plan
    /// (no shard), the default memory budget ([`limits::DEFAULT_MEMORY_BUDGET`]), progress shown,
    /// the free space of the output directory checked.
    pub fn new(plan: Plan) -> Study {
        Study {
            plan,
            threads: None,
            resume: false,
            force: false,
            shard: Shard::ALL,
            memory_budget: limits::DEFAULT_MEMORY_BUDGET,
            progress: Progress::Auto,
            check_free_space: true,
        }
    }

    /// The study of a spec file.
    pub fn from_spec_file(path: impl AsRef<Path>) -> Result<Study, Error> {
        Ok(Study::new(Plan::from_file(path, false)?))
    }

    /// The study of spec text; `file` names it in messages (and in the manifest).
    pub fn from_spec_text(text: &str, file: impl AsRef<Path>) -> Result<Study, Error> {
        Ok(Study::new(Plan::new(Spec::parse(text, file)?, false)?))
    }

    /// Worker threads (`--threads`; default: all cores). Checked by [`Study::run`] against
    /// [`limits::max_threads`].
    pub fn threads(mut self, n: usize) -> Study {
        self.threads = Some(n);
        self
    }

    /// Continue a dataset of the same plan, skipping the parts already written (`--resume`).
    pub fn resume(mut self, yes: bool) -> Study {
        self.resume = yes;
        self
    }

    /// Discard a dataset of another plan in the output directory, or write into a non-empty
    /// directory that holds none (`--force`).
    pub fn force(mut self, yes: bool) -> Study {
        self.force = yes;
        self
    }

    /// Run only this shard of the plan (`--shard I/N`).
    pub fn shard(mut self, shard: Shard) -> Study {
        self.shard = shard;
        self
    }

    /// The memory budget of the time series in flight, bytes (`--memory-budget`): chunks shrink
    /// to fit it, a run that cannot fit is refused.
    pub fn memory_budget(mut self, bytes: u64) -> Study {
        self.memory_budget = bytes;
        self
    }

    /// How progress is shown (`--quiet` is [`Progress::Quiet`]).
    pub fn progress(mut self, progress: Progress) -> Study {
        self.progress = progress;
        self
    }

    /// Whether to refuse a dataset estimated larger than the free space of the output directory
    /// (default; `--yes` turns it off).
    pub fn check_free_space(mut self, yes: bool) -> Study {
        self.check_free_space = yes;
        self
    }

    /// The plan.
    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Runs per part file of this study, or `None` for the runner's default
    /// ([`CHUNK_RUNS`], [`CHUNK_RUNS_TIMESERIES`]): a chunk of time series sized to the memory
    /// budget ([`timeseries_chunk`]), the spec's `chunk_runs`, or whole Sobol' base points
    /// ([`SOBOL_BASE_POINTS_PER_CHUNK`]).
    pub fn chunk_runs(&self) -> Result<Option<usize>, Error> {
        let plan = &self.plan;
        let chunk_runs = match plan.output().chunk_runs {
            Some(_) if self.writes_timeseries() => Some(timeseries_chunk(plan, self.memory_budget)?),
            Some(n) => Some(n),
            None if plan.output().timeseries => Some(timeseries_chunk(plan, self.memory_budget)?),
            None => None,
        };
        let sa = plan.sensitivity();
        Ok(chunk_runs.or_else(|| match sa.map(|d| d.design()) {
            Some(SaDesign::Sobol(_)) => Some(SOBOL_BASE_POINTS_PER_CHUNK * sa.map(|d| d.step()).unwrap_or(1) as usize),
            _ => None,
        }))
    }

    /// Whether the dataset gets time series (the spec asks for them and simulates the cylinder).
    fn writes_timeseries(&self) -> bool {
        self.plan.output().timeseries && self.plan.spec().model == ModelKind::Cylinder
    }

    /// Run the study into the dataset directory `out` (`--out`): check the shard against the plan,
    /// size the chunks, compare with a dataset already in `out` (an extension of it), check the
    /// free space, and run. The summary says what was done; every refusal is an [`Error`] with its
    /// exit code.
    pub fn run(&self, out: impl AsRef<Path>) -> Result<Summary, Error> {
        let out: PathBuf = out.as_ref().to_path_buf();
        let (plan, shard) = (&self.plan, self.shard);
        let spec = plan.spec();
        if shard.count as u64 > plan.len() {
            return Err(Error::flag(
                "--shard",
                format!(
                    "{}/{}: {} shards for a plan of {} runs; allowed: N in [1, {}] (at most one shard per run)",
                    shard.index,
                    shard.count,
                    shard.count,
                    plan.len(),
                    plan.len()
                ),
            ));
        }
        let timeseries = self.writes_timeseries();
        let chunk_runs = self.chunk_runs()?;
        let sa = plan.sensitivity();
        let case = |id: u64| plan.case(id);
        let tag = |id: u64| plan.design().tag(id).expect("a sampling design tags every run");
        let model = &spec.model;
        let eval = |id: u64| {
            let x = sa.expect("a test function is a sensitivity study").numbers(id);
            let y = model.eval(&x);
            (x, y)
        };
        let test_function = *model != ModelKind::Cylinder;
        let plan_sha256 = spec.plan_sha256(false);
        // A larger grid than the dataset's (a value added to an axis) keeps the dataset's runs.
        let extends = extend::check(&out, plan, &plan_sha256)?;
        if self.check_free_space {
            check_free_space(&out, plan, chunk_runs, timeseries.then(|| mean_samples(plan)), shard)?;
        }
        let ids = |first: u64, count: u64| plan.runs_from(first, count);
        let job = Job {
            runs: plan.len(),
            ids: &ids,
            case: &case,
            settings: *plan.solver(),
            audit: spec.audit,
            sample_dt: (plan.output().timeseries && !test_function).then_some(plan.output().sample_dt),
            spec_toml: spec.text.clone(),
            spec_sha256: spec.sha256.clone(),
            plan_sha256,
            extend_sha256: if spec.sobol_n().is_some() { spec.plan_sha256(true) } else { String::new() },
            sobol_n: spec.sobol_n(),
            spec_name: spec.name.clone(),
            spec_file: spec.file.display().to_string(),
            chunk_runs,
            bands: spec.resonance.clone(),
            tag: sa.map(|_| &tag as &(dyn Fn(u64) -> RowTag + Sync)),
            function: test_function.then(|| (model.inputs(), &eval as &(dyn Fn(u64) -> (Vec<f64>, f64) + Sync))),
            extends,
        };
        let opts = RunOptions { out, threads: self.threads, resume: self.resume, force: self.force, shard, progress: self.progress };
        super::run(&job, &opts)
    }
}

/// Refuse a dataset whose estimated size (`limits::dataset_bytes`, for the chunks of this shard
/// not written yet) exceeds the free space of `out`'s filesystem.
fn check_free_space(out: &Path, plan: &Plan, chunk_runs: Option<usize>, samples: Option<f64>, shard: Shard) -> Result<(), Error> {
    let Some(free) = limits::free_bytes(out) else { return Ok(()) };
    let chunk = chunk_runs.unwrap_or(CHUNK_RUNS) as u64;
    let n_chunks = plan.len().div_ceil(chunk);
    let (index, count) = (shard.index as u64, shard.count as u64);
    let mine = n_chunks.saturating_sub(index).div_ceil(count);
    let done = crate::dataset::layout::done_chunks(out).map(|d| d.iter().filter(|&&k| shard.owns(k)).count() as u64).unwrap_or(0);
    let share = mine.saturating_sub(done) as f64 / n_chunks.max(1) as f64;
    let need = limits::dataset_bytes(plan.len(), samples) * share;
    if need > free as f64 {
        return Err(Error::flag(
            "--out",
            format!(
                "the dataset needs about {} ({} of {} runs still to write{}), but the filesystem of {} has {} free; \
                 free some space, choose another --out, make it smaller (a larger sample_dt, or timeseries = false), \
                 or pass --yes to start anyway",
                limits::human_bytes(need),
                (plan.len() as f64 * share).round() as u64,
                plan.len(),
                samples.map(|s| format!(", about {s:.0} time-series samples each")).unwrap_or_default(),
                out.display(),
                limits::human_bytes(free as f64)
            ),
        ));
    }
    Ok(())
}

/// The mean samples per run of a plan with time series, over up to 1,000 runs spread evenly
/// (every `len/1000`-th valid run), picked by rank.
pub fn mean_samples(plan: &Plan) -> f64 {
    let len = plan.len();
    let step = (len / 1000).max(1);
    let dt = plan.output().sample_dt;
    let picked = len.div_ceil(step);
    (0..picked).map(|i| plan.params(plan.nth_run(i * step)).t_end / dt + 1.0).sum::<f64>() / picked.max(1) as f64
}

/// Runs per part with time series: 32, fewer for long records, so that a chunk holds at most
/// about 2e7 samples, and fewer still to keep the chunks in flight under the memory `budget`
/// (`limits::BYTES_PER_SAMPLE` per sample); or the spec's own `chunk_runs` when it fits. Checks
/// the sampling step against the longest record of the plan; a step that is too fine, or an
/// explicit chunk over the budget, is a spec error naming `output.sample_dt` (or
/// `output.chunk_runs`) at its line (line 1 when the spec does not write it) with the value that
/// would fit.
pub fn timeseries_chunk(plan: &Plan, budget: u64) -> Result<usize, Error> {
    let spec = plan.spec();
    let output = plan.output();
    let dt = output.sample_dt;
    let mut t_end = match spec.base_setting("t_end").map(|s| &s.value) {
        Some(Value::Num(x)) => *x,
        _ => Params::default().t_end,
    };
    for g in &spec.grids {
        for a in g.axes.iter().filter(|a| a.key == "t_end") {
            for v in &a.values {
                if let Value::Num(x) = v {
                    t_end = t_end.max(*x);
                }
            }
        }
    }
    let (dt_line, chunk_line) = (output.sample_dt_line.unwrap_or(1), output.chunk_runs_line.unwrap_or(1));
    let samples = limits::samples_per_run(t_end, dt);
    if samples > MAX_SAMPLES_PER_RUN {
        return Err(Error::Spec(spec.error(
            dt_line,
            Some("output.sample_dt".into()),
            format!(
                "{dt} s gives {samples:.0} samples for the longest record (t_end = {t_end} s); allowed: at most {} per run, so sample_dt ≥ {} s",
                MAX_SAMPLES_PER_RUN as u64,
                // The step that passes this limit and the memory budget's.
                limits::min_sample_dt(t_end, MAX_SAMPLES_PER_RUN.min(limits::max_samples(budget) as f64))
            ),
        )));
    }
    let default = ((2e7 / samples) as usize).clamp(1, CHUNK_RUNS_TIMESERIES);
    limits::timeseries_chunk_runs(samples, t_end, budget, default, output.chunk_runs).map_err(|refusal| match refusal {
        limits::ChunkRefusal::RunTooLarge { bytes, min_dt } => Error::Spec(spec.error(
            dt_line,
            Some("output.sample_dt".into()),
            format!(
                "{dt} s gives {samples:.0} samples for the longest record (t_end = {t_end} s): one run's time series needs about {} \
                 in flight, more than the memory budget of {} (--memory-budget); allowed: sample_dt ≥ {min_dt} s, or a larger --memory-budget",
                limits::show_bytes(bytes),
                limits::show_bytes(budget)
            ),
        )),
        limits::ChunkRefusal::ChunkTooLarge { bytes, max_runs } => Error::Spec(spec.error(
            chunk_line,
            Some("output.chunk_runs".into()),
            format!(
                "{} runs of {samples:.0} samples need about {} in flight, more than the memory budget of {} (--memory-budget); \
                 allowed: chunk_runs in [1, {max_runs}], or a larger --memory-budget",
                output.chunk_runs.unwrap_or(0),
                limits::show_bytes(bytes),
                limits::show_bytes(budget)
            ),
        )),
    })
}
