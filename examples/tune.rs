//! Tolerance tuning: accuracy against the rtol 1e-12 reference and cost, on every k-th case of
//! the bench workload. `cargo run --release --example tune -- [STRIDE]`.
use hydrosweep::bench::{accuracy, measure, workload_cases};
use hydrosweep::simulate::SolverSettings;

fn main() {
    let stride: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(41);
    let all = workload_cases(None);
    let cases: Vec<_> = all.iter().step_by(stride).cloned().collect();
    let method = std::env::args().nth(2).and_then(|m| hydrosweep::simulate::MethodKind::parse(&m)).unwrap_or(SolverSettings::default().method);
    let base = SolverSettings { method, ..SolverSettings::default() };
    let reference = SolverSettings::reference(method);
    let rtols: Vec<f64> = std::env::args().nth(3).map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![1e-6, 1e-7, 1e-8, 1e-9, 1e-10]);
    let atol_factors: Vec<f64> = std::env::args().nth(4).map(|s| s.split(',').map(|x| x.parse().unwrap()).collect()).unwrap_or(vec![1e-1, 1e-2]);
    println!("{} cases, method {}", cases.len(), method.as_str());
    for &rtol in &rtols {
        // atol = rtol × a typical scale × factor: x ~ 1 m, v ~ 0.1 m/s, p ~ 1e7 Pa.
        for &fa in &atol_factors {
            let (ax, av, ap) = (rtol * fa, rtol * 0.1 * fa, rtol * 1e7 * fa);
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
