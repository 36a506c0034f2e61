//! Dormand–Prince 8(5,3) (Hairer, Nørsett & Wanner, *Solving ODEs I*, §II.5 and §II.10; code
//! `DOP853`). Twelve stages for the 8th-order solution, a combined error estimate from an embedded
//! 5th-order and 3rd-order solution, local extrapolation, and the 7th-order continuous extension
//! (`CONTD8`), which costs three extra stages per step on which it is used.
//!
//! Not FSAL: f at the new point is a thirteenth evaluation, paid only by accepted steps.
//!
//! Coefficients: the decimal values of Hairer's `dop853.f` / `dop853.c`, as also used by SciPy
//! (`scipy/integrate/_ivp/dop853_coefficients.py`); the two sources agree digit for digit.

#![allow(clippy::excessive_precision, clippy::unreadable_literal)]

use super::{events, Attempt, Method, OdeSystem, Options, StepData};

// Nodes.
const C2: f64 = 0.526001519587677318785587544488e-01;
const C3: f64 = 0.789002279381515978178381316732e-01;
const C4: f64 = 0.118350341907227396726757197510e+00;
const C5: f64 = 0.281649658092772603273242802490e+00;
const C6: f64 = 0.333333333333333333333333333333e+00;
const C7: f64 = 0.25e+00;
const C8: f64 = 0.307692307692307692307692307692e+00;
const C9: f64 = 0.651282051282051282051282051282e+00;
const C10: f64 = 0.6e+00;
const C11: f64 = 0.857142857142857142857142857142e+00;
const C14: f64 = 0.1e+00;
const C15: f64 = 0.2e+00;
const C16: f64 = 0.777777777777777777777777777778e+00;

// 8th-order weights (stages 2..5 have weight 0).
const B1: f64 = 5.42937341165687622380535766363e-2;
const B6: f64 = 4.45031289275240888144113950566e0;
const B7: f64 = 1.89151789931450038304281599044e0;
const B8: f64 = -5.8012039600105847814672114227e0;
const B9: f64 = 3.1116436695781989440891606237e-1;
const B10: f64 = -1.52160949662516078556178806805e-1;
const B11: f64 = 2.01365400804030348374776537501e-1;
const B12: f64 = 4.47106157277725905176885569043e-2;

// 3rd-order error estimate: Σ b_i k_i − (BHH1 k1 + BHH2 k9 + BHH3 k12).
const BHH1: f64 = 0.244094488188976377952755905512e+00;
const BHH2: f64 = 0.733846688281611857341361741547e+00;
const BHH3: f64 = 0.220588235294117647058823529412e-01;

// 5th-order error estimate.
const ER1: f64 = 0.1312004499419488073250102996e-01;
const ER6: f64 = -0.1225156446376204440720569753e+01;
const ER7: f64 = -0.4957589496572501915214079952e+00;
const ER8: f64 = 0.1664377182454986536961530415e+01;
const ER9: f64 = -0.3503288487499736816886487290e+00;
const ER10: f64 = 0.3341791187130174790297318841e+00;
const ER11: f64 = 0.8192320648511571246570742613e-01;
const ER12: f64 = -0.2235530786388629525884427845e-01;

// Stage matrix.
const A21: f64 = 5.26001519587677318785587544488e-2;
const A31: f64 = 1.97250569845378994544595329183e-2;
const A32: f64 = 5.91751709536136983633785987549e-2;
const A41: f64 = 2.95875854768068491816892993775e-2;
const A43: f64 = 8.87627564304205475450678981324e-2;
const A51: f64 = 2.41365134159266685502369798665e-1;
const A53: f64 = -8.84549479328286085344864962717e-1;
const A54: f64 = 9.24834003261792003115737966543e-1;
const A61: f64 = 3.7037037037037037037037037037e-2;
const A64: f64 = 1.70828608729473871279604482173e-1;
const A65: f64 = 1.25467687566822425016691814123e-1;
const A71: f64 = 3.7109375e-2;
const A74: f64 = 1.70252211019544039314978060272e-1;
const A75: f64 = 6.02165389804559606850219397283e-2;
const A76: f64 = -1.7578125e-2;
const A81: f64 = 3.70920001185047927108779319836e-2;
const A84: f64 = 1.70383925712239993810214054705e-1;
const A85: f64 = 1.07262030446373284651809199168e-1;
const A86: f64 = -1.53194377486244017527936158236e-2;
const A87: f64 = 8.27378916381402288758473766002e-3;
const A91: f64 = 6.24110958716075717114429577812e-1;
const A94: f64 = -3.36089262944694129406857109825e0;
const A95: f64 = -8.68219346841726006818189891453e-1;
const A96: f64 = 2.75920996994467083049415600797e1;
const A97: f64 = 2.01540675504778934086186788979e1;
const A98: f64 = -4.34898841810699588477366255144e1;
const A101: f64 = 4.77662536438264365890433908527e-1;
const A104: f64 = -2.48811461997166764192642586468e0;
const A105: f64 = -5.90290826836842996371446475743e-1;
const A106: f64 = 2.12300514481811942347288949897e1;
const A107: f64 = 1.52792336328824235832596922938e1;
const A108: f64 = -3.32882109689848629194453265587e1;
const A109: f64 = -2.03312017085086261358222928593e-2;
const A111: f64 = -9.3714243008598732571704021658e-1;
const A114: f64 = 5.18637242884406370830023853209e0;
const A115: f64 = 1.09143734899672957818500254654e0;
const A116: f64 = -8.14978701074692612513997267357e0;
const A117: f64 = -1.85200656599969598641566180701e1;
const A118: f64 = 2.27394870993505042818970056734e1;
const A119: f64 = 2.49360555267965238987089396762e0;
const A1110: f64 = -3.0467644718982195003823669022e0;
const A121: f64 = 2.27331014751653820792359768449e0;
const A124: f64 = -1.05344954667372501984066689879e1;
const A125: f64 = -2.00087205822486249909675718444e0;
const A126: f64 = -1.79589318631187989172765950534e1;
const A127: f64 = 2.79488845294199600508499808837e1;
const A128: f64 = -2.85899827713502369474065508674e0;
const A129: f64 = -8.87285693353062954433549289258e0;
const A1210: f64 = 1.23605671757943030647266201528e1;
const A1211: f64 = 6.43392746015763530355970484046e-1;

// The three extra stages of the dense output (stage 13 is f at the new point).
const A141: f64 = 5.61675022830479523392909219681e-2;
const A147: f64 = 2.53500210216624811088794765333e-1;
const A148: f64 = -2.46239037470802489917441475441e-1;
const A149: f64 = -1.24191423263816360469010140626e-1;
const A1410: f64 = 1.5329179827876569731206322685e-1;
const A1411: f64 = 8.20105229563468988491666602057e-3;
const A1412: f64 = 7.56789766054569976138603589584e-3;
const A1413: f64 = -8.298e-3;
const A151: f64 = 3.18346481635021405060768473261e-2;
const A156: f64 = 2.83009096723667755288322961402e-2;
const A157: f64 = 5.35419883074385676223797384372e-2;
const A158: f64 = -5.49237485713909884646569340306e-2;
const A1511: f64 = -1.08347328697249322858509316994e-4;
const A1512: f64 = 3.82571090835658412954920192323e-4;
const A1513: f64 = -3.40465008687404560802977114492e-4;
const A1514: f64 = 1.41312443674632500278074618366e-1;
const A161: f64 = -4.28896301583791923408573538692e-1;
const A166: f64 = -4.69762141536116384314449447206e0;
const A167: f64 = 7.68342119606259904184240953878e0;
const A168: f64 = 4.06898981839711007970213554331e0;
const A169: f64 = 3.56727187455281109270669543021e-1;
const A1613: f64 = -1.39902416515901462129418009734e-3;
const A1614: f64 = 2.9475147891527723389556272149e0;
const A1615: f64 = -9.15095847217987001081870187138e0;

/// Dense-output weights: row r gives coefficient r + 5 of `CONTD8`, over the stages
/// 1, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16 (in that order).
const D: [[f64; 12]; 4] = [
    [
        -0.84289382761090128651353491142e+01,
        0.56671495351937776962531783590e+00,
        -0.30689499459498916912797304727e+01,
        0.23846676565120698287728149680e+01,
        0.21170345824450282767155149946e+01,
        -0.87139158377797299206789907490e+00,
        0.22404374302607882758541771650e+01,
        0.63157877876946881815570249290e+00,
        -0.88990336451333310820698117400e-01,
        0.18148505520854727256656404962e+02,
        -0.91946323924783554000451984436e+01,
        -0.44360363875948939664310572000e+01,
    ],
    [
        0.10427508642579134603413151009e+02,
        0.24228349177525818288430175319e+03,
        0.16520045171727028198505394887e+03,
        -0.37454675472269020279518312152e+03,
        -0.22113666853125306036270938578e+02,
        0.77334326684722638389603898808e+01,
        -0.30674084731089398182061213626e+02,
        -0.93321305264302278729567221706e+01,
        0.15697238121770843886131091075e+02,
        -0.31139403219565177677282850411e+02,
        -0.93529243588444783865713862664e+01,
        0.35816841486394083752465898540e+02,
    ],
    [
        0.19985053242002433820987653617e+02,
        -0.38703730874935176555105901742e+03,
        -0.18917813819516756882830838328e+03,
        0.52780815920542364900561016686e+03,
        -0.11573902539959630126141871134e+02,
        0.68812326946963000169666922661e+01,
        -0.10006050966910838403183860980e+01,
        0.77771377980534432092869265740e+00,
        -0.27782057523535084065932004339e+01,
        -0.60196695231264120758267380846e+02,
        0.84320405506677161018159903784e+02,
        0.11992291136182789328035130030e+02,
    ],
    [
        -0.25693933462703749003312586129e+02,
        -0.15418974869023643374053993627e+03,
        -0.23152937917604549567536039109e+03,
        0.35763911791061412378285349910e+03,
        0.93405324183624310003907691704e+02,
        -0.37458323136451633156875139351e+02,
        0.10409964950896230045147246184e+03,
        0.29840293426660503123344363579e+02,
        -0.43533456590011143754432175058e+02,
        0.96324553959188282948394950600e+02,
        -0.39177261675615439165231486172e+02,
        -0.14972683625798562581422125276e+03,
    ],
];

/// Dormand–Prince 8(5,3) with its 7th-order dense output.
#[derive(Debug, Clone, Copy)]
pub struct Dop853<const N: usize> {
    /// Stages 6..=12 of the last attempt (`k[0]` is stage 6), the ones the dense output needs;
    /// written in place by the attempt (stages 2..=5 stay local).
    k: [[f64; N]; 7],
    /// Dense coefficients 5..=8 of `CONTD8` (1..=4 are taken from the step's ends).
    r: [[f64; N]; 4],
}

impl<const N: usize> Default for Dop853<N> {
    fn default() -> Self {
        Dop853 { k: [[0.0; N]; 7], r: [[0.0; N]; 4] }
    }
}

impl<const N: usize> Method<N> for Dop853<N> {
    const NAME: &'static str = "dop853";
    const ORDER: i32 = 8;
    const ERR_EXPONENT: f64 = 1.0 / 8.0;
    const BETA: f64 = 0.0;
    const BETA_WEIGHT: f64 = 0.2;
    const FAC_MIN: f64 = 0.333;
    const FAC_MAX: f64 = 6.0;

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
        let [k6, k7, k8, k9, k10, k11, k12] = &mut self.k;
        let mut s = [0.0; N];
        for i in 0..N {
            s[i] = y[i] + h * A21 * k1[i];
        }
        let k2 = sys.rhs(piece, t + C2 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
        }
        let k3 = sys.rhs(piece, t + C3 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A41 * k1[i] + A43 * k3[i]);
        }
        let k4 = sys.rhs(piece, t + C4 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A51 * k1[i] + A53 * k3[i] + A54 * k4[i]);
        }
        let k5 = sys.rhs(piece, t + C5 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A61 * k1[i] + A64 * k4[i] + A65 * k5[i]);
        }
        *k6 = sys.rhs(piece, t + C6 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A71 * k1[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
        }
        *k7 = sys.rhs(piece, t + C7 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A81 * k1[i] + A84 * k4[i] + A85 * k5[i] + A86 * k6[i] + A87 * k7[i]);
        }
        *k8 = sys.rhs(piece, t + C8 * h, &s);
        for i in 0..N {
            s[i] = y[i] + h * (A91 * k1[i] + A94 * k4[i] + A95 * k5[i] + A96 * k6[i] + A97 * k7[i] + A98 * k8[i]);
        }
        *k9 = sys.rhs(piece, t + C9 * h, &s);
        for i in 0..N {
            s[i] = y[i]
                + h * (A101 * k1[i]
                    + A104 * k4[i]
                    + A105 * k5[i]
                    + A106 * k6[i]
                    + A107 * k7[i]
                    + A108 * k8[i]
                    + A109 * k9[i]);
        }
        *k10 = sys.rhs(piece, t + C10 * h, &s);
        for i in 0..N {
            s[i] = y[i]
                + h * (A111 * k1[i]
                    + A114 * k4[i]
                    + A115 * k5[i]
                    + A116 * k6[i]
                    + A117 * k7[i]
                    + A118 * k8[i]
                    + A119 * k9[i]
                    + A1110 * k10[i]);
        }
        *k11 = sys.rhs(piece, t + C11 * h, &s);
        for i in 0..N {
            s[i] = y[i]
                + h * (A121 * k1[i]
                    + A124 * k4[i]
                    + A125 * k5[i]
                    + A126 * k6[i]
                    + A127 * k7[i]
                    + A128 * k8[i]
                    + A129 * k9[i]
                    + A1210 * k10[i]
                    + A1211 * k11[i]);
        }
        *k12 = sys.rhs(piece, t + h, &s);
        *n_rhs += 11;

        // The 8th-order solution and the two error estimates, scaled as in `error_norm`, summed
        // per lane (component i is in lane i % S::LANES; one lane for a single system).
        const MAX_LANES: usize = 8;
        let lanes = S::LANES;
        assert!((1..=MAX_LANES).contains(&lanes) && N % lanes == 0);
        let mut y_new = [0.0; N];
        let mut sum5 = [0.0; MAX_LANES];
        let mut sum3 = [0.0; MAX_LANES];
        // First element by element (straight-line vector arithmetic over all N), then the
        // per-lane sums in the order of i (component i is in lane i % lanes): the same bits as
        // one pass accumulating `sum[i % lanes]`, which compiles to scalar code.
        let mut e5sq = [0.0; N];
        let mut e3sq = [0.0; N];
        for i in 0..N {
            let bk = B1 * k1[i]
                + B6 * k6[i]
                + B7 * k7[i]
                + B8 * k8[i]
                + B9 * k9[i]
                + B10 * k10[i]
                + B11 * k11[i]
                + B12 * k12[i];
            y_new[i] = y[i] + h * bk;
            let sc = opts.atol[i] + opts.rtol * y[i].abs().max(y_new[i].abs());
            let e3 = h * (bk - BHH1 * k1[i] - BHH2 * k9[i] - BHH3 * k12[i]) / sc;
            let e5 = h
                * (ER1 * k1[i]
                    + ER6 * k6[i]
                    + ER7 * k7[i]
                    + ER8 * k8[i]
                    + ER9 * k9[i]
                    + ER10 * k10[i]
                    + ER11 * k11[i]
                    + ER12 * k12[i])
                / sc;
            e5sq[i] = e5 * e5;
            e3sq[i] = e3 * e3;
        }
        for q in 0..N / lanes {
            for l in 0..lanes {
                sum5[l] += e5sq[q * lanes + l];
                sum3[l] += e3sq[q * lanes + l];
            }
        }
        // Hairer: err = |h|·Σ5 / sqrt(N·(Σ5 + 0.01·Σ3)) with the sums over the stage combinations
        // without h. With the h-scaled RMS norms e5² = h²Σ5/N, e3² = h²Σ3/N this is exactly
        // e5² / sqrt(e5² + 0.01·e3²): the factors of h and N cancel. Per lane (N / LANES
        // components each), then the largest over the lanes.
        // Hairer sets deno = 1 when it is 0; then the error is 0 as well.
        // A non-finite trial state is reported as a non-finite error, whatever the sums say.
        let per_lane = (N / lanes) as f64;
        let mut err = 0.0_f64;
        let mut finite = y_new.iter().all(|v| v.is_finite());
        for l in 0..lanes {
            let e5sq = sum5[l] / per_lane;
            let e3sq = sum3[l] / per_lane;
            let deno = e5sq + 0.01 * e3sq;
            finite &= deno.is_finite();
            let e = if deno > 0.0 { e5sq / deno.sqrt() } else { 0.0 };
            err = err.max(e);
        }
        if !finite {
            err = f64::NAN;
        }

        Attempt { y_new, err }
    }

    #[inline(always)]
    fn accept<S: OdeSystem<N>>(
        &mut self,
        sys: &S,
        piece: &S::Piece,
        t_new: f64,
        y_new: &[f64; N],
        n_rhs: &mut u64,
    ) -> [f64; N] {
        *n_rhs += 1;
        sys.rhs(piece, t_new, y_new)
    }

    #[inline(always)]
    fn prepare_dense<S: OdeSystem<N>>(&mut self, sys: &S, piece: &S::Piece, st: &StepData<N>, n_rhs: &mut u64) {
        let (t, h, y) = (st.t0, st.h, &st.y0);
        let k1 = &st.f0;
        let k13 = &st.f1;
        let [k6, k7, k8, k9, k10, k11, k12] = &self.k;
        let mut s = [0.0; N];
        for i in 0..N {
            s[i] = y[i]
                + h * (A141 * k1[i]
                    + A147 * k7[i]
                    + A148 * k8[i]
                    + A149 * k9[i]
                    + A1410 * k10[i]
                    + A1411 * k11[i]
                    + A1412 * k12[i]
                    + A1413 * k13[i]);
        }
        let k14 = sys.rhs(piece, t + C14 * h, &s);
        for i in 0..N {
            s[i] = y[i]
                + h * (A151 * k1[i]
                    + A156 * k6[i]
                    + A157 * k7[i]
                    + A158 * k8[i]
                    + A1511 * k11[i]
                    + A1512 * k12[i]
                    + A1513 * k13[i]
                    + A1514 * k14[i]);
        }
        let k15 = sys.rhs(piece, t + C15 * h, &s);
        for i in 0..N {
            s[i] = y[i]
                + h * (A161 * k1[i]
                    + A166 * k6[i]
                    + A167 * k7[i]
                    + A168 * k8[i]
                    + A169 * k9[i]
                    + A1613 * k13[i]
                    + A1614 * k14[i]
                    + A1615 * k15[i]);
        }
        let k16 = sys.rhs(piece, t + C16 * h, &s);
        *n_rhs += 3;

        let mut r = [[0.0; N]; 4];
        for (j, d) in D.iter().enumerate() {
            for i in 0..N {
                r[j][i] = h
                    * (d[0] * k1[i]
                        + d[1] * k6[i]
                        + d[2] * k7[i]
                        + d[3] * k8[i]
                        + d[4] * k9[i]
                        + d[5] * k10[i]
                        + d[6] * k11[i]
                        + d[7] * k12[i]
                        + d[8] * k13[i]
                        + d[9] * k14[i]
                        + d[10] * k15[i]
                        + d[11] * k16[i]);
            }
        }
        self.r = r;
    }

    #[inline(always)]
    fn error_power(err: f64) -> f64 {
        // err^(1/8) exactly (β = 0), three square roots instead of a `powf`.
        err.sqrt().sqrt().sqrt()
    }

    /// Safeguarded Newton on the degree-7 polynomials of the continuous output in θ, each
    /// component's value and slope evaluated together in the nested form of `CONTD8` (the
    /// values are those of [`Method::dense_component`], bit for bit): from the secant guess,
    /// quadratic convergence in ~3 evaluations where Illinois took ~8; a step leaving the
    /// bracket bisects it instead. Stops when the correction is below 1e-13 of the step (the
    /// Illinois tolerance was 1e-11).
    #[inline(always)]
    fn dense_root<const K: usize, G: Fn(f64, &[f64; K], &[f64; K]) -> (f64, f64)>(
        &self,
        st: &StepData<N>,
        comps: [usize; K],
        g: G,
        g0: f64,
        g1: f64,
    ) -> f64 {
        let h = st.h;
        // Per component: y0, ydiff, bspl, r4..r8.
        let coef: [[f64; 8]; K] = std::array::from_fn(|k| {
            let i = comps[k];
            let y0 = st.y0[i];
            let ydiff = st.y1[i] - y0;
            let bspl = h * st.f0[i] - ydiff;
            let r4 = ydiff - h * st.f1[i] - bspl;
            [y0, ydiff, bspl, r4, self.r[0][i], self.r[1][i], self.r[2][i], self.r[3][i]]
        });
        // p(θ) = y0 + θ(ydiff + θ'(bspl + θ(r4 + θ'(r5 + θ(r6 + θ'(r7 + θ r8)))))), θ' = 1 − θ;
        // inside out, each level q ← c + m·q with m = θ or θ' (dm/dθ = ±1).
        let eval = |s: f64| {
            let s1 = 1.0 - s;
            let mut val = [0.0; K];
            let mut der = [0.0; K];
            for k in 0..K {
                let [y0, ydiff, bspl, r4, r5, r6, r7, r8] = coef[k];
                let (q, dq) = (r7 + s * r8, r8);
                let (q, dq) = (r6 + s1 * q, s1 * dq - q);
                let (q, dq) = (r5 + s * q, q + s * dq);
                let (q, dq) = (r4 + s1 * q, s1 * dq - q);
                let (q, dq) = (bspl + s * q, q + s * dq);
                let (q, dq) = (ydiff + s1 * q, s1 * dq - q);
                val[k] = y0 + s * q;
                der[k] = q + s * dq;
            }
            g(st.t0 + s * h, &val, &der)
        };
        let s = events::newton_in_step(g0, g1, eval);
        (st.t0 + s * h).clamp(st.t0, st.t1)
    }

    #[inline(always)]
    fn dense_component(&self, st: &StepData<N>, theta: f64, i: usize) -> f64 {
        let (s, s1, h) = (theta, 1.0 - theta, st.h);
        let [r5, r6, r7, r8] = &self.r;
        let ydiff = st.y1[i] - st.y0[i];
        let bspl = h * st.f0[i] - ydiff;
        let r4 = ydiff - h * st.f1[i] - bspl;
        st.y0[i] + s * (ydiff + s1 * (bspl + s * (r4 + s1 * (r5[i] + s * (r6[i] + s1 * (r7[i] + s * r8[i]))))))
    }

    #[inline(always)]
    fn dense(&self, st: &StepData<N>, theta: f64) -> [f64; N] {
        let s = theta;
        let s1 = 1.0 - theta;
        let h = st.h;
        let [r5, r6, r7, r8] = &self.r;
        let mut out = [0.0; N];
        for i in 0..N {
            let ydiff = st.y1[i] - st.y0[i];
            let bspl = h * st.f0[i] - ydiff;
            let r4 = ydiff - h * st.f1[i] - bspl;
            out[i] =
                st.y0[i] + s * (ydiff + s1 * (bspl + s * (r4 + s1 * (r5[i] + s * (r6[i] + s1 * (r7[i] + s * r8[i]))))));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Facts every correct tableau satisfies, independent of the implementation: each stage's row
    /// sums to its node (so that t-dependence is integrated consistently), the weights are exact
    /// on polynomials t^k up to degree 7 (quadrature order 8), and both error estimates vanish on
    /// y' = 1 (their weights sum to 0).
    #[test]
    fn tableau_consistency() {
        let rows: [(f64, f64); 15] = [
            (C2, A21),
            (C3, A31 + A32),
            (C4, A41 + A43),
            (C5, A51 + A53 + A54),
            (C6, A61 + A64 + A65),
            (C7, A71 + A74 + A75 + A76),
            (C8, A81 + A84 + A85 + A86 + A87),
            (C9, A91 + A94 + A95 + A96 + A97 + A98),
            (C10, A101 + A104 + A105 + A106 + A107 + A108 + A109),
            (C11, A111 + A114 + A115 + A116 + A117 + A118 + A119 + A1110),
            (1.0, A121 + A124 + A125 + A126 + A127 + A128 + A129 + A1210 + A1211),
            (C14, A141 + A147 + A148 + A149 + A1410 + A1411 + A1412 + A1413),
            (C15, A151 + A156 + A157 + A158 + A1511 + A1512 + A1513 + A1514),
            (C16, A161 + A166 + A167 + A168 + A169 + A1613 + A1614 + A1615),
            (1.0, B1 + B6 + B7 + B8 + B9 + B10 + B11 + B12),
        ];
        for (k, (c, sum)) in rows.iter().enumerate() {
            assert!((c - sum).abs() < 1e-14, "row {k}: node {c} vs row sum {sum}");
        }
        let bc = [(B1, 0.0), (B6, C6), (B7, C7), (B8, C8), (B9, C9), (B10, C10), (B11, C11), (B12, 1.0)];
        for q in 0..8 {
            let s: f64 = bc.iter().map(|(b, c)| b * c.powi(q)).sum();
            assert!((s - 1.0 / (q as f64 + 1.0)).abs() < 1e-13, "b·c^{q} = {s}");
        }
        let er = ER1 + ER6 + ER7 + ER8 + ER9 + ER10 + ER11 + ER12;
        assert!(er.abs() < 1e-14, "5th-order error weights sum to {er}");
        let e3 = 1.0 - BHH1 - BHH2 - BHH3;
        assert!(e3.abs() < 1e-14, "3rd-order error weights sum to {e3}");
    }
}
