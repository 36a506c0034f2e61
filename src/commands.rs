//! The subcommands, as library functions: `main.rs` parses arguments and calls these.

use crate::cli::{AnalyzeArgs, BenchArgs, CaseArgs, EnvelopeArgs, PlanArgs, RunArgs, SolverArgs, StatusArgs};
use hydrosweep::dataset::{columns, Cell, Record};
use hydrosweep::error::Error;
use hydrosweep::model::{Params, Value};
use hydrosweep::runner::case::{self, CaseOptions};
use hydrosweep::runner::{estimate, limits, scaling, status as dataset_status, Progress, Shard, StatusReport, Study};
use hydrosweep::simulate::{resonance, MethodKind, SolverSettings};
use hydrosweep::study::Plan;
use std::fmt::Write as _;

/// Solver settings from the flags, over the defaults.
pub fn solver_settings(args: &SolverArgs) -> Result<SolverSettings, Error> {
    let mut s = SolverSettings::default();
    if let Some(m) = &args.method {
        s.method = MethodKind::parse(m)
            .ok_or_else(|| Error::flag("--method", format!("unknown method {m:?}; allowed: {}", MethodKind::ALL.join(", "))))?;
    }
    // The tolerance rule: an --atol-* left unset follows --rtol (`SolverSettings::at_rtol`).
    if let Some(r) = args.rtol.filter(|r| r.is_finite() && *r > 0.0) {
        let scaled = SolverSettings::at_rtol(r);
        (s.atol_x, s.atol_v, s.atol_p) = (scaled.atol_x, scaled.atol_v, scaled.atol_p);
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
    case::check_bands(&bands, args.allow_implausible)?;
    if !matches!(args.units.as_str(), "si" | "eng") {
        return Err(Error::flag("--units", format!("{:?}: allowed values are si (m, Pa) and eng (mm, MPa)", args.units)));
    }
    let opts = CaseOptions {
        params,
        settings,
        bands,
        allow_implausible: args.allow_implausible,
        timeseries: args.timeseries.clone().map(|path| (path, args.sample_dt)),
    };
    let result = case::run_case(&opts)?;
    let record = &result.record;
    // --audit: the run and its reference side by side (the run is the same one: a run's
    // outputs depend on its inputs and settings alone).
    let audit = args.audit.then(|| hydrosweep::simulate::audit::audit(&record.cylinder, &settings));
    // Resonance against the structure's bands, after the output columns.
    let mut extra: Vec<(&str, serde_json::Value, String)> = Vec::new();
    if let Some(r) = &result.resonance {
        let d = r.margin;
        extra.push(("resonance_margin", serde_json::Number::from_f64(d).map(serde_json::Value::Number).unwrap_or(serde_json::Value::Null), format_f64(d)));
        extra.push(("resonance_band", r.band.clone().map(serde_json::Value::String).unwrap_or(serde_json::Value::Null), r.band.clone().unwrap_or_else(|| "-".into())));
        extra.push(("resonant", serde_json::Value::Bool(r.resonant), r.resonant.to_string()));
    }
    let text = if args.json && extra.is_empty() && audit.is_none() {
        record_json(record)
    } else if args.json {
        let mut v: serde_json::Value = serde_json::from_str(&record_json(record)).expect("our own JSON");
        for (k, j, _) in extra {
            v.as_object_mut().expect("an object").insert(k.to_string(), j);
        }
        if let Some(a) = &audit {
            let num = |x: f64| serde_json::Number::from_f64(x).map(serde_json::Value::Number).unwrap_or(serde_json::Value::Null);
            let checks: Vec<serde_json::Value> = a
                .checks
                .iter()
                .map(|c| serde_json::json!({"output": c.output, "value": num(c.value), "reference": num(c.reference), "error": num(c.error), "bound": c.bound, "ratio": num(c.ratio)}))
                .collect();
            v.as_object_mut().expect("an object").insert(
                "audit".into(),
                serde_json::json!({"reference_method": a.reference_method, "reference_rtol": a.reference_rtol, "check_rtol": a.check_rtol, "reference_converged": a.converged, "worst_ratio": num(a.worst()), "checks": checks}),
            );
        }
        format!("{}\n", serde_json::to_string_pretty(&v).expect("JSON"))
    } else {
        // Which docs/MODEL.md (Model extensions) terms are on, above the columns.
        let names = record.cylinder.terms().names();
        let terms = if names.is_empty() { "none (the paper model)".to_string() } else { names.join(", ") };
        let mut t = format!("terms: {terms}\n{}", record_table(record, args.units == "eng"));
        let width = columns().iter().map(|c| c.name.len()).max().unwrap_or(0);
        for (k, _, text) in extra {
            let _ = writeln!(t, "{k:<width$}  {text:>16}");
        }
        if let Some(a) = &audit {
            let _ = writeln!(
                t,
                "\naccuracy audit: reference {} at rtol {:e} (checked at {:e}: {})",
                a.reference_method,
                a.reference_rtol,
                a.check_rtol,
                if a.converged { "converged" } else { "NOT converged: not vouched for" }
            );
            let _ = writeln!(t, "{:<12}  {:>22}  {:>22}  {:>10}  {:>6}  {:>10}", "output", "value", "reference", "error", "bound", "ratio");
            for c in &a.checks {
                let _ = writeln!(t, "{:<12}  {:>22}  {:>22}  {:>10.3e}  {:>6.0e}  {:>10.3e}{}", c.output, c.value, c.reference, c.error, c.bound, c.ratio, if c.ratio > 1.0 { "  over its bound" } else { "" });
            }
        }
        t
    };
    if let Some(a) = audit.filter(|a| !(a.worst() <= 1.0)) {
        // The table first, then exit 4: the run is complete, its accuracy is not vouched for.
        print!("{text}");
        return Err(Error::AuditMissed { runs: 1, worst: a.worst(), path: std::path::PathBuf::from("(case --audit)") });
    }
    Ok(text)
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
            Cell::Str("") => "-".to_string(),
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
    let all = limits::threads_or_all(args.threads)?;
    if let Some(n) = args.runs {
        limits::check_count(n, 1, limits::MAX_BENCH_RUNS, " (every case of the workload is held in memory)").map_err(|m| Error::flag("--runs", m))?;
    }
    limits::check_count(args.repeat, 1, limits::MAX_BENCH_REPEAT, "").map_err(|m| Error::flag("--repeat", m))?;
    let overrides = parse_set(&args.set)?;
    let workload = scaling::Workload::new(args.runs, &overrides)?;
    let terms = if workload.terms.is_empty() { "none (the paper model)".to_string() } else { workload.terms.join(", ") };
    let set = if overrides.is_empty() {
        String::new()
    } else {
        format!(" (--set {})", overrides.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" "))
    };
    let io = |e| Error::io("<stdout>", e);
    writeln!(
        out,
        "workload: {} transients (H 0.2..9.8 x 49, 3 oils, hoist/lower, 3 bores, 3 k_delta, 3 k_l); terms: {terms}{set}; method {} rtol {:e}; median of {}",
        workload.cases.len(),
        settings.method.as_str(),
        settings.rtol,
        args.repeat
    )
    .map_err(io)?;
    let simd = hydrosweep::simulate::batch::SimdPath::current();
    writeln!(out, "simd: {} ({} lanes per batch, each lane a run of its own)", simd.name(), simd.lanes()).map_err(io)?;
    let s = scaling::measure_scaling(&workload.cases, &settings, all, args.repeat);
    for m in [s.one, s.many] {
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
    writeln!(out, "scaling: {:.2}x on {} threads", s.speedup(), all).map_err(io)?;
    Ok(())
}

/// `hydrosweep plan`: validate, describe, and estimate the wall time from a short calibration.
pub fn plan(args: &PlanArgs) -> Result<String, Error> {
    let threads = limits::threads_or_all(args.threads)?;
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
    let est = estimate::estimate(&plan, threads, budget)?;
    if let Some(c) = est.calibration {
        let _ = writeln!(
            text,
            "estimate: {:.3} ms per run (calibrated on {} runs{}{}), {} on {} thread{}",
            c.per_run * 1e3,
            c.runs,
            match c.timeseries_runs {
                0 => String::new(),
                k if k == c.runs => ", time series sampled and written".to_string(),
                k => format!(", time series sampled and written for {k} of them"),
            },
            if c.failed > 0 { format!(", {} of them failed", c.failed) } else { String::new() },
            limits::human_seconds(c.total_seconds),
            c.threads,
            if c.threads == 1 { "" } else { "s" }
        );
    }
    if let Some(ts) = est.timeseries {
        let _ = writeln!(
            text,
            "time series: about {:.0} samples per run, {} runs per part (memory budget {})",
            ts.samples_per_run,
            ts.chunk_runs,
            limits::show_bytes(budget)
        );
    }
    let bytes = est.dataset_bytes;
    let _ = writeln!(text, "dataset size: about {}", limits::human_bytes(bytes));
    if bytes > 4e9 {
        let _ = writeln!(
            text,
            "warning: the dataset will take about {}; check the free space under --out (a larger sample_dt, or timeseries = false, makes it smaller)",
            limits::human_bytes(bytes)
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

/// `hydrosweep run`: the flags as a [`Study`], run.
pub fn run(args: &RunArgs) -> Result<hydrosweep::runner::Summary, Error> {
    if let Some(n) = args.threads {
        limits::check_threads(n).map_err(|m| Error::flag("--threads", m))?;
    }
    let shard = Shard::from_args(args.shard.as_deref(), args.shards, |k| std::env::var(k).ok())?;
    let budget = memory_budget(args.memory_budget.as_deref())?;
    let plan = Plan::from_file_allowing(&args.spec, args.yes, args.allow_implausible)?;
    let mut study = Study::new(plan)
        .resume(args.resume)
        .force(args.force)
        .shard(shard)
        .memory_budget(budget)
        .progress(if args.quiet { Progress::Quiet } else { Progress::Auto })
        .check_free_space(!args.yes);
    if let Some(n) = args.threads {
        study = study.threads(n);
    }
    study.run(&args.out)
}

/// `hydrosweep status`: the report as text (the caller exits by [`StatusReport::check`]).
pub fn status(args: &StatusArgs) -> Result<(StatusReport, String), Error> {
    let report = dataset_status::status_report(&args.dir, args.verify)?;
    let s = &report.status;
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
    let (planned, done, failed) = report.totals();
    let _ = writeln!(text, "{:>7}  {:>12}  {:>12}  {:>10}  {:>12}", "all", planned, done, failed, planned - done);
    if report.extension_in_progress {
        let _ = writeln!(
            text,
            "an extension to a larger plan is under way: the earlier runs wait in {} until every part of this plan is written \
             (`run SPEC --resume` with this spec finishes it)",
            args.dir.join(hydrosweep::runner::extend::PREVIOUS).display()
        );
    }
    if !report.stale_tmp.is_empty() {
        let _ = writeln!(
            text,
            "stale temporary directories of dead processes on this host: {} (`run --resume` removes them)",
            report.stale_tmp.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
        );
    }
    match report.audit {
        Some((runs, worst)) => {
            let verdict = if worst <= 1.0 { "every output within its MODEL.md bound" } else { "a run misses its bound: not vouched for (exit 4)" };
            let _ = writeln!(text, "accuracy audit: {runs} runs re-run at reference settings, worst ratio to bound {worst:.3}: {verdict}");
        }
        None => {
            let _ = writeln!(text, "accuracy audit: none (off, or not yet written: the dataset is incomplete)");
        }
    }
    if s.damaged.is_empty() {
        let _ = writeln!(text, "parts: every part present matches its checksum record ({})", if args.verify { "sha256 of every byte, size, rows, run_ids, plan" } else { "size, rows, run_ids, plan; --verify also hashes every byte" });
    } else {
        let _ = writeln!(text, "damaged parts (not counted as done; `run SPEC --resume` moves them to {} and recomputes them): {}", args.dir.join(hydrosweep::dataset::index::DAMAGED).display(), s.damaged.len());
        for d in &s.damaged {
            let _ = writeln!(text, "  {d}");
        }
    }
    Ok((report, text))
}

/// `hydrosweep analyze`: the report (warnings already on stderr), or the error of a bad flag
/// naming it.
pub fn analyze(args: &AnalyzeArgs) -> Result<hydrosweep::analyze::Report, Error> {
    use hydrosweep::analyze::{self, AnalyzeError};
    dataset_status::require_dir(&args.dir)?;
    if !(args.conf > 0.0 && args.conf < 1.0) {
        return Err(Error::flag("--conf", format!("{} is outside the allowed range (0, 1)", args.conf)));
    }
    let outputs = comma_list(args.outputs.as_deref());
    if outputs.as_ref().is_some_and(|v| v.is_empty()) {
        return Err(Error::flag("--outputs", "no output named; give comma-separated column names"));
    }
    let memory_budget = Some(memory_budget(args.memory_budget.as_deref())?);
    limits::check_count(args.resamples, 0, limits::MAX_RESAMPLES, " (0: no bootstrap)").map_err(|m| Error::flag("--resamples", m))?;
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

/// A comma-separated flag's items, trimmed, the empty ones dropped.
fn comma_list(items: Option<&[String]>) -> Option<Vec<String>> {
    items.map(|v| v.iter().map(|s| s.trim().to_string()).filter(|s| !s.is_empty()).collect())
}

/// `hydrosweep envelope`: the design envelope of a grid dataset.
pub fn envelope(args: &EnvelopeArgs) -> Result<hydrosweep::envelope::Envelope, Error> {
    dataset_status::require_dir(&args.dir)?;
    let opts = hydrosweep::envelope::Options { design: comma_list(args.design.as_deref()), spec: args.spec.clone() };
    Ok(hydrosweep::envelope::envelope(&args.dir, &opts)?)
}
