//! Step-size control: the first step of a piece (Hairer's `HINIT`, lane-aware) and the scaled
//! RMS error norm. The PI controller itself is in [`super::integrate`].

use super::{OdeSystem, Options};

/// Hairer's `HINIT`: a first step from the size of f and a finite-difference estimate of f'.
/// For a system in lanes, the norms are per lane (component i in lane i % LANES) and the
/// smallest step wins; the probe uses the smallest first guess. With one lane this is HINIT.
#[allow(clippy::too_many_arguments)]
pub(crate) fn initial_step<S: OdeSystem<N>, const N: usize>(
    sys: &S,
    piece: &S::Piece,
    t: f64,
    y: &[f64; N],
    f0: &[f64; N],
    opts: &Options<N>,
    order: i32,
    h_max: f64,
    n_rhs: &mut u64,
) -> f64 {
    const MAX_LANES: usize = 8;
    let lanes = S::LANES;
    assert!((1..=MAX_LANES).contains(&lanes) && N % lanes == 0);
    let mut dnf = [0.0; MAX_LANES];
    let mut dny = [0.0; MAX_LANES];
    let mut sk = [0.0; N];
    for i in 0..N {
        sk[i] = opts.atol[i] + opts.rtol * y[i].abs();
        dnf[i % lanes] += (f0[i] / sk[i]).powi(2);
        dny[i % lanes] += (y[i] / sk[i]).powi(2);
    }
    let mut h = f64::INFINITY;
    for l in 0..lanes {
        let hl = if dnf[l] <= 1e-10 || dny[l] <= 1e-10 { 1e-6 } else { 0.01 * (dny[l] / dnf[l]).sqrt() };
        h = h.min(hl);
    }
    h = h.min(h_max);
    let mut y1 = [0.0; N];
    for i in 0..N {
        y1[i] = y[i] + h * f0[i];
    }
    let f1 = sys.rhs(piece, t + h, &y1);
    *n_rhs += 1;
    let mut der2 = [0.0; MAX_LANES];
    for i in 0..N {
        der2[i % lanes] += ((f1[i] - f0[i]) / sk[i]).powi(2);
    }
    let mut out = f64::INFINITY;
    for l in 0..lanes {
        let der2 = der2[l].sqrt() / h;
        let der12 = der2.max(dnf[l].sqrt());
        let h1 = if der12 <= 1e-15 { (h * 1e-3).max(1e-6) } else { (0.01 / der12).powf(1.0 / order as f64) };
        out = out.min((100.0 * h).min(h1).min(h_max));
    }
    out
}

/// The scaled RMS norm of an error vector.
#[inline(always)]
pub(crate) fn error_norm<const N: usize>(err: &[f64; N], y: &[f64; N], y_new: &[f64; N], opts: &Options<N>) -> f64 {
    let mut s = 0.0;
    for i in 0..N {
        let sc = opts.atol[i] + opts.rtol * y[i].abs().max(y_new[i].abs());
        let e = err[i] / sc;
        s += e * e;
    }
    (s / N as f64).sqrt()
}
