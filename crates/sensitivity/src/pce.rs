//! Sobol' indices from a sparse polynomial chaos expansion (PCE).
//!
//! The output is approximated by y(ξ) ≈ Σ_α c_α Ψ_α(ξ), Ψ_α(ξ) = Π_i ψ_{α_i}(ξ_i), with
//! polynomials orthonormal for each factor's distribution ([`Germ`]): orthonormal Legendre
//! polynomials of ξ = 2u − 1 (u the factor's probability level F(x)), which is the exact germ
//! of a uniform factor and an isoprobabilistic transform for any other, and orthonormal
//! (probabilists') Hermite polynomials of ξ = Φ⁻¹(u) for an untruncated normal factor. With an
//! orthonormal basis the variance is Σ_{α≠0} c_α², and
//!
//! ```text
//! S1_i = Σ_{α: only α_i > 0} c_α² / V,   ST_i = Σ_{α: α_i > 0} c_α² / V,
//! S2_ij = Σ_{α: exactly α_i, α_j > 0} c_α² / V.
//! ```
//!
//! **Fit** (after Blatman & Sudret 2011 and OpenTURNS' `LeastSquaresMetaModelSelection`): for
//! each total degree p = 1, 2, … (candidates: the multi-indices of q-norm ≤ p) an orthogonal
//! matching pursuit path (the constant first, then at each step the candidate most correlated
//! with the residual, the active set refit by least squares through an incremental QR) gives
//! nested active sets; each is scored by the **corrected leave-one-out error**
//!
//! ```text
//! ε_LOO = T(k, n) · (1/n) Σ_i (r_i / (1 − h_i))² / Var(y),   T = n/(n − k) · (1 + tr((ΨᵀΨ)⁻¹)),
//! ```
//!
//! (r the residuals, h the leverages, k the active terms), and the (degree, active set) with the
//! smallest ε_LOO wins. The degree loop stops after two degrees without improvement, once
//! ε_LOO ≤ `loo_target` (1e-8), at `max_degree` (20), or when even the q = 0.5 candidate
//! matrix (points × candidates) would exceed `max_cells` (4·10⁶, 32 MB); a degree whose total-degree
//! set is too large uses the hyperbolic set of q = 0.75 or 0.5 (fewer interactions). The
//! coefficients of the winner are the least-squares solution on its active set (faer's QR).
//!
//! **Where it fails:** PCE is a smooth global surrogate. For non-smooth outputs (kinks, jumps,
//! thresholds: e.g. an amplitude that switches between regimes) the expansion converges
//! slowly, ε_LOO stays large and the indices are biased; ε_LOO is the warning sign (the caller
//! warns above [`WARN_LOO`]). A discrete (`choice`) factor makes the output a step function of
//! its probability level: the same caveat applies.

use rayon::prelude::*;
use serde::Serialize;

use super::SensitivityError;

/// Relative LOO error above which the indices should not be trusted without a check.
pub const WARN_LOO: f64 = 1e-2;

/// The family of orthonormal polynomials of one factor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Germ {
    /// Legendre, orthonormal for the uniform law on [−1, 1]; ξ = 2u − 1.
    Legendre,
    /// Probabilists' Hermite, orthonormal for the standard normal; ξ = Φ⁻¹(u).
    Hermite,
}

impl Germ {
    /// ψ_0(x) … ψ_p(x) into `out[..=p]`.
    pub fn values(self, x: f64, out: &mut [f64]) {
        let p = out.len() - 1;
        out[0] = 1.0;
        if p == 0 {
            return;
        }
        match self {
            Germ::Legendre => {
                // (k+1) P_{k+1} = (2k+1) x P_k − k P_{k−1}; ψ_k = √(2k+1) P_k.
                let (mut pm, mut pk) = (1.0, x);
                out[1] = 3f64.sqrt() * x;
                for k in 1..p {
                    let kf = k as f64;
                    let next = ((2.0 * kf + 1.0) * x * pk - kf * pm) / (kf + 1.0);
                    pm = pk;
                    pk = next;
                    out[k + 1] = (2.0 * kf + 3.0).sqrt() * pk;
                }
            }
            Germ::Hermite => {
                // ψ_{k+1} = (x ψ_k − √k ψ_{k−1}) / √(k+1).
                out[1] = x;
                for k in 1..p {
                    let kf = k as f64;
                    out[k + 1] = (x * out[k] - kf.sqrt() * out[k - 1]) / (kf + 1.0).sqrt();
                }
            }
        }
    }
}

/// Fit options.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PceOptions {
    /// The largest total degree tried.
    pub max_degree: usize,
    /// The q-norm of the candidate set (1: total degree; < 1: hyperbolic, fewer interactions).
    pub q_norm: f64,
    /// Largest candidate matrix (points × candidates) built; higher degrees are not tried.
    pub max_cells: usize,
    /// The degree loop stops once ε_LOO is at most this (the indices are then exact to about
    /// 2√ε_LOO).
    pub loo_target: f64,
}

impl Default for PceOptions {
    fn default() -> Self {
        PceOptions { max_degree: 20, q_norm: 1.0, max_cells: 4_000_000, loo_target: 1e-8 }
    }
}

/// One kept term.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PceTerm {
    /// Degree per factor.
    pub alpha: Vec<u32>,
    /// Coefficient (in output units).
    pub coef: f64,
}

/// A fitted expansion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PceFit {
    /// The chosen total degree.
    pub degree: usize,
    /// The q-norm of the candidates at the chosen degree.
    pub q_norm: f64,
    /// Candidates at the chosen degree.
    pub candidates: usize,
    /// The kept terms (constant first).
    pub terms: Vec<PceTerm>,
    /// Corrected relative leave-one-out error of the kept terms.
    pub loo_error: f64,
    /// (degree, best ε_LOO at that degree) for every degree tried.
    pub tried: Vec<(usize, f64)>,
    /// Points used (finite output and inputs).
    pub n_used: usize,
    /// Points given.
    pub n: usize,
    /// The germs, per factor.
    pub germs: Vec<Germ>,
}

/// Sobol' indices of an expansion.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PceIndices {
    /// First order, per factor.
    pub s1: Vec<f64>,
    /// Total, per factor.
    pub st: Vec<f64>,
    /// Second order (pure interaction) per pair i < j.
    pub s2: Vec<(usize, usize, f64)>,
    /// The expansion's mean c_0.
    pub mean: f64,
    /// The expansion's variance Σ_{α≠0} c_α².
    pub variance: f64,
}

impl PceFit {
    /// The indices from the coefficients.
    pub fn indices(&self) -> PceIndices {
        let d = self.germs.len();
        let mut mean = 0.0;
        let mut v = 0.0;
        let mut s1 = vec![0.0; d];
        let mut st = vec![0.0; d];
        let mut s2 = vec![vec![0.0; d]; d];
        for t in &self.terms {
            let support: Vec<usize> = (0..d).filter(|&i| t.alpha[i] > 0).collect();
            let c2 = t.coef * t.coef;
            match support.len() {
                0 => {
                    mean = t.coef;
                    continue;
                }
                1 => s1[support[0]] += c2,
                2 => s2[support[0]][support[1]] += c2,
                _ => {}
            }
            v += c2;
            for &i in &support {
                st[i] += c2;
            }
        }
        let norm = |x: f64| if v > 0.0 { x / v } else { 0.0 };
        let mut pairs = Vec::new();
        for i in 0..d {
            for j in i + 1..d {
                pairs.push((i, j, norm(s2[i][j])));
            }
        }
        PceIndices { s1: s1.into_iter().map(norm).collect(), st: st.into_iter().map(norm).collect(), s2: pairs, mean, variance: v }
    }

    /// The expansion at germ coordinates `xi` (one per factor).
    pub fn predict(&self, xi: &[f64]) -> f64 {
        let p = self.terms.iter().flat_map(|t| t.alpha.iter()).copied().max().unwrap_or(0) as usize;
        let vals: Vec<Vec<f64>> = self
            .germs
            .iter()
            .zip(xi)
            .map(|(g, &x)| {
                let mut o = vec![0.0; p + 1];
                g.values(x, &mut o);
                o
            })
            .collect();
        self.terms.iter().map(|t| t.coef * t.alpha.iter().enumerate().map(|(i, &a)| vals[i][a as usize]).product::<f64>()).sum()
    }
}

/// The germ coordinate of probability level `u` in (0, 1).
pub fn germ_coordinate(germ: Germ, u: f64) -> f64 {
    match germ {
        Germ::Legendre => 2.0 * u - 1.0,
        Germ::Hermite => super::dist::norm_ppf(u),
    }
}

/// Multi-indices of `d` factors with total degree ≤ p and q-norm ≤ p, the constant first, by
/// total degree then lexicographically.
pub fn multi_indices(d: usize, p: usize, q: f64) -> Vec<Vec<u32>> {
    fn rec(d: usize, i: usize, left: usize, cur: &mut Vec<u32>, out: &mut Vec<Vec<u32>>) {
        if i == d {
            out.push(cur.clone());
            return;
        }
        for a in 0..=left {
            cur.push(a as u32);
            rec(d, i + 1, left - a, cur, out);
            cur.pop();
        }
    }
    let mut all = Vec::new();
    rec(d, 0, p, &mut Vec::with_capacity(d), &mut all);
    let qn = |a: &Vec<u32>| a.iter().map(|&x| (x as f64).powf(q)).sum::<f64>().powf(1.0 / q);
    let mut out: Vec<Vec<u32>> = all.into_iter().filter(|a| q >= 1.0 || qn(a) <= p as f64 + 1e-9).collect();
    out.sort_by(|a, b| a.iter().sum::<u32>().cmp(&b.iter().sum::<u32>()).then_with(|| b.cmp(a)));
    out
}

/// x · y with eight partial sums (vectorises; the order is fixed, so results do not depend on threads).
fn dot(x: &[f64], y: &[f64]) -> f64 {
    let mut acc = [0.0f64; 8];
    let (xc, yc) = (x.chunks_exact(8), y.chunks_exact(8));
    let tail: f64 = xc.remainder().iter().zip(yc.remainder()).map(|(a, b)| a * b).sum();
    for (a, b) in xc.zip(yc) {
        for k in 0..8 {
            acc[k] += a[k] * b[k];
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// The OMP path on the columns `psi` (column-major, n rows): the selected columns in order and
/// the corrected relative LOO error after each selection.
fn omp_path(psi: &[f64], n: usize, y: &[f64], var_y: f64, cancel: &(dyn Fn() -> bool + Sync)) -> (Vec<usize>, Vec<f64>) {
    let ncols = psi.len() / n;
    let col = |j: usize| &psi[j * n..(j + 1) * n];
    let norms: Vec<f64> = (0..ncols).map(|j| dot(col(j), col(j)).sqrt()).collect();
    let mut excluded = vec![false; ncols];
    let mut q: Vec<Vec<f64>> = Vec::new();
    let mut rinv: Vec<Vec<f64>> = Vec::new(); // columns of R⁻¹ (upper triangular)
    let mut fro2 = 0.0;
    let mut h = vec![0.0; n];
    let mut r: Vec<f64> = y.to_vec();
    let mut order = Vec::new();
    let mut loo = Vec::new();
    let (mut best, mut k_best) = (f64::INFINITY, 0usize);
    let parallel = n * ncols > 200_000;
    loop {
        let k = order.len();
        if k + 2 >= n || k >= ncols || cancel() {
            break;
        }
        if k > k_best + 16.max(k_best / 2) {
            break;
        }
        // The candidate most correlated with the residual (the constant first).
        let j = if k == 0 {
            0
        } else {
            let score = |j: usize| -> f64 {
                if excluded[j] || norms[j] == 0.0 {
                    return -1.0;
                }
                (dot(col(j), &r) / norms[j]).abs()
            };
            let scores: Vec<f64> = if parallel { (0..ncols).into_par_iter().map(score).collect() } else { (0..ncols).map(score).collect() };
            let mut bj = usize::MAX;
            let mut bs = -1.0;
            for (j, &s) in scores.iter().enumerate() {
                if s > bs {
                    bs = s;
                    bj = j;
                }
            }
            if bj == usize::MAX || bs <= 0.0 {
                break;
            }
            bj
        };
        excluded[j] = true;
        // Orthogonalise against the active set (classical Gram–Schmidt, twice).
        let mut v = col(j).to_vec();
        let mut rc = vec![0.0; k];
        for _ in 0..2 {
            for (l, ql) in q.iter().enumerate() {
                let c = dot(ql, &v);
                rc[l] += c;
                for (vi, qi) in v.iter_mut().zip(ql) {
                    *vi -= c * qi;
                }
            }
        }
        let rho = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(rho > 1e-10 * norms[j]) {
            continue; // linearly dependent on the active set at these points
        }
        for vi in v.iter_mut() {
            *vi /= rho;
        }
        // R⁻¹'s new column: (−R⁻¹ rc / ρ, 1/ρ).
        let mut c = vec![0.0; k + 1];
        for (l, col_l) in rinv.iter().enumerate() {
            for (i, &x) in col_l.iter().enumerate() {
                c[i] -= x * rc[l] / rho;
            }
        }
        c[k] = 1.0 / rho;
        fro2 += c.iter().map(|x| x * x).sum::<f64>();
        rinv.push(c);
        let beta = dot(&v, y);
        for i in 0..n {
            h[i] += v[i] * v[i];
            r[i] -= beta * v[i];
        }
        q.push(v);
        order.push(j);
        let kk = order.len();
        let e = if h.iter().any(|&hi| hi >= 1.0 - 1e-12) {
            f64::INFINITY
        } else {
            let press = r.iter().zip(&h).map(|(ri, hi)| (ri / (1.0 - hi)).powi(2)).sum::<f64>() / n as f64;
            let t = n as f64 / (n - kk) as f64 * (1.0 + fro2);
            t * press / var_y
        };
        loo.push(e);
        if e < best {
            best = e;
            k_best = kk;
        }
        if !e.is_finite() && kk > 1 {
            break;
        }
    }
    (order, loo)
}

/// Fit a sparse PCE to `y` at germ coordinates `xi` (row-major, `y.len()` rows of `germs.len()`
/// columns). Rows with a non-finite output or coordinate are left out.
pub fn fit_pce(output: &str, xi: &[f64], germs: &[Germ], y: &[f64], opts: &PceOptions) -> Result<PceFit, SensitivityError> {
    fit_pce_cancellable(output, xi, germs, y, opts, &|| false)
}

/// [`fit_pce`], asking `cancel` between the steps of the fit (every selection of the OMP path,
/// every degree): once it says true the fit stops and returns [`SensitivityError::Cancelled`].
pub fn fit_pce_cancellable(output: &str, xi: &[f64], germs: &[Germ], y: &[f64], opts: &PceOptions, cancel: &(dyn Fn() -> bool + Sync)) -> Result<PceFit, SensitivityError> {
    let d = germs.len();
    if d == 0 || xi.len() != y.len() * d {
        return Err(SensitivityError::LengthMismatch { output: output.to_string(), got: xi.len(), expected: format!("{} (points × factors)", y.len() * d) });
    }
    if !(opts.q_norm > 0.0 && opts.q_norm <= 1.0) || opts.max_degree == 0 {
        return Err(SensitivityError::InvalidOption { name: "pce", reason: format!("q_norm {} must be in (0, 1] and max_degree ≥ 1", opts.q_norm) });
    }
    let keep: Vec<usize> = (0..y.len()).filter(|&i| y[i].is_finite() && xi[i * d..(i + 1) * d].iter().all(|v| v.is_finite())).collect();
    let n = keep.len();
    if n < 4 {
        return Err(SensitivityError::NoValidSamples { output: output.to_string(), n: y.len() });
    }
    let yk: Vec<f64> = keep.iter().map(|&i| y[i]).collect();
    let mean = yk.iter().sum::<f64>() / n as f64;
    let var_y = yk.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
    let pmax = opts.max_degree;
    // ψ_k(ξ_i) per factor: vals[j][k * n + i].
    let vals: Vec<Vec<f64>> = (0..d)
        .map(|j| {
            let mut t = vec![0.0; (pmax + 1) * n];
            let mut o = vec![0.0; pmax + 1];
            for (i, &row) in keep.iter().enumerate() {
                germs[j].values(xi[row * d + j], &mut o);
                for k in 0..=pmax {
                    t[k * n + i] = o[k];
                }
            }
            t
        })
        .collect();
    let columns = |alphas: &[Vec<u32>]| -> Vec<f64> {
        let mut psi = vec![1.0; alphas.len() * n];
        psi.par_chunks_mut(n).zip(alphas.par_iter()).for_each(|(c, a)| {
            for (j, &aj) in a.iter().enumerate() {
                if aj > 0 {
                    let v = &vals[j][aj as usize * n..(aj as usize + 1) * n];
                    for (ci, vi) in c.iter_mut().zip(v) {
                        *ci *= vi;
                    }
                }
            }
        });
        psi
    };
    // Constant, or varying only at rounding level (crate::ROUNDING_SD): the constant term alone.
    let constant = crate::is_constant(var_y.sqrt(), mean);
    let mut tried = Vec::new();
    let mut best: Option<(f64, usize, Vec<Vec<u32>>, usize, f64)> = None; // (loo, degree, active alphas, candidates, q)
    let mut worse = 0;
    for p in 1..=pmax {
        if constant {
            break;
        }
        if cancel() {
            return Err(SensitivityError::Cancelled { output: output.to_string() });
        }
        // The largest q-norm (opts.q_norm, then 0.75, 0.5) whose candidates fit in max_cells:
        // with many factors the higher degrees keep their univariate terms and lose interactions.
        let Some((q, alphas)) = [opts.q_norm, 0.75, 0.5]
            .into_iter()
            .filter(|&q| q <= opts.q_norm)
            .map(|q| (q, multi_indices(d, p, q)))
            .find(|(_, a)| a.len() * n <= opts.max_cells || p == 1)
        else {
            break;
        };
        let psi = columns(&alphas);
        let (order, loo) = omp_path(&psi, n, &yk, var_y, cancel);
        if cancel() {
            return Err(SensitivityError::Cancelled { output: output.to_string() });
        }
        let Some((kb, &e)) = loo.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) else { break };
        tried.push((p, e));
        if best.as_ref().is_none_or(|b| e < b.0) {
            let active: Vec<Vec<u32>> = order[..=kb].iter().map(|&j| alphas[j].clone()).collect();
            best = Some((e, p, active, alphas.len(), q));
            worse = 0;
            if e <= opts.loo_target {
                break;
            }
        } else {
            worse += 1;
            if worse >= 2 {
                break;
            }
        }
    }
    let (loo_error, degree, active, candidates, q_norm) = match best {
        Some(b) => b,
        None => (0.0, 0, vec![vec![0; d]], 1, opts.q_norm),
    };
    // Least squares on the active set (faer QR).
    use faer::linalg::solvers::SolveLstsq;
    let psi = columns(&active);
    let k = active.len();
    let a = faer::Mat::<f64>::from_fn(n, k, |i, j| psi[j * n + i]);
    let b = faer::Mat::<f64>::from_fn(n, 1, |i, _| yk[i]);
    let x = a.qr().solve_lstsq(b.as_ref());
    let terms: Vec<PceTerm> = active.into_iter().enumerate().map(|(j, alpha)| PceTerm { alpha, coef: x[(j, 0)] }).collect();
    if terms.iter().any(|t| !t.coef.is_finite()) {
        return Err(SensitivityError::InvalidDesign { reason: format!("output `{output}`: the PCE least-squares solution is not finite") });
    }
    Ok(PceFit { degree, q_norm, candidates, terms, loo_error, tried, n_used: n, n: y.len(), germs: germs.to_vec() })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gauss–Legendre-free check of orthonormality: a fine midpoint rule on [−1, 1] (weight ½)
    /// and Monte Carlo-free Gauss–Hermite via a wide trapezoid.
    #[test]
    fn polynomials_are_orthonormal() {
        let m = 200_000;
        let mut gram = [[0.0; 6]; 6];
        let mut o = [0.0; 6];
        for i in 0..m {
            let x = -1.0 + (i as f64 + 0.5) * 2.0 / m as f64;
            Germ::Legendre.values(x, &mut o);
            for a in 0..6 {
                for b in 0..6 {
                    gram[a][b] += o[a] * o[b] / m as f64;
                }
            }
        }
        let mut hg = [[0.0; 6]; 6];
        let (lo, hi, mh) = (-12.0, 12.0, 200_000);
        for i in 0..mh {
            let x = lo + (i as f64 + 0.5) * (hi - lo) / mh as f64;
            let w = (-x * x / 2.0f64).exp() / (2.0 * std::f64::consts::PI).sqrt() * (hi - lo) / mh as f64;
            Germ::Hermite.values(x, &mut o);
            for a in 0..6 {
                for b in 0..6 {
                    hg[a][b] += o[a] * o[b] * w;
                }
            }
        }
        for a in 0..6 {
            for b in 0..6 {
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((gram[a][b] - want).abs() < 1e-6, "Legendre {a},{b}: {}", gram[a][b]);
                assert!((hg[a][b] - want).abs() < 1e-9, "Hermite {a},{b}: {}", hg[a][b]);
            }
        }
    }

    #[test]
    fn multi_index_counts() {
        // Total degree p in d dims: C(p + d, d).
        assert_eq!(multi_indices(3, 10, 1.0).len(), 286);
        assert_eq!(multi_indices(8, 3, 1.0).len(), 165);
        assert!(multi_indices(4, 6, 0.5).len() < multi_indices(4, 6, 1.0).len());
        assert_eq!(multi_indices(2, 2, 1.0)[0], vec![0, 0]);
    }

    /// A polynomial that is inside the candidate set is recovered exactly, with its indices.
    #[test]
    fn exact_polynomial_recovered() {
        // y = 1 + 2 ψ1(x0) + ψ1(x0) ψ2(x1) (Legendre): V = 4 + 1, S1 = [0.8, 0], ST = [1, 0.2].
        let seq = crate::SobolSequence::new(3, 1).unwrap();
        let n = 128;
        let mut xi = Vec::new();
        let mut y = Vec::new();
        let mut u = [0.0; 3];
        let mut o0 = [0.0; 3];
        let mut o1 = [0.0; 3];
        for i in 0..n {
            seq.point(i, &mut u);
            let x: Vec<f64> = u.iter().map(|&v| 2.0 * v - 1.0).collect();
            Germ::Legendre.values(x[0], &mut o0);
            Germ::Legendre.values(x[1], &mut o1);
            y.push(1.0 + 2.0 * o0[1] + o0[1] * o1[2]);
            xi.extend(x);
        }
        let fit = fit_pce("y", &xi, &[Germ::Legendre; 3], &y, &PceOptions::default()).unwrap();
        let s = fit.indices();
        assert!(fit.loo_error < 1e-20, "{fit:?}");
        assert!((s.s1[0] - 0.8).abs() < 1e-12 && s.s1[1].abs() < 1e-12 && s.st[2].abs() < 1e-12, "{s:?}");
        assert!((s.st[1] - 0.2).abs() < 1e-12 && (s.s2[0].2 - 0.2).abs() < 1e-12);
        assert!((s.mean - 1.0).abs() < 1e-12 && (s.variance - 5.0).abs() < 1e-10);
    }
}
