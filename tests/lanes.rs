//! The batched (SIMD lanes) path: accuracy against the reference, determinism, and agreement
//! with the single-lane path where it must agree exactly.

use hydrosweep::bench::{accuracy_batched, workload_cases};
use hydrosweep::simulate::{simulate_group, simulate_par, LaneWorkspace, GROUP, LANES};
use hydrosweep::simulate::{simulate, RunOutput, SolverSettings};
use hydrosweep::model::{Direction, OilCatalog, Params};

fn bits(o: &[RunOutput]) -> Vec<String> {
    // Debug text: exact for f64 (shortest round-trip) and equal for NaN, unlike PartialEq.
    o.iter().map(|r| format!("{r:?}")).collect()
}

#[test]
fn batched_path_meets_the_accuracy_bounds_on_the_bench_workload() {
    // The same spread as tests/accuracy.rs (every 23rd case), each case run in its natural
    // batch of consecutive workload cases.
    let cases = workload_cases(None);
    let s = SolverSettings::default();
    let a = accuracy_batched(&cases, &s, &SolverSettings::reference(s.method), 23);
    println!("{a:?}");
    assert!(a.within_bounds(), "outside the accuracy bounds (bench::Accuracy::within_bounds): {a:?}");
}

#[test]
fn batched_results_depend_only_on_the_case_order() {
    let cases = workload_cases(Some(600));
    let refs: Vec<_> = cases.iter().collect();
    let s = SolverSettings::default();
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let v: Vec<RunOutput> = simulate_par(&cases, &s, |c| c, |_, _, o| o);
            bits(&v)
        })
    };
    let one = run(1);
    assert_eq!(one.len(), cases.len());
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    // And serially, in one workspace reused across chunks.
    let mut ws = LaneWorkspace::default();
    let serial: Vec<RunOutput> = refs.chunks(GROUP).flat_map(|c| simulate_group(c, &s, &mut ws)).collect();
    assert_eq!(one, bits(&serial));
}

#[test]
fn identical_lanes_reproduce_the_single_run_exactly() {
    // Per-lane error norm and per-lane first step: LANES copies of one case take exactly the
    // single run's steps, so every output (statistics included) is bit-identical.
    let c = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
    let single = simulate(&c, &SolverSettings::default());
    let group: Vec<_> = (0..LANES).map(|_| &c).collect();
    let out = simulate_group(&group, &SolverSettings::default(), &mut LaneWorkspace::default());
    assert_eq!(bits(&out), bits(&vec![single; LANES]));
}

#[test]
fn cases_that_cannot_share_a_batch_run_singly() {
    // LANES + 1 cases, the last with another valve schedule: the first LANES share a batch, the
    // last runs alone and matches the single path exactly.
    let oils = OilCatalog::default();
    let mut cases: Vec<_> = (0..LANES).map(|k| Params::new(1.0 + k as f64, Direction::Lower).resolve(&oils).unwrap()).collect();
    let mut p = Params::new(3.0, Direction::Hoist);
    p.t_move = 4.0;
    cases.push(p.resolve(&oils).unwrap());
    let refs: Vec<_> = cases.iter().collect();
    let s = SolverSettings::default();
    let out = simulate_group(&refs, &s, &mut LaneWorkspace::default());
    assert_eq!(out.len(), LANES + 1);
    assert_eq!(bits(&out[LANES..]), bits(&[simulate(&cases[LANES], &s)]));
    for o in &out[..LANES] {
        assert_eq!(o.status, hydrosweep::simulate::Status::Ok, "{}", o.message);
        // One batch: all lanes report its step count.
        assert_eq!(o.stats, out[0].stats);
    }
}

#[test]
fn every_simd_path_gives_the_same_bits_in_process() {
    // The library-level switch (`force_simd`), on 400 workload cases with the paper model and 80
    // with extension terms on (friction, air, leakage, stops: the extended right-hand side
    // and its own tracker branches): every path this CPU runs gives the same outputs bit for bit;
    // a path it cannot run is refused by `force_simd` and reported as skipped.
    use hydrosweep::simulate::batch::{force_simd, SimdPath};
    let paper = workload_cases(Some(400));
    let mut extended = hydrosweep::bench::workload_cases_with(
        Some(80),
        &[("friction_coulomb".into(), "5000".into()), ("air_fraction".into(), "0.005".into()), ("leak_internal".into(), "1e-13".into())],
    )
    .unwrap();
    extended.truncate(80);
    let s = SolverSettings::default();
    for cases in [&paper, &extended] {
        let refs: Vec<_> = cases.iter().collect();
        let mut want: Option<(SimdPath, Vec<String>)> = None;
        for path in SimdPath::ALL {
            if force_simd(Some(path)).is_err() {
                assert!(!path.supported());
                eprintln!("every_simd_path_gives_the_same_bits_in_process: SKIPPED the {} path: this CPU cannot run it", path.name());
                continue;
            }
            assert_eq!(SimdPath::current(), path);
            let mut ws = LaneWorkspace::default();
            let out: Vec<RunOutput> = refs.chunks(GROUP).flat_map(|c| simulate_group(c, &s, &mut ws)).collect();
            let b = bits(&out);
            match &want {
                None => want = Some((path, b)),
                Some((p0, w)) => assert!(b == *w, "the {} path differs from the {} path", path.name(), p0.name()),
            }
        }
        force_simd(None).unwrap();
    }
}
