//! Several transients integrated together in SIMD lanes, each lane a run of its own.
//!
//! Each lane carries one case with its own time, state, step size, valve piece, statistics and
//! events ([`TaylorRun`], the Taylor-series integration the single path runs too, and its own
//! [`Tracker`]). Per batch step the expansions of all lanes, each at its own time and on its
//! own piece, are computed together ([`physics::taylor::series_at`] on `Lanes<L>`: one vector
//! division for all lanes, the bulk of a step's work); then each lane takes its own step from
//! its own series, exactly as [`integrate_taylor`](crate::ode::taylor::integrate_taylor) does
//! for a single run, and a lane whose run ends (or fails) takes the next case of the group.
//! The series of a lane has the bits of the scalar series (element-wise IEEE operations), so a
//! run's outputs, statistics included, are those of `hydrosweep case` for its inputs and
//! settings, whatever its lane mates, its position, the lane count, the thread count or the
//! SIMD path (tests/lanes.rs, tests/lanes_paths.rs).
//!
//! The cases with extension terms (which have no expansion and run on DOP853), and every case
//! under DOPRI5 or DOP853, run singly: DOP853 in lanes would share a step between mates.
//!
//! On x86-64 the batched step loop (the series, the steps and the event tracking) is compiled
//! once per instruction set (generic, AVX2, AVX-512) and chosen at run time ([`SimdPath`];
//! `HYDROSWEEP_SIMD` forces one); each path has its own lane count ([`SimdPath::lanes`]).

use super::tracker::{Extremum, Tracker};
use super::{conclude, simulate_with, MethodKind, RunOutput, SolverSettings, Workspace};
use crate::model::physics::{self, Coeffs, Lanes, Real};
use crate::model::{taylor_cap, Cylinder, ValvePiece, N_STATE};
use crate::ode::taylor::{Series, TaylorRun, TaylorStep, ORDER};
use crate::ode::Stats;

/// Lanes per batch on the generic and the AVX2 paths (8 on AVX-512: [`SimdPath::lanes`]).
pub const LANES: usize = 4;

/// One lane's case in flight.
struct Slot<'a> {
    /// Index of the case in the batch's input.
    case: usize,
    cyl: &'a Cylinder,
    bp: [f64; 5],
    nbp: usize,
    run: TaylorRun<ValvePiece, N_STATE>,
    tracker: Tracker,
}

/// The body of [`taylor_lanes_generic`] and its instruction-set variants, expanded into each so
/// that the observer closure, defined inside the function with the target features, inherits
/// them (a closure defined in a shared `#[inline(always)]` helper would be compiled once,
/// without them).
macro_rules! taylor_lanes_body {
    ($l:ident, $cyls:expr, $settings:expr, $ext:expr, $out:expr) => {{
        let (cyls, settings, ext, out): (&[&Cylinder], &SolverSettings, &mut [Vec<Extremum>], &mut [Option<RunOutput>]) = ($cyls, $settings, $ext, $out);
        assert!(ext.len() >= $l && out.len() == cyls.len());
        let opts = settings.options();
        let n = cyls.len();
        if n > 0 {
            let mut next = 0;
            let mut slots: [Option<Slot<'_>>; $l] = std::array::from_fn(|_| None);
            // The cases the lanes hold (an idle lane keeps its last one, and its last state:
            // its series is computed and not used).
            let mut mates: [&Cylinder; $l] = [cyls[0]; $l];
            let y_first = cyls[0].initial_state();
            let mut y: [Lanes<$l>; N_STATE] = std::array::from_fn(|q| Lanes::splat(y_first[q]));
            let (mut u, mut du) = ([0.0; $l], [0.0; $l]);
            let mut coeffs = Coeffs::<Lanes<$l>>::gather(std::array::from_fn(|l| &mates[l].coeffs));
            let mut lanes_series = [[Lanes::<$l>::splat(0.0); N_STATE]; ORDER + 1];
            let mut series: Series<N_STATE> = [[0.0; N_STATE]; ORDER + 1];
            loop {
                // Idle lanes take the next cases.
                let mut changed = false;
                for l in 0..$l {
                    while slots[l].is_none() && next < n {
                        let (k, cyl) = (next, cyls[next]);
                        next += 1;
                        let y0 = cyl.initial_state();
                        let (bp, nbp) = cyl.breakpoints();
                        ext[l].clear();
                        let tracker = Tracker::new(cyl.inputs.t_move, &y0, cyl.terms());
                        match TaylorRun::new(cyl, y0, &bp[..nbp], &opts) {
                            None => out[k] = Some(conclude(cyl, Ok(tracker), &ext[l], Stats::default())),
                            Some(run) => {
                                slots[l] = Some(Slot { case: k, cyl, bp, nbp, run, tracker });
                                mates[l] = cyl;
                                changed = true;
                            }
                        }
                    }
                }
                if changed {
                    coeffs = Coeffs::<Lanes<$l>>::gather(std::array::from_fn(|l| &mates[l].coeffs));
                }
                if slots.iter().all(Option::is_none) {
                    break;
                }
                // Every lane's expansion at its own time, on its own piece.
                for l in 0..$l {
                    if let Some(s) = &slots[l] {
                        for q in 0..N_STATE {
                            y[q].0[l] = s.run.y[q];
                        }
                        u[l] = s.run.piece.at(s.run.t);
                        du[l] = s.run.piece.slope;
                    }
                }
                let w2 = physics::taylor::series_at(&coeffs, Lanes(u), Lanes(du), y, &mut lanes_series);
                // Each lane's step from its own series: the single run's code.
                for l in 0..$l {
                    let end = match &mut slots[l] {
                        None => continue,
                        Some(slot) => {
                            for k in 0..=ORDER {
                                for q in 0..N_STATE {
                                    series[k][q] = lanes_series[k][q].0[l];
                                }
                            }
                            let (tracker, e) = (&mut slot.tracker, &mut ext[l]);
                            slot.run.step(slot.cyl, &slot.bp[..slot.nbp], &opts, &series, taylor_cap(w2.0[l]), &mut |step: &mut TaylorStep<'_, Cylinder, N_STATE>| {
                                tracker.observe(step, e);
                                Ok(())
                            })
                        }
                    };
                    if let Some(end) = end {
                        let slot = slots[l].take().expect("a lane in flight");
                        out[slot.case] = Some(conclude(slot.cyl, end.map(|_| slot.tracker), &ext[l], slot.run.stats));
                    }
                }
            }
        }
    }};
}

type LanesFn = fn(&[&Cylinder], &SolverSettings, &mut [Vec<Extremum>], &mut [Option<RunOutput>]);

/// The Taylor-series runs of `cyls` (paper model only) through `L` lanes on the generic path:
/// `out[k]` gets case k's output.
#[inline(never)]
fn taylor_lanes_generic<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>]) {
    taylor_lanes_body!(L, cyls, settings, ext, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn taylor_lanes_avx2_impl<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>]) {
    taylor_lanes_body!(L, cyls, settings, ext, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
unsafe fn taylor_lanes_avx512_impl<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>]) {
    taylor_lanes_body!(L, cyls, settings, ext, out)
}

/// [`taylor_lanes_avx2_impl`] behind a safe signature; only reached when [`SimdPath::current`]
/// or [`SimdPath::supported`] said the CPU runs AVX2.
#[cfg(target_arch = "x86_64")]
fn taylor_lanes_avx2<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>]) {
    // SAFETY: only selected by `lanes_fn` for a path the CPU supports.
    unsafe { taylor_lanes_avx2_impl::<L>(cyls, settings, ext, out) }
}

/// As [`taylor_lanes_avx2`], for AVX-512F.
#[cfg(target_arch = "x86_64")]
fn taylor_lanes_avx512<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>]) {
    // SAFETY: only selected by `lanes_fn` for a path the CPU supports.
    unsafe { taylor_lanes_avx512_impl::<L>(cyls, settings, ext, out) }
}

/// The batched loop of `path` with `lanes` lanes (1, 2, 4 or 8; `None` for another count).
/// `path` must be supported by this CPU.
fn lanes_fn(path: SimdPath, lanes: usize) -> Option<LanesFn> {
    debug_assert!(path.supported());
    Some(match (path, lanes) {
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx512, 8) => taylor_lanes_avx512::<8>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx512, 4) => taylor_lanes_avx512::<4>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx2, 4) => taylor_lanes_avx2::<4>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx2, 8) => taylor_lanes_avx2::<8>,
        (_, 1) => taylor_lanes_generic::<1>,
        (_, 2) => taylor_lanes_generic::<2>,
        (_, 4) => taylor_lanes_generic::<4>,
        (_, 8) => taylor_lanes_generic::<8>,
        _ => return None,
    })
}

/// The instruction-set paths of the batched step loop, chosen at run time ([`SimdPath::current`]).
///
/// Each lane is a run of its own (its own steps), so neither the path nor its lane count
/// ([`SimdPath::lanes`]) changes a run's outputs: every path runs the same source with IEEE
/// operations rounded per element (Rust never contracts a multiply and an add into an FMA), so
/// all paths and lane counts give the same bits (tests/lanes.rs, tests/lanes_paths.rs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdPath {
    /// Plain x86-64 (SSE2) or whatever the target's baseline is.
    Generic,
    /// AVX2 (x86-64).
    Avx2,
    /// AVX-512F (x86-64).
    Avx512,
}

impl SimdPath {
    /// Every path, from the narrowest.
    pub const ALL: [SimdPath; 3] = [SimdPath::Generic, SimdPath::Avx2, SimdPath::Avx512];

    /// The name `HYDROSWEEP_SIMD` takes.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Generic => "generic",
            SimdPath::Avx2 => "avx2",
            SimdPath::Avx512 => "avx512",
        }
    }

    /// The path named `s` (as [`SimdPath::name`] gives it).
    pub fn parse(s: &str) -> Option<SimdPath> {
        SimdPath::ALL.into_iter().find(|p| p.name() == s.trim().to_ascii_lowercase())
    }

    /// Whether this CPU can run the path.
    pub fn supported(self) -> bool {
        match self {
            SimdPath::Generic => true,
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx2 => is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            SimdPath::Avx512 => is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The lanes of a batch on this path: one vector of f64 on AVX2 (4) and on AVX-512 (8);
    /// 4 on the generic path (two SSE2 vectors).
    pub fn lanes(self) -> usize {
        match self {
            SimdPath::Avx512 => 8,
            SimdPath::Generic | SimdPath::Avx2 => LANES,
        }
    }

    /// The widest path this CPU runs.
    pub fn best() -> SimdPath {
        SimdPath::ALL.into_iter().rev().find(|p| p.supported()).unwrap_or(SimdPath::Generic)
    }

    /// What the environment asks for: `HYDROSWEEP_SIMD=generic|avx2|avx512`, or the older
    /// `HYDROSWEEP_NO_AVX2` (any value: generic). `Err` names a value that is not a path.
    pub fn requested() -> Result<Option<SimdPath>, String> {
        if let Some(v) = std::env::var_os("HYDROSWEEP_SIMD") {
            let v = v.to_string_lossy();
            return SimdPath::parse(&v).map(Some).ok_or_else(|| format!("HYDROSWEEP_SIMD={v} is not one of generic, avx2, avx512"));
        }
        Ok(std::env::var_os("HYDROSWEEP_NO_AVX2").map(|_| SimdPath::Generic))
    }

    /// The path the batched runs take: [`force_simd`] if set, else the environment's request
    /// ([`SimdPath::requested`]) if this CPU runs it, else [`SimdPath::best`]. A request this
    /// CPU cannot run, or that is not a path, falls back to the best path with one warning on
    /// stderr (the outputs are the same on every path).
    pub fn current() -> SimdPath {
        match FORCED.load(Ordering::Relaxed) {
            1 => return SimdPath::Generic,
            2 => return SimdPath::Avx2,
            3 => return SimdPath::Avx512,
            _ => {}
        }
        *FROM_ENV.get_or_init(|| {
            let best = SimdPath::best();
            match SimdPath::requested() {
                Ok(None) => best,
                Ok(Some(p)) if p.supported() => p,
                Ok(Some(p)) => {
                    eprintln!("hydrosweep: HYDROSWEEP_SIMD={}: this CPU cannot run it; using {}", p.name(), best.name());
                    best
                }
                Err(msg) => {
                    eprintln!("hydrosweep: {msg}; using {}", best.name());
                    best
                }
            }
        })
    }
}

use std::sync::atomic::{AtomicU8, Ordering};
static FORCED: AtomicU8 = AtomicU8::new(0);
static FROM_ENV: std::sync::OnceLock<SimdPath> = std::sync::OnceLock::new();

/// Force the path of every batched run in this process (`None`: back to the environment's or
/// the best). `Err` if this CPU cannot run it. For tests and comparisons; not thread-local.
pub fn force_simd(path: Option<SimdPath>) -> Result<(), String> {
    let code = match path {
        None => 0,
        Some(p) if !p.supported() => return Err(format!("this CPU cannot run the {} path", p.name())),
        Some(SimdPath::Generic) => 1,
        Some(SimdPath::Avx2) => 2,
        Some(SimdPath::Avx512) => 3,
    };
    FORCED.store(code, Ordering::Relaxed);
    Ok(())
}

/// Reusable buffers of a worker that runs batches.
#[derive(Debug, Default)]
pub struct LaneWorkspace {
    /// Buffers of the single-lane path.
    pub single: Workspace,
    /// The x extrema of each lane.
    pub extrema: Vec<Vec<Extremum>>,
}

/// Whether a case runs in the lanes: the Taylor series on the paper model (a case with
/// extension terms, and the other methods, run singly).
fn in_lanes(c: &Cylinder, settings: &SolverSettings) -> bool {
    settings.method == MethodKind::Taylor && !c.coeffs.extended
}

/// Simulate `cyls`, in order: the Taylor-series runs of the paper model through the lanes of
/// the current SIMD path ([`SimdPath::current`], [`SimdPath::lanes`]), the others singly. Each
/// output is the single run's of its case ([`simulate_with`]), bit for bit.
pub fn simulate_group(cyls: &[&Cylinder], settings: &SolverSettings, ws: &mut LaneWorkspace) -> Vec<RunOutput> {
    let path = SimdPath::current();
    simulate_group_in(cyls, settings, ws, path, path.lanes()).expect("the current path runs its own lane count")
}

/// [`simulate_group`] on a given SIMD path with a given lane count (1, 2, 4 or 8), for tests
/// and comparisons: the outputs are the same bits on every path and lane count. `Err` for a
/// path this CPU cannot run or another lane count.
pub fn simulate_group_in(cyls: &[&Cylinder], settings: &SolverSettings, ws: &mut LaneWorkspace, path: SimdPath, lanes: usize) -> Result<Vec<RunOutput>, String> {
    if !path.supported() {
        return Err(format!("this CPU cannot run the {} path", path.name()));
    }
    let run = lanes_fn(path, lanes).ok_or_else(|| format!("{lanes} lanes: the batched loop has 1, 2, 4 or 8"))?;
    let mut out: Vec<Option<RunOutput>> = (0..cyls.len()).map(|_| None).collect();
    let batched: Vec<usize> = (0..cyls.len()).filter(|&k| in_lanes(cyls[k], settings)).collect();
    if !batched.is_empty() {
        if ws.extrema.len() < lanes {
            ws.extrema.resize_with(lanes, Vec::new);
        }
        let sub: Vec<&Cylinder> = batched.iter().map(|&k| cyls[k]).collect();
        let mut sub_out: Vec<Option<RunOutput>> = (0..sub.len()).map(|_| None).collect();
        run(&sub, settings, &mut ws.extrema, &mut sub_out);
        for (&k, o) in batched.iter().zip(sub_out) {
            out[k] = o;
        }
    }
    Ok(cyls
        .iter()
        .zip(out)
        .map(|(c, o)| match o {
            Some(o) => o,
            None => simulate_with(c, settings, &mut ws.single, None),
        })
        .collect())
}
