//! A/B of the single-lane path against the batched (SIMD lanes) path, interleaved in one
//! process on one thread: `cargo run --release --example ab -- [CASES] [ROUNDS]`.
//! With a third argument `simd`, the batched path on each SIMD path this CPU runs instead
//! (`hydrosweep::simulate::batch::force_simd`), on thread CPU time, side by side.
use hydrosweep::bench::workload_cases;
use hydrosweep::simulate::{simulate_group, LaneWorkspace};
use hydrosweep::simulate::{simulate_with, SolverSettings, Workspace};
use std::time::Instant;

/// CPU time of this thread, s: immune to being descheduled by other load on the machine.
fn cpu_now() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid timespec to write into.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn simd_paths(n: usize, rounds: usize) {
    use hydrosweep::simulate::batch::{force_simd, SimdPath};
    let cases = workload_cases(Some(n));
    let refs: Vec<_> = cases.iter().collect();
    let s = SolverSettings::default();
    let paths: Vec<SimdPath> = SimdPath::ALL.into_iter().filter(|p| p.supported()).collect();
    let mut rates: Vec<Vec<f64>> = vec![vec![]; paths.len()];
    for r in 0..rounds {
        let mut line = format!("round {r}:");
        for (k, &p) in paths.iter().enumerate() {
            force_simd(Some(p)).unwrap();
            let mut lws = LaneWorkspace::default();
            let c0 = cpu_now();
            for chunk in refs.chunks(hydrosweep::simulate::GROUP) {
                std::hint::black_box(simulate_group(chunk, &s, &mut lws));
            }
            let rate = n as f64 / (cpu_now() - c0);
            line += &format!("  {} {rate:.0}/s", p.name());
            rates[k].push(rate);
        }
        println!("{line}");
    }
    force_simd(None).unwrap();
    let first = median(rates[0].clone());
    for (k, p) in paths.iter().enumerate() {
        let m = median(rates[k].clone());
        println!("median (per thread-CPU-second) {}: {m:.0}/s, {:.3}x {}", p.name(), m / first, paths[0].name());
    }
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(2000);
    let rounds: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(3);
    if std::env::args().nth(3).as_deref() == Some("simd") {
        return simd_paths(n, rounds);
    }
    let cases = workload_cases(Some(n));
    let refs: Vec<_> = cases.iter().collect();
    let s = SolverSettings::default();
    let (mut a, mut b) = (vec![], vec![]);
    let (mut ca, mut cb) = (vec![], vec![]);
    let (mut steps_a, mut steps_b, mut rej_a, mut rej_b) = (0, 0, 0, 0);
    for r in 0..rounds {
        let mut ws = Workspace::default();
        let (t, c0) = (Instant::now(), cpu_now());
        let (mut st, mut rj) = (0, 0);
        for c in &cases {
            let o = simulate_with(c, &s, &mut ws, None);
            st += o.stats.n_steps;
            rj += o.stats.n_rejected;
        }
        let ra = n as f64 / t.elapsed().as_secs_f64();
        let cpu_a = n as f64 / (cpu_now() - c0);
        (steps_a, rej_a) = (st, rj);
        let mut lws = LaneWorkspace::default();
        let (t, c0) = (Instant::now(), cpu_now());
        let (mut st, mut rj) = (0, 0);
        for chunk in refs.chunks(hydrosweep::simulate::GROUP) {
            for o in simulate_group(chunk, &s, &mut lws) {
                st += o.stats.n_steps;
                rj += o.stats.n_rejected;
            }
        }
        let rb = n as f64 / t.elapsed().as_secs_f64();
        let cpu_b = n as f64 / (cpu_now() - c0);
        (steps_b, rej_b) = (st, rj);
        println!(
            "round {r}: wall: single {ra:.0}/s  batched {rb:.0}/s  ratio {:.3} | cpu: single {cpu_a:.0}/s  batched {cpu_b:.0}/s  ratio {:.3}",
            rb / ra,
            cpu_b / cpu_a
        );
        a.push(ra);
        b.push(rb);
        ca.push(cpu_a);
        cb.push(cpu_b);
    }
    let (ma, mb) = (median(a), median(b));
    let (mca, mcb) = (median(ca), median(cb));
    println!("median (per thread-CPU-second): single {mca:.0}/s  batched {mcb:.0}/s  ratio {:.3}", mcb / mca);
    println!(
        "median (wall): single {ma:.0}/s  batched {mb:.0}/s  ratio {:.3}\nsteps/transient: single {:.1} (+{:.1} rejected), batched {:.1} (+{:.1} rejected, steps of its batch)",
        mb / ma,
        steps_a as f64 / n as f64,
        rej_a as f64 / n as f64,
        steps_b as f64 / n as f64,
        rej_b as f64 / n as f64
    );
}
