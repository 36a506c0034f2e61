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

use super::tracker::{could_extend, Extremum, Tracker};
use super::{conclude, simulate_with, MethodKind, RunOutput, Sampler, SolverSettings, Workspace};
use crate::model::physics::{self, Coeffs, Lanes, Real};
use crate::model::{taylor_cap, Cylinder, ValvePiece, N_STATE, PL, PU, V, X};
use crate::ode::taylor::{Judged, TaylorRun, ORDER};
use crate::ode::{events, IntegrateError, StepData, Stats};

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
    /// The last two roots of each kind ([`Root::Value`], [`Root::Speed`], [`Root::Slope`]):
    /// the starting points of the next ([`Slot::predict`]).
    recent: [[f64; 2]; 3],
}

impl Slot<'_> {
    /// τ in the step [t0, t0 + h] of the predicted next root of `kind`: on an oscillation the
    /// last root plus the whole number of the last spacing nearest the step's midpoint (NaN
    /// for none). Only the starting point of the iteration: the run's own history.
    #[inline(always)]
    fn predict(&self, kind: Root, t0: f64, h: f64) -> f64 {
        let [prev, last] = self.recent[kind as usize - 1];
        let gap = last - prev;
        if !(gap > 0.0) {
            return f64::NAN;
        }
        let n = ((t0 + 0.5 * h - last) / gap).round().max(1.0);
        last + n * gap - t0
    }
    #[inline(always)]
    fn remember(&mut self, kind: Root, t: f64) {
        let r = &mut self.recent[kind as usize - 1];
        *r = [r[1], t];
    }
}

/// The expansions of `L` lanes: `s[k][q].0[l]` = coefficient k of state q in lane l.
type LaneSeries<const L: usize> = [[Lanes<L>; N_STATE]; ORDER + 1];

/// Which root a lane looks for in a step (MODEL.md, "Simulated"): none, v = 0 (an x extremum),
/// v = s u v_s (the pressures' extrema before the stop), dv/dt = 0 (a |v| extremum).
#[derive(Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
enum Root {
    None = 0,
    Value,
    Speed,
    Slope,
}

/// The roots of each lane's function `kind[l]` (from `g0[l]` at its step's start to `g1[l]` at
/// its end, opposite signs) inside its own step [`t0[l]`, `t0[l] + h[l]`], from its own series:
/// safeguarded Halley in θ = τ/h (cubic convergence; g, g' and g'' from one pass of Horner over
/// v's series) from the predicted root `hint[l]` (τ) when that lies inside the step, else from
/// the secant guess; a step that leaves the bracket bisects it instead. A lane stops when g
/// hits 0, its correction is below 1e-4 (the cubic convergence leaves an error of order 1e-12
/// of the step then: ~1e-14 s on the bench workload, and at a stationary point the value's
/// error is of second order in it) or its bracket below 1e-13, and keeps its value while the
/// others go on, so its root is a function of its own series and history alone (a single run
/// is one lane). Returns the instants, clamped to the steps.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lane_roots<const L: usize>(series: &LaneSeries<L>, c: &Coeffs<Lanes<L>>, pieces: &[ValvePiece; L], t0: [f64; L], h: [f64; L], kind: [Root; L], g0: [f64; L], g1: [f64; L], hint: [f64; L]) -> [f64; L] {
    let mut s = [0.5; L];
    let (mut a, mut b) = ([0.0; L], [1.0; L]);
    let mut done = [true; L];
    for l in 0..L {
        if kind[l] != Root::None {
            done[l] = false;
            s[l] = if hint[l] > 0.0 && hint[l] < h[l] { hint[l] / h[l] } else { events::secant_start(g0[l], g1[l]) };
        }
    }
    for _ in 0..events::NEWTON_MAX_ITER {
        let mut tau = [0.0; L];
        for l in 0..L {
            tau[l] = s[l] * h[l];
        }
        let tau = Lanes(tau);
        let zero = Lanes::<L>::splat(0.0);
        let (mut p, mut d1, mut d2, mut d3) = (series[ORDER][V], zero, zero, zero);
        for k in (0..ORDER).rev() {
            d3 = d3 * tau + d2;
            d2 = d2 * tau + d1;
            d1 = d1 * tau + p;
            p = p * tau + series[k][V];
        }
        let (d2, d3) = (Lanes::splat(2.0) * d2, Lanes::splat(6.0) * d3);
        for l in 0..L {
            if done[l] {
                continue;
            }
            let hl = h[l];
            let (g, dg, ddg) = match kind[l] {
                Root::Value => (p.0[l], d1.0[l] * hl, d2.0[l] * hl * hl),
                Root::Slope => (d1.0[l], d2.0[l] * hl, d3.0[l] * hl * hl),
                _ => {
                    // g = s u(t) v_s − v, u linear on the piece.
                    let (sign, speed) = (c.sign.0[l], c.speed.0[l]);
                    let u = pieces[l].at(t0[l] + tau.0[l]);
                    (sign * u * speed - p.0[l], (sign * pieces[l].slope * speed - d1.0[l]) * hl, -d2.0[l] * hl * hl)
                }
            };
            if g == 0.0 {
                done[l] = true;
                continue;
            }
            if (g > 0.0) == (g0[l] > 0.0) {
                a[l] = s[l];
            } else {
                b[l] = s[l];
            }
            // Halley: θ − 2 g g' / (2 g'² − g g'').
            let mut next = s[l] - 2.0 * g * dg / (2.0 * dg * dg - g * ddg);
            if !(next > a[l] && next < b[l]) {
                next = 0.5 * (a[l] + b[l]);
            }
            done[l] = (next - s[l]).abs() < 1e-4 || (b[l] - a[l]) < 1e-13;
            s[l] = next;
        }
        if done.iter().all(|&x| x) {
            break;
        }
    }
    let mut t = [0.0; L];
    for l in 0..L {
        t[l] = (t0[l] + s[l] * h[l]).clamp(t0[l], t0[l] + h[l]);
    }
    t
}

/// The state of each lane at `t[l]` in its step `d[l]` (the ends as stored, inside the series
/// at τ = t − t0), all lanes' Horner side by side.
#[inline(always)]
fn lane_states<const L: usize>(series: &LaneSeries<L>, d: &[StepData<N_STATE>; L], t: [f64; L]) -> [[f64; N_STATE]; L] {
    let mut tau = [0.0; L];
    for l in 0..L {
        tau[l] = t[l] - d[l].t0;
    }
    let tau = Lanes(tau);
    let mut y = series[ORDER];
    for k in (0..ORDER).rev() {
        for q in 0..N_STATE {
            y[q] = y[q] * tau + series[k][q];
        }
    }
    let mut out = [[0.0; N_STATE]; L];
    for l in 0..L {
        out[l] = if t[l] == d[l].t0 {
            d[l].y0
        } else if t[l] == d[l].t1 {
            d[l].y1
        } else {
            [y[0].0[l], y[1].0[l], y[2].0[l], y[3].0[l]]
        };
    }
    out
}

/// Lane `l`'s series at τ (the same operations as the lanes' Horner side by side).
#[inline(always)]
fn lane_horner<const L: usize>(series: &LaneSeries<L>, l: usize, tau: f64) -> [f64; N_STATE] {
    let mut y = [series[ORDER][0].0[l], series[ORDER][1].0[l], series[ORDER][2].0[l], series[ORDER][3].0[l]];
    for k in (0..ORDER).rev() {
        for q in 0..N_STATE {
            y[q] = y[q] * tau + series[k][q].0[l];
        }
    }
    y
}

/// The events of one accepted step on every lane that took one (`on[l]`): the paper model's
/// rules of [`Tracker::events`] (MODEL.md, "Simulated"), the same tests in the same order, each
/// root found on the lane's own series ([`lane_roots`], all lanes that have one together).
#[inline(always)]
fn lane_events<const L: usize>(slots: &mut [Option<Slot<'_>>; L], ext: &mut [Vec<Extremum>], series: &LaneSeries<L>, c: &Coeffs<Lanes<L>>, on: [bool; L], d: &[StepData<N_STATE>; L]) {
    let mut pieces = [ValvePiece { u0: 0.0, slope: 0.0, held: false }; L];
    let (mut t0, mut h) = ([0.0; L], [0.0; L]);
    let (mut kind, mut g0, mut g1) = ([Root::None; L], [0.0; L], [0.0; L]);
    let mut is_max = [false; L];
    let mut at_end = [false; L];
    let mut any = false;
    for l in 0..L {
        if !on[l] {
            continue;
        }
        let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
        let (dl, tr) = (&d[l], &mut slot.tracker);
        (pieces[l], t0[l], h[l]) = (slot.run.piece, dl.t0, dl.h);
        tr.begin(dl.t0, dl.t1, &dl.y1, dl.y0[V]);
        let (v0, v1) = (dl.y0[V], dl.y1[V]);
        if dl.t0 >= tr.t_move {
            // An x extremum: v changes sign (the pressures are stationary there too).
            is_max[l] = v0 > 0.0 && v1 <= 0.0;
            if is_max[l] || (v0 < 0.0 && v1 >= 0.0) {
                if v1 == 0.0 {
                    at_end[l] = true;
                } else {
                    (kind[l], g0[l], g1[l]) = (Root::Value, v0, v1);
                    any = true;
                }
            }
        } else {
            // Pressure extrema before the stop: v = s u v_s inside the step (Eq. 2-3).
            let (a0, a1) = (slot.cyl.commanded_speed(&pieces[l], dl.t0) - v0, slot.cyl.commanded_speed(&pieces[l], dl.t1) - v1);
            if a0 * a1 < 0.0
                && (could_extend(dl.y0[PL], dl.y1[PL], dl.h * dl.f0[PL], dl.h * dl.f1[PL], tr.pl) || could_extend(dl.y0[PU], dl.y1[PU], dl.h * dl.f0[PU], dl.h * dl.f1[PU], tr.pu))
            {
                (kind[l], g0[l], g1[l]) = (Root::Speed, a0, a1);
                any = true;
            }
        }
    }
    if any || at_end.iter().any(|&x| x) {
        let mut hint = [f64::NAN; L];
        for l in 0..L {
            if kind[l] != Root::None {
                hint[l] = slots[l].as_ref().expect("a lane that stepped holds a run").predict(kind[l], t0[l], h[l]);
            }
        }
        let mut t = lane_roots(series, c, &pieces, t0, h, kind, g0, g1, hint);
        for l in 0..L {
            if at_end[l] {
                t[l] = d[l].t1;
            }
        }
        let y = lane_states(series, d, t);
        for l in 0..L {
            if kind[l] == Root::None && !at_end[l] {
                continue;
            }
            let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
            if kind[l] != Root::Speed {
                ext[l].push(Extremum { t: t[l], x: y[l][X], is_max: is_max[l] });
                slot.remember(Root::Value, t[l]);
            } else {
                slot.remember(Root::Speed, t[l]);
            }
            slot.tracker.include(&y[l]);
        }
    }
    // |v| extrema: the acceleration of Eq. (1) changes sign inside the step.
    let mut any = false;
    for l in 0..L {
        kind[l] = Root::None;
        if !on[l] {
            continue;
        }
        let (dl, tr) = (&d[l], &slots[l].as_ref().expect("a lane that stepped holds a run").tracker);
        let (a0, a1) = (dl.f0[V], dl.f1[V]);
        if a0 * a1 < 0.0 && could_extend(dl.y0[V], dl.y1[V], dl.h * a0, dl.h * a1, (-tr.v_abs_max, tr.v_abs_max)) {
            (kind[l], g0[l], g1[l]) = (Root::Slope, a0, a1);
            any = true;
        }
    }
    if any {
        let mut hint = [f64::NAN; L];
        for l in 0..L {
            if kind[l] != Root::None {
                hint[l] = slots[l].as_ref().expect("a lane that stepped holds a run").predict(Root::Slope, t0[l], h[l]);
            }
        }
        let t = lane_roots(series, c, &pieces, t0, h, kind, g0, g1, hint);
        let y = lane_states(series, d, t);
        for l in 0..L {
            if kind[l] != Root::None {
                let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
                slot.remember(Root::Slope, t[l]);
                slot.tracker.include(&y[l]);
            }
        }
    }
}

/// The body of [`taylor_lanes_generic`] and its instruction-set variants, expanded into each so
/// that all of it is compiled with the path's target features.
///
/// Per batch step: every lane's expansion at its own time ([`physics::taylor::series_at`]);
/// each lane's step size from its own series ([`TaylorRun::plan`], [`TaylorRun::attempt`]);
/// the new states of all lanes (Horner side by side, each at its own step); each lane's checks
/// and retries ([`TaylorRun::judge`]: a retry evaluates that lane's series alone, the same
/// operations) and its slope at the end ([`TaylorRun::accept`]); the events
/// ([`lane_events`]); the move to the step's end ([`TaylorRun::commit`]). A lane whose run ends
/// takes the next case. With a sampler (one case, one lane) the time series is read from the
/// series of every step.
macro_rules! taylor_lanes_body {
    ($l:ident, $cyls:expr, $settings:expr, $ext:expr, $out:expr, $sampler:expr) => {{
        let (cyls, settings, ext, out, sampler): (&[&Cylinder], &SolverSettings, &mut [Vec<Extremum>], &mut [Option<RunOutput>], Option<Sampler<'_>>) = ($cyls, $settings, $ext, $out, $sampler);
        assert!(ext.len() >= $l && out.len() == cyls.len());
        assert!(sampler.is_none() || (cyls.len() == 1 && $l == 1), "a sampler runs one case in one lane");
        let opts = settings.options();
        let n = cyls.len();
        let mut sampler = sampler;
        let mut k_sample: u64 = 1;
        if n > 0 {
            if let Some(sm) = sampler.as_mut() {
                (sm.sink)(0.0, &cyls[0].initial_state());
            }
            let mut next = 0;
            let mut slots: [Option<Slot<'_>>; $l] = std::array::from_fn(|_| None);
            // The cases the lanes hold (an idle lane keeps its last one, and its last state:
            // its series is computed and not used).
            let mut mates: [&Cylinder; $l] = [cyls[0]; $l];
            let y_first = cyls[0].initial_state();
            let mut y: [Lanes<$l>; N_STATE] = [Lanes::splat(y_first[0]), Lanes::splat(y_first[1]), Lanes::splat(y_first[2]), Lanes::splat(y_first[3])];
            let (mut u, mut du) = ([0.0; $l], [0.0; $l]);
            let mut coeffs = Coeffs::<Lanes<$l>>::gather(std::array::from_fn(|l| &mates[l].coeffs));
            let mut series: LaneSeries<$l> = [[Lanes::<$l>::splat(0.0); N_STATE]; ORDER + 1];
            let blank = StepData { t0: 0.0, t1: 0.0, h: 0.0, y0: [0.0; N_STATE], y1: [0.0; N_STATE], f0: [0.0; N_STATE], f1: [0.0; N_STATE] };
            let mut data = [blank; $l];
            let mut ended: [Option<Result<(), IntegrateError>>; $l] = std::array::from_fn(|_| None);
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
                                slots[l] = Some(Slot { case: k, cyl, bp, nbp, run, tracker, recent: [[f64::NAN; 2]; 3] });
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
                let w2 = physics::taylor::series_at(&coeffs, Lanes(u), Lanes(du), y, &mut series);
                // Each lane's step size from its own series.
                let mut hs = [0.0; $l];
                let mut landing = [false; $l];
                let mut on = [false; $l];
                for l in 0..$l {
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
                for l in 0..$l {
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
                for l in 0..$l {
                    if on[l] {
                        let slot = slots[l].as_mut().expect("a lane that stepped holds a run");
                        if let Some(end) = slot.run.commit(slot.cyl, &slot.bp[..slot.nbp], &opts, &data[l]) {
                            ended[l] = Some(end.map(|_| ()));
                        }
                    }
                    if let Some(end) = ended[l].take() {
                        let slot = slots[l].take().expect("a lane that ends holds a run");
                        out[slot.case] = Some(conclude(slot.cyl, end.map(|_| slot.tracker), &ext[l], slot.run.stats));
                    }
                }
            }
        }
    }};
}

type LanesFn = fn(&[&Cylinder], &SolverSettings, &mut [Vec<Extremum>], &mut [Option<RunOutput>], Option<Sampler<'_>>);

/// The Taylor-series runs of `cyls` (paper model only) through `L` lanes on the generic path:
/// `out[k]` gets case k's output.
#[inline(never)]
fn taylor_lanes_generic<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], sampler: Option<Sampler<'_>>) {
    taylor_lanes_body!(L, cyls, settings, ext, out, sampler)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn taylor_lanes_avx2_impl<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], sampler: Option<Sampler<'_>>) {
    taylor_lanes_body!(L, cyls, settings, ext, out, sampler)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2")]
unsafe fn taylor_lanes_avx512_impl<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], sampler: Option<Sampler<'_>>) {
    taylor_lanes_body!(L, cyls, settings, ext, out, sampler)
}

/// [`taylor_lanes_avx2_impl`] behind a safe signature; only reached through [`lanes_fn`], for
/// a path the CPU supports.
#[cfg(target_arch = "x86_64")]
fn taylor_lanes_avx2<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], sampler: Option<Sampler<'_>>) {
    // SAFETY: `lanes_fn` only hands this out for a path the CPU supports.
    unsafe { taylor_lanes_avx2_impl::<L>(cyls, settings, ext, out, sampler) }
}

/// As [`taylor_lanes_avx2`], for AVX-512F.
#[cfg(target_arch = "x86_64")]
fn taylor_lanes_avx512<const L: usize>(cyls: &[&Cylinder], settings: &SolverSettings, ext: &mut [Vec<Extremum>], out: &mut [Option<RunOutput>], sampler: Option<Sampler<'_>>) {
    // SAFETY: `lanes_fn` only hands this out for a path the CPU supports.
    unsafe { taylor_lanes_avx512_impl::<L>(cyls, settings, ext, out, sampler) }
}

/// The batched loop of `path` with `lanes` lanes (1, 2, 4 or 8; `None` for another count or a
/// path this CPU cannot run).
fn lanes_fn(path: SimdPath, lanes: usize) -> Option<LanesFn> {
    if !path.supported() {
        return None;
    }
    Some(match (path, lanes) {
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx512, 1) => taylor_lanes_avx512::<1>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx512, 8) => taylor_lanes_avx512::<8>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx2, 1) => taylor_lanes_avx2::<1>,
        #[cfg(target_arch = "x86_64")]
        (SimdPath::Avx2, 4) => taylor_lanes_avx2::<4>,
        (_, 1) => taylor_lanes_generic::<1>,
        (_, 2) => taylor_lanes_generic::<2>,
        (_, 4) => taylor_lanes_generic::<4>,
        (_, 8) => taylor_lanes_generic::<8>,
        _ => return None,
    })
}

/// One Taylor-series run of the paper model (optionally sampled): one lane of the batched loop
/// on the current path, so that a single run and a batched lane are one code.
pub(super) fn simulate_taylor_single(cyl: &Cylinder, settings: &SolverSettings, ws: &mut Workspace, sampler: Option<Sampler<'_>>) -> RunOutput {
    let run = lanes_fn(SimdPath::current(), 1).expect("every path has one lane");
    let mut out = [None];
    run(&[cyl], settings, std::slice::from_mut(&mut ws.extrema), &mut out, sampler);
    out[0].take().expect("the lane gave its output")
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
