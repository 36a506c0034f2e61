//! Where the steps and rejections of the bench workload go (issue #12, fewer steps).
//!
//! `cargo run --release --example steps_study -- MODE [STRIDE]`
//! - `lanes`: steps of the batched path against the single-lane steps of the same cases, and
//!   what ordering the cases within a GROUP would save (max of the singles in each batch).
//! - `phases`: single-lane runs with every attempt recorded: accepted/rejected per phase
//!   (moving, hold), rejections in the first attempts after each restart, the restart step.
//! - `acc RTOL [AX AV AP]`: batched steps and accuracy (every STRIDE-th case) at given tolerances.
use hydrosweep::bench::accuracy_batched;
use hydrosweep::model::{Cylinder, ValvePiece, N_STATE};
use hydrosweep::ode::{self, Dop853, OdeSystem};
use hydrosweep::simulate::{simulate_par, simulate_with, SolverSettings, Workspace, LANES};
use rayon::prelude::*;
use std::cell::RefCell;

/// A cylinder that records every trial point (`check` sees each attempt).
struct Rec<'a> {
    cyl: &'a Cylinder,
    trials: RefCell<Vec<f64>>,
}

impl OdeSystem<N_STATE> for Rec<'_> {
    type Piece = ValvePiece;
    fn piece(&self, t0: f64, t1: f64) -> ValvePiece {
        OdeSystem::piece(self.cyl, t0, t1)
    }
    fn rhs(&self, p: &ValvePiece, t: f64, y: &[f64; N_STATE]) -> [f64; N_STATE] {
        OdeSystem::rhs(self.cyl, p, t, y)
    }
    fn max_step(&self, piece: &ValvePiece) -> f64 {
        OdeSystem::max_step(self.cyl, piece)
    }
    fn check(&self, t: f64, y: &[f64; N_STATE]) -> Result<(), &'static str> {
        self.trials.borrow_mut().push(t);
        OdeSystem::check(self.cyl, t, y)
    }
}

fn mode_lanes(cases: &[Cylinder], s: &SolverSettings) {
    let singles: Vec<(u64, u64)> = cases
        .par_iter()
        .map_init(Workspace::default, |ws, c| {
            let o = simulate_with(c, s, ws, None);
            (o.stats.n_steps, o.stats.n_rejected)
        })
        .collect();
    let batched: Vec<(u64, u64)> = simulate_par(cases, s, |c| c, |_, _, o| (o.stats.n_steps, o.stats.n_rejected));
    let n = cases.len() as f64;
    let sum = |v: &[(u64, u64)]| (v.iter().map(|x| x.0).sum::<u64>() as f64 / n, v.iter().map(|x| x.1).sum::<u64>() as f64 / n);
    let (ss, sr) = sum(&singles);
    let (bs, br) = sum(&batched);
    println!("single lane: {ss:.1} steps {sr:.1} rejected per transient");
    println!("batched    : {bs:.1} steps {br:.1} rejected per transient (x{:.3} the single steps)", bs / ss);
    // Max of the singles in each batch of the natural order, and with each GROUP sorted by the
    // single-lane steps (an oracle), by f_d_lin, by k_hyd/m.
    let maxbatch_w = |w: usize, order: &dyn Fn(&[usize]) -> Vec<usize>| {
        let mut tot = 0u64;
        for g in (0..cases.len()).collect::<Vec<_>>().chunks(w) {
            let o = order(g);
            for b in o.chunks(LANES) {
                let m = b.iter().map(|&i| singles[i].0).max().unwrap();
                tot += m * b.len() as u64;
            }
        }
        tot as f64 / n
    };
    let maxbatch = |order: &dyn Fn(&[usize]) -> Vec<usize>| maxbatch_w(64, order);
    let lin: Vec<f64> = cases.iter().map(|c| hydrosweep::model::linear::analyse(c).map(|l| l.f_d_lin).unwrap_or(0.0)).collect();
    println!("max-of-singles per batch, natural order : {:.1}", maxbatch(&|g| g.to_vec()));
    println!(
        "max-of-singles per batch, oracle sort   : {:.1}",
        maxbatch(&|g| {
            let mut v = g.to_vec();
            v.sort_by_key(|&i| singles[i].0);
            v
        })
    );
    println!(
        "max-of-singles per batch, f_d_lin sort  : {:.1}",
        maxbatch(&|g| {
            let mut v = g.to_vec();
            v.sort_by(|&a, &b| lin[a].total_cmp(&lin[b]));
            v
        })
    );
    let w2: Vec<f64> = cases
        .iter()
        .map(|c| {
            let a = hydrosweep::model::linear::hold_matrix(c);
            -(a[0][1] * a[1][0] + a[0][2] * a[2][0])
        })
        .collect();
    println!(
        "max-of-singles per batch, k_hyd/m sort  : {:.1}",
        maxbatch(&|g| {
            let mut v = g.to_vec();
            v.sort_by(|&a, &b| w2[a].total_cmp(&w2[b]));
            v
        })
    );
    for w in [128, 256, 1024, cases.len()] {
        println!(
            "window {w}: oracle {:.1}, k_hyd/m {:.1}",
            maxbatch_w(w, &|g| {
                let mut v = g.to_vec();
                v.sort_by_key(|&i| singles[i].0);
                v
            }),
            maxbatch_w(w, &|g| {
                let mut v = g.to_vec();
                v.sort_by(|&a, &b| w2[a].total_cmp(&w2[b]));
                v
            })
        );
    }
    // Correlation of steps with f_d_lin.
    let mut pairs: Vec<(f64, u64)> = lin.iter().zip(&singles).map(|(&f, s)| (f, s.0)).collect();
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    for q in [0, pairs.len() / 4, pairs.len() / 2, 3 * pairs.len() / 4, pairs.len() - 1] {
        println!("  f_d_lin {:.3} Hz: {} steps", pairs[q].0, pairs[q].1);
    }
}

fn mode_phases(cases: &[Cylinder], s: &SolverSettings) {
    let opts = s.options();
    // [moving, hold] × (accepted, rejected); rejections in the first 3 attempts after each
    // restart; sum of restart-h / typical-h.
    let res: Vec<[u64; 8]> = cases
        .par_iter()
        .map(|c| {
            let rec = Rec { cyl: c, trials: RefCell::new(Vec::new()) };
            let (bp, nbp) = c.breakpoints();
            let mut acc: Vec<(f64, f64)> = Vec::new();
            let y0 = c.initial_state();
            let _ = ode::integrate::<Rec<'_>, Dop853<N_STATE>, _, N_STATE>(&rec, y0, &bp[..nbp], &opts, &mut |st| {
                acc.push((st.data.t0, st.data.t1));
                Ok(())
            });
            let trials = rec.trials.into_inner();
            let t_move = c.inputs.t_move;
            let mut out = [0u64; 8];
            // Walk the trials: a trial equal to the next accepted t1 is that acceptance.
            let mut k = 0;
            let mut since_restart = 0;
            for &t in &trials {
                let phase = if t <= t_move { 0 } else { 1 };
                if k < acc.len() && t == acc[k].1 {
                    out[2 * phase] += 1;
                    // restart after landing on a breakpoint
                    if bp[..nbp].contains(&t) {
                        since_restart = 0;
                    } else {
                        since_restart += 1;
                    }
                    k += 1;
                } else {
                    out[2 * phase + 1] += 1;
                    if since_restart < 5 {
                        out[4 + phase] += 1;
                    }
                    since_restart += 1;
                }
            }
            out
        })
        .collect();
    let n = cases.len() as f64;
    let tot: Vec<f64> = (0..8).map(|j| res.iter().map(|r| r[j]).sum::<u64>() as f64 / n).collect();
    println!("moving: {:.1} accepted {:.1} rejected ({:.1} within 5 attempts of the restart)", tot[0], tot[1], tot[4]);
    println!("hold  : {:.1} accepted {:.1} rejected ({:.1} within 5 attempts of the restart)", tot[2], tot[3], tot[5]);
}

fn mode_acc(cases: &[Cylinder], s: &SolverSettings, stride: usize) {
    let batched: Vec<(u64, u64, u64)> = simulate_par(cases, s, |c| c, |_, _, o| (o.stats.n_steps, o.stats.n_rejected, o.stats.n_rhs));
    let n = cases.len() as f64;
    let rhs = batched.iter().map(|x| x.2).sum::<u64>() as f64 / n;
    let st = batched.iter().map(|x| x.0).sum::<u64>() as f64 / n;
    let rj = batched.iter().map(|x| x.1).sum::<u64>() as f64 / n;
    let a = accuracy_batched(cases, s, &SolverSettings::reference(s.method), stride);
    if stride == 1 {
        // The full workload without the three cases near a null of the swing (x_amplitude ≈ 1.7 µm
        // at x ≈ 6 m: 4941..=4943), where any absolute error is a large relative one.
        let outs: Vec<_> = simulate_par(cases, s, |c| c, |_, _, o| o);
        let r = SolverSettings::reference(s.method);
        let b = (0..cases.len())
            .into_par_iter()
            .filter(|k| !(4941..=4943).contains(k))
            .map_init(Workspace::default, |ws, k| hydrosweep::bench::compare(&outs[k], &simulate_with(&cases[k], &r, ws, None)))
            .reduce(hydrosweep::bench::Accuracy::default, hydrosweep::bench::Accuracy::max);
        println!(
            "   batched without 4941..=4943: ok={} f {:.2e} zeta {:.2e} amp {:.2e} ctr {:.2e} p {:.2e} v {:.2e}",
            b.within_bounds(), b.f_sim, b.zeta_sim, b.x_amplitude, b.x_center, b.p_extremes, b.v_max
        );
    }
    println!(
        "rtol {:.1e} atol ({:.1e},{:.1e},{:.1e}): steps {st:.1} rej {rj:.1} rhs {rhs:.0} | ok={} f {:.2e} zeta {:.2e} amp {:.2e} ctr {:.2e} p {:.2e} v {:.2e}",
        s.rtol,
        s.atol_x,
        s.atol_v,
        s.atol_p,
        a.within_bounds(),
        a.f_sim,
        a.zeta_sim,
        a.x_amplitude,
        a.x_center,
        a.p_extremes,
        a.v_max
    );
    let sub: Vec<Cylinder> = cases.iter().step_by(stride).cloned().collect();
    let a = hydrosweep::bench::accuracy(&sub, s, &SolverSettings::reference(s.method));
    println!(
        "   single lane: ok={} f {:.2e} zeta {:.2e} amp {:.2e} ctr {:.2e} p {:.2e} v {:.2e}",
        a.within_bounds(),
        a.f_sim,
        a.zeta_sim,
        a.x_amplitude,
        a.x_center,
        a.p_extremes,
        a.v_max
    );
}

fn mode_worst(cases: &[Cylinder], s: &SolverSettings) {
    let outs: Vec<_> = simulate_par(cases, s, |c| c, |_, _, o| o);
    let r = SolverSettings::reference(s.method);
    let tighter = SolverSettings { rtol: s.rtol / 10.0, atol_x: s.atol_x / 10.0, atol_v: s.atol_v / 10.0, atol_p: s.atol_p / 10.0, ..*s };
    let mut rows: Vec<(f64, f64, f64, f64, f64, f64, u64, f64)> = (0..cases.len())
        .into_par_iter()
        .map_init(Workspace::default, |ws, k| {
            let b = simulate_with(&cases[k], &r, ws, None);
            let single = simulate_with(&cases[k], s, ws, None);
            let t = simulate_with(&cases[k], &tighter, ws, None);
            let a = hydrosweep::bench::compare(&outs[k], &b);
            let a1 = hydrosweep::bench::compare(&single, &b);
            let at = hydrosweep::bench::compare(&t, &b);
            (a.zeta_sim, a1.zeta_sim, at.zeta_sim, b.zeta_sim, b.linear.f_d_lin, a.x_amplitude, outs[k].stats.n_steps, k as f64)
        })
        .collect();
    // Distribution: zeta error × (1e-5 / zeta_ref) would be flat if ζ_num were the same everywhere.
    for (lo, hi) in [(0.0, 1e-6), (1e-6, 3e-6), (3e-6, 1e-5), (1e-5, 3e-5), (3e-5, 1e-4), (1e-4, 1.0)] {
        let sel: Vec<_> = rows.iter().filter(|r| r.3 >= lo && r.3 < hi).collect();
        if sel.is_empty() { continue; }
        let mx = sel.iter().map(|r| r.0).fold(0.0, f64::max);
        let znum = sel.iter().map(|r| r.0 * r.3).fold(0.0, f64::max);
        let st = sel.iter().map(|r| r.6).sum::<u64>() as f64 / sel.len() as f64;
        let amp = sel.iter().map(|r| r.5).fold(0.0, f64::max);
        println!("zeta_ref [{lo:.0e},{hi:.0e}): {} cases, max zeta err {mx:.2e}, max |dzeta| {znum:.2e}, max amp err {amp:.2e}, mean steps {st:.0}", sel.len());
    }
    let mut r2 = rows.clone();
    r2.sort_by(|a, b| b.1.total_cmp(&a.1));
    println!("worst single-lane zeta:");
    for r in r2.iter().take(12) {
        let c = &cases[r.7 as usize];
        println!("{:.2e} {:.2e} {:.2e} {:.2e} {:.3} {:.2e} {} {} | H {} bore {} kd {} kl {} {:?}", r.0, r.1, r.2, r.3, r.4, r.5, r.6, r.7, c.inputs.h, c.inputs.bore, c.inputs.k_delta, c.inputs.k_l, c.inputs.direction);
    }
    rows.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("zeta err batched | single | single rtol/10 | zeta_ref | f_d_lin | amp err | steps | case");
    for r in rows.iter().take(15) {
        println!("{:.2e} {:.2e} {:.2e} {:.2e} {:.3} {:.2e} {} {}", r.0, r.1, r.2, r.3, r.4, r.5, r.6, r.7);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let mode = args.get(1).map(|s| s.as_str()).unwrap_or("lanes");
    // STUDY_SET="key=value,key=value": overrides on every case (as `bench --set`).
    let sets: Vec<(String, String)> = std::env::var("STUDY_SET")
        .map(|v| v.split(',').filter_map(|kv| kv.split_once('=')).map(|(k, v)| (k.to_string(), v.to_string())).collect())
        .unwrap_or_default();
    let cases = hydrosweep::bench::workload_cases_with(None, &sets).expect("valid overrides");
    let s = SolverSettings::default();
    match mode {
        "lanes" => mode_lanes(&cases, &s),
        "phases" => mode_phases(&cases, &s),
        "acc" => {
            let f = |i: usize, d: f64| args.get(i).and_then(|x| x.parse().ok()).unwrap_or(d);
            let rtol = f(2, s.rtol);
            let k = rtol / s.rtol;
            let s2 = SolverSettings { rtol, atol_x: f(3, s.atol_x * k), atol_v: f(4, s.atol_v * k), atol_p: f(5, s.atol_p * k), ..s };
            let stride = f(6, 7.0) as usize;
            mode_acc(&cases, &s2, stride);
        }
        "worst" => mode_worst(&cases, &s),
        "case" => {
            let k: usize = args[2].parse().unwrap();
            let c = &cases[k];
            let mut ws = Workspace::default();
            let a = simulate_with(c, &s, &mut ws, None);
            let ea = ws.extrema.clone();
            let b = simulate_with(c, &SolverSettings::reference(s.method), &mut ws, None);
            let eb = ws.extrema.clone();
            println!("default: {} extrema zeta {:e} amp {:e} | reference: {} extrema zeta {:e} amp {:e}", ea.len(), a.zeta_sim, a.x_amplitude, eb.len(), b.zeta_sim, b.x_amplitude);
            for i in 0..ea.len().max(eb.len()).min(args.get(3).and_then(|x| x.parse().ok()).unwrap_or(12)) {
                let f = |e: Option<&hydrosweep::simulate::Extremum>| e.map(|e| format!("{:.9} {:.12} {}", e.t, e.x, if e.is_max { "max" } else { "min" })).unwrap_or_default();
                println!("{i:3} {} | {}", f(ea.get(i)), f(eb.get(i)));
            }
        }
        _ => eprintln!("modes: lanes, phases, acc, worst"),
    }
}
