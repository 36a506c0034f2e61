//! The batched step loop: every lane a Taylor-series run of its own, the expansions of all
//! lanes computed together ([`taylor_lanes`]).

use super::roots::{lane_events, lane_horner, LaneSeries, RootHistory};
use crate::model::physics::{self, Coeffs, Lanes, Real};
use crate::model::{taylor_cap, Cylinder, ValvePiece, N_STATE};
use crate::ode::taylor::{Judged, TaylorRun, ORDER};
use crate::ode::{IntegrateError, StepData, Stats};
use crate::simulate::tracker::{Extremum, Tracker};
use crate::simulate::{conclude, RunOutput, Sampler, SolverSettings};

/// One lane's case in flight.
pub(super) struct Slot<'a> {
    /// Index of the case in the batch's input.
    case: usize,
    pub(super) cyl: &'a Cylinder,
    bp: [f64; 5],
    nbp: usize,
    pub(super) run: TaylorRun<ValvePiece, N_STATE>,
    pub(super) tracker: Tracker,
    /// The lane's last roots, the starting points of the next.
    pub(super) recent: RootHistory,
}

/// The Taylor-series runs of `cyls` (paper model only) through `L` lanes: `out[k]` gets case
/// k's output. Always inlined into the entry point of each SIMD path ([`super::simd`]), so that all of it is compiled with the path's target features.
///
/// Per batch step: every lane's expansion at its own time ([`physics::taylor::series_at`]);
/// each lane's step size from its own series ([`TaylorRun::plan`], [`TaylorRun::attempt`]);
/// the new states of all lanes (Horner side by side, each at its own step); each lane's checks
/// and retries ([`TaylorRun::judge`]: a retry evaluates that lane's series alone, the same
/// operations) and its slope at the end ([`TaylorRun::accept`]); the events
/// ([`lane_events`]); the move to the step's end ([`TaylorRun::commit`]). When every lane's run
/// has ended, the lanes take the next cases together. With a sampler (one case, one lane) the
/// time series is read from the series of every step.
#[inline(always)]
pub(super) fn taylor_lanes<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], mut sampler: Option<Sampler<'_>>) {
    assert!(ext.len() >= L && out.len() == cyls.len());
    assert!(sampler.is_none() || (cyls.len() == 1 && L == 1), "a sampler runs one case in one lane");
    let opts = settings.options();
    let n = cyls.len();
    let mut k_sample: u64 = 1;
    if n == 0 {
        return;
    }
    if let Some(sm) = sampler.as_mut() {
        (sm.sink)(0.0, &cyls[0].initial_state());
    }
    let mut next = 0;
    let mut slots: [Option<Slot<'_>>; L] = std::array::from_fn(|_| None);
    // The cases the lanes hold (an idle lane keeps its last one, and its last state:
    // its series is computed and not used).
    let mut mates: [&Cylinder; L] = [cyls[0]; L];
    let y_first = cyls[0].initial_state();
    let mut y: [Lanes<L>; N_STATE] = [Lanes::splat(y_first[0]), Lanes::splat(y_first[1]), Lanes::splat(y_first[2]), Lanes::splat(y_first[3])];
    let (mut u, mut du) = ([0.0; L], [0.0; L]);
    let mut coeffs = Coeffs::<Lanes<L>>::gather(std::array::from_fn(|l| &mates[l].coeffs));
    let mut series: LaneSeries<L> = [[Lanes::<L>::splat(0.0); N_STATE]; ORDER + 1];
    let blank = StepData { t0: 0.0, t1: 0.0, h: 0.0, y0: [0.0; N_STATE], y1: [0.0; N_STATE], f0: [0.0; N_STATE], f1: [0.0; N_STATE] };
    let mut data = [blank; L];
    // A lane's end: (x, v) at t_end (the tracker's x_end, v_end), or the error.
    let mut ended: [Option<Result<(f64, f64), IntegrateError>>; L] = std::array::from_fn(|_| None);
    loop {
        // When every lane is idle, the lanes take the next cases together: like mates (the
        // group's order, `mate_key`) that start together step alike, and meet their events in
        // the same batch steps (one root pass for all of them).
        let mut changed = false;
        let refill = slots.iter().all(Option::is_none);
        for l in 0..L {
            while refill && slots[l].is_none() && next < n {
                let (k, cyl) = (next, cyls[next]);
                next += 1;
                let y0 = cyl.initial_state();
                let (bp, nbp) = cyl.breakpoints();
                ext[l].clear();
                let tracker = Tracker::new(cyl.inputs.t_move, &y0, cyl.terms());
                match TaylorRun::new(cyl, y0, &bp[..nbp], &opts) {
                    None => out[k] = Some(conclude(cyl, Ok(tracker), &ext[l], Stats::default())),
                    Some(run) => {
                        slots[l] = Some(Slot { case: k, cyl, bp, nbp, run, tracker, recent: RootHistory::NONE });
                        mates[l] = cyl;
                        changed = true;
                    }
                }
            }
        }
        if changed {
            coeffs = Coeffs::<Lanes<L>>::gather(std::array::from_fn(|l| &mates[l].coeffs));
        }
        if slots.iter().all(Option::is_none) {
            break;
        }
        // Every lane's expansion at its own time, on its own piece.
        for l in 0..L {
            if let Some(s) = &slots[l] {
                for q in 0..N_STATE {
                    y[q].0[l] = s.run.y[q];
                }
                u[l] = s.run.piece().at(s.run.t);
                du[l] = s.run.piece().slope;
            }
        }
        let w2 = physics::taylor::series_at(&coeffs, Lanes(u), Lanes(du), y, &mut series);
        // Each lane's step size from its own series.
        let mut hs = [0.0; L];
        let mut landing = [false; L];
        let mut on = [false; L];
        for l in 0..L {
            let Some(slot) = slots[l].as_mut() else { continue };
            let (c1, c2) = (&series[ORDER - 1], &series[ORDER]);
            let c_km1 = [c1[0].0[l], c1[1].0[l], c1[2].0[l], c1[3].0[l]];
            let c_k = [c2[0].0[l], c2[1].0[l], c2[2].0[l], c2[3].0[l]];
            match slot.run.plan(slot.cyl, &c_km1, &c_k, &opts, taylor_cap(w2.0[l], slot.cyl.taylor_theta)).and_then(|h| slot.run.attempt(slot.cyl, &opts, h)) {
                Ok((h, land)) => (hs[l], landing[l], on[l]) = (h, land, true),
                Err(e) => ended[l] = Some(Err(e)),
            }
        }
        // The new states of all lanes, each at its own step.
        let tau = Lanes(hs);
        let mut yn = series[ORDER];
        for k in (0..ORDER).rev() {
            for q in 0..N_STATE {
                yn[q] = yn[q] * tau + series[k][q];
            }
        }
        // Each lane's checks, retries and slope at the end.
        for l in 0..L {
            if !on[l] {
                continue;
            }
            let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
            let (mut h, mut land) = (hs[l], landing[l]);
            let mut y_new = [yn[0].0[l], yn[1].0[l], yn[2].0[l], yn[3].0[l]];
            loop {
                match slot.run.judge(slot.cyl, h, land, &y_new) {
                    Judged::Accept(t_new) => {
                        data[l] = slot.run.accept(slot.cyl, h, t_new, y_new);
                        break;
                    }
                    Judged::Retry(h_next) => match slot.run.attempt(slot.cyl, &opts, h_next) {
                        Ok((h2, land2)) => {
                            (h, land) = (h2, land2);
                            y_new = lane_horner(&series, l, h);
                        }
                        Err(e) => {
                            ended[l] = Some(Err(e));
                            on[l] = false;
                            break;
                        }
                    },
                    Judged::Fail(e) => {
                        ended[l] = Some(Err(e));
                        on[l] = false;
                        break;
                    }
                }
            }
        }
        lane_events(&mut slots, ext, &series, &coeffs, on, &data);
        if let Some(sm) = sampler.as_mut() {
            if on[0] {
                let d = &data[0];
                loop {
                    let t = k_sample as f64 * sm.dt;
                    if t > d.t1 {
                        break;
                    }
                    let ys = if t == d.t0 {
                        d.y0
                    } else if t == d.t1 {
                        d.y1
                    } else {
                        lane_horner(&series, 0, t - d.t0)
                    };
                    (sm.sink)(t, &ys);
                    k_sample += 1;
                }
            }
        }
        // Each lane to its step's end; a run that is over gives its output.
        for l in 0..L {
            if on[l] {
                let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
                if let Some(end) = slot.run.commit(slot.cyl, &slot.bp[..slot.nbp], &opts, &data[l]) {
                    ended[l] = Some(end.map(|y| (y[crate::model::X], y[crate::model::V])));
                }
            }
            if let Some(end) = ended[l].take() {
                let slot = slots[l].take().expect("a lane that ends holds a run");
                let mut tracker = slot.tracker;
                out[slot.case] = Some(conclude(slot.cyl, end.map(|(x, v)| {
                    (tracker.x_end, tracker.v_end) = (x, v);
                    tracker
                }), &ext[l], slot.run.stats));
            }
        }
    }
}
