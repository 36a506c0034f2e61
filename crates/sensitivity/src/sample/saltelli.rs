//! Saltelli's design for Sobol' indices: blocks `A, AB_1..AB_D, [BA_1..BA_D], B` per base point
//! on scrambled Sobol' sequences, with independently scrambled replicates and factor groups.

use serde::Serialize;

use super::{out_of_range, Matrix, Row, RowMeta};
use crate::rng::stream;
use crate::sobol_seq::SobolSequence;
use crate::SensitivityError;

/// Block layout of a Saltelli design: D factors, with or without the BA rows, and R
/// independently scrambled replicates.
///
/// Base point `j` owns rows `j·step .. (j+1)·step`, in the order
/// `A_j, AB_j,1 … AB_j,D, [BA_j,1 … BA_j,D], B_j` (SALib's `sobol.sample`), with
/// `step = 2D + 2` (second order) or `D + 2`. Base point `j` belongs to replicate `j mod R`
/// (see [`SobolDesign`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct SaltelliLayout {
    /// Number of factors D.
    pub d: usize,
    /// Whether the BA rows (second-order indices) are present.
    pub second_order: bool,
    /// Independently scrambled replicates R (1: one scrambled sequence).
    pub replicates: usize,
}

impl SaltelliLayout {
    /// The layout of `d` factors with one scrambled sequence (R = 1).
    pub fn single(d: usize, second_order: bool) -> Self {
        SaltelliLayout { d, second_order, replicates: 1 }
    }

    /// The replicate of base point `j`: `j mod R`.
    pub fn replicate(&self, j: usize) -> usize {
        j % self.replicates.max(1)
    }

    /// Rows per base point.
    pub fn step(&self) -> usize {
        if self.second_order {
            2 * self.d + 2
        } else {
            self.d + 2
        }
    }

    /// Offset of A_j within a block.
    pub fn a(&self) -> usize {
        0
    }

    /// Offset of B_j within a block.
    pub fn b(&self) -> usize {
        self.step() - 1
    }

    /// Offset of AB_j,i within a block.
    pub fn ab(&self, i: usize) -> usize {
        1 + i
    }

    /// Offset of BA_j,i within a block (second order only).
    pub fn ba(&self, i: usize) -> usize {
        debug_assert!(self.second_order);
        1 + self.d + i
    }

    /// Matrix and factor of block offset `k`.
    pub fn classify(&self, k: usize) -> (Matrix, Option<usize>) {
        let d = self.d;
        if k == 0 {
            (Matrix::A, None)
        } else if k == self.step() - 1 {
            (Matrix::B, None)
        } else if k <= d {
            (Matrix::AB, Some(k - 1))
        } else {
            (Matrix::BA, Some(k - 1 - d))
        }
    }
}

/// A Saltelli design on scrambled Sobol' sequences of dimension 2D (A = first D columns,
/// B = last D columns of a point), as SALib 1.5+'s `SALib.sample.sobol.sample`.
///
/// **Replicates (randomized QMC).** The N base points are split over R independently
/// scrambled sequences (R a power of two dividing N): base point `j` is point `j div R` of
/// replicate `r = j mod R`. Replicate 0 is scrambled with `seed` itself (so R = 1 is the
/// single-sequence design), replicate r ≥ 1 with a seed mixed from (`seed`, r). Each
/// replicate's N/R points are the first N/R points of its own sequence, a (t, m, 2D)-net,
/// and the replicates are independent, which is what the interval of [`crate::sobol_indices`]
/// is made of.
///
/// Prefix-stable: the sequences do not depend on `n`, so the design with `2n` base points
/// starts with the `n` design, row for row (same `run_id`, same coordinates): the first `n`
/// base points of the `2n` design are the first `n/R` points of every replicate. Growing `n`
/// (same R) keeps every earlier run.
#[derive(Debug, Clone)]
pub struct SobolDesign {
    layout: SaltelliLayout,
    /// Factors D (the layout's `d` is the number of groups G, D without groups).
    dims: usize,
    /// Group of each factor (`None`: every factor its own group).
    groups: Option<Vec<usize>>,
    n: u64,
    seed: u64,
    seqs: Vec<SobolSequence>,
}

const TAG_REPLICATE: u64 = 0x5245_504C_4943_0001;

/// The scrambling seed of replicate `r` of a design seeded `seed` (`seed` itself for r = 0).
pub fn replicate_seed(seed: u64, r: u64) -> u64 {
    if r == 0 {
        seed
    } else {
        stream(seed, TAG_REPLICATE, r).next_u64()
    }
}

impl SobolDesign {
    /// `n` base points (a power of two: every prefix N/2^k is then a (t, m, 2D)-net) for `d`
    /// factors.
    pub fn new(d: usize, n: u64, second_order: bool, seed: u64) -> Result<Self, SensitivityError> {
        Self::with_replicates(d, n, second_order, seed, 1)
    }

    /// `n` base points over `replicates` independently scrambled sequences (R a power of
    /// two, 1 ≤ R ≤ n).
    pub fn with_replicates(d: usize, n: u64, second_order: bool, seed: u64, replicates: u64) -> Result<Self, SensitivityError> {
        if !replicates.is_power_of_two() || replicates > n.max(1) {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("Sobol' replicates = {replicates} must be a power of two no larger than n = {n}"),
            });
        }
        if d == 0 {
            return Err(SensitivityError::InvalidDesign { reason: "no factors".into() });
        }
        if !n.is_power_of_two() {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("Sobol' n = {n} must be a power of two"),
            });
        }
        let seqs = (0..replicates).map(|r| SobolSequence::new(2 * d, replicate_seed(seed, r))).collect::<Result<Vec<_>, _>>()?;
        let layout = SaltelliLayout { d, second_order, replicates: replicates as usize };
        if n.checked_mul(layout.step() as u64).is_none() {
            return Err(SensitivityError::InvalidDesign { reason: format!("n = {n} too large") });
        }
        Ok(SobolDesign { layout, dims: d, groups: None, n, seed, seqs })
    }

    /// The same design with factor groups (SALib's `groups`): `group[i]` is the group of factor
    /// i, the groups numbered 0..G in order of first appearance. An AB_g (BA_g) row takes every
    /// factor of group g from B (A) at once, so a base point has G + 2 (2G + 2) rows and the
    /// indices are per group. The A and B points are those of the ungrouped design.
    pub fn with_groups(self, group: Vec<usize>) -> Result<Self, SensitivityError> {
        if group.len() != self.dims {
            return Err(SensitivityError::InvalidDesign { reason: format!("{} group labels for {} factors", group.len(), self.dims) });
        }
        let g = group.iter().max().map_or(0, |m| m + 1);
        let mut next = 0;
        for &x in &group {
            if x > next {
                return Err(SensitivityError::InvalidDesign { reason: format!("groups must be numbered in order of first appearance, got {group:?}") });
            }
            if x == next {
                next += 1;
            }
        }
        let layout = SaltelliLayout { d: g, ..self.layout };
        if self.n.checked_mul(layout.step() as u64).is_none() {
            return Err(SensitivityError::InvalidDesign { reason: format!("n = {} too large", self.n) });
        }
        Ok(SobolDesign { layout, groups: Some(group), ..self })
    }

    /// The group of each factor, if the design has groups.
    pub fn groups(&self) -> Option<&[usize]> {
        self.groups.as_deref()
    }

    /// Whether factor `i` belongs to index (group, or factor) `k`.
    fn in_index(&self, i: usize, k: usize) -> bool {
        match &self.groups {
            Some(g) => g[i] == k,
            None => i == k,
        }
    }

    /// Independently scrambled replicates R.
    pub fn replicates(&self) -> u64 {
        self.seqs.len() as u64
    }

    /// Unit point of base point `j` (2D coordinates: A then B) into `x`.
    fn point(&self, j: u64, x: &mut [f64]) {
        let r = self.seqs.len() as u64;
        self.seqs[(j % r) as usize].point(j / r, x);
    }

    /// The same design with `n` base points (a larger power of two extends it).
    pub fn with_n(&self, n: u64) -> Result<Self, SensitivityError> {
        if !n.is_power_of_two() || n < self.replicates() {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("Sobol' n = {n} must be a power of two, at least replicates = {}", self.replicates()),
            });
        }
        Ok(SobolDesign { n, ..self.clone() })
    }

    /// The block layout.
    pub fn layout(&self) -> SaltelliLayout {
        self.layout
    }

    /// Number of factors D (the number of indices is `layout().d`, the groups).
    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Number of base points N.
    pub fn n(&self) -> u64 {
        self.n
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Whether the BA rows are present.
    pub fn second_order(&self) -> bool {
        self.layout.second_order
    }

    /// Number of rows, N·(2D+2) or N·(D+2).
    pub fn len(&self) -> u64 {
        self.n * self.layout.step() as u64
    }

    /// Never empty (N ≥ 1, D ≥ 1); for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rows A_j and B_j of base point `j` (each D long).
    pub fn base_point(&self, j: u64) -> (Vec<f64>, Vec<f64>) {
        let d = self.dims;
        let mut x = vec![0.0; 2 * d];
        self.point(j, &mut x);
        let b = x.split_off(d);
        (x, b)
    }

    /// Provenance of row `id`.
    pub fn meta(&self, id: u64) -> Result<RowMeta, SensitivityError> {
        if id >= self.len() {
            return Err(out_of_range(id, self.len()));
        }
        let step = self.layout.step() as u64;
        let (matrix, factor) = self.layout.classify((id % step) as usize);
        Ok(RowMeta { run_id: id, sample: id / step, matrix, factor })
    }

    /// Row `id` into `unit[..D]` (no allocation); returns its provenance.
    pub fn row_into(&self, id: u64, unit: &mut [f64]) -> Result<RowMeta, SensitivityError> {
        let meta = self.meta(id)?;
        let d = self.dims;
        let mut x = [0.0f64; 128];
        let mut heap;
        let ab: &mut [f64] = if 2 * d <= x.len() {
            &mut x[..2 * d]
        } else {
            heap = vec![0.0; 2 * d];
            &mut heap
        };
        self.point(meta.sample, ab);
        let (a, b) = ab.split_at(d);
        let out = &mut unit[..d];
        match (meta.matrix, meta.factor) {
            (Matrix::A, _) => out.copy_from_slice(a),
            (Matrix::B, _) => out.copy_from_slice(b),
            (Matrix::AB, Some(k)) => {
                out.copy_from_slice(a);
                for i in 0..d {
                    if self.in_index(i, k) {
                        out[i] = b[i];
                    }
                }
            }
            (Matrix::BA, Some(k)) => {
                out.copy_from_slice(b);
                for i in 0..d {
                    if self.in_index(i, k) {
                        out[i] = a[i];
                    }
                }
            }
            _ => unreachable!(),
        }
        Ok(meta)
    }

    /// Row `id`.
    pub fn row(&self, id: u64) -> Result<Row, SensitivityError> {
        let mut unit = vec![0.0; self.dims];
        let meta = self.row_into(id, &mut unit)?;
        Ok(Row { meta, unit })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saltelli_layout_matches_salib() {
        let des = SobolDesign::new(3, 4, true, 7).unwrap();
        assert_eq!(des.len(), 4 * 8);
        let labels: Vec<String> = (0..8)
            .map(|k| {
                let m = des.meta(8 + k).unwrap();
                assert_eq!(m.sample, 1);
                format!("{}{}", m.matrix, m.factor.map(|f| f.to_string()).unwrap_or_default())
            })
            .collect();
        assert_eq!(labels, ["A", "AB0", "AB1", "AB2", "BA0", "BA1", "BA2", "B"]);
        let (a, b) = des.base_point(1);
        assert_eq!(des.row(8).unwrap().unit, a);
        assert_eq!(des.row(15).unwrap().unit, b);
        assert_eq!(des.row(10).unwrap().unit, vec![a[0], b[1], a[2]]);
        assert_eq!(des.row(13).unwrap().unit, vec![b[0], a[1], b[2]]);
        assert!(des.row(32).is_err());
        let first = SobolDesign::new(3, 4, false, 7).unwrap();
        assert_eq!(first.len(), 20);
        assert_eq!(first.meta(9).unwrap().matrix, Matrix::B);
        assert!(SobolDesign::new(3, 6, false, 7).is_err());
    }

    #[test]
    fn sobol_design_prefix_stable() {
        let small = SobolDesign::new(5, 64, true, 11).unwrap();
        let big = small.with_n(256).unwrap();
        let fresh = SobolDesign::new(5, 256, true, 11).unwrap();
        for id in 0..small.len() {
            assert_eq!(small.row(id).unwrap(), big.row(id).unwrap());
            assert_eq!(small.row(id).unwrap(), fresh.row(id).unwrap());
        }
        assert_ne!(
            SobolDesign::new(5, 64, true, 12).unwrap().row(0).unwrap(),
            small.row(0).unwrap()
        );
    }

    #[test]
    fn replicates_are_independent_scrambles_and_prefix_stable() {
        let (d, r) = (3usize, 8u64);
        let small = SobolDesign::with_replicates(d, 64, true, 5, r).unwrap();
        let big = small.with_n(256).unwrap();
        let fresh = SobolDesign::with_replicates(d, 256, true, 5, r).unwrap();
        for id in 0..small.len() {
            assert_eq!(small.row(id).unwrap(), big.row(id).unwrap());
            assert_eq!(small.row(id).unwrap(), fresh.row(id).unwrap());
        }
        // Base point j is point j div R of the sequence scrambled with replicate_seed(seed, j mod R);
        // replicate 0 is the single-scramble design.
        let single = SobolDesign::new(d, 64, true, 5).unwrap();
        for j in 0..256u64 {
            let seq = SobolSequence::new(2 * d, replicate_seed(5, j % r)).unwrap();
            let mut x = vec![0.0; 2 * d];
            seq.point(j / r, &mut x);
            let (a, b) = fresh.base_point(j);
            assert_eq!([a, b].concat(), x, "base point {j}");
            if j % r == 0 && j / r < 64 {
                assert_eq!(fresh.base_point(j), single.base_point(j / r));
            }
        }
        // Each replicate's first N/R points are a net: in every dimension, each of the N/R
        // intervals [k R/N, (k+1) R/N) holds exactly one point.
        for rep in 0..r {
            for dim in 0..2 * d {
                let mut hit = vec![0; 32];
                for k in 0..32u64 {
                    let (a, b) = fresh.base_point(k * r + rep);
                    let u = [a, b].concat()[dim];
                    hit[(u * 32.0) as usize] += 1;
                }
                assert!(hit.iter().all(|&h| h == 1), "replicate {rep}, dim {dim}: {hit:?}");
            }
        }
        assert!(SobolDesign::with_replicates(d, 64, true, 5, 3).is_err());
        assert!(SobolDesign::with_replicates(d, 4, true, 5, 8).is_err());
        assert!(small.with_n(4).is_err());
    }
}
