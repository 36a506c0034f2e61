//! The subcommands, as library functions: `main.rs` parses arguments and calls these.

use crate::cli::{AnalyzeArgs, BenchArgs, EnvelopeArgs, CaseArgs, PlanArgs, RunArgs, SolverArgs, StatusArgs};
use hydrosweep::bench;
use hydrosweep::dataset::parquet::{self as sink, TimeSeries};
use hydrosweep::dataset::{columns, Cell, Record};
use hydrosweep::error::Error;
use hydrosweep::model::{OilCatalog, Params, Value};
use hydrosweep::runner::{self, limits, Shard};
use hydrosweep::simulate::{resonance, simulate_with, MethodKind, Sampler, SolverSettings, Workspace};
use hydrosweep::study::sensitivity::SaDesign;
use hydrosweep::study::spec::ModelKind;
use hydrosweep::study::Plan;
use std::fmt::Write as _;

/// Solver settings from the flags, over the defaults.
pub fn solver_settings(args: &SolverArgs) -> Result<SolverSettings, Error> {
    let mut s = SolverSettings::default();
    if let Some(m) = &args.method {
        s.method = MethodKind::parse(m)
            .ok_or_else(|| Error::flag("--method", format!("unknown method {m:?}; allowed: {}", MethodKind::ALL.join(", "))))?;
    }
    for (flag, value, slot, allowed) in [
        ("--rtol", args.rtol, &mut s.rtol, (1e-15, 1.0)),
        ("--atol-x", args.atol_x, &mut s.atol_x, (0.0, f64::INFINITY)),
        ("--atol-v", args.atol_v, &mut s.atol_v, (0.0, f64::INFINITY)),
        ("--atol-p", args.atol_p, &mut s.atol_p, (0.0, f64::INFINITY)),
    ] {
        if let Some(v) = value {
            if !(v.is_finite() && v > allowed.0 && v < allowed.1) {
                return Err(Error::flag(flag, format!("{v} is outside the allowed range ({:e}, {:e})", allowed.0, allowed.1)));
            }
            *slot = v;
        }
    }
    s.validate().map_err(|e| Error::flag(&format!("--{}", e.key.replace('_', "-")), e.to_string()))?;
    Ok(s)
}

/// `hydrosweep case`: one run, every output column.
pub fn case(args: &CaseArgs) -> Result<String, Error> {
    let mut params = Params::default();
    params.set("H", Value::Num(args.h))?;
    params.set("direction", Value::Str(args.direction.clone()))?;
    if let Some(oil) = &args.oil {
        params.set("oil", Value::Str(oil.clone()))?;
    }
    for (k, v) in parse_set(&args.set)? {
        params.set_str(&k, &v)?;
    }
    let settings = solver_settings(&args.solver)?;
    let bands = args.band.iter().map(|b| parse_band(b)).collect::<Result<Vec<_>, _>>()?;
    let (lo, hi) = hydrosweep::study::spec::BAND_PLAUSIBLE_HZ;
    if let Some((a, b)) = bands.iter().find(|(a, b)| !args.allow_implausible && !(*a >= lo && *b <= hi)) {
        let hint = if *b > hi && b * 1e-3 <= hi && a * 1e-3 >= lo { format!(": did you mean mHz? (give Hz: --band {}:{})", a * 1e-3, b * 1e-3) } else { String::new() };
        return Err(Error::flag("--band", format!("{a}:{b} Hz is outside the plausible range [{lo}, {hi}] Hz{hint}; if it is intended, pass --allow-implausible")));
    }
    if !matches!(args.units.as_str(), "si" | "eng") {
        return Err(Error::flag("--units", format!("{:?}: allowed values are si (m, Pa) and eng (mm, MPa)", args.units)));
    }
    let cylinder = params.resolve(&OilCatalog::default())?;
    if !args.allow_implausible {
        cylinder.inputs.check_plausible()?;
    }
    let mut ts = TimeSeries::default();
    let output = if args.timeseries.is_some() {
        let dt = args.sample_dt;
        let n = cylinder.inputs.t_end / dt;
        if !(dt.is_finite() && dt > 0.0) || n + 1.0 > MAX_SAMPLES_PER_RUN {
            return Err(Error::flag(
                "--sample-dt",
                format!(
                    "{dt} is outside the allowed range [{}, inf) s (at most {} samples per run of t_end = {} s)",
                    limits::min_sample_dt(cylinder.inputs.t_end, MAX_SAMPLES_PER_RUN),
                    MAX_SAMPLES_PER_RUN as u64,
                    cylinder.inputs.t_end
                ),
            ));
        }
        let mut sink = |t: f64, y: &[f64; 4]| ts.push(0, t, y);
        simulate_with(&cylinder, &settings, &mut Workspace::default(), Some(Sampler { dt, sink: &mut sink }))
    } else {
        simulate_with(&cylinder, &settings, &mut Workspace::default(), None)
    };
    let record = Record { run_id: 0, cylinder, output };
    if let Some(path) = &args.timeseries {
        let meta = sink::file_metadata(None, None, TimeSeries::units_json());
        sink::write_parquet_atomic(path, TimeSeries::schema(), &[ts.batch()], meta)?;
    }
    // Resonance against the structure's bands, after the output columns.
    let mut extra: Vec<(&str, serde_json::Value, String)> = Vec::new();
    if !bands.is_empty() {
        let (d, i) = resonance::margin(record.output.linear.f_d_lin, record.output.f_sim, &bands);
        let band = i.map(|i| resonance::band_name(bands[i]));
        extra.push(("resonance_margin", serde_json::Number::from_f64(d).map(serde_json::Value::Number).unwrap_or(serde_json::Value::Null), format_f64(d)));
        extra.push(("resonance_band", band.clone().map(serde_json::Value::String).unwrap_or(serde_json::Value::Null), band.unwrap_or_else(|| "-".into())));
        extra.push(("resonant", serde_json::Value::Bool(d <= 0.0), (d <= 0.0).to_string()));
    }
    Ok(if args.json && extra.is_empty() {
        record_json(&record)
    } else if args.json {
        let mut v: serde_json::Value = serde_json::from_str(&record_json(&record)).expect("our own JSON");
        for (k, j, _) in extra {
            v.as_object_mut().expect("an object").insert(k.to_string(), j);
        }
        format!("{}\n", serde_json::to_string_pretty(&v).expect("JSON"))
    } else {
        // Which docs/MODEL.md (Model extensions) terms are on, above the columns.
        let names = record.cylinder.terms().names();
        let terms = if names.is_empty() { "none (the paper model)".to_string() } else { names.join(", ") };
        let mut t = format!("terms: {terms}\n{}", record_table(&record, args.units == "eng"));
        let width = columns().iter().map(|c| c.name.len()).max().unwrap_or(0);
        for (k, _, text) in extra {
            let _ = writeln!(t, "{k:<width$}  {text:>16}");
        }
        t
    })
}

/// The `--set KEY=VALUE` flags as (key, value) pairs, trimmed, in order.
fn parse_set(set: &[String]) -> Result<Vec<(String, String)>, Error> {
    set.iter()
        .map(|kv| {
            kv.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| Error::flag("--set", format!("expected KEY=VALUE, got {kv:?}")))
        })
        .collect()
}

/// `--band LO:HI` in Hz, 0 < LO < HI.
fn parse_band(text: &str) -> Result<resonance::Band, Error> {
    let bad = || Error::flag("--band", format!("{text:?} is not LO:HI in Hz with 0 < LO < HI (e.g. --band 3.0:4.5)"));
    let (lo, hi) = text.split_once(':').ok_or_else(bad)?;
    let (lo, hi): (f64, f64) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
    if !(lo > 0.0 && hi > lo && hi.is_finite()) {
        return Err(bad());
    }
    Ok((lo, hi))
}

/// Every column of a record as a table: name, value, unit. `eng`: lengths in mm, speeds in
/// mm/s, pressures in MPa (engineering units); otherwise SI.
pub fn record_table(r: &Record, eng: bool) -> String {
    let mut s = String::new();
    let width = columns().iter().map(|c| c.name.len()).max().unwrap_or(0);
    for c in columns() {
        let (scale, unit) = display_unit(c.unit, eng);
        let value = match r.cell(c.name) {
            Cell::F64(x) => format_f64(x * scale),
            Cell::Bool(b) => b.to_string(),
            Cell::U64(n) => n.to_string(),
            Cell::Str(t) if t.is_empty() => "-".to_string(),
            Cell::Str(t) => t.to_string(),
        };
        let unit = if unit == "-" { "" } else { unit };
        let _ = writeln!(s, "{:<width$}  {:>16}  {}", c.name, value, unit);
    }
    s
}

/// The factor and unit a value of SI unit `unit` is shown in.
fn display_unit(unit: &str, eng: bool) -> (f64, &str) {
    match (eng, unit) {
        (true, "m") => (1e3, "mm"),
        (true, "m/s") => (1e3, "mm/s"),
        (true, "Pa") => (1e-6, "MPa"),
        (_, u) => (1.0, u),
    }
}

/// One number format for the table: 7 significant digits, plain between 1e-3 and 1e6, else
/// engineering notation (the exponent a multiple of 3).
fn format_f64(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let trim = |t: String| if t.contains('.') { t.trim_end_matches('0').trim_end_matches('.').to_string() } else { t };
    let digits = |m: f64| (6 - m.abs().log10().floor() as i32).clamp(0, 12) as usize;
    if x.abs() >= 1e-3 && x.abs() < 1e6 {
        trim(format!("{x:.*}", digits(x)))
    } else {
        let e3 = 3 * (x.abs().log10().floor() as i32).div_euclid(3);
        let m = x / 10f64.powi(e3);
        format!("{}e{e3}", trim(format!("{m:.*}", digits(m))))
    }
}

/// Every column of a record as one JSON object (NaN as null).
pub fn record_json(r: &Record) -> String {
    let mut map = serde_json::Map::new();
    for c in columns() {
        let v = match r.cell(c.name) {
            Cell::F64(x) => serde_json::Number::from_f64(x).map(serde_json::Value::Number).unwrap_or(serde_json::Value::Null),
            Cell::Bool(b) => serde_json::Value::Bool(b),
            Cell::U64(n) => serde_json::Value::from(n),
            Cell::Str(t) => serde_json::Value::String(t.to_string()),
        };
        map.insert(c.name.to_string(), v);
    }
    serde_json::to_string_pretty(&serde_json::Value::Object(map)).expect("JSON of plain values")
}

/// `hydrosweep bench`: the standard workload on 1 thread and on all threads, side by side.
pub fn bench(args: &BenchArgs, mut out: impl std::io::Write) -> Result<(), Error> {
    let settings = solver_settings(&args.solver)?;
    let all = match args.threads {
        Some(n) => {
            limits::check_threads(n).map_err(|m| Error::flag("--threads", m))?;
            n
        }
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    if args.runs == Some(0) {
        return Err(Error::flag("--runs", "0 is outside the allowed range [1, inf)"));
    }
    let overrides = parse_set(&args.set)?;
    let cases = bench::workload_cases_with(args.runs, &overrides).map_err(|e| Error::flag("--set", e.to_string()))?;
    // The extension terms that are on in any case (the overrides apply to all of them alike).
    let mut names: Vec<&str> = Vec::new();
    for c in &cases {
        for n in c.terms().names() {
            if !names.contains(&n) {
                names.push(n);
            }
        }
    }
    let terms = if names.is_empty() { "none (the paper model)".to_string() } else { names.join(", ") };
    let set = if overrides.is_empty() {
        String::new()
    } else {
        format!(" (--set {})", overrides.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" "))
    };
    let io = |e| Error::io("<stdout>", e);
    writeln!(
        out,
        "workload: {} transients (H 0.2..9.8 x 49, 3 oils, hoist/lower, 3 bores, 3 k_delta, 3 k_l); terms: {terms}{set}; method {} rtol {:e}; median of {}",
        cases.len(),
        settings.method.as_str(),
        settings.rtol,
        args.repeat.max(1)
    )
    .map_err(io)?;
    let simd = hydrosweep::simulate::batch::SimdPath::current();
    writeln!(out, "simd: {} ({} lanes per batch, each lane a run of its own)", simd.name(), simd.lanes()).map_err(io)?;
    // Warm up (page in, thread pools), then interleave the two measurements.
    let _ = bench::measure(&cases[..cases.len().min(200)], &settings, all);
    let mut one = Vec::new();
    let mut many = Vec::new();
    for _ in 0..args.repeat.max(1) {
        one.push(bench::measure(&cases, &settings, 1));
        many.push(bench::measure(&cases, &settings, all));
    }
    let med = |mut v: Vec<bench::Measurement>| {
        v.sort_by(|a, b| a.seconds.total_cmp(&b.seconds));
        v[v.len() / 2]
    };
    let (one, many) = (med(one), med(many));
    for m in [one, many] {
        writeln!(
            out,
            "threads {:>3}: {:>10.0} transients/s  {:>8.3e} RHS/s  {:>7.1} steps/transient  {:>5.2} rejected/transient  {:>6.3} s  failures {}",
            m.threads,
            m.transients_per_s(),
            m.rhs_per_s(),
            m.steps_per_transient(),
            m.n_rejected as f64 / m.transients as f64,
            m.seconds,
            m.failures
        )
        .map_err(io)?;
    }
    writeln!(out, "scaling: {:.2}x on {} threads", many.transients_per_s() / one.transients_per_s(), all).map_err(io)?;
    Ok(())
}

/// `hydrosweep plan`: validate, describe, and estimate the wall time from a short calibration.
pub fn plan(args: &PlanArgs) -> Result<String, Error> {
    let threads = match args.threads {
        Some(n) => {
            limits::check_threads(n).map_err(|m| Error::flag("--threads", m))?;
            n
        }
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    let budget = memory_budget(args.memory_budget.as_deref())?;
    let plan = Plan::from_file_allowing(&args.spec, args.yes, args.allow_implausible)?;
    let mut text = plan.describe();
    {
        use hydrosweep::study::criteria::spec_num;
        let spec = plan.spec();
        if !spec.resonance.is_empty() {
            let bands: Vec<String> = spec.resonance.iter().map(|(a, b)| format!("[{}, {}]", spec_num(*a), spec_num(*b))).collect();
            let _ = writeln!(text, "resonance: bands = [{}] Hz", bands.join(", "));
        }
        for c in &spec.criteria {
            let _ = writeln!(text, "criterion: {}", c.to_spec());
        }
        if let Some(e) = &spec.envelope {
            let design: Vec<&str> = e.design.to_vec();
            let operating: Vec<&str> = spec.varying_keys().into_iter().filter(|k| !design.contains(k)).collect();
            let _ = writeln!(
                text,
                "envelope: design = [{}]; operating conditions: {}",
                design.iter().map(|k| format!("{k:?}")).collect::<Vec<_>>().join(", "),
                if operating.is_empty() { "none".to_string() } else { operating.join(", ") }
            );
        }
    }
    // Calibration: up to 64 runs spread evenly over the plan, on one thread. The run ids are
    // picked by rank, never listed: memory does not grow with the plan.
    let len = plan.len();
    // (A test function costs nothing to calibrate: it is evaluated, not simulated.)
    let n_cal = if plan.spec().model == ModelKind::Cylinder { len.min(64) } else { 0 };
    if n_cal > 0 {
        let mut ws = Workspace::default();
        // With time series the cost of sampling them and writing them (as `run` does: on long
        // records that, not the integration, is most of the cost) is measured on the first runs
        // of the calibration that fit one part under the memory budget, and added per run.
        let ts_dt = plan.output().timeseries.then(|| plan.output().sample_dt);
        let ts_runs = match ts_dt {
            Some(_) => (timeseries_chunk(&plan, budget)? as u64).min(n_cal),
            None => 0,
        };
        let ids: Vec<u64> = (0..n_cal).map(|i| plan.nth_run((i as u128 * len as u128 / n_cal as u128) as u64)).collect();
        let mut failed = 0;
        let start = std::time::Instant::now();
        let mut plain_first = 0.0; // seconds of the first ts_runs runs without time series
        for (i, &id) in ids.iter().enumerate() {
            let cyl = plan.case(id).map_err(|e| Error::Spec(plan.explain(id, &e)))?;
            failed += (simulate_with(&cyl, plan.solver(), &mut ws, None).status == hydrosweep::Status::Failed) as usize;
            if i as u64 + 1 == ts_runs {
                plain_first = start.elapsed().as_secs_f64();
            }
        }
        let mut per_run = start.elapsed().as_secs_f64() / n_cal as f64;
        if let (Some(dt), true) = (ts_dt, ts_runs > 0) {
            let scratch = tempfile::tempdir().map_err(|e| Error::io(std::env::temp_dir(), e))?;
            let mut ts = TimeSeries::default();
            let start = std::time::Instant::now();
            for &id in &ids[..ts_runs as usize] {
                let cyl = plan.case(id).map_err(|e| Error::Spec(plan.explain(id, &e)))?;
                let mut sink = |t: f64, y: &[f64; 4]| ts.push(id, t, y);
                simulate_with(&cyl, plan.solver(), &mut ws, Some(Sampler { dt, sink: &mut sink }));
            }
            let path = scratch.path().join("calibration.parquet");
            let meta = sink::file_metadata(None, None, TimeSeries::units_json());
            sink::write_parquet_atomic(&path, TimeSeries::schema(), &[ts.batch()], meta)?;
            per_run += ((start.elapsed().as_secs_f64() - plain_first) / ts_runs as f64).max(0.0);
        }
        let total = per_run * len as f64 / threads as f64;
        let _ = writeln!(
            text,
            "estimate: {:.3} ms per run (calibrated on {n_cal} runs{}{}), {} on {threads} thread{}",
            per_run * 1e3,
            match ts_runs {
                0 => String::new(),
                k if k == n_cal => ", time series sampled and written".to_string(),
                k => format!(", time series sampled and written for {k} of them"),
            },
            if failed > 0 { format!(", {failed} of them failed") } else { String::new() },
            human_seconds(total),
            if threads == 1 { "" } else { "s" }
        );
    }
    let samples = if plan.output().timeseries && plan.spec().model == ModelKind::Cylinder {
        // The same checks as `run`: a too-fine sample_dt, or a chunk over the memory budget, is refused here too.
        let chunk = timeseries_chunk(&plan, budget)?;
        let samples = mean_samples(&plan);
        let _ = writeln!(text, "time series: about {samples:.0} samples per run, {chunk} runs per part (memory budget {})", limits::show_bytes(budget));
        Some(samples)
    } else {
        None
    };
    let bytes = limits::dataset_bytes(len, samples);
    let _ = writeln!(text, "dataset size: about {}", human_bytes(bytes));
    if bytes > 4e9 {
        let _ = writeln!(
            text,
            "warning: the dataset will take about {}; check the free space under --out (a larger sample_dt, or timeseries = false, makes it smaller)",
            human_bytes(bytes)
        );
    }
    Ok(text)
}

/// `--memory-budget SIZE`, or the default.
fn memory_budget(flag: Option<&str>) -> Result<u64, Error> {
    match flag {
        Some(t) => limits::parse_bytes(t).map_err(|m| Error::flag("--memory-budget", m)),
        None => Ok(limits::DEFAULT_MEMORY_BUDGET),
    }
}

/// The mean samples per run of a plan with time series, over up to 1,000 runs spread evenly
/// (every `len/1000`-th valid run), picked by rank.
fn mean_samples(plan: &Plan) -> f64 {
    let len = plan.len();
    let step = (len / 1000).max(1);
    let dt = plan.output().sample_dt;
    let picked = len.div_ceil(step);
    (0..picked).map(|i| plan.params(plan.nth_run(i * step)).t_end / dt + 1.0).sum::<f64>() / picked.max(1) as f64
}

fn human_bytes(b: f64) -> String {
    match b {
        b if b < 1e6 => format!("{:.0} kB", b / 1e3),
        b if b < 1e9 => format!("{:.1} MB", b / 1e6),
        b => format!("{:.1} GB", b / 1e9),
    }
}

fn human_seconds(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// The most samples one run may have (t_end/sample_dt).
pub const MAX_SAMPLES_PER_RUN: f64 = 1e7;

/// Runs per part with time series: 32, fewer for long records, so that a chunk holds at most
/// about 2e7 samples, and fewer still to keep the chunks in flight under the memory `budget`
/// (`limits::BYTES_PER_SAMPLE` per sample); or the spec's own `chunk_runs` when it fits. Checks
/// the sampling step against the longest record of the plan; a step that is too fine, or an
/// explicit chunk over the budget, is a spec error naming `output.sample_dt` (or
/// `output.chunk_runs`) with the value that would fit.
fn timeseries_chunk(plan: &Plan, budget: u64) -> Result<usize, Error> {
    let spec = plan.spec();
    let dt = plan.output().sample_dt;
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
    let line_of = |key: &str| spec.text.lines().position(|l| l.trim_start().starts_with(key)).map(|i| i + 1).unwrap_or(1);
    let samples = limits::samples_per_run(t_end, dt);
    if samples > MAX_SAMPLES_PER_RUN {
        return Err(Error::Spec(spec.error(
            line_of("sample_dt"),
            Some("output.sample_dt".into()),
            format!(
                "{dt} s gives {samples:.0} samples for the longest record (t_end = {t_end} s); allowed: at most {} per run, so sample_dt ≥ {} s",
                MAX_SAMPLES_PER_RUN as u64,
                // The step that passes this limit and the memory budget's.
                limits::min_sample_dt(t_end, MAX_SAMPLES_PER_RUN.min(limits::max_samples(budget) as f64))
            ),
        )));
    }
    let default = ((2e7 / samples) as usize).clamp(1, runner::CHUNK_RUNS_TIMESERIES);
    limits::timeseries_chunk_runs(samples, t_end, budget, default, plan.output().chunk_runs).map_err(|refusal| match refusal {
        limits::ChunkRefusal::RunTooLarge { bytes, min_dt } => Error::Spec(spec.error(
            line_of("sample_dt"),
            Some("output.sample_dt".into()),
            format!(
                "{dt} s gives {samples:.0} samples for the longest record (t_end = {t_end} s): one run's time series needs about {} \
                 in flight, more than the memory budget of {} (--memory-budget); allowed: sample_dt ≥ {min_dt} s, or a larger --memory-budget",
                limits::show_bytes(bytes),
                limits::show_bytes(budget)
            ),
        )),
        limits::ChunkRefusal::ChunkTooLarge { bytes, max_runs } => Error::Spec(spec.error(
            line_of("chunk_runs"),
            Some("output.chunk_runs".into()),
            format!(
                "{} runs of {samples:.0} samples need about {} in flight, more than the memory budget of {} (--memory-budget); \
                 allowed: chunk_runs in [1, {max_runs}], or a larger --memory-budget",
                plan.output().chunk_runs.unwrap_or(0),
                limits::show_bytes(bytes),
                limits::show_bytes(budget)
            ),
        )),
    })
}

/// `hydrosweep run`.
pub fn run(args: &RunArgs) -> Result<runner::Summary, Error> {
    if let Some(n) = args.threads {
        limits::check_threads(n).map_err(|m| Error::flag("--threads", m))?;
    }
    let shard = Shard::from_args(args.shard.as_deref(), args.shards, |k| std::env::var(k).ok())?;
    let budget = memory_budget(args.memory_budget.as_deref())?;
    let plan = Plan::from_file_allowing(&args.spec, args.yes, args.allow_implausible)?;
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
    let timeseries = plan.output().timeseries && spec.model == ModelKind::Cylinder;
    let chunk_runs = match plan.output().chunk_runs {
        Some(_) if timeseries => Some(timeseries_chunk(&plan, budget)?),
        Some(n) => Some(n),
        None if plan.output().timeseries => Some(timeseries_chunk(&plan, budget)?),
        None => None,
    };
    let sa = plan.sensitivity();
    // A Sobol' study is cut into chunks of whole base points (256 of them), the same for every
    // n, so that extending n with --resume keeps every earlier part.
    let chunk_runs = chunk_runs.or_else(|| match sa.map(|d| d.design()) {
        Some(SaDesign::Sobol(_)) => Some(256 * sa.map(|d| d.step()).unwrap_or(1) as usize),
        _ => None,
    });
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
    let extends = runner::extend::check(&args.out, &plan, &plan_sha256)?;
    if !args.yes {
        check_free_space(&args.out, &plan, chunk_runs, timeseries.then(|| mean_samples(&plan)), shard)?;
    }
    let ids = |first: u64, count: u64| plan.runs_from(first, count);
    let job = runner::Job {
        runs: plan.len(),
        ids: &ids,
        case: &case,
        settings: *plan.solver(),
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
        tag: sa.map(|_| &tag as &(dyn Fn(u64) -> hydrosweep::study::design::RowTag + Sync)),
        function: test_function.then(|| (model.inputs(), &eval as &(dyn Fn(u64) -> (Vec<f64>, f64) + Sync))),
        extends,
    };
    let opts = runner::RunOptions {
        out: args.out.clone(),
        threads: args.threads,
        resume: args.resume,
        force: args.force,
        shard,
        progress: if args.quiet { runner::Progress::Quiet } else { runner::Progress::Auto },
    };
    runner::run(&job, &opts)
}

/// Refuse a dataset whose estimated size (`limits::dataset_bytes`, for the chunks of this shard
/// not written yet) exceeds the free space of `out`'s filesystem; `--yes` skips this check.
fn check_free_space(out: &std::path::Path, plan: &Plan, chunk_runs: Option<usize>, samples: Option<f64>, shard: Shard) -> Result<(), Error> {
    let Some(free) = limits::free_bytes(out) else { return Ok(()) };
    let chunk = chunk_runs.unwrap_or(runner::CHUNK_RUNS) as u64;
    let n_chunks = plan.len().div_ceil(chunk);
    let (index, count) = (shard.index as u64, shard.count as u64);
    let mine = n_chunks.saturating_sub(index).div_ceil(count);
    let done = hydrosweep::dataset::layout::done_chunks(out).map(|d| d.iter().filter(|&&k| shard.owns(k)).count() as u64).unwrap_or(0);
    let share = mine.saturating_sub(done) as f64 / n_chunks.max(1) as f64;
    let need = limits::dataset_bytes(plan.len(), samples) * share;
    if need > free as f64 {
        return Err(Error::flag(
            "--out",
            format!(
                "the dataset needs about {} ({} of {} runs still to write{}), but the filesystem of {} has {} free; \
                 free some space, choose another --out, make it smaller (a larger sample_dt, or timeseries = false), \
                 or pass --yes to start anyway",
                human_bytes(need),
                (plan.len() as f64 * share).round() as u64,
                plan.len(),
                samples.map(|s| format!(", about {s:.0} time-series samples each")).unwrap_or_default(),
                out.display(),
                human_bytes(free as f64)
            ),
        ));
    }
    Ok(())
}

/// What `status` found.
#[derive(Debug, Clone, PartialEq)]
pub struct StatusReport {
    pub text: String,
    pub planned: u64,
    pub done: u64,
    pub failed: u64,
    pub missing: u64,
    /// Damaged parts, one line each (exit 1).
    pub damaged: Vec<String>,
}

/// `hydrosweep status`.
pub fn status(args: &StatusArgs) -> Result<StatusReport, Error> {
    if !args.dir.is_dir() {
        return Err(Error::flag("DIR", format!("{} is not a directory (give the --out of `hydrosweep run`)", args.dir.display())));
    }
    if std::fs::read_dir(&args.dir).map_err(|e| Error::io(&args.dir, e))?.next().is_none() {
        return Err(Error::flag(
            "DIR",
            format!("{} is empty: it holds no dataset (give the --out of `hydrosweep run`)", args.dir.display()),
        ));
    }
    let s = runner::status_verified(&args.dir, args.verify)?;
    let mut text = String::new();
    let _ = writeln!(text, "dataset: {} (spec {}, sha256 {})", args.dir.display(), s.spec_name, s.spec_sha256);
    let _ = writeln!(text, "{:>7}  {:>12}  {:>12}  {:>10}  {:>12}", "shard", "planned", "done", "failed", "missing");
    for (i, sh) in s.shards.iter().enumerate() {
        let _ = writeln!(text, "{:>7}  {:>12}  {:>12}  {:>10}  {:>12}", format!("{i}/{}", s.shard_count), sh.planned, sh.done, sh.failed, sh.planned - sh.done);
    }
    if s.shard_count > s.shards.len() {
        let _ = writeln!(
            text,
            "{:>7}  shards {}..{} of {} have no part planned (the plan has {} part(s))",
            "",
            s.shards.len(),
            s.shard_count - 1,
            s.shard_count,
            s.shards.len()
        );
    }
    let (planned, done, failed) = s.shards.iter().fold((0, 0, 0), |a, sh| (a.0 + sh.planned, a.1 + sh.done, a.2 + sh.failed));
    let _ = writeln!(text, "{:>7}  {:>12}  {:>12}  {:>10}  {:>12}", "all", planned, done, failed, planned - done);
    if runner::extend::in_progress(&args.dir) {
        let _ = writeln!(
            text,
            "an extension to a larger plan is under way: the earlier runs wait in {} until every part of this plan is written \
             (`run SPEC --resume` with this spec finishes it)",
            args.dir.join(runner::extend::PREVIOUS).display()
        );
    }
    let stale = hydrosweep::dataset::layout::stale_tmp_dirs(&args.dir);
    if !stale.is_empty() {
        let _ = writeln!(
            text,
            "stale temporary directories of dead processes on this host: {} (`run --resume` removes them)",
            stale.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    if s.damaged.is_empty() {
        let _ = writeln!(text, "parts: every part present matches its checksum record ({})", if args.verify { "sha256 of every byte, size, rows, run_ids, plan" } else { "size, rows, run_ids, plan; --verify also hashes every byte" });
    } else {
        let _ = writeln!(text, "damaged parts (not counted as done; `run SPEC --resume` moves them to {} and recomputes them): {}", args.dir.join(hydrosweep::dataset::index::DAMAGED).display(), s.damaged.len());
        for d in &s.damaged {
            let _ = writeln!(text, "  {d}");
        }
    }
    Ok(StatusReport { text, planned, done, failed, missing: planned - done, damaged: s.damaged })
}

/// `hydrosweep analyze`: the report (warnings already on stderr), or the error of a bad flag
/// naming it.
pub fn analyze(args: &AnalyzeArgs) -> Result<hydrosweep::analyze::Report, Error> {
    use hydrosweep::analyze::{self, AnalyzeError};
    if !args.dir.is_dir() {
        return Err(Error::flag("DIR", format!("{} is not a directory (give the --out of `hydrosweep run`)", args.dir.display())));
    }
    if !(args.conf > 0.0 && args.conf < 1.0) {
        return Err(Error::flag("--conf", format!("{} is outside the allowed range (0, 1)", args.conf)));
    }
    let outputs = args.outputs.as_ref().map(|v| v.iter().map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect::<Vec<_>>());
    if outputs.as_ref().is_some_and(|v| v.is_empty()) {
        return Err(Error::flag("--outputs", "no output named; give comma-separated column names"));
    }
    let memory_budget = Some(memory_budget(args.memory_budget.as_deref())?);
    let opts = analyze::Options { resamples: args.resamples, conf_level: args.conf, seed: args.seed, outputs, convergence: true, memory_budget, pce: args.pce };
    let report = analyze::analyze(&args.dir, &opts).map_err(|e| match e {
        AnalyzeError::BadOutput(m) => Error::flag("--outputs", m),
        AnalyzeError::BadOption { name, reason } if name.starts_with("--") => Error::flag(name, reason),
        other => Error::from(other),
    })?;
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    Ok(report)
}

/// `hydrosweep envelope`: the design envelope of a grid dataset.
pub fn envelope(args: &EnvelopeArgs) -> Result<hydrosweep::envelope::Envelope, Error> {
    if !args.dir.is_dir() {
        return Err(Error::flag("DIR", format!("{} is not a directory (give the --out of `hydrosweep run`)", args.dir.display())));
    }
    let design = args.design.as_ref().map(|v| v.iter().map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect::<Vec<_>>());
    let opts = hydrosweep::envelope::Options { design, spec: args.spec.clone() };
    Ok(hydrosweep::envelope::envelope(&args.dir, &opts)?)
}
