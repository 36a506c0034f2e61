//! The integrator against problems with closed-form solutions, through both methods.
//!
//! Everything asserted here is a mathematical fact about a correct adaptive Runge–Kutta code
//! (convergence, observed order, dense-output accuracy, exact landing on breakpoints, RHS
//! bookkeeping, error reporting). The only numbers taken from the code's own output are the
//! step-count regression bounds at the end, and they say so.

use std::cell::Cell;

use hydrosweep::ode::{integrate, Dop853, Dopri5, Method, OdeSystem, Options, Stats, StepView};
use hydrosweep::IntegrateError;

// ---------------------------------------------------------------------------------------------
// Problems
// ---------------------------------------------------------------------------------------------

/// An ODE with a closed-form solution on `t_points[0]..=t_points[last]`.
trait Problem<const N: usize>: OdeSystem<N> {
    const NAME: &'static str;
    fn t_points(&self) -> Vec<f64>;
    fn y0(&self) -> [f64; N];
    fn exact(&self, t: f64) -> [f64; N];
    /// atol = `ATOL_RATIO`·rtol for every state. 1 for the O(1) problems; the decay problem uses
    /// (nearly) pure relative control.
    const ATOL_RATIO: f64 = 1.0;
}

/// x'' = −ω² x: x = cos ωt, v = −ω sin ωt.
struct Harmonic {
    omega: f64,
    t_end: f64,
}

const HARMONIC: Harmonic = Harmonic { omega: 2.0, t_end: 20.0 };

impl OdeSystem<2> for Harmonic {
    type Piece = ();
    fn piece(&self, _: f64, _: f64) {}
    fn rhs(&self, _: &(), _t: f64, y: &[f64; 2]) -> [f64; 2] {
        [y[1], -self.omega * self.omega * y[0]]
    }
}

impl Problem<2> for Harmonic {
    const NAME: &'static str = "harmonic";
    fn t_points(&self) -> Vec<f64> {
        vec![0.0, self.t_end]
    }
    fn y0(&self) -> [f64; 2] {
        [1.0, 0.0]
    }
    fn exact(&self, t: f64) -> [f64; 2] {
        let w = self.omega;
        [(w * t).cos(), -w * (w * t).sin()]
    }
}

/// y' = −λ y: y = y0·e^{−λt} (down to e^{−21} ≈ 8e−10).
struct Decay {
    lambda: f64,
    t_end: f64,
}

const DECAY: Decay = Decay { lambda: 0.7, t_end: 30.0 };

impl OdeSystem<1> for Decay {
    type Piece = ();
    fn piece(&self, _: f64, _: f64) {}
    fn rhs(&self, _: &(), _t: f64, y: &[f64; 1]) -> [f64; 1] {
        [-self.lambda * y[0]]
    }
}

impl Problem<1> for Decay {
    const NAME: &'static str = "decay";
    // Relative control makes y' = −λy scale invariant: the step size is the same all along.
    const ATOL_RATIO: f64 = 1e-6;
    fn t_points(&self) -> Vec<f64> {
        vec![0.0, self.t_end]
    }
    fn y0(&self) -> [f64; 1] {
        [1.0]
    }
    fn exact(&self, t: f64) -> [f64; 1] {
        [(-self.lambda * t).exp()]
    }
}

/// x'' + 2ζω x' + ω² x = F cos Ωt, x(0) = x0, x'(0) = v0 (underdamped, ζ < 1).
/// x = a cos Ωt + b sin Ωt + e^{−ζωt}(c cos ω_d t + d sin ω_d t), ω_d = ω√(1−ζ²), with
/// a = F(ω²−Ω²)/Δ, b = 2ζωΩF/Δ, Δ = (ω²−Ω²)² + (2ζωΩ)², and c, d from the initial state.
struct Forced {
    omega: f64,
    zeta: f64,
    force: f64,
    big_omega: f64,
    x0: f64,
    v0: f64,
    t_end: f64,
}

const FORCED: Forced = Forced { omega: 3.0, zeta: 0.1, force: 2.0, big_omega: 1.7, x0: 1.0, v0: -0.5, t_end: 15.0 };

impl Forced {
    fn coefficients(&self) -> (f64, f64, f64, f64, f64) {
        let (w, z, f, wf) = (self.omega, self.zeta, self.force, self.big_omega);
        let delta = (w * w - wf * wf).powi(2) + (2.0 * z * w * wf).powi(2);
        let a = f * (w * w - wf * wf) / delta;
        let b = f * 2.0 * z * w * wf / delta;
        let wd = w * (1.0 - z * z).sqrt();
        let c = self.x0 - a;
        // x'(0) = bΩ − ζω c + ω_d d.
        let d = (self.v0 - b * wf + z * w * c) / wd;
        (a, b, c, d, wd)
    }
}

impl OdeSystem<2> for Forced {
    type Piece = ();
    fn piece(&self, _: f64, _: f64) {}
    fn rhs(&self, _: &(), t: f64, y: &[f64; 2]) -> [f64; 2] {
        let w = self.omega;
        [y[1], self.force * (self.big_omega * t).cos() - 2.0 * self.zeta * w * y[1] - w * w * y[0]]
    }
}

impl Problem<2> for Forced {
    const NAME: &'static str = "forced";
    fn t_points(&self) -> Vec<f64> {
        vec![0.0, self.t_end]
    }
    fn y0(&self) -> [f64; 2] {
        [self.x0, self.v0]
    }
    fn exact(&self, t: f64) -> [f64; 2] {
        let (a, b, c, d, wd) = self.coefficients();
        let (wf, s) = (self.big_omega, self.zeta * self.omega);
        let e = (-s * t).exp();
        let (cw, sw) = ((wd * t).cos(), (wd * t).sin());
        let x = a * (wf * t).cos() + b * (wf * t).sin() + e * (c * cw + d * sw);
        let v =
            -a * wf * (wf * t).sin() + b * wf * (wf * t).cos() + e * ((d * wd - s * c) * cw - (c * wd + s * d) * sw);
        [x, v]
    }
}

/// x'' = −ω² x + u(t), u a constant force switched on and off at the breakpoints: on piece k
/// (between `bps[k]` and `bps[k+1]`) u = F for odd k, 0 for even k. On each piece the motion is a
/// harmonic oscillation about x_e = u/ω²; the closed form is propagated from piece to piece.
/// The RHS counts evaluations outside its own piece.
struct Switched {
    omega: f64,
    force: f64,
    bps: [f64; 7],
    outside: Cell<u64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct SwitchPiece {
    t0: f64,
    t1: f64,
    u: f64,
}

fn switched() -> Switched {
    // Includes a short piece (1.9..2.0) and breakpoints that are not binary fractions.
    Switched { omega: 2.5, force: 3.0, bps: [0.0, 0.7, 1.9, 2.0, 4.3, 4.31, 7.0], outside: Cell::new(0) }
}

impl Switched {
    fn u_on(&self, k: usize) -> f64 {
        if k % 2 == 1 {
            self.force
        } else {
            0.0
        }
    }
    /// Closed form on piece k from state `s` at its start, `dt` into it.
    fn flow(&self, k: usize, s: [f64; 2], dt: f64) -> [f64; 2] {
        let w = self.omega;
        let xe = self.u_on(k) / (w * w);
        let (c, sn) = ((w * dt).cos(), (w * dt).sin());
        [xe + (s[0] - xe) * c + s[1] / w * sn, -(s[0] - xe) * w * sn + s[1] * c]
    }
}

impl OdeSystem<2> for Switched {
    type Piece = SwitchPiece;
    fn piece(&self, t0: f64, t1: f64) -> SwitchPiece {
        let k = self.bps.windows(2).position(|w| w[0] == t0 && w[1] == t1).expect("piece between two breakpoints");
        SwitchPiece { t0, t1, u: self.u_on(k) }
    }
    fn rhs(&self, p: &SwitchPiece, t: f64, y: &[f64; 2]) -> [f64; 2] {
        // Stage times t + c·h with h = t1 − t can round to one ulp beyond t1.
        let slack = 4.0 * f64::EPSILON * p.t1.abs().max(1.0);
        if t < p.t0 - slack || t > p.t1 + slack {
            self.outside.set(self.outside.get() + 1);
        }
        [y[1], p.u - self.omega * self.omega * y[0]]
    }
}

impl Problem<2> for Switched {
    const NAME: &'static str = "switched";
    fn t_points(&self) -> Vec<f64> {
        self.bps.to_vec()
    }
    fn y0(&self) -> [f64; 2] {
        [0.2, 1.0]
    }
    fn exact(&self, t: f64) -> [f64; 2] {
        let mut s = self.y0();
        for k in 0..self.bps.len() - 1 {
            let (a, b) = (self.bps[k], self.bps[k + 1]);
            if t <= b || k == self.bps.len() - 2 {
                return self.flow(k, s, t - a);
            }
            s = self.flow(k, s, b - a);
        }
        unreachable!()
    }
}

/// Four copies of a 2-state problem side by side in SIMD-lane layout (SoA: all first states,
/// then all second states), as the batched cylinder path integrates them: `LANES = 4`, so DOP853
/// controls the step by the largest per-lane error. The closed form is each lane's own.
struct InLanes<P: Problem<2>>([P; 4]);

impl<P: Problem<2>> OdeSystem<8> for InLanes<P> {
    type Piece = P::Piece;
    const LANES: usize = 4;
    fn piece(&self, t0: f64, t1: f64) -> P::Piece {
        self.0[0].piece(t0, t1)
    }
    fn rhs(&self, piece: &P::Piece, t: f64, y: &[f64; 8]) -> [f64; 8] {
        let mut out = [0.0; 8];
        for l in 0..4 {
            let f = self.0[l].rhs(piece, t, &[y[l], y[4 + l]]);
            out[l] = f[0];
            out[4 + l] = f[1];
        }
        out
    }
}

impl<P: Problem<2>> Problem<8> for InLanes<P> {
    const NAME: &'static str = "4 lanes";
    const ATOL_RATIO: f64 = P::ATOL_RATIO;
    fn t_points(&self) -> Vec<f64> {
        self.0[0].t_points()
    }
    fn y0(&self) -> [f64; 8] {
        let y: Vec<[f64; 2]> = self.0.iter().map(|p| p.y0()).collect();
        std::array::from_fn(|i| y[i % 4][i / 4])
    }
    fn exact(&self, t: f64) -> [f64; 8] {
        let y: Vec<[f64; 2]> = self.0.iter().map(|p| p.exact(t)).collect();
        std::array::from_fn(|i| y[i % 4][i / 4])
    }
}

/// Four harmonic oscillators of different frequencies in lanes.
fn harmonic_lanes() -> InLanes<Harmonic> {
    InLanes([2.0, 2.5, 3.0, 1.5].map(|omega| Harmonic { omega, t_end: 20.0 }))
}

// ---------------------------------------------------------------------------------------------
// Harness
// ---------------------------------------------------------------------------------------------

fn opts<const N: usize>(rtol: f64) -> Options<N> {
    Options { rtol, atol: [rtol; N], max_steps: 1_000_000, h_max: f64::INFINITY }
}

/// The options of problem P at `rtol`.
fn opts_for<P: Problem<N>, const N: usize>(rtol: f64) -> Options<N> {
    Options { atol: [P::ATOL_RATIO * rtol; N], ..opts(rtol) }
}

/// The global error in the norm the tolerances define: max_i |y_i − exact_i| / (a + |exact_i|)
/// with a = atol/rtol (so an absolute error for the O(1) problems, relative for the decay).
fn weighted_err<P: Problem<N>, const N: usize>(y: &[f64; N], exact: &[f64; N]) -> f64 {
    (0..N).map(|i| (y[i] - exact[i]).abs() / (P::ATOL_RATIO + exact[i].abs())).fold(0.0, f64::max)
}

/// Interior fractions of each step at which the dense output is checked.
const THETAS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

struct Run {
    result: Result<Vec<f64>, IntegrateError>,
    stats: Stats,
    /// Max weighted error over all accepted step ends.
    err_ends: f64,
    /// Max weighted error of the dense output at the interior points (0 if not asked for).
    err_dense: f64,
    /// (t0, t1, h) of every accepted step.
    steps: Vec<(f64, f64, f64)>,
    /// Steps on which the dense output was evaluated at interior points.
    n_dense_steps: u64,
    /// Number of integration segments (consecutive increasing breakpoints).
    n_segments: u64,
}

fn max_abs_diff<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn run<M: Method<N>, P: Problem<N>, const N: usize>(p: &P, o: &Options<N>, dense: bool) -> Run {
    let tp = p.t_points();
    let mut err_ends = 0.0_f64;
    let mut err_dense = 0.0_f64;
    let mut steps = Vec::new();
    let mut n_dense_steps = 0;
    let mut observe = |v: &mut StepView<'_, P, M, N>| -> Result<(), &'static str> {
        let (t0, t1, h) = (v.data.t0, v.data.t1, v.data.h);
        steps.push((t0, t1, h));
        err_ends = err_ends.max(weighted_err::<P, N>(&v.data.y1, &p.exact(t1)));
        if dense {
            let mut used = false;
            for th in THETAS {
                let t = t0 + th * (t1 - t0);
                if t > t0 && t < t1 {
                    used = true;
                    err_dense = err_dense.max(weighted_err::<P, N>(&v.dense(t), &p.exact(t)));
                }
            }
            n_dense_steps += used as u64;
        }
        Ok(())
    };
    let (result, stats) = integrate::<P, M, _, N>(p, p.y0(), &tp, o, &mut observe);
    let n_segments = tp.windows(2).filter(|w| w[1] > w[0]).count() as u64;
    Run { result: result.map(|y| y.to_vec()), stats, err_ends, err_dense, steps, n_dense_steps, n_segments }
}

/// RHS evaluations a run must have made, from the structure of each method:
/// per segment 1 (f at its start) + 1 (the HINIT probe); per attempted step the stages after the
/// first (DOPRI5: 6, FSAL; DOP853: 11); per accepted step f at the new point (DOPRI5: free, it is
/// stage 7; DOP853: 1); per step with dense output the extra stages (DOPRI5: 0; DOP853: 3).
fn expected_rhs<M: Method<N>, const N: usize>(r: &Run) -> u64 {
    let s = &r.stats;
    let attempts = s.n_steps + s.n_rejected;
    match M::NAME {
        "dopri5" => 2 * r.n_segments + 6 * attempts,
        "dop853" => 2 * r.n_segments + 11 * attempts + s.n_steps + 3 * r.n_dense_steps,
        other => panic!("no RHS formula for {other}"),
    }
}

/// Least-squares slope of y against x.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    sxy / sxx
}

fn tolerances(from: i32, to: i32) -> Vec<f64> {
    (from..=to).map(|k| 10f64.powi(-k)).collect()
}

/// The tolerance sweep of each method: from loose to just above where round-off takes over.
fn sweep_of<M: Method<N>, const N: usize>() -> Vec<f64> {
    match M::NAME {
        "dopri5" => tolerances(4, 10),
        "dop853" => tolerances(4, 12),
        other => panic!("no sweep for {other}"),
    }
}

/// Sweep the tolerance on `p`: the error must fall with every decade, and the observed order
/// −d log(err) / d log(n_rhs) must lie in `band`. Returns the observed order.
fn check_convergence<M: Method<N>, P: Problem<N>, const N: usize>(p: &P, band: (f64, f64)) -> f64 {
    let tols = sweep_of::<M, N>();
    let mut log_n = Vec::new();
    let mut log_e = Vec::new();
    let mut prev = f64::INFINITY;
    for &rtol in &tols {
        let r = run::<M, P, N>(p, &opts_for::<P, N>(rtol), false);
        assert!(r.result.is_ok(), "{} {} rtol {rtol:e}: {:?}", M::NAME, P::NAME, r.result);
        assert!(
            r.err_ends < prev,
            "{} {}: error {:e} at rtol {rtol:e} did not fall below {:e} at the looser tolerance",
            M::NAME,
            P::NAME,
            r.err_ends,
            prev
        );
        prev = r.err_ends;
        eprintln!(
            "  {} {} rtol {rtol:e}: n_steps {} n_rej {} n_rhs {} err {:e}",
            M::NAME,
            P::NAME,
            r.stats.n_steps,
            r.stats.n_rejected,
            r.stats.n_rhs,
            r.err_ends
        );
        log_n.push((r.stats.n_rhs as f64).ln());
        log_e.push(r.err_ends.ln());
    }
    let order = -slope(&log_n, &log_e);
    eprintln!("{} {}: observed order {order:.2}", M::NAME, P::NAME);
    assert!(
        order > band.0 && order < band.1,
        "{} {}: observed order {order:.2} outside ({}, {})",
        M::NAME,
        P::NAME,
        band.0,
        band.1
    );
    order
}

// Order bands: the nominal order ± 1 for DOPRI5 and ± 1.5 for DOP853. An adaptive code's
// error/work slope approaches the method's order from the work side only asymptotically, so the
// bands are symmetric about the nominal order, not about a measurement.
const BAND_DOPRI5: (f64, f64) = (4.0, 6.0);
const BAND_DOP853: (f64, f64) = (6.5, 9.5);

/// On the breakpoint problem every piece restarts (f, HINIT, a ramp-up from a small first step)
/// and the two short pieces take one step whatever the tolerance: a cost that does not grow as
/// the tolerance falls. n_rhs = c0 + c1·tol^(−1/p) with c0 > 0 makes the apparent slope steeper
/// than p, never flatter, so there only the lower side of the band is a fact.
fn lower_side(band: (f64, f64)) -> (f64, f64) {
    (band.0, f64::INFINITY)
}

#[test]
fn convergence_and_order_dopri5() {
    check_convergence::<Dopri5<2>, _, 2>(&HARMONIC, BAND_DOPRI5);
    check_convergence::<Dopri5<1>, _, 1>(&DECAY, BAND_DOPRI5);
    check_convergence::<Dopri5<2>, _, 2>(&FORCED, BAND_DOPRI5);
    check_convergence::<Dopri5<2>, _, 2>(&switched(), lower_side(BAND_DOPRI5));
}

#[test]
fn convergence_and_order_dop853() {
    check_convergence::<Dop853<2>, _, 2>(&HARMONIC, BAND_DOP853);
    check_convergence::<Dop853<1>, _, 1>(&DECAY, BAND_DOP853);
    check_convergence::<Dop853<2>, _, 2>(&FORCED, BAND_DOP853);
    check_convergence::<Dop853<2>, _, 2>(&switched(), lower_side(BAND_DOP853));
}

/// The SIMD-lane layout through the same harness: the per-lane error norm keeps every lane
/// convergent at the method's order, and identical lanes take exactly the single run's steps.
#[test]
fn convergence_and_order_dop853_in_lanes() {
    check_convergence::<Dop853<8>, _, 8>(&harmonic_lanes(), BAND_DOP853);
    let same = InLanes([0; 4].map(|_| Harmonic { omega: 2.0, t_end: 20.0 }));
    let (a, b) = (run::<Dop853<8>, _, 8>(&same, &opts(1e-8), false), run::<Dop853<2>, _, 2>(&HARMONIC, &opts(1e-8), false));
    assert_eq!((a.stats.n_steps, a.stats.n_rejected), (b.stats.n_steps, b.stats.n_rejected), "{:?} vs {:?}", a.stats, b.stats);
    assert_eq!(a.steps, b.steps);
}

/// The higher-order method is the cheaper one at tight tolerance on a smooth problem.
#[test]
fn dop853_beats_dopri5_at_tight_tolerance() {
    let o = opts::<2>(1e-10);
    let a = run::<Dopri5<2>, _, 2>(&HARMONIC, &o, false);
    let b = run::<Dop853<2>, _, 2>(&HARMONIC, &o, false);
    assert!(b.stats.n_rhs < a.stats.n_rhs, "dop853 {:?} vs dopri5 {:?}", b.stats, a.stats);
}

/// The global error is controlled by the tolerance: within a modest multiple of rtol over the
/// interval (both methods use local extrapolation, so the error per unit step is far below rtol).
fn check_error_vs_tolerance<M: Method<N>, P: Problem<N>, const N: usize>(p: &P) {
    for rtol in [1e-6, 1e-9] {
        let r = run::<M, P, N>(p, &opts_for::<P, N>(rtol), false);
        assert!(r.result.is_ok());
        assert!(r.err_ends < 100.0 * rtol, "{} {} rtol {rtol:e}: error {:e}", M::NAME, P::NAME, r.err_ends);
        // The returned state is the last step's end, which lies on the end point.
        let y_end = r.result.unwrap();
        let exact = p.exact(*p.t_points().last().unwrap());
        assert!(weighted_err::<P, N>(&<[f64; N]>::try_from(y_end).unwrap(), &exact) <= r.err_ends);
    }
}

#[test]
fn error_is_bounded_by_tolerance() {
    check_error_vs_tolerance::<Dopri5<2>, _, 2>(&HARMONIC);
    check_error_vs_tolerance::<Dopri5<1>, _, 1>(&DECAY);
    check_error_vs_tolerance::<Dopri5<2>, _, 2>(&FORCED);
    check_error_vs_tolerance::<Dopri5<2>, _, 2>(&switched());
    check_error_vs_tolerance::<Dop853<2>, _, 2>(&HARMONIC);
    check_error_vs_tolerance::<Dop853<1>, _, 1>(&DECAY);
    check_error_vs_tolerance::<Dop853<2>, _, 2>(&FORCED);
    check_error_vs_tolerance::<Dop853<2>, _, 2>(&switched());
}

/// The dense output between step ends is as accurate as the steps, up to a small multiple: it
/// inherits the global error of the step's ends and adds its own interpolation error, which is of
/// the size of one step's local error, itself of the size of the per-step tolerance (≤ rtol in
/// the weighted norm). So err_dense ≤ K·(err_ends + rtol).
/// - DOPRI5: the interpolant (order 4, local error h^5) and the solution's global error (h^5) are
///   of the same order, so the two terms are comparable and K = 2.
/// - DOP853: the interpolant (order 7, local error h^8) is one order below the solution and is
///   not what the error estimate controls (the combined 5th/3rd-order estimate can be far below
///   the 5th-order one). On damped problems the step-end errors decay with the solution while the
///   interpolant's local error stays at a few times the per-step tolerance (about 8× on the forced
///   oscillator). There is no derived constant here: K = 30 is an allowance of one and a half
///   digits that still catches a broken interpolant (errors of O(h^k) with k ≤ 7, orders of
///   magnitude above the tolerance).
///
/// The sharp checks of the interpolants are `dense_output_order` (fixed steps) and
/// `dense_output_exact_on_polynomials`.
fn check_dense<M: Method<N>, P: Problem<N>, const N: usize>(p: &P) {
    let k = match M::NAME {
        "dopri5" => 2.0,
        "dop853" => 30.0,
        other => panic!("no dense bound for {other}"),
    };
    for rtol in [1e-5, 1e-7, 1e-9, 1e-11] {
        let r = run::<M, P, N>(p, &opts_for::<P, N>(rtol), true);
        assert!(r.result.is_ok());
        assert!(r.n_dense_steps > 0);
        let ratio = r.err_dense / (r.err_ends + rtol);
        eprintln!(
            "{} {} rtol {rtol:e}: dense {:.2e} ends {:.2e}, dense/(ends + rtol) {ratio:.2}",
            M::NAME,
            P::NAME,
            r.err_dense,
            r.err_ends
        );
        assert!(
            ratio <= k,
            "{} {} rtol {rtol:e}: dense error {:e} vs step-end error {:e}",
            M::NAME,
            P::NAME,
            r.err_dense,
            r.err_ends
        );
        // Asking for dense output must not change the solution itself.
        let plain = run::<M, P, N>(p, &opts_for::<P, N>(rtol), false);
        assert_eq!(plain.steps, r.steps);
        assert_eq!(plain.result, r.result);
    }
}

#[test]
fn dense_output_accuracy() {
    check_dense::<Dopri5<2>, _, 2>(&HARMONIC);
    check_dense::<Dopri5<1>, _, 1>(&DECAY);
    check_dense::<Dopri5<2>, _, 2>(&FORCED);
    check_dense::<Dopri5<2>, _, 2>(&switched());
    check_dense::<Dop853<2>, _, 2>(&HARMONIC);
    check_dense::<Dop853<1>, _, 1>(&DECAY);
    check_dense::<Dop853<2>, _, 2>(&FORCED);
    check_dense::<Dop853<2>, _, 2>(&switched());
}

/// The order of the continuous extension, at (nearly) fixed steps: h_max = T/n with a tolerance
/// so loose that h_max binds. A continuous extension of order q has local error O(h^(q+1)); the
/// solution's global error is O(h^p) with p ≥ q + 1 here (DOPRI5: q = 4, p = 5; DOP853: q = 7,
/// p = 8), so the dense output's global error falls as h^(q+1): slope 5 resp. 8 in log h.
fn dense_order<M: Method<N>, P: Problem<N>, const N: usize>(p: &P, ns: &[u32]) -> f64 {
    let t_end = *p.t_points().last().unwrap();
    let mut log_h = Vec::new();
    let mut log_e = Vec::new();
    for &n in ns {
        let h = t_end / n as f64;
        let o = Options { h_max: h, ..opts_for::<P, N>(0.5) };
        let r = run::<M, P, N>(p, &o, true);
        assert!(r.result.is_ok());
        // h_max binds: apart from HINIT's ramp-up at the start, every step is h.
        assert!(r.stats.n_steps <= n as u64 + 4, "{} {}: {} steps for n = {n}", M::NAME, P::NAME, r.stats.n_steps);
        log_h.push(h.ln());
        log_e.push(r.err_dense.ln());
    }
    let q1 = slope(&log_h, &log_e);
    eprintln!("{} {}: dense-output error slope {q1:.2}", M::NAME, P::NAME);
    q1
}

/// y' = k·(t − t_c)^(k−1), y = (t − t_c)^k: a quadrature problem with a polynomial solution. A
/// continuous extension of order q reproduces polynomials of degree ≤ q exactly, and the
/// propagated solution of order p those of degree ≤ p (up to round-off), whatever the steps.
/// Since f depends on t only, this checks the stage nodes c_i together with the weights.
struct Poly {
    k: i32,
}

const T_C: f64 = 0.3;

impl OdeSystem<1> for Poly {
    type Piece = ();
    fn piece(&self, _: f64, _: f64) {}
    fn rhs(&self, _: &(), t: f64, _y: &[f64; 1]) -> [f64; 1] {
        [self.k as f64 * (t - T_C).powi(self.k - 1)]
    }
}

impl Problem<1> for Poly {
    const NAME: &'static str = "poly";
    fn t_points(&self) -> Vec<f64> {
        vec![0.0, 1.0, 2.0]
    }
    fn y0(&self) -> [f64; 1] {
        [(-T_C).powi(self.k)]
    }
    fn exact(&self, t: f64) -> [f64; 1] {
        [(t - T_C).powi(self.k)]
    }
}

#[test]
fn dense_output_exact_on_polynomials() {
    fn one<M: Method<1>>(q: i32, p: i32) {
        // Round-off: values up to 1.7^8 ≈ 70, weighted by 1 + |y|.
        let tiny = 1e-13;
        for k in 1..=p {
            let r = run::<M, Poly, 1>(&Poly { k }, &Options { h_max: 0.4, ..opts::<1>(1e-6) }, true);
            assert!(r.result.is_ok());
            assert!(r.err_ends < tiny, "{}: solution not exact on degree {k}: {:e}", M::NAME, r.err_ends);
            if k <= q {
                assert!(r.err_dense < tiny, "{}: dense output not exact on degree {k}: {:e}", M::NAME, r.err_dense);
            }
        }
    }
    one::<Dopri5<1>>(4, 5);
    one::<Dop853<1>>(7, 8);
}

#[test]
fn dense_output_order() {
    for q1 in [
        dense_order::<Dopri5<2>, _, 2>(&HARMONIC, &[80, 160, 320, 640]),
        dense_order::<Dopri5<1>, _, 1>(&DECAY, &[40, 80, 160, 320]),
    ] {
        assert!((q1 - 5.0).abs() < 0.5, "dopri5 dense slope {q1}");
    }
    for q1 in [
        dense_order::<Dop853<2>, _, 2>(&HARMONIC, &[40, 80, 160]),
        dense_order::<Dop853<1>, _, 1>(&DECAY, &[20, 40, 80]),
        dense_order::<Dop853<2>, _, 2>(&FORCED, &[30, 60, 120]),
        dense_order::<Dop853<2>, _, 2>(&FORCED, &[120, 240]),
    ] {
        assert!((q1 - 8.0).abs() < 0.5, "dop853 dense slope {q1}");
    }
}

/// The dense output is a polynomial that interpolates the step's ends: as θ → 0 and θ → 1 it
/// tends to y0 and y1 (`StepView::dense` returns the ends exactly at θ = 0, 1, so this checks the
/// polynomial itself just inside).
fn check_dense_continuity<M: Method<N>, P: Problem<N>, const N: usize>(p: &P) {
    let mut worst = 0.0_f64;
    let mut observe = |v: &mut StepView<'_, P, M, N>| -> Result<(), &'static str> {
        let d = *v.data;
        let eps = 1e-9 * d.h;
        let a = v.dense(d.t0 + eps);
        let b = v.dense(d.t1 - eps);
        for i in 0..N {
            // Distance moved in time eps is about |f|·eps; allow twice that plus round-off.
            let tol0 = 2.0 * d.f0[i].abs() * eps + 1e-13;
            let tol1 = 2.0 * d.f1[i].abs() * eps + 1e-13;
            worst = worst.max((a[i] - d.y0[i]).abs() / tol0).max((b[i] - d.y1[i]).abs() / tol1);
        }
        Ok(())
    };
    let (res, _) = integrate::<P, M, _, N>(p, p.y0(), &p.t_points(), &opts(1e-7), &mut observe);
    assert!(res.is_ok());
    assert!(worst <= 1.0, "{} {}: dense output does not meet the step ends ({worst})", M::NAME, P::NAME);
}

#[test]
fn dense_output_meets_step_ends() {
    check_dense_continuity::<Dopri5<2>, _, 2>(&FORCED);
    check_dense_continuity::<Dop853<2>, _, 2>(&FORCED);
    check_dense_continuity::<Dop853<2>, _, 2>(&switched());
}

/// Every breakpoint is the end of an accepted step, bitwise; no step crosses one; consecutive
/// steps tile the interval without gaps; the RHS of a piece is never evaluated outside it; the
/// observer sees the piece the step lies in.
fn check_breakpoints<M: Method<2>>() {
    for rtol in [1e-4, 1e-7, 1e-10] {
        let p = switched();
        let tp = p.t_points();
        let mut pieces_ok = true;
        let mut steps = Vec::new();
        let mut observe = |v: &mut StepView<'_, Switched, M, 2>| -> Result<(), &'static str> {
            let d = v.data;
            pieces_ok &= v.piece.t0 <= d.t0 && d.t1 <= v.piece.t1;
            steps.push((d.t0, d.t1));
            // Ask for dense output too, so the extra stages are exercised for the piece check.
            let _ = v.dense(0.5 * (d.t0 + d.t1));
            Ok(())
        };
        let (res, _) = integrate::<Switched, M, _, 2>(&p, p.y0(), &tp, &opts(rtol), &mut observe);
        assert!(res.is_ok(), "{}: {res:?}", M::NAME);
        assert!(pieces_ok, "{}: a step was shown with a piece it does not lie in", M::NAME);
        assert_eq!(p.outside.get(), 0, "{}: RHS evaluated outside its piece", M::NAME);
        assert_eq!(steps.first().unwrap().0, tp[0]);
        for w in steps.windows(2) {
            assert_eq!(w[0].1, w[1].0, "{}: gap between steps", M::NAME);
        }
        for &b in &tp[1..] {
            assert!(steps.iter().any(|s| s.1 == b), "{} rtol {rtol:e}: no step ends exactly on {b}", M::NAME);
            assert!(!steps.iter().any(|s| s.0 < b && b < s.1), "{}: a step crosses {b}", M::NAME);
        }
        assert_eq!(steps.last().unwrap().1, *tp.last().unwrap());
    }
}

#[test]
fn breakpoints_are_hit_exactly() {
    check_breakpoints::<Dopri5<2>>();
    check_breakpoints::<Dop853<2>>();
}

/// Without `piece` telling the pieces apart the breakpoint problem would be solved wrongly:
/// guard against a test problem whose force never switches (the check above would then pass
/// trivially). The exact solution with and without the force differs by far more than the error.
#[test]
fn switched_problem_depends_on_its_pieces() {
    let p = switched();
    let free = |t: f64| p.flow(0, p.y0(), t);
    let t_end = *p.t_points().last().unwrap();
    assert!(max_abs_diff(&p.exact(t_end), &free(t_end)) > 0.1);
    let r = run::<Dop853<2>, _, 2>(&p, &opts(1e-9), false);
    assert!(r.err_ends < 1e-6);
}

/// The statistics add up: n_rhs follows from the counts of segments, attempts, accepted steps and
/// dense steps, with and without dense output.
fn check_stats<M: Method<N>, P: Problem<N>, const N: usize>(p: &P) {
    for dense in [false, true] {
        for rtol in [1e-3, 1e-6, 1e-9] {
            let r = run::<M, P, N>(p, &opts_for::<P, N>(rtol), dense);
            assert!(r.result.is_ok());
            assert_eq!(r.stats.n_steps, r.steps.len() as u64);
            assert_eq!(
                r.stats.n_rhs,
                expected_rhs::<M, N>(&r),
                "{} {} rtol {rtol:e} dense {dense}: {:?}",
                M::NAME,
                P::NAME,
                r.stats
            );
        }
    }
}

#[test]
fn statistics_add_up() {
    check_stats::<Dopri5<2>, _, 2>(&HARMONIC);
    check_stats::<Dopri5<1>, _, 1>(&DECAY);
    check_stats::<Dopri5<2>, _, 2>(&FORCED);
    check_stats::<Dopri5<2>, _, 2>(&switched());
    check_stats::<Dop853<2>, _, 2>(&HARMONIC);
    check_stats::<Dop853<1>, _, 1>(&DECAY);
    check_stats::<Dop853<2>, _, 2>(&FORCED);
    check_stats::<Dop853<2>, _, 2>(&switched());
}

/// Some rejections happen on a loose tolerance with a first step that is too large, so the
/// formula is checked with n_rejected > 0 as well (h_max does not cap HINIT's 100·h guess here).
#[test]
fn statistics_add_up_with_rejections() {
    fn one<M: Method<2>>() {
        let p = Forced { force: 40.0, ..FORCED };
        let mut total_rej = 0;
        for rtol in [1e-2, 1e-3, 1e-4, 1e-5, 1e-6] {
            let r = run::<M, _, 2>(&p, &opts(rtol), true);
            assert!(r.result.is_ok());
            total_rej += r.stats.n_rejected;
            assert_eq!(r.stats.n_rhs, expected_rhs::<M, 2>(&r));
        }
        assert!(total_rej > 0, "{}: the sweep produced no rejection; the check needs one", M::NAME);
    }
    one::<Dopri5<2>>();
    one::<Dop853<2>>();
}

/// h_max is honoured.
#[test]
fn h_max_is_respected() {
    fn one<M: Method<2>>() {
        let o = Options { h_max: 0.05, ..opts::<2>(1e-6) };
        let r = run::<M, _, 2>(&HARMONIC, &o, false);
        assert!(r.result.is_ok());
        assert!(r.steps.iter().all(|s| s.2 <= 0.05), "{}", M::NAME);
        assert!(r.stats.n_steps as f64 >= HARMONIC.t_end / 0.05);
    }
    one::<Dopri5<2>>();
    one::<Dop853<2>>();
}

// ---------------------------------------------------------------------------------------------
// Error paths
// ---------------------------------------------------------------------------------------------

#[test]
fn max_steps_guard() {
    fn one<M: Method<2>>() {
        let o = Options { max_steps: 10, ..opts::<2>(1e-10) };
        let r = run::<M, _, 2>(&HARMONIC, &o, false);
        match r.result {
            Err(IntegrateError::MaxSteps { t, max_steps }) => {
                assert_eq!(max_steps, 10);
                assert!(t > 0.0 && t < HARMONIC.t_end);
            }
            other => panic!("{}: expected MaxSteps, got {other:?}", M::NAME),
        }
        assert_eq!(r.stats.n_steps + r.stats.n_rejected, 10);
        assert_eq!(r.stats.n_rhs, expected_rhs::<M, 2>(&r));
    }
    one::<Dopri5<2>>();
    one::<Dop853<2>>();
}

/// y' = y², y(0) = 1: y = 1/(1 − t) blows up at t = 1. Integrating to t = 2 must end in an error
/// (step-size underflow or a non-finite state), not in a panic and not in an `Ok`, near t = 1.
/// "Near": the computed solution carries a relative error ε (of the order of the tolerance) and
/// 1/(t* − t) perturbed by a relative ε at y = Y blows up at t* shifted by ε/Y; once y ≥ 1 the
/// shift is below ε, so the run stops within ~rtol of t = 1, on either side.
struct BlowUp;

impl OdeSystem<1> for BlowUp {
    type Piece = ();
    fn piece(&self, _: f64, _: f64) {}
    fn rhs(&self, _: &(), _t: f64, y: &[f64; 1]) -> [f64; 1] {
        [y[0] * y[0]]
    }
}

#[test]
fn blow_up_is_an_error() {
    fn one<M: Method<1>>() {
        for rtol in [1e-4, 1e-8] {
            let mut last_t = 0.0;
            let mut worst_rel = 0.0_f64;
            let mut observe = |v: &mut StepView<'_, BlowUp, M, 1>| -> Result<(), &'static str> {
                last_t = v.data.t1;
                // Away from the singularity the solution is the closed form.
                if v.data.t1 < 0.9 {
                    worst_rel = worst_rel.max((v.data.y1[0] * (1.0 - v.data.t1) - 1.0).abs());
                }
                Ok(())
            };
            let (res, stats) = integrate::<BlowUp, M, _, 1>(&BlowUp, [1.0], &[0.0, 2.0], &opts(rtol), &mut observe);
            match res {
                Err(IntegrateError::StepSizeUnderflow { t, .. }) | Err(IntegrateError::NonFinite { t }) => {
                    assert!((t - 1.0).abs() < rtol, "{} rtol {rtol:e}: stopped at t = {t}", M::NAME);
                    assert_eq!(t, last_t);
                }
                other => panic!("{} rtol {rtol:e}: expected an underflow or non-finite error, got {other:?}", M::NAME),
            }
            assert!(worst_rel < 1e3 * rtol, "{}: {worst_rel}", M::NAME);
            assert!(stats.n_steps > 0);
        }
    }
    one::<Dopri5<1>>();
    one::<Dop853<1>>();
}

/// `check` returning Err on a trial state rejects that step; the integrator closes in on the
/// domain boundary by halving the step, and when the step underflows it ends the run with
/// `Model` at the last accepted time, which is then the boundary to within rounding.
struct DecayWithFloor;

impl OdeSystem<1> for DecayWithFloor {
    type Piece = ();
    fn piece(&self, _: f64, _: f64) {}
    fn rhs(&self, _: &(), _t: f64, y: &[f64; 1]) -> [f64; 1] {
        [-y[0]]
    }
    fn check(&self, _t: f64, y: &[f64; 1]) -> Result<(), &'static str> {
        if y[0] < 0.5 {
            Err("below one half")
        } else {
            Ok(())
        }
    }
}

#[test]
fn model_check_ends_the_run() {
    fn one<M: Method<1>>() {
        let mut last = (0.0, 1.0);
        let mut observe = |v: &mut StepView<'_, DecayWithFloor, M, 1>| -> Result<(), &'static str> {
            last = (v.data.t1, v.data.y1[0]);
            Ok(())
        };
        let (res, stats) =
            integrate::<DecayWithFloor, M, _, 1>(&DecayWithFloor, [1.0], &[0.0, 5.0], &opts(1e-8), &mut observe);
        // e^{−t} = 1/2 at t = ln 2.
        let ln2 = std::f64::consts::LN_2;
        match res {
            Err(IntegrateError::Model { t, reason }) => {
                assert_eq!(reason, "below one half");
                assert_eq!(t, last.0, "{}: the error is reported at the last accepted state", M::NAME);
                assert!((t - ln2).abs() < 1e-6, "{}: {t}", M::NAME);
                // No accepted state ever left the domain.
                assert!(last.1 >= 0.5, "{}: {}", M::NAME, last.1);
            }
            other => panic!("{}: expected Model, got {other:?}", M::NAME),
        }
        assert!(stats.n_steps >= 2 && stats.n_rejected > 10);
    }
    one::<Dopri5<1>>();
    one::<Dop853<1>>();
}

/// An observer's Err also ends the run with `Model`, at the end of the step it refused.
#[test]
fn observer_can_stop_the_run() {
    fn one<M: Method<2>>() {
        let mut seen = 0;
        let mut observe = |_: &mut StepView<'_, Harmonic, M, 2>| -> Result<(), &'static str> {
            seen += 1;
            if seen == 3 {
                Err("enough")
            } else {
                Ok(())
            }
        };
        let (res, stats) =
            integrate::<Harmonic, M, _, 2>(&HARMONIC, HARMONIC.y0(), &HARMONIC.t_points(), &opts(1e-8), &mut observe);
        assert!(matches!(res, Err(IntegrateError::Model { reason: "enough", .. })), "{res:?}");
        assert_eq!(stats.n_steps, 3);
    }
    one::<Dopri5<2>>();
    one::<Dop853<2>>();
}

// ---------------------------------------------------------------------------------------------
// Efficiency regression
// ---------------------------------------------------------------------------------------------

/// Step counts on the harmonic oscillator (ω = 2, t ∈ [0, 20]) at rtol = atol = 1e-8, without
/// dense output. The BOUNDS ARE MEASURED, not derived: about 20 % above this code's counts when
/// they were set, so that an efficiency regression (a worse controller, a wrong error estimate
/// that over-rejects) fails. The accuracy floor below them is mathematical.
#[test]
fn step_counts_do_not_regress() {
    fn one<M: Method<2>>(max_steps: u64, max_rhs: u64) {
        let r = run::<M, _, 2>(&HARMONIC, &opts(1e-8), false);
        assert!(r.result.is_ok());
        eprintln!("{} harmonic rtol 1e-8: {:?}, max error {:e}", M::NAME, r.stats, r.err_ends);
        assert!(r.stats.n_steps <= max_steps, "{}: {:?} (bound {max_steps})", M::NAME, r.stats);
        assert!(r.stats.n_rhs <= max_rhs, "{}: {:?} (bound {max_rhs})", M::NAME, r.stats);
        // Fewer steps must not have been bought with accuracy.
        assert!(r.err_ends < 100.0 * 1e-8);
    }
    // Measured when set: DOPRI5 413 steps / 2480 RHS, DOP853 66 steps / 794 RHS (no rejections).
    one::<Dopri5<2>>(495, 2976);
    one::<Dop853<2>>(80, 953);
}
