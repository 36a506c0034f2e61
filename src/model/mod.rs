//! The hoist-cylinder model (MODEL.md; equation numbers are the paper's).
//!
//! A vertical double-acting cylinder carries the equivalent mass m. The lower (no-rod) chamber,
//! area A_L, and the upper (rod) chamber, area A_U, hold compressible oil of bulk modulus E.
//! For `t_move` seconds a valve feeds the lower chamber and drains the upper one at the flows
//! that move the piston at `speed`; then it closes and the oil columns act as springs.
//!
//! All quantities are SI; pressures are gauge.

pub mod oil;
pub mod params;

pub use oil::{Oil, OilCatalog, BUILTIN_OILS};
pub use params::{Direction, KeyKind, KeySpec, Params, Value, KEYS};

use std::f64::consts::PI;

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

/// Validated inputs of one run, every oil property filled in. Built by [`Params::resolve`].
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    pub mass: f64,
    pub stroke: f64,
    pub bore: f64,
    pub rod: f64,
    pub speed: f64,
    pub h: f64,
    pub direction: Direction,
    pub oil: String,
    pub k_delta: f64,
    pub k_l: f64,
    pub t_move: f64,
    pub t_end: f64,
    pub t_ramp: f64,
    pub dead_length: f64,
    pub p_back: f64,
    pub bulk_modulus: f64,
    pub density: f64,
    pub viscosity_cst: f64,
    pub p_cav: f64,
    pub g: f64,
}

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
    pub inputs: Inputs,
    pub derived: Derived,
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
        Cylinder { inputs, derived }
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

    /// Valve command u(t) ∈ [0, 1]: a step (τ = 0) or linear ramps of τ at start and at stop.
    #[inline]
    pub fn valve(&self, t: f64) -> f64 {
        let (tau, tm) = (self.inputs.t_ramp, self.inputs.t_move);
        if t < 0.0 || t >= tm {
            0.0
        } else if tau > 0.0 && t < tau {
            t / tau
        } else if tau > 0.0 && t > tm - tau {
            (tm - t) / tau
        } else {
            1.0
        }
    }

    /// The instants where the right-hand side is not smooth: {0, τ, T − τ, T}, sorted, unique,
    /// followed by t_end. An integrator lands on each and restarts there.
    pub fn breakpoints(&self) -> ([f64; 5], usize) {
        let (tau, tm) = (self.inputs.t_ramp, self.inputs.t_move);
        let mut out = [0.0; 5];
        let mut n = 1;
        for t in [tau, tm - tau, tm, self.inputs.t_end] {
            if t > out[n - 1] {
                out[n] = t;
                n += 1;
            }
        }
        (out, n)
    }

    /// Initial state, at rest in static equilibrium: x = H, v = 0, p_U = p_b,
    /// p_L = (m g + p_b A_U) / A_L.
    pub fn initial_state(&self) -> [f64; N_STATE] {
        let (p, d) = (&self.inputs, &self.derived);
        [p.h, 0.0, (p.mass * p.g + p.p_back * d.area_upper) / d.area_lower, p.p_back]
    }

    /// The right-hand side of Eq. (1)-(3) with the valve command `u` given.
    ///
    /// Q1 = s·u·A_L·v_s, Q2 = s·u·A_U·v_s, so E/V_L·(Q1 − A_L v) = E/(x + L0)·(s u v_s − v)
    /// and E/V_U·(A_U v − Q2) = E/(S − x + L0)·(v − s u v_s): the areas cancel.
    #[inline(always)]
    pub fn rhs_with_valve(&self, u: f64, y: &[f64; N_STATE]) -> [f64; N_STATE] {
        let (p, d) = (&self.inputs, &self.derived);
        let [x, v, pl, pu] = *y;
        let q = d.sign * u * p.speed; // commanded piston speed
        let ll = x + p.dead_length; // V_L / A_L
        let lu = p.stroke - x + p.dead_length; // V_U / A_U
        let e_over = p.bulk_modulus / (ll * lu); // one division for both chambers
        [
            v,                                                                             // dx/dt = v
            (pl * d.area_lower - pu * d.area_upper - d.weight - d.damping_c * v) * d.inv_mass, // Eq. (1)
            e_over * lu * (q - v),                                                          // Eq. (2): E/V_L·(Q1 − A_L v)
            e_over * ll * (v - q),                                                          // Eq. (3): E/V_U·(A_U v − Q2)
        ]
    }

    /// The valve command on the smooth piece between breakpoints `t0` and `t1`, as u = u0 + slope·t.
    /// Evaluated at the piece's midpoint, so a step that ends exactly on a breakpoint uses the
    /// left limit of u there, never the value after the jump.
    pub fn valve_piece(&self, t0: f64, t1: f64) -> ValvePiece {
        let tm = 0.5 * (t0 + t1);
        let (tau, t_move) = (self.inputs.t_ramp, self.inputs.t_move);
        if tm >= t_move || tm < 0.0 {
            ValvePiece { u0: 0.0, slope: 0.0 }
        } else if tau > 0.0 && tm < tau {
            ValvePiece { u0: 0.0, slope: 1.0 / tau }
        } else if tau > 0.0 && tm > t_move - tau {
            ValvePiece { u0: t_move / tau, slope: -1.0 / tau }
        } else {
            ValvePiece { u0: 1.0, slope: 0.0 }
        }
    }

    /// The right-hand side of Eq. (1)-(3) at time t (u from [`Cylinder::valve`]).
    #[inline]
    pub fn rhs(&self, t: f64, y: &[f64; N_STATE]) -> [f64; N_STATE] {
        self.rhs_with_valve(self.valve(t), y)
    }

    /// Commanded piston speed s·u·v_s: the velocity at which both pressures are stationary.
    #[inline]
    pub fn commanded_speed(&self, piece: &ValvePiece, t: f64) -> f64 {
        self.derived.sign * piece.at(t) * self.inputs.speed
    }
}

/// The valve command on one smooth piece: u(t) = u0 + slope·t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValvePiece {
    pub u0: f64,
    pub slope: f64,
}

impl ValvePiece {
    #[inline(always)]
    pub fn at(&self, t: f64) -> f64 {
        self.u0 + self.slope * t
    }
}

impl crate::integrate::OdeSystem<N_STATE> for Cylinder {
    type Piece = ValvePiece;

    fn piece(&self, t0: f64, t1: f64) -> ValvePiece {
        self.valve_piece(t0, t1)
    }

    #[inline(always)]
    fn rhs(&self, piece: &ValvePiece, t: f64, y: &[f64; N_STATE]) -> [f64; N_STATE] {
        self.rhs_with_valve(piece.at(t), y)
    }
    /// A step-size underflow with a chamber below 1 % of its dead volume is that chamber
    /// collapsing: its pressure E·ln(V) runs away as V → 0.
    fn diagnose(&self, y: &[f64; N_STATE]) -> Option<&'static str> {
        let (x, l0) = (y[X], self.inputs.dead_length);
        if x + l0 < 0.01 * l0 {
            Some("lower chamber volume reached zero")
        } else if self.inputs.stroke - x + l0 < 0.01 * l0 {
            Some("upper chamber volume reached zero")
        } else {
            None
        }
    }

    /// A chamber volume that reaches zero ends the run: the model has left its domain.
    #[inline]
    fn check(&self, _t: f64, y: &[f64; N_STATE]) -> Result<(), &'static str> {
        let x = y[X];
        if x + self.inputs.dead_length <= 0.0 {
            Err("lower chamber volume reached zero")
        } else if self.inputs.stroke - x + self.inputs.dead_length <= 0.0 {
            Err("upper chamber volume reached zero")
        } else {
            Ok(())
        }
    }
}
