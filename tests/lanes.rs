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
    // Each lane is a run of its own: LANES copies of one case take exactly the single run's
    // steps, so every output (statistics included) is bit-identical.
    let c = Params::new(5.0, Direction::Hoist).resolve(&OilCatalog::default()).unwrap();
    let single = simulate(&c, &SolverSettings::default());
    let group: Vec<_> = (0..LANES).map(|_| &c).collect();
    let out = simulate_group(&group, &SolverSettings::default(), &mut LaneWorkspace::default());
    assert_eq!(bits(&out), bits(&vec![single; LANES]));
}

/// A small deterministic generator (64-bit LCG, the top 53 bits): the same cases every run.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// `n` random cases over a wide input range: both directions, different valve schedules
/// (t_ramp, t_move, t_end), stiff and soft oils, light and heavy gates, the three damping
/// factors over decades, so lane mates differ in every way a batch could couple them; every
/// 7th case has an extension term (it runs singly, on DOP853), one collapses a chamber (fails).
fn random_cases(n: usize, seed: u64) -> Vec<hydrosweep::model::Cylinder> {
    let oils = OilCatalog::default();
    let mut g = Lcg(seed);
    let mut out = Vec::new();
    while out.len() < n {
        let k = out.len();
        let dir = if g.next() < 0.5 { Direction::Hoist } else { Direction::Lower };
        let mut p = Params::new(g.range(0.3, 9.7), dir);
        p.speed = g.range(0.02, 0.3);
        p.mass = g.range(5e3, 1e5);
        p.bulk_modulus = Some(g.range(0.8e9, 1.9e9));
        p.t_move = g.range(1.0, 6.0);
        p.t_ramp = g.range(0.0, 0.4 * p.t_move);
        p.t_end = p.t_move + g.range(1.0, 8.0);
        p.k_delta = 10f64.powf(g.range(3.0, 5.0));
        if k % 7 == 3 {
            p.leak_internal = 1e-13;
        }
        if k == n / 2 {
            // The collapsing case of tests/physics.rs: a soft oil, 1 mm dead length.
            p = Params::new(9.0, Direction::Hoist);
            (p.speed, p.dead_length, p.bulk_modulus) = (0.198, 0.001, Some(1.0e6));
        }
        if let Ok(c) = p.resolve(&oils) {
            out.push(c);
        }
    }
    out
}

/// A permutation of 0..n from the generator (Fisher–Yates).
fn shuffled(n: usize, seed: u64) -> Vec<usize> {
    let mut g = Lcg(seed);
    let mut idx: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (g.next() * (i + 1) as f64) as usize;
        idx.swap(i, j.min(i));
    }
    idx
}

#[test]
fn a_run_depends_on_its_own_inputs_alone() {
    // 150 random cases: each row of a batched group, in any order, with any lane count, on
    // every SIMD path this CPU runs and on 1 to 3 threads, is bit for bit (statistics
    // included) the single run of its case.
    use hydrosweep::simulate::batch::SimdPath;
    use hydrosweep::simulate::simulate_group_in;
    let cases = random_cases(150, 19);
    let s = SolverSettings::default();
    let alone: Vec<String> = cases.iter().map(|c| format!("{:?}", simulate(c, &s))).collect();
    assert!(alone.iter().any(|o| o.contains("Failed")), "the collapsing case must fail");
    let mut checked = 0;
    for path in SimdPath::ALL {
        if !path.supported() {
            eprintln!("a_run_depends_on_its_own_inputs_alone: SKIPPED the {} path: this CPU cannot run it", path.name());
            continue;
        }
        for lanes in [1, 2, 4, 8] {
            for seed in [0u64, 1, 2] {
                // seed 0: the plan's order; else a shuffle. Groups of GROUP as the runner cuts them.
                let order: Vec<usize> = if seed == 0 { (0..cases.len()).collect() } else { shuffled(cases.len(), seed) };
                let refs: Vec<_> = order.iter().map(|&k| &cases[k]).collect();
                let mut ws = LaneWorkspace::default();
                let mut out = Vec::new();
                for chunk in refs.chunks(GROUP) {
                    out.extend(simulate_group_in(chunk, &s, &mut ws, path, lanes).unwrap());
                }
                for (o, &k) in out.iter().zip(&order) {
                    assert_eq!(format!("{o:?}"), alone[k], "case {k}: {} path, {lanes} lanes, order {seed}", path.name());
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 12);
    // Threads: the parallel dispatch of the runner and the benchmark.
    for threads in [1, 2, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let v: Vec<RunOutput> = pool.install(|| simulate_par(&cases, &s, |c| c, |_, _, o| o));
        assert_eq!(bits(&v), alone, "{threads} threads");
    }
    // A lane count the loop does not have is refused, not guessed.
    assert!(simulate_group_in(&[&cases[0]], &s, &mut LaneWorkspace::default(), SimdPath::Generic, 3).is_err());
}

#[test]
fn dop853_groups_equal_single_runs() {
    // DOP853 (and extension terms under the Taylor method) run singly inside a group: the same
    // bits as a single run, in any order.
    let cases = random_cases(40, 7);
    let s = SolverSettings { method: hydrosweep::simulate::MethodKind::Dop853, ..SolverSettings::default() };
    let alone: Vec<String> = cases.iter().map(|c| format!("{:?}", simulate(c, &s))).collect();
    let order = shuffled(cases.len(), 5);
    let refs: Vec<_> = order.iter().map(|&k| &cases[k]).collect();
    let out = simulate_group(&refs, &s, &mut LaneWorkspace::default());
    for (o, &k) in out.iter().zip(&order) {
        assert_eq!(format!("{o:?}"), alone[k], "case {k}");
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
