//! Dormand–Prince 5(4) (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5; code `DOPRI5`).
//! Seven stages, FSAL (the seventh stage is f at the new point), local extrapolation, and the
//! 4th-order continuous extension of Shampine / Hairer (`CONTD5`), which costs no extra RHS.

use super::control::error_norm;
use super::{Attempt, Method, OdeSystem, Options, StepData};

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// 5th-order weights (= the seventh row of A: FSAL).
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error weights: 5th minus 4th order.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Dense output.
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Dormand–Prince 5(4) with its 4th-order dense output.
#[derive(Debug, Clone, Copy)]
pub struct Dopri5<const N: usize> {
    k2: [f64; N],
    k3: [f64; N],
    k4: [f64; N],
    k5: [f64; N],
    k6: [f64; N],
    k7: [f64; N],
    /// Dense coefficients r3, r4, r5 (r1 = y0, r2 = y1 − y0 are taken from the step).
    r: [[f64; N]; 3],
}

impl<const N: usize> Default for Dopri5<N> {
    fn default() -> Self {
        Dopri5 { k2: [0.0; N], k3: [0.0; N], k4: [0.0; N], k5: [0.0; N], k6: [0.0; N], k7: [0.0; N], r: [[0.0; N]; 3] }
    }
}

impl<const N: usize> Method<N> for Dopri5<N> {
    const NAME: &'static str = "dopri5";
    const ORDER: i32 = 5;
    const ERR_EXPONENT: f64 = 0.2;
    const BETA: f64 = 0.04;
    const BETA_WEIGHT: f64 = 0.75;
    const FAC_MIN: f64 = 0.2;
    const FAC_MAX: f64 = 10.0;

    #[inline(always)]
    fn attempt<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        piece: &S::Piece,
        t: f64,
        y: &[f64; N],
        k1: &[f64; N],
        h: f64,
        opts: &Options<N>,
        n_rhs: &mut u64,
    ) -> Attempt<N> {
        let mut s = [0.0; N];
        for i in 0..N {
            s[i] = y[i] + h * A21 * k1[i];
        }
        self.k2 = sys.rhs(piece, t + C2 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A31 * k1[i] + A32 * self.k2[i]);
        }
        self.k3 = sys.rhs(piece, t + C3 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A41 * k1[i] + A42 * self.k2[i] + A43 * self.k3[i]);
        }
        self.k4 = sys.rhs(piece, t + C4 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A51 * k1[i] + A52 * self.k2[i] + A53 * self.k3[i] + A54 * self.k4[i]);
        }
        self.k5 = sys.rhs(piece, t + C5 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A61 * k1[i] + A62 * self.k2[i] + A63 * self.k3[i] + A64 * self.k4[i] + A65 * self.k5[i]);
        }
        self.k6 = sys.rhs(piece, t + h, &s);
        let mut y_new = [0.0; N];
        for i in 0..N {
            y_new[i] = y[i] + h * (A71 * k1[i] + A73 * self.k3[i] + A74 * self.k4[i] + A75 * self.k5[i] + A76 * self.k6[i]);
        }
        self.k7 = sys.rhs(piece, t + h, &y_new);
        *n_rhs += 6;
        let mut e = [0.0; N];
        for i in 0..N {
            e[i] = h * (E1 * k1[i] + E3 * self.k3[i] + E4 * self.k4[i] + E5 * self.k5[i] + E6 * self.k6[i] + E7 * self.k7[i]);
        }
        Attempt { y_new, err: error_norm(&e, y, &y_new, opts) }
    }

    #[inline(always)]
    fn accept<S: OdeSystem<N>>(&mut self, _sys: &S, _piece: &S::Piece, _t_new: f64, _y_new: &[f64; N], _n_rhs: &mut u64) -> [f64; N] {
        self.k7
    }

    #[inline]
    fn prepare_dense<S: OdeSystem<N>>(&mut self, _sys: &S, _piece: &S::Piece, st: &StepData<N>, _n_rhs: &mut u64) {
        let h = st.h;
        for i in 0..N {
            let ydiff = st.y1[i] - st.y0[i];
            let bspl = h * st.f0[i] - ydiff;
            self.r[0][i] = bspl;
            self.r[1][i] = ydiff - h * st.f1[i] - bspl;
            self.r[2][i] = h
                * (D1 * st.f0[i] + D3 * self.k3[i] + D4 * self.k4[i] + D5 * self.k5[i] + D6 * self.k6[i] + D7 * st.f1[i]);
        }
    }

    #[inline]
    fn dense_component(&self, st: &StepData<N>, theta: f64, i: usize) -> f64 {
        let th1 = 1.0 - theta;
        let ydiff = st.y1[i] - st.y0[i];
        st.y0[i] + theta * (ydiff + th1 * (self.r[0][i] + theta * (self.r[1][i] + th1 * self.r[2][i])))
    }

    #[inline]
    fn dense(&self, st: &StepData<N>, theta: f64) -> [f64; N] {
        let th1 = 1.0 - theta;
        let mut out = [0.0; N];
        for i in 0..N {
            let ydiff = st.y1[i] - st.y0[i];
            out[i] = st.y0[i] + theta * (ydiff + th1 * (self.r[0][i] + theta * (self.r[1][i] + th1 * self.r[2][i])));
        }
        out
    }
}
