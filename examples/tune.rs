//! Tolerance tuning: accuracy against the rtol 1e-12 reference and cost, on every k-th case of
//! the bench workload. `cargo run --release --example tune -- [STRIDE]`.
use hydrosweep::bench::{accuracy, measure, workload_cases};
use hydrosweep::metrics::SolverSettings;

fn main() {
    let stride: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(41);
    let all = workload_cases(None);
    let cases: Vec<_> = all.iter().step_by(stride).cloned().collect();
    let base = SolverSettings::default();
    let reference = SolverSettings::reference(base.method);
    println!("{} cases", cases.len());
    for rtol in [1e-6, 3e-7, 1e-7, 3e-8, 1e-8] {
        for (ax, av, ap) in [(1e-9, 1e-9, 1e-1), (1e-10, 1e-10, 1e-2), (1e-8, 1e-8, 1.0)] {
            let s = SolverSettings { rtol, atol_x: ax, atol_v: av, atol_p: ap, ..base };
            let a = accuracy(&cases, &s, &reference);
            let m = measure(&cases, &s, 1);
            println!(
                "rtol {rtol:.0e} atol ({ax:.0e},{av:.0e},{ap:.0e}): ok={} f {:.1e} zeta {:.1e} amp {:.1e} ctr {:.1e} p {:.1e} v {:.1e} | steps {:.0} {:.0}/s",
                a.within_bounds(), a.f_sim, a.zeta_sim, a.x_amplitude, a.x_center, a.p_extremes, a.v_max,
                m.steps_per_transient(), m.transients_per_s()
            );
        }
    }
}
