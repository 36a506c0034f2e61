//! One run and one batch: integrate the transient, track its events, measure it (MODEL.md,
//! "Simulated") and attach the linear analysis.
//!
//! - [`settings`]: the method and tolerances;
//! - [`tracker`]: the events of every accepted step (extrema by root finding on the continuous
//!   output);
//! - [`metrics`]: the output columns from the tracked events;
//! - [`batch`]: several transients at once in SIMD lanes;
//! - [`audit`]: a run against its reference, in units of the MODEL.md bounds;
//! - [`resonance`]: margins of the hold frequencies to structural bands;
//! - here: [`simulate_with`] (one run, optionally sampled) and [`simulate_group`] (many runs, the
//!   single/batched dispatch written once).

pub mod audit;
pub mod batch;
pub mod metrics;
pub mod output;
pub mod resonance;
pub mod settings;
pub mod tracker;

pub use batch::{simulate_group, simulate_group_in, LaneWorkspace, LANES};
pub use output::{RunOutput, Status};
pub use settings::{MethodKind, SolverSettings};
pub use tracker::{creep_speed, Extremum, CREEP_SPEED};

use crate::model::linear;
use crate::model::{Cylinder, N_STATE};
use crate::ode::taylor::{integrate_taylor, TaylorStep};
use crate::ode::{self, Dop853, Dopri5, IntegrateError, Method, Stats};
use output::{failed, nan_linear};
use rayon::prelude::*;
use std::borrow::Borrow;
use tracker::Tracker;

/// Runs per parallel work item: the lanes of the batched path take them 4 (or 8) at a time,
/// like cases together (`batch`: sorted by their step frequency, then all lanes start at once,
/// so that mates step alike; a lane whose run ends first idles until its mates' end, about 1 %
/// of the batch steps on the bench and Sobol' workloads). A run's outputs do not depend on its
/// group, its lane mates or the number of threads (each lane is a run of its own, `batch`).
pub const GROUP: usize = 256;

/// Simulate `items` on the current rayon pool, in order: each item becomes a case (`case`), the
/// cases go in fixed groups of [`GROUP`] through [`simulate_group`] (batched through SIMD
/// lanes where they can be), and `done` turns each (item, case, output) into a result.
/// The one place the parallel, batched dispatch is written (the runner and the benchmark use it).
pub fn simulate_par<'a, T, C, R>(
    items: &'a [T],
    settings: &SolverSettings,
    case: impl Fn(&'a T) -> C + Sync,
    done: impl Fn(&'a T, C, RunOutput) -> R + Sync,
) -> Vec<R>
where
    T: Sync,
    C: Borrow<Cylinder> + Send,
    R: Send,
{
    items
        .par_chunks(GROUP)
        .map_init(LaneWorkspace::default, |ws, group| {
            let cases: Vec<C> = group.iter().map(&case).collect();
            let outs = {
                let refs: Vec<&Cylinder> = cases.iter().map(|c| c.borrow()).collect();
                simulate_group(&refs, settings, ws)
            };
            group.iter().zip(cases).zip(outs).map(|((item, c), out)| done(item, c, out)).collect::<Vec<R>>()
        })
        .flatten_iter()
        .collect()
}

/// Reusable buffers for runs on one worker thread: nothing is allocated per run once warm.
#[derive(Debug, Default)]
pub struct Workspace {
    /// The x extrema of the current run.
    pub extrema: Vec<Extremum>,
}

/// Simulate one case with fresh buffers and no time series.
pub fn simulate(cyl: &Cylinder, settings: &SolverSettings) -> RunOutput {
    simulate_with(cyl, settings, &mut Workspace::default(), None)
}

/// A sampler for the time series: the sampling step and a sink for (t, state).
pub struct Sampler<'a> {
    /// The sampling step, s.
    pub dt: f64,
    /// Receives (t, y) at t = 0, dt, 2 dt, … up to t_end.
    pub sink: &'a mut dyn FnMut(f64, &[f64; N_STATE]),
}

/// Simulate one case. A failure (step-size underflow, non-finite state, the max-steps guard, a
/// chamber volume reaching zero, an eigen failure) is reported in `status` and `message`; the
/// measured columns are then NaN.
pub fn simulate_with(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>) -> RunOutput {
    simulate_by(cyl, settings, ws, sampler, false)
}

/// [`simulate_with`] by the Taylor series whatever the terms (`settings.method` is ignored):
/// a case with extension terms takes the series of the one right-hand side by Taylor-mode AD
/// (`model::physics::jet`), with its switches. Not what `method = "taylor"` runs for such a
/// case (DOP853): the jet costs about 70x DOP853's CPU per transient with air, friction and
/// leakage (9.8 against 707 transients/s, one run at a time; docs/PERFORMANCE.md, 2026-12-17 (3)).
pub fn simulate_taylor_all_terms(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>) -> RunOutput {
    simulate_by(cyl, settings, ws, sampler, true)
}

fn simulate_by(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>, jet: bool) -> RunOutput {
    let (result, stats) = match settings.method {
        _ if jet => run_transient_taylor(cyl, settings, ws, sampler),
        MethodKind::Dopri5 => run_transient::<Dopri5<N_STATE>>(cyl, settings, ws, sampler),
        MethodKind::Dop853 => run_transient::<Dop853<N_STATE>>(cyl, settings, ws, sampler),
        // The jet series of the extension terms costs more than DOP853 (see
        // `simulate_taylor_all_terms`): DOP853 for those.
        MethodKind::Taylor if cyl.coeffs.extended => run_transient::<Dop853<N_STATE>>(cyl, settings, ws, sampler),
        MethodKind::Taylor => return batch::simulate_taylor_single(cyl, settings, ws, sampler),
    };
    conclude(cyl, result, &ws.extrema, stats)
}

/// A run's output from its transient (the tracker at the end, or the error), its x extrema and
/// statistics, and the linear analysis of its case: the one place a single run and a batched
/// lane finish.
pub(crate) fn conclude(cyl: &Cylinder, result: Result<Tracker, IntegrateError>, extrema: &[Extremum], stats: Stats) -> RunOutput {
    let (linear, eigen_error) = match linear::analyse(cyl) {
        Ok(l) => (l, None),
        Err(e) => (nan_linear(cyl), Some(e.to_string())),
    };
    match (result, eigen_error) {
        (Ok(tracker), None) => tracker.finish(cyl, extrema, stats, linear),
        (Err(err), _) => failed(err.to_string(), stats, linear),
        (Ok(_), Some(msg)) => failed(msg, stats, linear),
    }
}

type TransientResult = (Result<Tracker, IntegrateError>, Stats);

/// The samples t = k·dt of one accepted step (k from `*k` on, while t ≤ `t1`), read from the
/// step's continuous output `dense` into `sink`.
#[inline]
fn sample_step(k: &mut u64, dt: f64, t1: f64, mut dense: impl FnMut(f64) -> [f64; N_STATE], sink: &mut dyn FnMut(f64, &[f64; N_STATE])) {
    loop {
        let t = *k as f64 * dt;
        if t > t1 {
            break;
        }
        sink(t, &dense(t));
        *k += 1;
    }
}

fn run_transient<M: Method<N_STATE>>(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>) -> TransientResult {
    let opts = settings.options_for(cyl);
    let y0 = cyl.initial_state();
    let (bp, nbp) = cyl.breakpoints();
    ws.extrema.clear();
    let mut tracker = Tracker::new(cyl.inputs.t_move, &y0, cyl.terms());
    let extrema = &mut ws.extrema;
    let result = match sampler {
        None => ode::integrate::<Cylinder, M, _, N_STATE>(cyl, y0, &bp[..nbp], &opts, &mut |step| {
            tracker.observe(step, extrema);
            Ok(())
        }),
        Some(Sampler { dt, sink }) => {
            sink(0.0, &y0);
            let mut k: u64 = 1;
            ode::integrate::<Cylinder, M, _, N_STATE>(cyl, y0, &bp[..nbp], &opts, &mut |step| {
                tracker.observe(step, extrema);
                let t1 = step.data.t1;
                sample_step(&mut k, dt, t1, |t| step.dense(t), sink);
                Ok(())
            })
        }
    };
    let (end, stats) = result;
    (
        end.map(|y| {
            (tracker.x_end, tracker.v_end) = (y[crate::model::X], y[crate::model::V]);
            tracker
        }),
        stats,
    )
}

/// [`run_transient`] with the Taylor-series method (extension terms: `Cylinder`'s jet series).
fn run_transient_taylor(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>) -> TransientResult {
    let opts = settings.options();
    let y0 = cyl.initial_state();
    let (bp, nbp) = cyl.breakpoints();
    ws.extrema.clear();
    let mut tracker = Tracker::new(cyl.inputs.t_move, &y0, cyl.terms());
    let extrema = &mut ws.extrema;
    let result = match sampler {
        None => integrate_taylor(cyl, y0, &bp[..nbp], &opts, &mut |step: &mut TaylorStep<'_, Cylinder, N_STATE>| {
            tracker.observe(step, extrema);
            Ok(())
        }),
        Some(Sampler { dt, sink }) => {
            sink(0.0, &y0);
            let mut k: u64 = 1;
            integrate_taylor(cyl, y0, &bp[..nbp], &opts, &mut |step: &mut TaylorStep<'_, Cylinder, N_STATE>| {
                tracker.observe(step, extrema);
                sample_step(&mut k, dt, step.data.t1, |t| step.dense(t), sink);
                Ok(())
            })
        }
    };
    let (end, stats) = result;
    (
        end.map(|y| {
            (tracker.x_end, tracker.v_end) = (y[crate::model::X], y[crate::model::V]);
            tracker
        }),
        stats,
    )
}
