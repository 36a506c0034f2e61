//! The hoist-cylinder model (MODEL.md; equation numbers are the paper's).
//!
//! A vertical double-acting cylinder carries the equivalent mass m. The lower (no-rod) chamber,
//! area A_L, and the upper (rod) chamber, area A_U, hold compressible oil of bulk modulus E.
//! For `t_move` seconds a valve feeds the lower chamber and drains the upper one at the flows
//! that move the piston at `speed`; then it closes and the oil columns act as springs.
//!
//! All quantities are SI; pressures are gauge.

pub mod error;
pub mod linear;
pub mod oil;
pub mod params;
pub mod physics;

pub use error::ParamError;
pub use linear::{EigenError, Linear};
pub use oil::{Oil, OilCatalog, BUILTIN_OILS};
pub use params::{Direction, Hold, Inputs, KeyKind, KeySpec, KeyValue, Params, Value, KEYS};
pub use physics::{Terms, ValvePiece};

use physics::{valve, Coeffs};
use std::f64::consts::PI;

/// The largest ω·h the integrator may take on a cylinder after the stop (valve closed), ω the
/// linearized hold's angular frequency ([`crate::ode::OdeSystem::max_step`]): at least
/// 2π/0.75 ≈ 8.4 steps per period of the hold oscillation, whatever the tolerances.
///
/// The binding accuracy bound is zeta_sim: the numerical damping of the hold oscillation must
/// stay far below the physical ζ ~ 1e-6..1e-4. DOP853's damping per radian on an oscillator
/// grows as (ω h)^9, and the step controller, which equalizes the local error estimate, lets h
/// swing with the phase of the oscillation (long steps where the estimate passes through small
/// values, then rejections): for the same number of steps that costs several times the damping
/// of a steady step, and an oscillation too small for the tolerances to see (a swing of µm at
/// x of m) is not resolved at all. With the cap the step is steady through the swing,
/// rejections nearly vanish and zeta_sim is set by the cap, not by the tolerances
/// (examples/steps_study.rs, mode `acc`, bench workload: zeta error 5e-4 at 0.6, 2e-3 at 0.7,
/// 4e-3 at 0.75, 6e-3 at 0.8, against 5e-3 uncapped at rtol 2e-8).
pub const MAX_OMEGA_H_HOLD: f64 = 0.75;

/// [`MAX_OMEGA_H_HOLD`] while the valve is open (before the stop), with the same ω. The swing
/// after the stop is the difference of the state at the stop from the hold equilibrium; where
/// that nearly cancels (bench cases with x_amplitude ≈ 1.7 µm at x ≈ 6 m) its relative error
/// is set by the error of the moving phase: at 0.55 the x_amplitude error of the bench
/// workload is 3.5e-5 (7e-5 at 0.6, 2e-4 at 0.7, 4e-4 uncapped at rtol 2e-8).
pub const MAX_OMEGA_H_MOVING: f64 = 0.55;

/// The Taylor-series method's step cap: ω·h ≤ this, ω² = E (A_L/(x + L0) + A_U/(S − x + L0))/m
/// the local angular frequency of the oil springs at the step's start (k_hyd/m of Eq. 7 at x),
/// before and after the stop. At order 22 the truncation error per step is about
/// θ^23/23! ≈ 7e-13 of the swing at θ = 2.8; a step spans less than half a period (π), so the
/// sign tests at step ends see every turning point, and the events' cubic Hermite pre-test
/// still over-covers a swing's range in a step (by ≥ 4 % of its amplitude at 2.8,
/// `ode::events` tests). Measured on the bench workload (orders 16-24, caps 2.0-3.0,
/// examples/taylor_study.rs and `hydrosweep bench`): the fastest that keeps every error at
/// least 10× inside its bound.
pub const MAX_OMEGA_H_TAYLOR: f64 = 2.8;

/// The Taylor method's pressure tolerances are relative to min(|p|, this factor × the larger
/// static chamber pressure) ([`Cylinder::p_scale`]): the bench workload's pressures stay
/// within 1.75× of it (so its steps are unchanged); a stiff column's GPa peaks (240× in the
/// nonlinear hold of MODEL.md's Solver section) get the tolerance of 4× the load pressure.
pub const P_SCALE_FACTOR: f64 = 4.0;

/// Below this damping ratio of the linearized hold the Taylor step angle shrinks
/// ([`taylor_theta`]): at θ = [`MAX_OMEGA_H_TAYLOR`] the numerical damping of the series
/// (and of the roots on it) stays below 1e-3 of ζ above it.
pub const ZETA_FULL_THETA: f64 = 1e-8;

/// Below this damping ratio of the linearized hold the Taylor method's relative tolerance
/// shrinks in proportion ([`taylor_rtol_scale`]): the numerical damping the error control lets
/// through is about proportional to rtol, so its share of ζ stays where it is at this ζ. Every
/// default dataset's holds are above it (the bench workload's smallest ζ_lin is 4.4e-7), so
/// their steps are unchanged.
pub const ZETA_FULL_RTOL: f64 = 3e-7;

/// ζ = (c + f_v) / (2√(k_hyd m)) of the linearized hold at x_nom (the closed form of MODEL.md,
/// Eq. 7 and 13, c with seal viscous friction added), known before the run.
fn hold_zeta(p: &Inputs, d: &Derived) -> f64 {
    let x = d.x_nominal;
    let (vl, vu) = (d.area_lower * (x + p.dead_length), d.area_upper * (p.stroke - x + p.dead_length));
    let k_hyd = p.bulk_modulus * (d.area_lower * d.area_lower / vl + d.area_upper * d.area_upper / vu);
    (d.damping_c + p.friction_viscous) / (2.0 * (k_hyd * p.mass).sqrt())
}

/// The Taylor step angle of a case, known before the run: with ζ = c / (2√(k_hyd m)) of the
/// linearized hold (`hold_zeta`),
/// θ = [`MAX_OMEGA_H_TAYLOR`] · min(1, (ζ / [`ZETA_FULL_THETA`])^(1/22)) and at least 1
/// (0.4 steps per radian: the truncation per step falls as θ^23, the numerical damping per
/// radian as θ^22, so ζ_num / ζ stays where it is at ζ = [`ZETA_FULL_THETA`]).
pub fn taylor_theta(p: &Inputs, d: &Derived) -> f64 {
    let zref = ZETA_FULL_THETA;
    let zeta = hold_zeta(p, d);
    if !(zeta < zref) {
        return MAX_OMEGA_H_TAYLOR;
    }
    (MAX_OMEGA_H_TAYLOR * (zeta / zref).powf(1.0 / 22.0)).max(1.0)
}

/// The factor on the Taylor method's rtol of a case, known before the run (MODEL.md, Solver:
/// tolerance from the known damping): ζ / [`ZETA_FULL_RTOL`] for [`ZETA_FULL_THETA`] ≤ ζ <
/// [`ZETA_FULL_RTOL`] (so at least 1/30), with ζ of `hold_zeta`; exactly 1 elsewhere. Below
/// [`ZETA_FULL_THETA`] the smaller step angle ([`taylor_theta`]) keeps the numerical damping
/// down, and a tighter rtol there measured worse (the steps leave the cap: zeta_sim 2-5× its
/// bound at ζ_lin 4e-10 in `tests/hard_regimes.rs`, against 0.3× without).
pub fn taylor_rtol_scale(p: &Inputs, d: &Derived) -> f64 {
    let zeta = hold_zeta(p, d);
    if (0.0..ZETA_FULL_RTOL).contains(&zeta) {
        zeta / ZETA_FULL_RTOL
    } else {
        1.0
    }
}

/// Whether a case's Taylor tolerances below [`ZETA_FULL_THETA`] scale the absolute tolerances
/// with the relative one (issue 29): there ζ/[`ZETA_FULL_RTOL`] scales rtol and atol alike
/// (rtol kept at least [`TAYLOR_RTOL_FLOOR`]), so the damping a hold of ζ 1e-12 to 1e-8 near a
/// stroke end (where the series' error bound, not the cap, sets the step) is resolved: issue
/// 29's `case --H 9.813333333333334 --direction hoist --set dead_length=0.002 --set k_delta=10
/// --set k_l=0.01 --set viscosity_cst=26.7747` (ζ_lin 1e-10) gave zeta_sim 7.77e-11 at the
/// default tolerances and converges as rtol and atol tighten together (1.0006e-10 at 1e-10).
pub fn taylor_atol_scaled(p: &Inputs, d: &Derived) -> bool {
    hold_zeta(p, d) < ZETA_FULL_THETA
}

/// The tightest rtol the damping scaling of [`taylor_atol_scaled`] goes to.
pub const TAYLOR_RTOL_FLOOR: f64 = 1e-13;

/// The four states y = (x, v, p_L, p_U).
pub const N_STATE: usize = 4;
/// Index of the position x (m, up positive).
pub const X: usize = 0;
/// Index of the velocity v (m/s).
pub const V: usize = 1;
/// Index of the lower-chamber pressure p_L (Pa, gauge).
pub const PL: usize = 2;
/// Index of the upper-chamber pressure p_U (Pa, gauge).
pub const PU: usize = 3;

/// Quantities derived from the inputs (MODEL.md, "Derived quantities").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Derived {
    /// A_L = π D²/4, the lower (no-rod) chamber area, m².
    pub area_lower: f64,
    /// A_U = π (D² − d²)/4, the upper (rod) chamber area, m².
    pub area_upper: f64,
    /// c = π ρ ν k_δ k_l D, viscous damping of the piston gap, N·s/m (Eq. 13).
    pub damping_c: f64,
    /// r_b = c / A_L², equivalent linear resistance seen from the lower chamber, Pa·s/m³ (Eq. 16).
    pub r_b_lower: f64,
    /// r_b = c / A_U², the same seen from the upper chamber, Pa·s/m³ (Eq. 17).
    pub r_b_upper: f64,
    /// x_nom = H + s·v_s·(T − τ), the nominal stop position, m.
    pub x_nominal: f64,
    /// s = +1 for hoist, −1 for lower.
    pub sign: f64,
    /// ν in m²/s.
    pub viscosity: f64,
    /// m g, N.
    pub weight: f64,
    /// 1/m, 1/kg.
    pub inv_mass: f64,
}

/// One validated case: inputs plus derived quantities. This is the ODE system of Eq. (1)-(3).
#[derive(Debug, Clone, PartialEq)]
pub struct Cylinder {
    /// The validated inputs.
    pub inputs: Inputs,
    /// The derived quantities.
    pub derived: Derived,
    /// The coefficients of the right-hand side ([`physics::rhs`]).
    pub coeffs: Coeffs<f64>,
    /// The Taylor method's step angle θ (ω·h ≤ θ, [`taylor_theta`]): [`MAX_OMEGA_H_TAYLOR`],
    /// less for a nearly undamped hold.
    pub taylor_theta: f64,
    /// The factor on the Taylor method's rtol ([`taylor_rtol_scale`]): 1, less for a nearly
    /// undamped hold.
    pub taylor_rtol_scale: f64,
    /// Whether the damping scaling also scales the absolute tolerances ([`taylor_atol_scaled`]).
    pub taylor_atol_scaled: bool,
    /// The pressure scale of the Taylor method's tolerances, Pa: [`P_SCALE_FACTOR`] times the
    /// larger static chamber pressure of the initial state, max((m g + p_b A_U)/A_L, |p_b|).
    pub p_scale: f64,
}

impl Cylinder {
    /// Compute the derived quantities. `inputs` must come from [`Params::resolve`].
    pub(crate) fn derive(inputs: Inputs) -> Self {
        let p = &inputs;
        let area_lower = PI * p.bore * p.bore / 4.0;
        let area_upper = PI * (p.bore * p.bore - p.rod * p.rod) / 4.0;
        let viscosity = p.viscosity_cst * 1e-6;
        // Eq. (13), the bore as the sliding diameter.
        let damping_c = PI * p.density * viscosity * p.k_delta * p.k_l * p.bore;
        let sign = p.direction.sign();
        let derived = Derived {
            area_lower,
            area_upper,
            damping_c,
            r_b_lower: damping_c / (area_lower * area_lower), // Eq. (16)
            r_b_upper: damping_c / (area_upper * area_upper), // Eq. (17)
            x_nominal: p.h + sign * p.speed * (p.t_move - p.t_ramp),
            sign,
            viscosity,
            weight: p.mass * p.g,
            inv_mass: 1.0 / p.mass,
        };
        let terms = Terms {
            air: p.air_fraction > 0.0,
            wall: p.wall_compliance > 0.0,
            leak: p.leak_internal > 0.0 || p.leak_external_lower > 0.0 || p.leak_external_upper > 0.0,
            vent: p.hold == Hold::RodVented,
            friction: p.friction_coulomb > 0.0 || p.friction_pressure > 0.0 || p.friction_viscous > 0.0,
            stops: p.stop_stiffness > 0.0,
        };
        let stribeck_gain = (2.0 * std::f64::consts::E).sqrt() * (p.friction_breakaway_ratio - 1.0);
        let coeffs = Coeffs {
            sign,
            speed: p.speed,
            dead: p.dead_length,
            stroke: p.stroke,
            bulk: p.bulk_modulus,
            area_lower,
            area_upper,
            weight: derived.weight,
            damping: damping_c,
            inv_mass: derived.inv_mass,
            terms,
            extended: terms.any(),
            stribeck: terms.friction && stribeck_gain != 0.0,
            air_fraction: p.air_fraction,
            inv_polytropic: 1.0 / p.polytropic_index,
            p_atm: p.p_atm,
            wall_compliance: p.wall_compliance,
            leak_internal: p.leak_internal,
            leak_external_lower: p.leak_external_lower,
            leak_external_upper: p.leak_external_upper,
            vent_conductance: p.vent_conductance,
            p_tank: p.p_tank,
            friction_coulomb: p.friction_coulomb,
            friction_pressure: p.friction_pressure,
            stribeck_gain,
            inv_v_stribeck: 1.0 / (std::f64::consts::SQRT_2 * p.friction_v_breakaway),
            inv_v_coulomb: 10.0 / p.friction_v_breakaway,
            friction_viscous: p.friction_viscous,
            stop_stiffness: p.stop_stiffness,
            stop_damping: p.stop_damping,
        };
        let theta = taylor_theta(&inputs, &derived);
        let rtol_scale = taylor_rtol_scale(&inputs, &derived);
        let p_scale = P_SCALE_FACTOR * ((inputs.mass * inputs.g + inputs.p_back * area_upper) / area_lower).abs().max(inputs.p_back.abs());
        let atol_scaled = taylor_atol_scaled(&inputs, &derived);
        Cylinder { inputs, derived, coeffs, taylor_theta: theta, taylor_rtol_scale: rtol_scale, taylor_atol_scaled: atol_scaled, p_scale }
    }

    /// Lower-chamber volume V_L(x) = A_L (x + L0), m³.
    #[inline]
    pub fn volume_lower(&self, x: f64) -> f64 {
        self.derived.area_lower * (x + self.inputs.dead_length)
    }

    /// Upper-chamber volume V_U(x) = A_U (S − x + L0), m³.
    #[inline]
    pub fn volume_upper(&self, x: f64) -> f64 {
        self.derived.area_upper * (self.inputs.stroke - x + self.inputs.dead_length)
    }

    /// Valve command u(t) ∈ [0, 1] ([`valve::command`]).
    #[inline]
    pub fn valve(&self, t: f64) -> f64 {
        valve::command(self.inputs.t_ramp, self.inputs.t_move, t)
    }

    /// The instants where the right-hand side is not smooth: {0, τ, T − τ, T}, sorted, unique,
    /// followed by t_end ([`valve::breakpoints`]).
    pub fn breakpoints(&self) -> ([f64; 5], usize) {
        valve::breakpoints(self.inputs.t_ramp, self.inputs.t_move, self.inputs.t_end)
    }

    /// Initial state, at rest in static equilibrium: x = H, v = 0, p_U = p_b,
    /// p_L = (m g + p_b A_U) / A_L.
    pub fn initial_state(&self) -> [f64; N_STATE] {
        let (p, d) = (&self.inputs, &self.derived);
        [p.h, 0.0, (p.mass * p.g + p.p_back * d.area_upper) / d.area_lower, p.p_back]
    }

    /// The extension terms that are on (none: the paper model).
    #[inline]
    pub fn terms(&self) -> Terms {
        self.coeffs.terms
    }

    /// The right-hand side of Eq. (1)-(3) with the valve command `u` given, before the stop
    /// (the vent of `hold = "rod_vented"` closed) ([`physics::rhs`]).
    #[inline(always)]
    pub fn rhs_with_valve(&self, u: f64, y: &[f64; N_STATE]) -> [f64; N_STATE] {
        physics::rhs(&self.coeffs, u, false, *y)
    }

    /// The right-hand side on a smooth piece at time t ([`physics::rhs`]).
    #[inline(always)]
    pub fn rhs_on(&self, piece: &ValvePiece, t: f64, y: &[f64; N_STATE]) -> [f64; N_STATE] {
        physics::rhs(&self.coeffs, piece.at(t), piece.held, *y)
    }

    /// The valve command on the smooth piece between breakpoints `t0` and `t1`
    /// ([`ValvePiece::between`]: the left limit at a breakpoint).
    pub fn valve_piece(&self, t0: f64, t1: f64) -> ValvePiece {
        ValvePiece::between(self.inputs.t_ramp, self.inputs.t_move, t0, t1)
    }

    /// The right-hand side of Eq. (1)-(3) at time t (u from [`Cylinder::valve`]; the vent,
    /// if any, open for t ≥ T).
    #[inline]
    pub fn rhs(&self, t: f64, y: &[f64; N_STATE]) -> [f64; N_STATE] {
        physics::rhs(&self.coeffs, self.valve(t), t >= self.inputs.t_move, *y)
    }

    /// Commanded piston speed s·u·v_s: the velocity at which both pressures are stationary.
    #[inline]
    pub fn commanded_speed(&self, piece: &ValvePiece, t: f64) -> f64 {
        valve::commanded_speed(&self.coeffs, piece.at(t))
    }
}

/// The paper model's expansion ([`physics::taylor::series`], hand-written), capped at
/// [`MAX_OMEGA_H_TAYLOR`] / ω. With any extension term on, the expansion of the one right-hand
/// side by Taylor-mode AD ([`physics::jet::series`]), capped the same way (ω² with K_s/m added
/// in contact with an end stop) and, where the terms have switches (end-stop contact and
/// release, friction's max(p, 0)), ended just past the first switch the expansion crosses
/// ([`physics::jet::first_switch`]): a jet expands the branch active at the step's start.
impl crate::ode::taylor::TaylorSystem<N_STATE> for Cylinder {
    #[inline(always)]
    fn series(&self, piece: &ValvePiece, t: f64, y: &[f64; N_STATE], out: &mut crate::ode::taylor::Series<N_STATE>) -> f64 {
        if self.coeffs.extended {
            return self.series_extended(piece, t, y, out);
        }
        taylor_cap(physics::taylor::series(&self.coeffs, piece.at(t), piece.slope, *y, out), self.taylor_theta)
    }

    /// atol + rtol·|y| per component, except that the pressures' relative part is taken of
    /// min(|p|, [`Cylinder::p_scale`]) (MODEL.md, Solver: tolerances that follow the motion):
    /// the pressure swing of a stiff column (GPa peaks in a column of millimetres) gets the
    /// tolerance of the pressure that holds the load, not a tolerance that grows with the
    /// peak.
    #[inline(always)]
    fn tolerance(&self, y: &[f64; N_STATE], opts: &crate::ode::Options<N_STATE>) -> [f64; N_STATE] {
        let ps = self.p_scale;
        // × 1.0 (every hold with ζ ≥ ZETA_FULL_RTOL) leaves rtol as it is, bit for bit.
        let mut rtol = opts.rtol * self.taylor_rtol_scale;
        let mut ka = 1.0;
        if self.taylor_atol_scaled {
            rtol = rtol.max(opts.rtol.min(TAYLOR_RTOL_FLOOR));
            ka = rtol / opts.rtol;
        }
        [
            opts.atol[X] * ka + rtol * y[X].abs(),
            opts.atol[V] * ka + rtol * y[V].abs(),
            opts.atol[PL] * ka + rtol * y[PL].abs().min(ps),
            opts.atol[PU] * ka + rtol * y[PU].abs().min(ps),
        ]
    }
}

/// The Taylor method's step cap from ω² of [`physics::taylor::series`]: θ / ω (θ the case's
/// [`Cylinder::taylor_theta`]), none when ω² is not positive (the single run and each batched
/// lane, the same operations).
#[inline(always)]
pub fn taylor_cap(w2: f64, theta: f64) -> f64 {
    if w2 > 0.0 {
        theta / w2.sqrt()
    } else {
        f64::INFINITY
    }
}

impl Cylinder {
    /// [`crate::ode::taylor::TaylorSystem::series`] with extension terms (see there).
    #[inline(never)]
    fn series_extended(&self, piece: &ValvePiece, t: f64, y: &[f64; N_STATE], out: &mut crate::ode::taylor::Series<N_STATE>) -> f64 {
        let c = &self.coeffs;
        physics::jet::series(c, piece.at(t), piece.slope, piece.held, *y, out);
        let (a, b) = physics::chamber::lengths(c, y[X]);
        let mut w2 = c.bulk * c.inv_mass * (c.area_lower / a + c.area_upper / b);
        if c.terms.stops && (y[X] < 0.0 || y[X] > c.stroke) {
            w2 += c.stop_stiffness * c.inv_mass;
        }
        let cap = taylor_cap(w2, self.taylor_theta);
        // Search the switches over the cap, or over the piece when there is none.
        let span = if cap.is_finite() { cap } else { f64::MAX };
        match physics::jet::first_switch(c, out, span) {
            // Just past the switch (1e-9 of the way, at least 1e-13 s): the next step starts on
            // the new branch; over the sliver the old branch's series is an O(sliver²) error.
            Some(r) => (r * (1.0 + 1e-9) + 1e-13).min(cap),
            None => cap,
        }
    }
}

impl crate::ode::OdeSystem<N_STATE> for Cylinder {
    type Piece = ValvePiece;

    fn piece(&self, t0: f64, t1: f64) -> ValvePiece {
        self.valve_piece(t0, t1)
    }

    #[inline(always)]
    fn rhs(&self, piece: &ValvePiece, t: f64, y: &[f64; N_STATE]) -> [f64; N_STATE] {
        self.rhs_on(piece, t, y)
    }
    /// [`MAX_OMEGA_H_HOLD`] / ω after the stop, [`MAX_OMEGA_H_MOVING`] / ω before it, with
    /// ω² = k_hyd/m of the linearized hold ([`linear::hold_matrix`]: the coupling of v with the
    /// two pressures, no eigen solve); no cap when ω² is not positive, nor with seal friction or
    /// end stops: there the swing dies (stick) or is cut by contacts, and a cap would only hold
    /// the step down on the still piston (bench workload with `friction_coulomb = 5000`: +11 %
    /// RHS evaluations with the cap).
    #[inline]
    fn max_step(&self, piece: &ValvePiece) -> f64 {
        let a = linear::hold_matrix(self);
        let w2 = -(a[0][1] * a[1][0] + a[0][2] * a[2][0]);
        let nu = if piece.held { MAX_OMEGA_H_HOLD } else { MAX_OMEGA_H_MOVING };
        if self.coeffs.terms.stops {
            // The contact's own time scale (issue 29): ω² of the oil springs plus K_s/m of the
            // stop, so that no step spans more than a fraction of a contact's half-period and
            // a contact is never stepped over between two sign tests of its switch.
            let w2c = w2.max(0.0) + self.coeffs.stop_stiffness * self.coeffs.inv_mass;
            return if w2c > 0.0 && w2c.is_finite() { nu / w2c.sqrt() } else { f64::INFINITY };
        }
        if self.coeffs.terms.friction {
            return f64::INFINITY;
        }
        if w2 > 0.0 && w2.is_finite() {
            nu / w2.sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// With end stops (docs/MODEL.md, Model extensions: End stops) the instants where the contact force switches on
    /// or off are state events: g_0 = max(x, K_s x + D_s v) at the lower stop (the force
    /// max(0, −K_s x − D_s v) acts iff g_0 < 0: contact at x = 0, release where the damper
    /// would pull, K_s x + D_s v = 0, while x < 0 still) and g_1 = min(x − S, K_s (x − S) +
    /// D_s v) at the upper one (acts iff g_1 > 0). None without.
    #[inline]
    fn switches(&self) -> usize {
        if self.coeffs.terms.stops {
            2
        } else {
            0
        }
    }

    #[inline]
    fn switch(&self, k: usize, y: &[f64; N_STATE]) -> f64 {
        let (ks, ds) = (self.inputs.stop_stiffness, self.inputs.stop_damping);
        if k == 0 {
            y[X].max(ks * y[X] + ds * y[V])
        } else {
            let d = y[X] - self.inputs.stroke;
            d.min(ks * d + ds * y[V])
        }
    }

    /// A step-size underflow with a chamber below 1 % of its dead volume is that chamber
    /// collapsing: its pressure E·ln(V) runs away as V → 0.
    fn diagnose(&self, y: &[f64; N_STATE]) -> Option<&'static str> {
        let (x, l0) = (y[X], self.inputs.dead_length);
        if x + l0 < 0.01 * l0 {
            Some("lower chamber volume reached zero")
        } else if self.inputs.stroke - x + l0 < 0.01 * l0 {
            Some("upper chamber volume reached zero")
        } else if self.coeffs.terms.air && y[PL] + self.inputs.p_atm < 1e-3 * self.inputs.p_atm {
            Some("lower chamber absolute pressure reached zero (air)")
        } else if self.coeffs.terms.air && y[PU] + self.inputs.p_atm < 1e-3 * self.inputs.p_atm {
            Some("upper chamber absolute pressure reached zero (air)")
        } else {
            None
        }
    }

    /// A chamber volume that reaches zero ends the run: the model has left its domain. So does,
    /// with air in the oil (α > 0), an absolute chamber pressure p + p_a ≤ 0, where E_air is
    /// undefined (docs/MODEL.md (Model extensions): such a trial step is rejected).
    #[inline]
    fn check(&self, _t: f64, y: &[f64; N_STATE]) -> Result<(), &'static str> {
        let x = y[X];
        if x + self.inputs.dead_length <= 0.0 {
            Err("lower chamber volume reached zero")
        } else if self.inputs.stroke - x + self.inputs.dead_length <= 0.0 {
            Err("upper chamber volume reached zero")
        } else if self.coeffs.terms.air {
            // `!(p > 0)` also rejects a NaN pressure.
            if !(y[PL] + self.inputs.p_atm > 0.0) {
                Err("lower chamber absolute pressure reached zero (air)")
            } else if !(y[PU] + self.inputs.p_atm > 0.0) {
                Err("upper chamber absolute pressure reached zero (air)")
            } else {
                Ok(())
            }
        } else {
            Ok(())
        }
    }
}

