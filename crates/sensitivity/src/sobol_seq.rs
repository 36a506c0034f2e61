//! Scrambled, seeded Sobol' points in the open unit cube, with random access.
//!
//! The generator is the classical Sobol' sequence in Gray-code order (Antonov & Saleev), the
//! order of Joe & Kuo's `sobol.cc`, of `scipy.stats.qmc.Sobol` and so of SALib, built from
//! the Joe–Kuo `new-joe-kuo-6.21201` direction numbers (embedded for dimensions 1–1000, see
//! [`MAX_DIMS`]) with 64-bit direction words. Point `i` is computed directly,
//! `x_i = ⊕_k g_k(i) v_k` over the bits of the Gray code `g(i) = i ⊕ (i >> 1)`, in
//! O(d · log i): nothing is stored per point, and point `i` does not depend on how many points
//! are requested, so every design built on it is **prefix-stable** (the first `N` points of a
//! `2N` design are the `N` design).
//!
//! Scrambling is Matoušek's random linear matrix scramble plus a random digital shift (LMS +
//! shift, the default of `scipy.stats.qmc.Sobol(scramble=True)` used by SALib): per dimension a
//! random unit lower-triangular 64 × 64 binary matrix `L` and a random 64-bit shift `e`, so
//! `x' = L x ⊕ e`. It keeps the (t, m, s)-net property of every power-of-two prefix, removes the
//! sequence's point at the origin, and makes estimates unbiased over seeds. The matrices and
//! shifts come from a SplitMix64 stream per (seed, dimension), so a seed fixes the sequence.
//!
//! Conversion to `f64`: the top 52 bits `k` of the scrambled word map to `(k + ½)·2⁻⁵²`, the
//! midpoint of a cell of width 2⁻⁵². Every coordinate therefore lies in the *open* interval
//! `[2⁻⁵³, 1 − 2⁻⁵³]` ⊂ (0, 1), exactly representable, so inverse CDFs of unbounded
//! distributions never see 0 or 1.

use std::sync::OnceLock;

use super::rng::stream;
use super::SensitivityError;

/// Highest dimension for which direction numbers are embedded (Joe–Kuo, d = 1..=1000).
pub const MAX_DIMS: usize = 1000;

/// Bits per direction word.
const BITS: usize = 64;

const TAG_SCRAMBLE: u64 = 0x5C4A_3B1E_0000_0001;

static JOE_KUO: &str = include_str!("joe_kuo_6_1000.txt");

/// One line of the Joe–Kuo file: degree `s`, polynomial coefficients `a`, initial `m_1..m_s`.
struct Primitive {
    s: usize,
    a: u64,
    m: Vec<u64>,
}

fn table() -> &'static [Primitive] {
    static TABLE: OnceLock<Vec<Primitive>> = OnceLock::new();
    TABLE.get_or_init(|| {
        JOE_KUO
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
            .map(|l| {
                let v: Vec<u64> =
                    l.split_whitespace().map(|t| t.parse().expect("Joe–Kuo table")).collect();
                let s = v[1] as usize;
                assert_eq!(v.len(), 3 + s, "Joe–Kuo line {l}");
                Primitive { s, a: v[2], m: v[3..].to_vec() }
            })
            .collect()
    })
}

/// The 64 direction words of dimension `dim` (0-based; 0 is van der Corput), MSB = 2⁻¹.
fn directions(dim: usize) -> [u64; BITS] {
    let mut v = [0u64; BITS];
    if dim == 0 {
        for (k, vk) in v.iter_mut().enumerate() {
            *vk = 1u64 << (BITS - 1 - k);
        }
        return v;
    }
    let p = &table()[dim - 1];
    let s = p.s;
    for k in 0..s.min(BITS) {
        v[k] = p.m[k] << (BITS - 1 - k);
    }
    for k in s..BITS {
        // Joe & Kuo's recurrence: v_k = v_{k-s} ⊕ (v_{k-s} >> s) ⊕ ⊕_{j=1}^{s-1} a_j v_{k-j}.
        let mut x = v[k - s] ^ (v[k - s] >> s);
        for j in 1..s {
            if (p.a >> (s - 1 - j)) & 1 == 1 {
                x ^= v[k - j];
            }
        }
        v[k] = x;
    }
    v
}

/// Parity of the set bits of `x`.
#[inline]
fn parity(x: u64) -> u64 {
    (x.count_ones() & 1) as u64
}

/// A Sobol' sequence of fixed dimension, optionally LMS + shift scrambled.
///
/// ```
/// use hydrosweep_sensitivity::SobolSequence;
/// let seq = SobolSequence::new(4, 7).unwrap();
/// let mut x = [0.0; 4];
/// seq.point(3, &mut x);
/// assert!(x.iter().all(|&u| u > 0.0 && u < 1.0));
/// ```
#[derive(Debug, Clone)]
pub struct SobolSequence {
    dims: usize,
    /// `dirs[d][k]`: scrambled direction word k of dimension d.
    dirs: Vec<[u64; BITS]>,
    /// Digital shift per dimension (0 when unscrambled).
    shift: Vec<u64>,
    scrambled: bool,
}

impl SobolSequence {
    /// A scrambled sequence of `dims` dimensions for `seed`.
    pub fn new(dims: usize, seed: u64) -> Result<Self, SensitivityError> {
        Self::build(dims, Some(seed))
    }

    /// The plain (unscrambled) sequence; its point 0 is the origin, mapped to 2⁻⁵³.
    pub fn unscrambled(dims: usize) -> Result<Self, SensitivityError> {
        Self::build(dims, None)
    }

    fn build(dims: usize, seed: Option<u64>) -> Result<Self, SensitivityError> {
        if dims == 0 || dims > MAX_DIMS {
            return Err(SensitivityError::TooManyDimensions { dims, max: MAX_DIMS });
        }
        let mut dirs = Vec::with_capacity(dims);
        let mut shift = Vec::with_capacity(dims);
        for d in 0..dims {
            let v = directions(d);
            match seed {
                None => {
                    dirs.push(v);
                    shift.push(0);
                }
                Some(seed) => {
                    let mut rng = stream(seed, TAG_SCRAMBLE, d as u64);
                    // Row r of L (r = 0 is the most significant output bit): the diagonal bit
                    // plus random bits in the more significant columns.
                    let mut rows = [0u64; BITS];
                    for (r, row) in rows.iter_mut().enumerate() {
                        let diag = 1u64 << (BITS - 1 - r);
                        let above = if r == 0 { 0 } else { !((1u64 << (BITS - r)) - 1) };
                        *row = diag | (rng.next_u64() & above);
                    }
                    let mut sv = [0u64; BITS];
                    for (k, svk) in sv.iter_mut().enumerate() {
                        let x = v[k];
                        let mut y = 0u64;
                        for (r, row) in rows.iter().enumerate() {
                            y |= parity(row & x) << (BITS - 1 - r);
                        }
                        *svk = y;
                    }
                    dirs.push(sv);
                    shift.push(rng.next_u64());
                }
            }
        }
        Ok(SobolSequence { dims, dirs, shift, scrambled: seed.is_some() })
    }

    /// Number of dimensions.
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Whether the sequence is scrambled.
    pub fn is_scrambled(&self) -> bool {
        self.scrambled
    }

    /// The 64-bit words of point `i` (binary fractions, MSB = ½) into `out[..dims]`.
    pub fn point_bits(&self, i: u64, out: &mut [u64]) {
        let g = i ^ (i >> 1);
        for (d, o) in out[..self.dims].iter_mut().enumerate() {
            let v = &self.dirs[d];
            let mut x = self.shift[d];
            let mut bits = g;
            while bits != 0 {
                let k = bits.trailing_zeros() as usize;
                x ^= v[k];
                bits &= bits - 1;
            }
            *o = x;
        }
    }

    /// Point `i` in the open unit cube into `out[..dims]` (see the module docs for the mapping).
    pub fn point(&self, i: u64, out: &mut [f64]) {
        let g = i ^ (i >> 1);
        for (d, o) in out[..self.dims].iter_mut().enumerate() {
            let v = &self.dirs[d];
            let mut x = self.shift[d];
            let mut bits = g;
            while bits != 0 {
                let k = bits.trailing_zeros() as usize;
                x ^= v[k];
                bits &= bits - 1;
            }
            *o = to_open_unit(x);
        }
    }
}

/// `(top 52 bits + ½)·2⁻⁵²`: strictly inside (0, 1).
#[inline]
pub(crate) fn to_open_unit(x: u64) -> f64 {
    ((x >> 12) as f64 + 0.5) * (1.0 / (1u64 << 52) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_covers_max_dims() {
        assert_eq!(table().len() + 1, MAX_DIMS);
        assert!(SobolSequence::new(MAX_DIMS + 1, 0).is_err());
        assert!(SobolSequence::new(0, 0).is_err());
    }

    #[test]
    fn unscrambled_matches_reference() {
        // scipy.stats.qmc.Sobol(d=3, scramble=False).random(8) (Joe–Kuo 6.21201, Gray order).
        let want = [
            [0.0, 0.0, 0.0],
            [0.5, 0.5, 0.5],
            [0.75, 0.25, 0.25],
            [0.25, 0.75, 0.75],
            [0.375, 0.375, 0.625],
            [0.875, 0.875, 0.125],
            [0.625, 0.125, 0.875],
            [0.125, 0.625, 0.375],
        ];
        let s = SobolSequence::unscrambled(3).unwrap();
        let mut x = [0.0; 3];
        for (i, w) in want.iter().enumerate() {
            s.point(i as u64, &mut x);
            for d in 0..3 {
                assert!((x[d] - w[d]).abs() < 1e-15, "i={i} d={d}: {} vs {}", x[d], w[d]);
            }
        }
    }

    #[test]
    fn scrambled_prefixes_are_stratified() {
        // Every power-of-two prefix of a (t,m,s)-net sequence has one point per dyadic
        // interval of width 2^-m in every 1-D projection; LMS + shift keeps that.
        let dims = 64;
        let s = SobolSequence::new(dims, 42).unwrap();
        for m in [1u32, 4, 10] {
            let n = 1u64 << m;
            let mut seen = vec![vec![false; n as usize]; dims];
            let mut x = vec![0u64; dims];
            for i in 0..n {
                s.point_bits(i, &mut x);
                for d in 0..dims {
                    let cell = (x[d] >> (64 - m)) as usize;
                    assert!(!seen[d][cell], "m={m} d={d} cell {cell} twice");
                    seen[d][cell] = true;
                }
            }
        }
    }
}
