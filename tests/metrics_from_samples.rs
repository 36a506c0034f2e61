//! The metric definitions of docs/MODEL.md, checked independently: a run's continuous output
//! is sampled finely through the time-series path (`hydrosweep case --timeseries F --sample-dt
//! 1e-4`), every post-stop metric is recomputed from the samples by the MODEL.md definition
//! (extrema refined between samples), and compared with the run's own columns.
//!
//! The samples are read from the same dense output the run measures itself on, so the two agree
//! far below the solver's tolerance: the tolerances below bound the error of the recomputation
//! (interpolation between samples 0.1 ms apart), not the solver's.

use arrow::array::{AsArray, RecordBatch};
use arrow::datatypes::Float64Type;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::process::Command;

const DT: f64 = 1e-4;

/// One run: its columns (numbers exactly as printed, NaN for null) and its samples.
struct Run {
    cols: HashMap<String, f64>,
    t: Vec<f64>,
    x: Vec<f64>,
    v: Vec<f64>,
    pl: Vec<f64>,
    pu: Vec<f64>,
}

impl Run {
    fn c(&self, name: &str) -> f64 {
        *self.cols.get(name).unwrap_or_else(|| panic!("no column {name}"))
    }
}

fn case(args: &[&str]) -> Run {
    let dir = tempfile::tempdir().unwrap();
    let ts = dir.path().join("ts.parquet");
    let dt = DT.to_string();
    let mut all = vec!["case", "--json", "--timeseries", ts.to_str().unwrap(), "--sample-dt", &dt];
    all.extend_from_slice(args);
    let o = Command::new(env!("CARGO_BIN_EXE_hydrosweep")).args(&all).output().unwrap();
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    // Numbers by str::parse (correctly rounded), from the pretty JSON's "key": value lines.
    let mut cols = HashMap::new();
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        if let Some((k, v)) = line.trim().trim_end_matches(',').split_once("\": ") {
            let k = k.trim_start_matches('"').to_string();
            if v == "null" {
                cols.insert(k, f64::NAN);
            } else if let Ok(x) = v.parse::<f64>() {
                cols.insert(k, x);
            }
        }
    }
    assert!(String::from_utf8_lossy(&o.stdout).contains("\"status\": \"ok\""), "{args:?}");
    let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&ts).unwrap()).unwrap().build().unwrap();
    let batches: Vec<RecordBatch> = reader.map(|b| b.unwrap()).collect();
    let column = |name: &str| -> Vec<f64> {
        batches.iter().flat_map(|b| b.column_by_name(name).unwrap().as_primitive::<Float64Type>().values().to_vec()).collect()
    };
    Run { t: column("t"), x: column("x"), v: column("v"), pl: column("p_lower"), pu: column("p_upper"), cols }
}

/// An extremum of x: time, value, maximum or not.
#[derive(Debug, Clone, Copy)]
struct Ext {
    t: f64,
    x: f64,
    is_max: bool,
}

/// The post-stop extrema of x (MODEL.md, choices 1): where v goes from > 0 to ≤ 0 (maximum)
/// or from < 0 to ≥ 0 (minimum). Between two samples the state is interpolated by cubic
/// Hermite polynomials: x with its derivative v, v with its derivative a from Eq. 1 evaluated
/// on the sample; the root of v is found by bisection on that cubic, x read there.
fn extrema(r: &Run) -> Vec<Ext> {
    let (al, au, m, g, c) = (r.c("area_lower"), r.c("area_upper"), r.c("mass"), r.c("g"), r.c("damping_c"));
    let acc = |k: usize| (r.pl[k] * al - r.pu[k] * au - m * g - c * r.v[k]) / m;
    let t_move = r.c("t_move");
    let hermite = |y0: f64, y1: f64, d0: f64, d1: f64, h: f64, s: f64| {
        let (h00, h10, h01, h11) = (2.0 * s * s * s - 3.0 * s * s + 1.0, s * s * s - 2.0 * s * s + s, -2.0 * s * s * s + 3.0 * s * s, s * s * s - s * s);
        h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1
    };
    let mut out = Vec::new();
    for k in 0..r.t.len() - 1 {
        if r.t[k] < t_move - 1e-12 {
            continue;
        }
        let (v0, v1) = (r.v[k], r.v[k + 1]);
        let is_max = v0 > 0.0 && v1 <= 0.0;
        let is_min = v0 < 0.0 && v1 >= 0.0;
        if !(is_max || is_min) {
            continue;
        }
        let h = r.t[k + 1] - r.t[k];
        let (a0, a1) = (acc(k), acc(k + 1));
        let vs = |s: f64| hermite(v0, v1, a0, a1, h, s);
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            if (vs(mid) > 0.0) == (v0 > 0.0) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let s = 0.5 * (lo + hi);
        out.push(Ext { t: r.t[k] + s * h, x: hermite(r.x[k], r.x[k + 1], v0, v1, h, s), is_max });
    }
    out
}

/// The post-stop metrics of MODEL.md ("Simulated", choices 3–5) from the extrema.
struct Metrics {
    f_sim: f64,
    zeta_sim: f64,
    x_amplitude: f64,
    x_center: f64,
    t_settle: f64,
    /// How far the extremum that decides t_settle is from the band edge, relative to the band.
    settle_margin: f64,
    n_pairs: usize,
}

fn metrics(ext: &[Ext], x_end: f64, t_move: f64) -> Metrics {
    let maxima: Vec<&Ext> = ext.iter().filter(|e| e.is_max).collect();
    let minima: Vec<&Ext> = ext.iter().filter(|e| !e.is_max).collect();
    let f_sim = if maxima.len() >= 3 { (maxima.len() - 1) as f64 / (maxima[maxima.len() - 1].t - maxima[0].t) } else { f64::NAN };
    // Each maximum with the first minimum after it; positive differences only.
    let a: Vec<f64> = ext
        .iter()
        .enumerate()
        .filter(|(_, e)| e.is_max)
        .filter_map(|(k, e)| ext[k + 1..].iter().find(|m| !m.is_max).map(|m| e.x - m.x))
        .filter(|&d| d > 0.0)
        .collect();
    let zeta_sim = if a.len() >= 3 {
        let n = a.len() as f64;
        let mean_i = (n - 1.0) / 2.0;
        let mean_l = a.iter().map(|d| d.ln()).sum::<f64>() / n;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for (i, d) in a.iter().enumerate() {
            sxy += (i as f64 - mean_i) * (d.ln() - mean_l);
            sxx += (i as f64 - mean_i).powi(2);
        }
        let delta = -sxy / sxx;
        delta / (4.0 * PI * PI + delta * delta).sqrt()
    } else {
        f64::NAN
    };
    let x_amplitude = match (maxima.iter().map(|e| e.x).reduce(f64::max), minima.iter().map(|e| e.x).reduce(f64::min)) {
        (Some(hi), Some(lo)) => 0.5 * (hi - lo),
        _ => 0.0,
    };
    let x_center = match (maxima.last(), minima.last()) {
        (Some(a), Some(b)) => 0.5 * (a.x + b.x),
        _ => x_end,
    };
    let (mut t_settle, mut settle_margin) = (f64::NAN, f64::INFINITY);
    if let Some(first) = ext.first() {
        let band = 0.05 * (first.x - x_center).abs();
        let dist = |e: &Ext| (e.x - x_center).abs();
        // The first extremum from which every later one stays within the band.
        let mut start = None;
        for k in (0..ext.len()).rev() {
            if dist(&ext[k]) > band {
                break;
            }
            start = Some(k);
        }
        if let Some(k) = start {
            t_settle = ext[k].t - t_move;
        }
        // The extrema next to the decision: the last one outside, the first one inside.
        for e in [start.map(|k| ext[k]), start.map_or(ext.last().copied(), |k| k.checked_sub(1).map(|j| ext[j]))].into_iter().flatten() {
            settle_margin = settle_margin.min((dist(&e) - band).abs() / band);
        }
    }
    Metrics { f_sim, zeta_sim, x_amplitude, x_center, t_settle, settle_margin, n_pairs: a.len() }
}

/// The largest sample of `y`, refined by the parabola through it and its neighbours when it is
/// an interior local maximum away from the valve's breakpoints (where dy/dt jumps and the
/// extreme is a sample itself).
fn refined_max(t: &[f64], y: &[f64], kinks: &[f64]) -> f64 {
    let k = (0..y.len()).max_by(|&i, &j| y[i].total_cmp(&y[j])).unwrap();
    if k == 0 || k + 1 == y.len() || kinks.iter().any(|&b| (t[k] - b).abs() < 1.5 * DT) {
        return y[k];
    }
    let (a, b, c) = (y[k - 1], y[k], y[k + 1]);
    let den = a - 2.0 * b + c;
    if den >= 0.0 {
        return b;
    }
    b - 0.125 * (c - a) * (c - a) / den
}

fn check(what: &str, args: &[&str], expect_settle: bool) {
    let r = case(args);
    let (t_move, t_end, t_ramp) = (r.c("t_move"), r.c("t_end"), r.c("t_ramp"));
    assert_eq!(r.t.len(), (t_end / DT).round() as usize + 1, "{what}: samples");
    let ext = extrema(&r);
    let m = metrics(&ext, *r.x.last().unwrap(), t_move);
    let amp = r.c("x_amplitude");
    let report = format!("{what}: {} extrema, {} pairs", ext.len(), m.n_pairs);
    assert!(ext.len() >= 10, "{report}");

    // Tolerances. The extrema are roots of v on the same continuous output the run measures;
    // between samples 0.1 ms apart the Hermite cubics differ from it by O((ω·dt)⁴) ≈ 3e-11 of
    // the swing at ω = 23/s, and their end slopes by the dense output's error (rtol 2e-8), which
    // moves a root by ≤ 1e-12 s. So each extremum time is good to ~1e-12 s and each value to
    // ~1e-12 of the swing (x is stationary there). Bounds: 1e3–1e4 times that.
    // f_sim: a count over a span of ≥ 2 s: 1e-12 s / 2 s, bound 1e-9 relative.
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(m.f_sim, r.c("f_sim")) < 1e-9, "{report}: f_sim {} vs {} ({:e})", m.f_sim, r.c("f_sim"), rel(m.f_sim, r.c("f_sim")));
    // zeta_sim: δ = 2πζ is the slope of ln a_i, a_i ≈ 2 × swing. An error of 1e-12 of the swing
    // in each a_i moves the slope by ≤ 1e-12 per pair, against δ ≥ 6e-5 (ζ ≥ 1e-5): 1e-8
    // relative; bound 1e-6.
    assert!(rel(m.zeta_sim, r.c("zeta_sim")) < 1e-6, "{report}: zeta_sim {} vs {} ({:e})", m.zeta_sim, r.c("zeta_sim"), rel(m.zeta_sim, r.c("zeta_sim")));
    // x_amplitude and x_center: values of extrema, bound 1e-9 of the swing.
    assert!((m.x_amplitude - amp).abs() < 1e-9 * amp, "{report}: x_amplitude {} vs {amp}", m.x_amplitude);
    assert!((m.x_center - r.c("x_center")).abs() < 1e-9 * amp, "{report}: x_center {} vs {} ({:e} of the swing)", m.x_center, r.c("x_center"), (m.x_center - r.c("x_center")).abs() / amp);
    assert!((r.c("position_error") - (r.c("x_center") - r.c("x_nominal"))).abs() < 1e-12 * r.c("x_nominal").max(1.0), "{report}: position_error");
    // t_settle: the time of an extremum minus T, good to ~1e-12 s; bound 1e-9 s. Only
    // meaningful when the deciding extremum is not at the band's edge to within the values'
    // error (then the two may legitimately pick neighbouring extrema).
    assert!(m.settle_margin > 1e-6, "{report}: an extremum sits on the t_settle band's edge ({:e}): pick another case", m.settle_margin);
    if expect_settle {
        assert!(m.t_settle.is_finite() && r.c("t_settle").is_finite(), "{report}: t_settle should be defined: {} / {}", m.t_settle, r.c("t_settle"));
        assert!((m.t_settle - r.c("t_settle")).abs() < 1e-9, "{report}: t_settle {} vs {}", m.t_settle, r.c("t_settle"));
    } else {
        assert!(m.t_settle.is_nan() && r.c("t_settle").is_nan(), "{report}: t_settle should be NaN: {} / {}", m.t_settle, r.c("t_settle"));
    }
    // x_stop = x(T), a sample.
    let k_stop = r.t.iter().position(|&t| (t - t_move).abs() < 1e-9).expect("a sample at T");
    assert!((r.x[k_stop] - r.c("x_stop")).abs() < 1e-12 * r.c("x_stop").abs().max(1.0), "{report}: x_stop {} vs {}", r.x[k_stop], r.c("x_stop"));

    // Pressure extremes and v_max over the whole record. The refined sample maximum misses a
    // smooth maximum by the parabola's error, ≤ |y'''| dt³ / 12 ≈ ω³ dt³ Y / 12 for an
    // oscillation of amplitude Y; with ω ≤ 200/s (a start next to a bottom) that is ≤ 7e-7 Y,
    // and with Y ≤ the chamber's pressure scale a bound of 1e-6 of that scale holds. The
    // recorded extreme may never be below the refined sample (beyond rounding): two-sided.
    let kinks = [0.0, t_ramp, t_move - t_ramp, t_move];
    let neg = |y: &[f64]| y.iter().map(|v| -v).collect::<Vec<f64>>();
    let mut worst_p = 0.0f64;
    for (side, y) in [("lower", &r.pl), ("upper", &r.pu)] {
        let scale = r.c(&format!("p_{side}_max")).abs().max(r.c(&format!("p_{side}_min")).abs());
        let hi = refined_max(&r.t, y, &kinks);
        let lo = -refined_max(&r.t, &neg(y), &kinks);
        for (which, sampled) in [("max", hi), ("min", lo)] {
            let recorded = r.c(&format!("p_{side}_{which}"));
            let e = (recorded - sampled).abs() / scale;
            worst_p = worst_p.max(e);
            assert!(e < 1e-6, "{report}: p_{side}_{which} {recorded} vs refined samples {sampled} ({e:e} of {scale} Pa)");
        }
    }
    let vabs: Vec<f64> = r.v.iter().map(|v| v.abs()).collect();
    let v_hi = refined_max(&r.t, &vabs, &kinks);
    assert!(rel(v_hi, r.c("v_max")) < 1e-6, "{report}: v_max {} vs refined samples {v_hi}", r.c("v_max"));
    println!("{report}: f_sim {:e}, zeta_sim {:e}, x_center {:e} of the swing, pressures {worst_p:e} of the scale, v_max {:e}, t_settle {} (margin {:e})",
        rel(m.f_sim, r.c("f_sim")), rel(m.zeta_sim, r.c("zeta_sim")), (m.x_center - r.c("x_center")).abs() / amp, rel(v_hi, r.c("v_max")), r.c("t_settle"), m.settle_margin);
}

#[test]
fn paper_cases_recomputed_from_their_samples() {
    check("hoist H = 5 ISO VG32", &["--H", "5", "--direction", "hoist"], false);
    check("lower H = 2 Skydrol LD-4", &["--H", "2", "--direction", "lower", "--oil", "Skydrol LD-4"], false);
    // Leaving the bottom: the stiffest start (ω ≈ 190/s in the first cm).
    check("hoist H = 0 Skydrol 500B-4", &["--H", "0", "--direction", "hoist", "--oil", "Skydrol 500B-4"], false);
}

#[test]
fn ramped_valve_recomputed_from_its_samples() {
    // Breakpoints at 0, τ, T − τ, T: the pressure extremes may sit on a ramp's corner.
    check("hoist H = 5, t_ramp = 0.3", &["--H", "5", "--direction", "hoist", "--set", "t_ramp=0.3"], false);
}

#[test]
fn settling_cases_recomputed_from_their_samples() {
    // t_settle is NaN on every bench row (ζ ≈ 1e-4: the swing barely decays). A viscous oil
    // and a long tight piston (c = π ρ ν k_δ k_l D) raise ζ until the swing falls below 5 % of
    // the first half-swing within the record: ln(20)/(ζ ω_n) ≤ t_end − T.
    check("ζ ≈ 0.05 (2500 cSt)", &["--H", "5", "--direction", "hoist", "--set", "viscosity_cst=2500", "--set", "k_delta=4e4", "--set", "k_l=1.5"], true);
    check("ζ ≈ 0.02 (1000 cSt), lowering", &["--H", "6", "--direction", "lower", "--set", "viscosity_cst=1000", "--set", "k_delta=4e4", "--set", "k_l=1.5"], true);
    check("ζ ≈ 0.015, 20 s record", &["--H", "3", "--direction", "hoist", "--set", "viscosity_cst=800", "--set", "k_delta=4e4", "--set", "k_l=1.5", "--set", "t_end=20"], true);
}
