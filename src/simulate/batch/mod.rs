//! Several transients integrated together in SIMD lanes, each lane a run of its own.
//!
//! Each lane carries one case with its own time, state, step size, valve piece, statistics and
//! events ([`TaylorRun`](crate::ode::taylor::TaylorRun), the Taylor-series integration the single path runs too, and its own
//! `Tracker`). Per batch step the expansions of all lanes, each at its own time and on its
//! own piece, are computed together ([`series_at`](crate::model::physics::taylor::series_at) on `Lanes<L>`: one vector
//! division for all lanes, the bulk of a step's work); then each lane takes its own step from
//! its own series, exactly as [`integrate_taylor`](crate::ode::taylor::integrate_taylor) does
//! for a single run. When every lane's run has ended (or failed), the lanes take the next cases
//! of the group together, in the order of `mate_key` (like cases side by side): mates that
//! start together and are alike step alike, so they meet their events in the same batch steps.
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
//!
//! The files: `simd` (the paths, their detection and the loop's entry point per path), `lanes`
//! (the batched step loop), `roots` (the lanes' events and their roots on the series).

mod lanes;
mod roots;
mod simd;

pub use simd::{force_simd, SimdPath};

use super::tracker::Extremum;
use super::{simulate_with, MethodKind, RunOutput, Sampler, SolverSettings, Workspace};
use crate::model::{linear, Cylinder};
use simd::lanes_fn;

/// Lanes per batch on the generic and the AVX2 paths (8 on AVX-512: [`SimdPath::lanes`]).
pub const LANES: usize = 4;

/// One Taylor-series run of the paper model (optionally sampled): one lane of the batched loop
/// on the current path, so that a single run and a batched lane are one code.
pub(super) fn simulate_taylor_single(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>) -> RunOutput {
    let run = lanes_fn(SimdPath::current(), 1).expect("every path has one lane");
    let mut out = [None];
    run(&[cyl], settings, std::slice::from_mut(&mut ws.extrema), &mut out, sampler);
    out[0].take().expect("the lane gave its output")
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

/// The order in which the cases of a group enter the lanes ([`simulate_group_in`] sorts by it,
/// stably): by direction, duration of the move, end time, ω² = k_hyd/m of the oil springs at the
/// nominal stop position ([`linear::hydraulic_stiffness`], the square of the frequency that caps
/// the Taylor step after the stop) and the damping coefficient c.
///
/// Lane mates that start together (the lanes take new cases together, `lanes`) and are alike
/// take alike steps and meet their events (the roots of v and of dv/dt) in the same batch steps,
/// so one root pass serves them all and their branches agree. A grid's neighbours are alike
/// already; a Sobol' design's random points are not. This is the schedule only: a run's
/// outputs do not depend on its lane mates or their order.
fn mate_key(c: &Cylinder) -> [f64; 5] {
    let w2 = linear::hydraulic_stiffness(c) * c.derived.inv_mass;
    [c.coeffs.sign, c.inputs.t_move, c.inputs.t_end, w2, c.coeffs.damping]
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
    let mut batched: Vec<usize> = (0..cyls.len()).filter(|&k| in_lanes(cyls[k], settings)).collect();
    let mut keyed: Vec<([f64; 5], usize)> = batched.iter().map(|&k| (mate_key(cyls[k]), k)).collect();
    keyed.sort_by(|(a, _), (b, _)| a.iter().zip(b).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(std::cmp::Ordering::Equal));
    batched = keyed.into_iter().map(|(_, k)| k).collect();
    if !batched.is_empty() {
        if ws.extrema.len() < lanes {
            ws.extrema.resize_with(lanes, Vec::new);
        }
        let sub: Vec<&Cylinder> = batched.iter().map(|&k| cyls[k]).collect();
        let mut sub_out: Vec<Option<RunOutput>> = (0..sub.len()).map(|_| None).collect();
        run(&sub, settings, &mut ws.extrema, &mut sub_out, None);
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
