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
//!
//! [`rhs`] composes them into dy/dt for y = (x, v, p_L, p_U).

pub mod chamber;
pub mod piston;
pub mod real;
pub mod valve;

pub use real::{Lanes, Real};
pub use valve::ValvePiece;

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
}

impl<const L: usize> Coeffs<Lanes<L>> {
    /// The coefficients of `L` cases side by side, lane `l` from `cases[l]`.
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
        }
    }
}

/// dy/dt of Eq. (1)-(3) for y = (x, v, p_L, p_U) with the valve command `u` given.
#[inline(always)]
pub fn rhs<R: Real>(c: &Coeffs<R>, u: f64, y: [R; 4]) -> [R; 4] {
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
