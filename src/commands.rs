//! The subcommands, as library functions: `main.rs` parses arguments and calls these.

use crate::bench;
use crate::cli::{BenchArgs, CaseArgs, SolverArgs};
use crate::columns::{columns, Cell, Record};
use crate::error::Error;
use crate::metrics::{simulate_with, MethodKind, Sampler, SolverSettings, Workspace};
use crate::model::{OilCatalog, Params, Value};
use crate::sink::{self, TimeSeries};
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
    for kv in &args.set {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| Error::flag("--set", format!("expected KEY=VALUE, got {kv:?}")))?;
        params.set_str(k.trim(), v.trim())?;
    }
    let settings = solver_settings(&args.solver)?;
    let cylinder = params.resolve(&OilCatalog::default())?;
    let mut ts = TimeSeries::default();
    let output = if args.timeseries.is_some() {
        let dt = args.sample_dt;
        let n = cylinder.inputs.t_end / dt;
        if !(dt.is_finite() && dt > 0.0) || n > 1e8 {
            return Err(Error::flag(
                "--sample-dt",
                format!("{dt} is outside the allowed range (t_end/1e8 = {}, inf)", cylinder.inputs.t_end / 1e8),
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
    Ok(if args.json { record_json(&record) } else { record_table(&record) })
}

/// Every column of a record as a table: name, value, unit.
pub fn record_table(r: &Record) -> String {
    let mut s = String::new();
    let width = columns().iter().map(|c| c.name.len()).max().unwrap_or(0);
    for c in columns() {
        let value = match r.cell(c.name) {
            Cell::F64(x) => format_f64(x),
            Cell::Bool(b) => b.to_string(),
            Cell::U64(n) => n.to_string(),
            Cell::Str(t) if t.is_empty() => "-".to_string(),
            Cell::Str(t) => t.to_string(),
        };
        let unit = if c.unit == "-" { "" } else { c.unit };
        let _ = writeln!(s, "{:<width$}  {:>22}  {}", c.name, value, unit);
    }
    s
}

fn format_f64(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x == 0.0 {
        "0".into()
    } else if x.abs() >= 1e-3 && x.abs() < 1e6 {
        format!("{x:.9}").trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{x:.9e}")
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
        Some(0) => return Err(Error::flag("--threads", "0 is outside the allowed range [1, inf)")),
        Some(n) => n,
        None => std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
    };
    if args.runs == Some(0) {
        return Err(Error::flag("--runs", "0 is outside the allowed range [1, inf)"));
    }
    let cases = bench::workload_cases(args.runs);
    let io = |e| Error::io("<stdout>", e);
    writeln!(
        out,
        "workload: {} transients (H 0.2..9.8 x 49, 3 oils, hoist/lower, 3 bores, 3 k_delta, 3 k_l); method {} rtol {:e}; median of {}",
        cases.len(),
        settings.method.as_str(),
        settings.rtol,
        args.repeat.max(1)
    )
    .map_err(io)?;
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
