//! Criterion benchmark of one transient (hoist from H = 5 m, ISO VG32) at default settings (the
//! Taylor series), the same with DOP853, and the dense-output-heavy variant with a 1 ms time
//! series.
//! `cargo bench --bench transient`. In test mode (`cargo test --all-targets`, which runs every
//! benchmark once) the runs are checked first: status, step counts, the sample count.

use criterion::{criterion_group, criterion_main, Criterion};
use hydrosweep::simulate::{simulate_with, MethodKind, Sampler, SolverSettings, Status, Workspace};
use hydrosweep::model::{Cylinder, Direction, OilCatalog, Params};
use std::hint::black_box;

/// The default method (the Taylor series) on this case: measured 126 steps, 0 rejected
/// (tests/accuracy.rs, the same case); the bound sits about 20 % above, so an efficiency
/// regression fails here too.
const STEPS_BOUND: u64 = 150;
/// DOP853 with its step cap on the same case: measured 549 steps and 0 rejections.
const STEPS_BOUND_DOP853: u64 = 660;
const REJECT_BOUND_DOP853: u64 = 10;

/// What the benchmark times must be a real, successful transient.
fn check(cyl: &Cylinder, settings: &SolverSettings) {
    let plain = simulate_with(cyl, settings, &mut Workspace::default(), None);
    assert_eq!(plain.status, Status::Ok, "{}", plain.message);
    let st = plain.stats;
    if settings.method == MethodKind::Taylor {
        // One expansion and one f(t1) per step, one f at each of the 2 pieces' starts.
        assert!(st.n_steps > 100 && st.n_steps <= STEPS_BOUND, "{st:?}");
        assert_eq!(st.n_rejected, 0, "{st:?}");
        assert_eq!(st.n_rhs, 2 * st.n_steps + 2, "{st:?}");
    } else {
        assert!(st.n_steps > 400 && st.n_steps <= STEPS_BOUND_DOP853, "{st:?}");
        assert!(st.n_rejected <= REJECT_BOUND_DOP853, "{st:?}");
        assert!(st.n_rhs > 11 * st.n_steps, "{st:?}");
    }
    // The hold oscillation at the linear prediction (tests/physics.rs).
    assert!((plain.f_sim / plain.linear.f_d_lin - 1.0).abs() < 1e-4, "{plain:?}");
    // Sampling reads the dense output and leaves the steps alone: the same steps and metrics.
    let mut n = 0usize;
    let mut sink = |_t: f64, _y: &[f64; 4]| n += 1;
    let sampled = simulate_with(cyl, settings, &mut Workspace::default(), Some(Sampler { dt: 1e-3, sink: &mut sink }));
    assert_eq!(sampled.status, Status::Ok, "{}", sampled.message);
    assert_eq!((sampled.stats.n_steps, sampled.stats.n_rejected), (st.n_steps, st.n_rejected));
    assert_eq!(format!("{:?}", (sampled.f_sim, sampled.x_amplitude, sampled.p_lower_max)), format!("{:?}", (plain.f_sim, plain.x_amplitude, plain.p_lower_max)));
    // t = 0, 1 ms, ..., 15 s.
    assert_eq!(n, 15_001);
}

fn one_transient(c: &mut Criterion) {
    let cyl = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
    let settings = SolverSettings::default();
    check(&cyl, &settings);
    let dop853 = SolverSettings { method: MethodKind::Dop853, ..settings };
    check(&cyl, &dop853);
    let mut ws = Workspace::default();
    c.bench_function("transient_dop853", |b| {
        b.iter(|| black_box(simulate_with(black_box(&cyl), &dop853, &mut ws, None)))
    });
    c.bench_function("transient_default", |b| {
        b.iter(|| black_box(simulate_with(black_box(&cyl), &settings, &mut ws, None)))
    });
    c.bench_function("transient_with_timeseries_1ms", |b| {
        b.iter(|| {
            let mut n = 0usize;
            let mut sink = |_t: f64, _y: &[f64; 4]| n += 1;
            let out = simulate_with(black_box(&cyl), &settings, &mut ws, Some(Sampler { dt: 1e-3, sink: &mut sink }));
            black_box((out, n))
        })
    });
}

criterion_group!(benches, one_transient);
criterion_main!(benches);
