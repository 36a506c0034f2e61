//! Criterion benchmark of one transient (hoist from H = 5 m, ISO VG32) at default settings,
//! plus the dense-output-heavy variant with a 1 ms time series.
//! `cargo bench --bench transient`.

use criterion::{criterion_group, criterion_main, Criterion};
use hydrosweep::simulate::{simulate_with, Sampler, SolverSettings, Workspace};
use hydrosweep::model::{Direction, OilCatalog, Params};
use std::hint::black_box;

fn one_transient(c: &mut Criterion) {
    let cyl = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
    let settings = SolverSettings::default();
    let mut ws = Workspace::default();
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
