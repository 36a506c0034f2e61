//! The right-hand side of the model, written once.
//!
//! Each physical term is a small pure function, generic over the number type [`Real`]: the
//! scalar system ([`Cylinder`](super::Cylinder), `R = f64`) and the batched SIMD lanes
//! (`R = Lanes<L>`, in `crate::simulate`) instantiate the same source, so a term is written once
//! and a lane computes exactly the bits of the scalar run of its case.
//!
//! - [`valve`]: the valve command u(t), its smooth pieces and breakpoints, the commanded speed.
//! - [`chamber`]: the chamber lengths V/A and the pressure rates of Eq. (2)-(3).
//! - [`piston`]: the force balance of Eq. (1).
//! - docs/MODEL.md (Model extensions), each off by default: [`air`] (air in the oil, wall compliance: the
//!   effective bulk modulus), [`leakage`] (internal and external leakage, the vented rod
//!   chamber), [`friction`] (seal friction), [`stops`] (end stops).
//!
//! - [`taylor`]: the Taylor coefficients of the paper model's solution (the Taylor-series method),
//!   hand-written; [`jet`]: the Taylor coefficients of [`rhs`] with every term, by Taylor-mode
//!   AD ([`Jet`] implements [`Real`]); [`dual`]: exact first derivatives ([`Dual`]).
//!
//! [`rhs`] composes them into dy/dt for y = (x, v, p_L, p_U). With every extension term off it
//! takes the paper's path, operation for operation: the terms are branches not taken, never
//! zeros multiplied, so the paper model stays bit-identical.

pub mod air;
pub mod chamber;
pub mod dual;
pub mod friction;
pub mod jet;
pub mod leakage;
pub mod piston;
pub mod real;
pub mod stops;
pub mod taylor;
pub mod valve;

pub use dual::Dual;
pub use jet::Jet;
pub use real::{Lanes, Real};
pub use valve::ValvePiece;

/// Which extension terms of docs/MODEL.md (Model extensions) are on for a case. Cases batched in lanes share
/// them (`crate::simulate::batch`), so they are plain booleans, not lanes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Terms {
    /// α > 0: entrained air (E_air).
    pub air: bool,
    /// C_w > 0: wall compliance.
    pub wall: bool,
    /// C_i, C_eL or C_eU > 0: leakage.
    pub leak: bool,
    /// `hold = "rod_vented"`: the rod chamber vents to the tank after the stop.
    pub vent: bool,
    /// F_C0, f_p or f_v > 0: seal friction.
    pub friction: bool,
    /// K_s > 0: end stops.
    pub stops: bool,
}

impl Terms {
    /// Whether any extension term is on (else the model is the paper's).
    #[inline(always)]
    pub fn any(&self) -> bool {
        self.air || self.wall || self.leak || self.vent || self.friction || self.stops
    }
    /// Whether the bulk modulus depends on the pressure (air or wall).
    #[inline(always)]
    pub fn compliance(&self) -> bool {
        self.air || self.wall
    }
    /// Whether any flow other than the valve's enters or leaves a chamber (leakage or vent).
    #[inline(always)]
    pub fn flows(&self) -> bool {
        self.leak || self.vent
    }
    /// The names of the terms that are on, e.g. `["air", "friction"]`.
    pub fn names(&self) -> Vec<&'static str> {
        [
            (self.air, "air"),
            (self.wall, "wall"),
            (self.leak, "leakage"),
            (self.vent, "vent"),
            (self.friction, "friction"),
            (self.stops, "stops"),
        ]
        .into_iter()
        .filter_map(|(on, n)| on.then_some(n))
        .collect()
    }
}

/// The coefficients of the right-hand side of one case (`R = f64`) or of `L` cases lane by lane
/// (`R = Lanes<L>`). Built once per case from its inputs and derived quantities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coeffs<R> {
    /// s = +1 hoisting, −1 lowering.
    pub sign: R,
    /// v_s, m/s.
    pub speed: R,
    /// L0, the dead length of each chamber, m.
    pub dead: R,
    /// S, the stroke, m.
    pub stroke: R,
    /// E, the bulk modulus, Pa.
    pub bulk: R,
    /// A_L, m².
    pub area_lower: R,
    /// A_U, m².
    pub area_upper: R,
    /// m g, N.
    pub weight: R,
    /// c of Eq. (13), N·s/m.
    pub damping: R,
    /// 1/m, 1/kg.
    pub inv_mass: R,
    /// Which extension terms are on; the fields below are read only by their own term.
    pub terms: Terms,
    /// `terms.any()`, cached: the one test the paper model's hot path makes per evaluation.
    pub extended: bool,
    /// The Stribeck peak of seal friction is on: `stribeck_gain` ≠ 0, i.e. r_b ≠ 1 (for lanes:
    /// in any lane). Off, [`friction::force`] skips its exp(−w²), whose term is then ±0.
    pub stribeck: bool,
    /// α, undissolved air per liquid volume at p_a.
    pub air_fraction: R,
    /// 1/n, the inverse polytropic index.
    pub inv_polytropic: R,
    /// p_a, Pa.
    pub p_atm: R,
    /// C_w, 1/Pa.
    pub wall_compliance: R,
    /// C_i, m³/(s·Pa).
    pub leak_internal: R,
    /// C_eL, m³/(s·Pa).
    pub leak_external_lower: R,
    /// C_eU, m³/(s·Pa).
    pub leak_external_upper: R,
    /// G, m³/(s·Pa).
    pub vent_conductance: R,
    /// p_t, Pa (gauge).
    pub p_tank: R,
    /// F_C0, N.
    pub friction_coulomb: R,
    /// f_p, N/Pa.
    pub friction_pressure: R,
    /// √(2e)·(r_b − 1), the Stribeck peak's gain.
    pub stribeck_gain: R,
    /// 1/v_St = 1/(√2 v_brk), s/m.
    pub inv_v_stribeck: R,
    /// 1/v_Coul = 10/v_brk, s/m.
    pub inv_v_coulomb: R,
    /// f_v, N·s/m.
    pub friction_viscous: R,
    /// K_s, N/m.
    pub stop_stiffness: R,
    /// D_s, N·s/m.
    pub stop_damping: R,
}

impl Coeffs<f64> {
    /// The same coefficients in another number type, each field [`Real::splat`] (a [`Dual`]
    /// constant, a constant jet, or the same value in every lane).
    pub fn splat<S: Real>(&self) -> Coeffs<S> {
        let k = S::splat;
        Coeffs {
            sign: k(self.sign),
            speed: k(self.speed),
            dead: k(self.dead),
            stroke: k(self.stroke),
            bulk: k(self.bulk),
            area_lower: k(self.area_lower),
            area_upper: k(self.area_upper),
            weight: k(self.weight),
            damping: k(self.damping),
            inv_mass: k(self.inv_mass),
            terms: self.terms,
            extended: self.extended,
            stribeck: self.stribeck,
            air_fraction: k(self.air_fraction),
            inv_polytropic: k(self.inv_polytropic),
            p_atm: k(self.p_atm),
            wall_compliance: k(self.wall_compliance),
            leak_internal: k(self.leak_internal),
            leak_external_lower: k(self.leak_external_lower),
            leak_external_upper: k(self.leak_external_upper),
            vent_conductance: k(self.vent_conductance),
            p_tank: k(self.p_tank),
            friction_coulomb: k(self.friction_coulomb),
            friction_pressure: k(self.friction_pressure),
            stribeck_gain: k(self.stribeck_gain),
            inv_v_stribeck: k(self.inv_v_stribeck),
            inv_v_coulomb: k(self.inv_v_coulomb),
            friction_viscous: k(self.friction_viscous),
            stop_stiffness: k(self.stop_stiffness),
            stop_damping: k(self.stop_damping),
        }
    }
}

impl<const L: usize> Coeffs<Lanes<L>> {
    /// The coefficients of `L` cases side by side, lane `l` from `cases[l]`. The cases must
    /// share their [`Terms`] (the batcher groups them so); they are taken from lane 0.
    #[inline]
    pub fn gather(cases: [&Coeffs<f64>; L]) -> Self {
        let g = |f: fn(&Coeffs<f64>) -> f64| Lanes(std::array::from_fn(|l| f(cases[l])));
        Coeffs {
            sign: g(|c| c.sign),
            speed: g(|c| c.speed),
            dead: g(|c| c.dead),
            stroke: g(|c| c.stroke),
            bulk: g(|c| c.bulk),
            area_lower: g(|c| c.area_lower),
            area_upper: g(|c| c.area_upper),
            weight: g(|c| c.weight),
            damping: g(|c| c.damping),
            inv_mass: g(|c| c.inv_mass),
            terms: cases[0].terms,
            extended: cases[0].extended,
            stribeck: cases.iter().any(|c| c.stribeck),
            air_fraction: g(|c| c.air_fraction),
            inv_polytropic: g(|c| c.inv_polytropic),
            p_atm: g(|c| c.p_atm),
            wall_compliance: g(|c| c.wall_compliance),
            leak_internal: g(|c| c.leak_internal),
            leak_external_lower: g(|c| c.leak_external_lower),
            leak_external_upper: g(|c| c.leak_external_upper),
            vent_conductance: g(|c| c.vent_conductance),
            p_tank: g(|c| c.p_tank),
            friction_coulomb: g(|c| c.friction_coulomb),
            friction_pressure: g(|c| c.friction_pressure),
            stribeck_gain: g(|c| c.stribeck_gain),
            inv_v_stribeck: g(|c| c.inv_v_stribeck),
            inv_v_coulomb: g(|c| c.inv_v_coulomb),
            friction_viscous: g(|c| c.friction_viscous),
            stop_stiffness: g(|c| c.stop_stiffness),
            stop_damping: g(|c| c.stop_damping),
        }
    }
}

/// dy/dt of Eq. (1)-(3) for y = (x, v, p_L, p_U) with the valve command `u` given; `held` is
/// true after the stop (t ≥ T: the vent of `hold = "rod_vented"` is open). With every extension
/// term off this is exactly the paper's right-hand side; otherwise [`rhs_extended`].
#[inline(always)]
pub fn rhs<R: Real>(c: &Coeffs<R>, u: f64, held: bool, y: [R; 4]) -> [R; 4] {
    if c.extended {
        return rhs_extended(c, u, held, y);
    }
    rhs_paper(c, u, y)
}

/// [`rhs`] with every extension term off (`c.extended` false): the paper's right-hand side.
/// For a caller that knows the terms once for many evaluations (the batched lanes), so that the
/// hot loop has no branch to the extended model.
#[inline(always)]
pub fn rhs_paper<R: Real>(c: &Coeffs<R>, u: f64, y: [R; 4]) -> [R; 4] {
    let [x, v, pl, pu] = y;
    let q = valve::commanded_speed(c, u);
    let (ll, lu) = chamber::lengths(c, x);
    let (dpl, dpu) = chamber::pressure_rates(c, ll, lu, q, v);
    [
        v,                                   // dx/dt = v
        piston::acceleration(c, v, pl, pu), // Eq. (1)
        dpl,                                 // Eq. (2)
        dpu,                                 // Eq. (3)
    ]
}

/// dy/dt of docs/MODEL.md's (Model extensions) state equations, each term only if it is on.
/// Inlined into the integrator's stages like the paper's: as a call (spilling the stage state,
/// the result returned through memory) it cost the realistic bench workload 1/6 of its time,
/// and inlining it did not slow the paper model's DOP853 loop (docs/PERFORMANCE.md).
#[inline(always)]
pub fn rhs_extended<R: Real>(c: &Coeffs<R>, u: f64, held: bool, y: [R; 4]) -> [R; 4] {
    let [x, v, pl, pu] = y;
    let q = valve::commanded_speed(c, u);
    let (ll, lu) = chamber::lengths(c, x);
    let (dpl, dpu) = chamber::pressure_rates_extended(c, held, ll, lu, q, v, pl, pu);
    [v, piston::acceleration_extended(c, x, v, pl, pu), dpl, dpu]
}
