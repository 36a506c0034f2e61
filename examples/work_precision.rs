//! The hydrosweep side of the work-precision study (`analysis/work_precision.py`, issue #12).
//!
//!     cargo run --release --example work_precision -- [--cases 200]
//!         [--rtols 1e-6,1e-8,1e-10] [--methods taylor,dop853,dopri5] [--lanes] [--repeat 3]
//!
//! Takes `cases` cases spread evenly over the bench workload (`hydrosweep::bench::workload_cases`,
//! 7,938 cases: indices ⌊k·7938/n⌋, k = 0 … n−1, i.e. about every 40th for n = 200), and prints
//! one JSON document on stdout:
//! - `cases`: every input of the paper model's right-hand side, resolved (oil properties
//!   included), the derived quantities and the initial state as hydrosweep computes them (so the
//!   Python side can check its own), and the reference metrics: hydrosweep DOP853 at
//!   `SolverSettings::reference` (rtol 1e-12);
//! - `runs`: for each method × rtol, hydrosweep's metrics and the CPU time of every case, one
//!   transient at a time (the single-lane path of `hydrosweep case`), and with `--lanes` also the
//!   batched path of sweeps and `bench` (DOP853 only: each case in its natural batch of four
//!   consecutive workload cases, one 16-state system; a case is charged a quarter of its
//!   batch's time).
//!
//! Tolerances: atol = rtol × (0.1 m, 0.01 m/s, 1e6 Pa), the scaling of the defaults (rtol 2e-8).
//! Timing: the calling thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), one thread, the median of
//! `repeat` runs of each case (each batch), after one untimed warm-up pass.

use hydrosweep::bench::workload_cases;
use hydrosweep::model::Cylinder;
use hydrosweep::simulate::{simulate_group, simulate_with, LaneWorkspace, MethodKind, RunOutput, SolverSettings, Status, Workspace, LANES};
use serde_json::{json, Value};

/// CPU time of the calling thread, s.
fn thread_cpu() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid pointer to a timespec; CLOCK_THREAD_CPUTIME_ID exists on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

/// JSON has no NaN: a NaN metric becomes null.
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn settings_at(method: MethodKind, rtol: f64) -> SolverSettings {
    SolverSettings { method, rtol, atol_x: rtol * 0.1, atol_v: rtol * 0.01, atol_p: rtol * 1e6, ..SolverSettings::default() }
}

fn settings_json(s: &SolverSettings) -> Value {
    json!({"method": s.method.as_str(), "rtol": s.rtol, "atol": [s.atol_x, s.atol_v, s.atol_p, s.atol_p]})
}

fn metrics_json(outs: &[RunOutput], cpu: &[f64]) -> Value {
    let col = |f: fn(&RunOutput) -> f64| outs.iter().map(|o| num(f(o))).collect::<Vec<_>>();
    json!({
        "status": outs.iter().map(|o| o.status.as_str()).collect::<Vec<_>>(),
        "f_sim": col(|o| o.f_sim),
        "zeta_sim": col(|o| o.zeta_sim),
        "x_amplitude": col(|o| o.x_amplitude),
        "x_center": col(|o| o.x_center),
        "n_steps": outs.iter().map(|o| o.stats.n_steps).collect::<Vec<_>>(),
        "n_rhs": outs.iter().map(|o| o.stats.n_rhs).collect::<Vec<_>>(),
        "cpu_s": cpu,
    })
}

/// Every case alone, `repeat` times each (median CPU time), after a warm-up pass.
fn run_single(cases: &[Cylinder], s: &SolverSettings, repeat: usize) -> (Vec<RunOutput>, Vec<f64>) {
    let mut ws = Workspace::default();
    let outs: Vec<RunOutput> = cases.iter().map(|c| simulate_with(c, s, &mut ws, None)).collect();
    let cpu = cases
        .iter()
        .map(|c| {
            median(
                (0..repeat)
                    .map(|_| {
                        let t0 = thread_cpu();
                        let o = simulate_with(c, s, &mut ws, None);
                        let dt = thread_cpu() - t0;
                        std::hint::black_box(o);
                        dt
                    })
                    .collect(),
            )
        })
        .collect();
    (outs, cpu)
}

/// The batched path as a sweep or `bench` runs it: each case in its natural batch, the [`LANES`]
/// consecutive workload cases `all[i - i % LANES ..][..LANES]` (the runner's groups of 64 are
/// multiples of 4 and every workload case has the same valve schedule), `repeat` times each;
/// the case's lane is its output, and it is charged its batch's time / [`LANES`].
fn run_lanes(all: &[Cylinder], index: &[usize], s: &SolverSettings, repeat: usize) -> (Vec<RunOutput>, Vec<f64>) {
    let mut ws = LaneWorkspace::default();
    let mut outs = Vec::with_capacity(index.len());
    let mut cpu = Vec::with_capacity(index.len());
    for &i in index {
        let start = i - i % LANES;
        let refs: Vec<&Cylinder> = all[start..(start + LANES).min(all.len())].iter().collect();
        let mut group = simulate_group(&refs, s, &mut ws);
        let t = median(
            (0..repeat)
                .map(|_| {
                    let t0 = thread_cpu();
                    let o = simulate_group(&refs, s, &mut ws);
                    let dt = thread_cpu() - t0;
                    std::hint::black_box(o);
                    dt
                })
                .collect(),
        );
        outs.push(group.swap_remove(i - start));
        cpu.push(t / refs.len() as f64);
    }
    (outs, cpu)
}

fn usage() -> ! {
    eprintln!("usage: work_precision [--cases N] [--rtols R1,R2,...] [--methods taylor,dop853,dopri5] [--lanes] [--repeat N]");
    std::process::exit(2)
}

fn main() {
    let mut n_cases = 200usize;
    let mut rtols: Vec<f64> = vec![1e-6, 1e-8, 1e-10];
    let mut methods = vec![MethodKind::Taylor, MethodKind::Dop853, MethodKind::Dopri5];
    let mut lanes = false;
    let mut repeat = 3usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| usage());
        match a.as_str() {
            "--cases" => n_cases = val().parse().unwrap_or_else(|_| usage()),
            "--rtols" => rtols = val().split(',').filter(|s| !s.is_empty()).map(|s| s.parse().unwrap_or_else(|_| usage())).collect(),
            "--methods" => methods = val().split(',').filter(|s| !s.is_empty()).map(|m| MethodKind::parse(m).unwrap_or_else(|| usage())).collect(),
            "--lanes" => lanes = true,
            "--repeat" => repeat = val().parse().unwrap_or_else(|_| usage()),
            _ => usage(),
        }
    }
    if n_cases == 0 || repeat == 0 {
        usage();
    }

    let all = workload_cases(None);
    let n_cases = n_cases.min(all.len());
    let index: Vec<usize> = (0..n_cases).map(|k| k * all.len() / n_cases).collect();
    let cases: Vec<Cylinder> = index.iter().map(|&i| all[i].clone()).collect();
    for c in &cases {
        assert!(!c.terms().any(), "the bench workload is the paper model (no extension terms)");
    }

    let reference = SolverSettings::reference(MethodKind::Dop853);
    let (ref_outs, ref_cpu) = run_single(&cases, &reference, 1);

    let case_json: Vec<Value> = cases
        .iter()
        .zip(&index)
        .zip(ref_outs.iter().zip(&ref_cpu))
        .map(|((c, &i), (r, &cpu))| {
            let (p, d, k) = (&c.inputs, &c.derived, &c.coeffs);
            let (bp, nbp) = c.breakpoints();
            json!({
                "index": i,
                "inputs": {
                    "mass": p.mass, "stroke": p.stroke, "bore": p.bore, "rod": p.rod, "speed": p.speed,
                    "H": p.h, "direction": p.direction.as_str(), "oil": p.oil,
                    "k_delta": p.k_delta, "k_l": p.k_l, "t_move": p.t_move, "t_end": p.t_end,
                    "t_ramp": p.t_ramp, "dead_length": p.dead_length, "p_back": p.p_back,
                    "bulk_modulus": p.bulk_modulus, "density": p.density, "viscosity_cst": p.viscosity_cst,
                    "g": p.g,
                },
                "derived": {
                    "area_lower": d.area_lower, "area_upper": d.area_upper, "damping_c": d.damping_c,
                    "x_nominal": d.x_nominal, "sign": k.sign, "weight": k.weight, "inv_mass": k.inv_mass,
                },
                "y0": c.initial_state(),
                "breakpoints": &bp[..nbp],
                "reference": {
                    "status": r.status.as_str(),
                    "f_sim": num(r.f_sim), "zeta_sim": num(r.zeta_sim), "x_amplitude": num(r.x_amplitude),
                    "x_center": num(r.x_center), "f_d_lin": num(r.linear.f_d_lin), "zeta_lin": num(r.linear.zeta_lin),
                    "n_steps": r.stats.n_steps, "cpu_s": cpu,
                },
            })
        })
        .collect();
    if let Some(bad) = ref_outs.iter().position(|o| o.status != Status::Ok) {
        eprintln!("reference run of case {} failed: {}", index[bad], ref_outs[bad].message);
        std::process::exit(1);
    }

    let mut runs = Vec::new();
    for &method in &methods {
        for &rtol in &rtols {
            let s = settings_at(method, rtol);
            let (outs, cpu) = run_single(&cases, &s, repeat);
            runs.push(json!({"solver": "hydrosweep", "path": "single", "settings": settings_json(&s), "cases": metrics_json(&outs, &cpu)}));
            if lanes && matches!(method, MethodKind::Dop853 | MethodKind::Taylor) {
                let (outs, cpu) = run_lanes(&all, &index, &s, repeat);
                runs.push(json!({"solver": "hydrosweep", "path": "lanes", "settings": settings_json(&s), "cases": metrics_json(&outs, &cpu)}));
            }
        }
    }

    let doc = json!({
        "workload": "hydrosweep::bench::workload_cases(None)",
        "n_workload": all.len(),
        "selection": format!("workload index floor(k * {} / {n_cases}), k = 0..{n_cases}", all.len()),
        "timing": format!("thread CPU time (CLOCK_THREAD_CPUTIME_ID), 1 thread, median of {repeat} per case after a warm-up pass"),
        "atol_scale": [0.1, 0.01, 1e6, 1e6],
        "reference": settings_json(&reference),
        "cases": case_json,
        "runs": runs,
    });
    println!("{doc}");
}
