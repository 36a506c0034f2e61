//! Sensitivity designs: lazy, random-access row generators.
//!
//! A design never stores its rows: [`SobolDesign::row`], [`MorrisDesign::row`] and
//! [`LocalDesign::row`] compute row `run_id` on demand in O(D · log N) (Sobol'), O(D)
//! (Morris) or O(D) (local) time, so a 10⁶-run design costs a few kilobytes. Rows know where
//! they come from ([`RowMeta`]: base sample or trajectory, [`Matrix`], factor), which the
//! dataset stores as `sa_sample`, `sa_matrix`, `sa_factor` and the estimators rely on.
//!
//! Row layouts are SALib's, so a dataset's rows (ordered by `run_id`) can be fed to
//! `SALib.analyze.sobol.analyze` / `SALib.analyze.morris.analyze` as they are.

use serde::Serialize;

use super::rng::stream;
use super::sobol_seq::SobolSequence;
use super::SensitivityError;

/// Which part of a design a row belongs to (the dataset's `sa_matrix` column).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Matrix {
    /// Saltelli matrix A (first D columns of the 2D-dimensional Sobol' point).
    A,
    /// Saltelli matrix B (last D columns).
    B,
    /// A with column `factor` taken from B.
    AB,
    /// B with column `factor` taken from A (second order only).
    BA,
    /// A point of a Morris trajectory.
    Morris,
    /// A point of a local (finite-difference) design.
    Local,
}

impl Matrix {
    /// The label stored in the dataset: `A`, `B`, `AB`, `BA`, `morris`, `local`.
    pub fn as_str(self) -> &'static str {
        match self {
            Matrix::A => "A",
            Matrix::B => "B",
            Matrix::AB => "AB",
            Matrix::BA => "BA",
            Matrix::Morris => "morris",
            Matrix::Local => "local",
        }
    }
}

impl std::fmt::Display for Matrix {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Provenance of one row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct RowMeta {
    /// The row's index in the design (the dataset's `run_id`).
    pub run_id: u64,
    /// Sobol': base point `j`; Morris: trajectory; local: 0.
    pub sample: u64,
    /// The matrix (or design kind) of the row.
    pub matrix: Matrix,
    /// The factor that differs from the row's reference: the AB/BA column (the group, in a grouped
    /// Sobol' design), the factor a
    /// Morris step moved, the factor a local row perturbs; `None` for A, B, the first point
    /// of a trajectory and the local base point.
    pub factor: Option<usize>,
}

/// One row of a unit-cube design: provenance plus coordinates in [0, 1]^D.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Provenance.
    pub meta: RowMeta,
    /// Unit-cube coordinates, one per factor (map through [`super::Factor::ppf`]).
    pub unit: Vec<f64>,
}

fn out_of_range(id: u64, len: u64) -> SensitivityError {
    SensitivityError::RowOutOfRange { id, len }
}

// ---------------------------------------------------------------------------------------------
// Saltelli / Sobol'
// ---------------------------------------------------------------------------------------------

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
/// and the replicates are independent, which is what the interval of [`super::sobol_indices`]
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

// ---------------------------------------------------------------------------------------------
// Morris
// ---------------------------------------------------------------------------------------------

const TAG_MORRIS: u64 = 0x4D6F_7272_6973_0001;

/// One Morris trajectory in grid terms.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Trajectory {
    /// Base grid level `l_i ∈ {0, …, p/2 − 1}` of each factor; factor i takes levels
    /// `l_i` and `l_i + p/2` (unit values `l/(p−1)`, so the jump is Δ = p/(2(p−1))).
    pub low_level: Vec<u32>,
    /// Whether factor i moves up (starts low) or down (starts high).
    pub up: Vec<bool>,
    /// `order[s]`: the factor moved at step s + 1 (a random permutation).
    pub order: Vec<usize>,
}

/// Morris' elementary-effects design (Morris 1991; SALib's `morris.sample` without the
/// optimised-trajectory selection): `r` trajectories of D + 1 points on the p-level grid
/// {0, 1/(p−1), …, 1}, each factor moving once by Δ = p/(2(p−1)) in a random order and
/// direction. Trajectory t owns rows `t·(D+1) .. (t+1)·(D+1)`; row 0 of a trajectory is its
/// start, row s moves factor `order[s−1]`.
///
/// The starting levels follow SALib (uniform over the lower half of the grid, then the
/// factor takes either that level or the level Δ above it, up or down with equal
/// probability), so the design has SALib's distribution, though not numpy's random draws.
/// Trajectory t depends only on (seed, t): prefix-stable in r.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MorrisDesign {
    d: usize,
    r: u64,
    levels: u32,
    seed: u64,
}

impl MorrisDesign {
    /// `r` trajectories for `d` factors on a `levels`-level grid (even, ≥ 2; SALib's default 4).
    pub fn new(d: usize, r: u64, levels: u32, seed: u64) -> Result<Self, SensitivityError> {
        if d == 0 {
            return Err(SensitivityError::InvalidDesign { reason: "no factors".into() });
        }
        if r == 0 {
            return Err(SensitivityError::InvalidDesign {
                reason: "Morris needs at least one trajectory".into(),
            });
        }
        if levels < 2 || levels % 2 != 0 {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("Morris levels = {levels} must be even and at least 2"),
            });
        }
        if r.checked_mul(d as u64 + 1).is_none() {
            return Err(SensitivityError::InvalidDesign { reason: format!("r = {r} too large") });
        }
        Ok(MorrisDesign { d, r, levels, seed })
    }

    /// Number of factors D.
    pub fn dims(&self) -> usize {
        self.d
    }

    /// Number of trajectories r.
    pub fn trajectories(&self) -> u64 {
        self.r
    }

    /// Grid levels p.
    pub fn levels(&self) -> u32 {
        self.levels
    }

    /// The seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// The jump Δ = p / (2(p − 1)) in unit-cube units.
    pub fn delta(&self) -> f64 {
        self.levels as f64 / (2.0 * (self.levels as f64 - 1.0))
    }

    /// Number of rows r·(D + 1).
    pub fn len(&self) -> u64 {
        self.r * (self.d as u64 + 1)
    }

    /// Never empty; for API symmetry.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Trajectory `t` (t < r is not checked: trajectories continue past r, prefix-stably).
    pub fn trajectory(&self, t: u64) -> Trajectory {
        let d = self.d;
        let mut rng = stream(self.seed, TAG_MORRIS, t);
        let half = (self.levels / 2) as u64;
        let low_level = (0..d).map(|_| rng.below(half) as u32).collect();
        let up = (0..d).map(|_| rng.coin()).collect();
        let mut order: Vec<usize> = (0..d).collect();
        for i in (1..d).rev() {
            let j = rng.below(i as u64 + 1) as usize;
            order.swap(i, j);
        }
        Trajectory { low_level, up, order }
    }

    /// Provenance of row `id`.
    pub fn meta(&self, id: u64) -> Result<RowMeta, SensitivityError> {
        Ok(self.locate(id)?.0)
    }

    fn locate(&self, id: u64) -> Result<(RowMeta, Trajectory), SensitivityError> {
        if id >= self.len() {
            return Err(out_of_range(id, self.len()));
        }
        let w = self.d as u64 + 1;
        let t = id / w;
        let s = (id % w) as usize;
        let traj = self.trajectory(t);
        let factor = if s == 0 { None } else { Some(traj.order[s - 1]) };
        Ok((RowMeta { run_id: id, sample: t, matrix: Matrix::Morris, factor }, traj))
    }

    /// Row `id` into `unit[..D]`; returns its provenance.
    pub fn row_into(&self, id: u64, unit: &mut [f64]) -> Result<RowMeta, SensitivityError> {
        let (meta, traj) = self.locate(id)?;
        let s = (id % (self.d as u64 + 1)) as usize;
        let half = self.levels / 2;
        let top = (self.levels - 1) as f64;
        // moved[i]: factor i's step has happened by row s.
        let mut moved = vec![false; self.d];
        for &i in &traj.order[..s] {
            moved[i] = true;
        }
        for i in 0..self.d {
            let high = moved[i] == traj.up[i];
            let level = traj.low_level[i] + if high { half } else { 0 };
            unit[i] = level as f64 / top;
        }
        Ok(meta)
    }

    /// Row `id`.
    pub fn row(&self, id: u64) -> Result<Row, SensitivityError> {
        let mut unit = vec![0.0; self.d];
        let meta = self.row_into(id, &mut unit)?;
        Ok(Row { meta, unit })
    }
}

// ---------------------------------------------------------------------------------------------
// Local
// ---------------------------------------------------------------------------------------------

/// Default relative step h of [`LocalDesign`]: 2·10⁻³.
///
/// Central differences `(y(θ(1+h)) − y(θ(1−h))) / (2hθ)` have truncation error
/// ≈ h²·|θ³ y'''| / 6 and, with output noise of relative size ε, noise error ≈ ε / h (relative
/// to y / θ). Their sum is smallest at h* = (3ε / c)^{1/3} with c = |θ³ y''' / y| of order 1
/// for smooth physics, giving an error of order ε^{2/3}. The simulation's outputs carry the
/// integrator's relative error, rtol = 2·10⁻⁸ per step, i.e. ε ≈ 10⁻⁸ … 10⁻⁷ once
/// accumulated and measured (peak times, zero crossings): h* ≈ 3·10⁻³ … 7·10⁻³. We take
/// h = 2·10⁻³, at the small end because the cube root makes the noise side forgiving, while
/// a nearly-discontinuous metric (a peak changing identity) is less likely to be straddled:
/// the elasticity error is then ≈ 10⁻⁶ (truncation) + 5·10⁻⁶ … 5·10⁻⁵ (noise), far below any
/// physical interest. Steps below 10⁻⁴ would let integrator noise dominate; above 10⁻² the
/// truncation error reaches 10⁻⁵ · c and nonlinear factors start to show.
pub const DEFAULT_LOCAL_STEP: f64 = 2e-3;

/// Which side of the base point a local row lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Side {
    /// The base point.
    Base,
    /// θ_i (1 − h).
    Minus,
    /// θ_i (1 + h).
    Plus,
}

/// One row of a local design, in factor units.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LocalRow {
    /// Provenance (`matrix` = local, `sample` = 0).
    pub meta: RowMeta,
    /// Which side of the base point.
    pub side: Side,
    /// Factor values (the base point with at most one factor perturbed).
    pub values: Vec<f64>,
}

/// A local (one-at-a-time, central-difference) design around a base point, in factor units:
/// row 0 is the base point, rows 1 + 2i and 2 + 2i perturb factor i to θ_i(1 − h) and
/// θ_i(1 + h). 1 + 2D rows.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalDesign {
    names: Vec<String>,
    base: Vec<f64>,
    step: f64,
}

impl LocalDesign {
    /// A design for the named numeric factors at `base` with relative step `step`
    /// (use [`DEFAULT_LOCAL_STEP`]); base values must be finite and non-zero (the step is
    /// relative), `0 < step < 0.5`.
    pub fn new(names: Vec<String>, base: Vec<f64>, step: f64) -> Result<Self, SensitivityError> {
        if names.is_empty() {
            return Err(SensitivityError::InvalidDesign { reason: "no factors".into() });
        }
        if names.len() != base.len() {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("{} factor names but {} base values", names.len(), base.len()),
            });
        }
        if !(step > 0.0 && step < 0.5) {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("local step {step} must lie in (0, 0.5)"),
            });
        }
        for (name, &x) in names.iter().zip(&base) {
            if !x.is_finite() || x == 0.0 {
                return Err(SensitivityError::InvalidFactor {
                    factor: name.clone(),
                    reason: format!(
                        "local base value {x} must be finite and non-zero (the step is relative)"
                    ),
                });
            }
        }
        Ok(LocalDesign { names, base, step })
    }

    /// Factor names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The base point.
    pub fn base(&self) -> &[f64] {
        &self.base
    }

    /// The relative step h.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Number of factors D.
    pub fn dims(&self) -> usize {
        self.base.len()
    }

    /// Number of rows 1 + 2D.
    pub fn len(&self) -> u64 {
        1 + 2 * self.base.len() as u64
    }

    /// Never empty; for API symmetry.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The perturbed value of factor `i` on `side`.
    pub fn value(&self, i: usize, side: Side) -> f64 {
        let x = self.base[i];
        match side {
            Side::Base => x,
            Side::Minus => x * (1.0 - self.step),
            Side::Plus => x * (1.0 + self.step),
        }
    }

    /// Checks that the base point and both perturbations of every factor lie in that
    /// factor's support (`supports[i]` for factor i, e.g. from [`super::Factor::support`]);
    /// the error names the first factor that leaves it.
    pub fn check_within(&self, supports: &[super::Support]) -> Result<(), SensitivityError> {
        if supports.len() != self.dims() {
            return Err(SensitivityError::InvalidDesign {
                reason: format!("{} supports for {} local factors", supports.len(), self.dims()),
            });
        }
        for (i, sup) in supports.iter().enumerate() {
            for side in [Side::Base, Side::Minus, Side::Plus] {
                let x = self.value(i, side);
                if !sup.contains(&super::FactorValue::Number(x)) {
                    return Err(SensitivityError::InvalidFactor {
                        factor: self.names[i].clone(),
                        reason: format!(
                            "local value {x} ({side:?} step of {}) lies outside {sup:?}",
                            self.step
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Row `id`.
    pub fn row(&self, id: u64) -> Result<LocalRow, SensitivityError> {
        if id >= self.len() {
            return Err(out_of_range(id, self.len()));
        }
        let mut values = self.base.clone();
        let (side, factor) = if id == 0 {
            (Side::Base, None)
        } else {
            let i = ((id - 1) / 2) as usize;
            let side = if id % 2 == 1 { Side::Minus } else { Side::Plus };
            values[i] = self.value(i, side);
            (side, Some(i))
        };
        Ok(LocalRow {
            meta: RowMeta { run_id: id, sample: 0, matrix: Matrix::Local, factor },
            side,
            values,
        })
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
        use crate::sensitivity::{replicate_seed, SobolSequence};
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

    #[test]
    fn morris_trajectories() {
        let des = MorrisDesign::new(4, 20, 4, 3).unwrap();
        let delta = des.delta();
        assert!((delta - 2.0 / 3.0).abs() < 1e-15);
        for t in 0..20u64 {
            let rows: Vec<Row> = (0..5).map(|s| des.row(t * 5 + s).unwrap()).collect();
            assert_eq!(rows[0].meta.factor, None);
            let mut moved = vec![false; 4];
            for s in 1..5 {
                let i = rows[s].meta.factor.unwrap();
                assert!(!moved[i]);
                moved[i] = true;
                for k in 0..4 {
                    let dx = rows[s].unit[k] - rows[s - 1].unit[k];
                    if k == i {
                        assert!((dx.abs() - delta).abs() < 1e-15);
                    } else {
                        assert_eq!(dx, 0.0);
                    }
                }
            }
            for r in &rows {
                assert!(r.unit.iter().all(|&u| [0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0].contains(&u)));
            }
        }
        assert!(MorrisDesign::new(4, 20, 5, 3).is_err());
    }

    #[test]
    fn local_rows() {
        let des = LocalDesign::new(vec!["H".into(), "k".into()], vec![5.0, -2.0], 1e-2).unwrap();
        assert_eq!(des.len(), 5);
        assert_eq!(des.row(0).unwrap().values, vec![5.0, -2.0]);
        assert_eq!(des.row(1).unwrap().values, vec![5.0 * 0.99, -2.0]);
        assert_eq!(des.row(4).unwrap().values, vec![5.0, -2.0 * 1.01]);
        assert_eq!(des.row(4).unwrap().side, Side::Plus);
        let e = LocalDesign::new(vec!["H".into()], vec![0.0], 1e-2).unwrap_err();
        assert!(e.to_string().contains('H'));
        use crate::sensitivity::Support;
        let wide = Support::Interval { lo: -10.0, hi: 10.0 };
        des.check_within(&[wide.clone(), wide.clone()]).unwrap();
        let tight = Support::Interval { lo: 0.5, hi: 5.0 };
        let e = des.check_within(&[tight, wide]).unwrap_err();
        assert!(e.to_string().contains("`H`"), "{e}");
    }
}
