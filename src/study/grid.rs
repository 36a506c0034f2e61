//! The grid design: every point of every `[[grid]]` block of a [`Spec`], decoded lazily.
//!
//! Nothing is stored per run. A `run_id` is the 0-based index into the concatenation of the
//! blocks (file order); inside a block it is a mixed-radix number whose digits are the axes'
//! value indices, the first key being the most significant (the outermost loop). So
//! [`Design::params`] decodes any id in O(axes), and the ids depend only on
//! the spec text: the same on every machine, with or without `skip_invalid`.
//!
//! [`GridDesign::new`] checks every point with [`Params::resolve`] (in parallel chunks, an odometer
//! inside each chunk). Any invalid point is an error listing how many and the first few, unless
//! the spec sets `skip_invalid = true`: then they are marked in a bitmap (one bit per point,
//! only kept when some point is invalid), not valid by [`Design::is_valid`] and counted by
//! [`Design::n_invalid`]; the remaining ids keep their value (the list has gaps).
//!
//! A plan of more than [`MAX_RUNS`] points is refused unless the caller passes `yes = true`.

use super::design::Design;
use super::spec::{Axis, Generator, Spec, SpecError};
use crate::model::{OilCatalog, ParamError, Params, Value};
use rayon::prelude::*;
use std::fmt::Write as _;

/// The largest plan built without `yes = true`.
pub const MAX_RUNS: u64 = 100_000_000;

/// How many invalid points an error lists.
const SHOW_INVALID: usize = 5;

/// Points checked per parallel task (a multiple of 64, so each task owns whole bitmap words).
const CHUNK: u64 = 1 << 16;

/// One `[[grid]]` block in the plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// 0-based position among the blocks.
    pub index: usize,
    /// Line of the `[[grid]]` header.
    pub line: usize,
    /// The axes in file order (first = outermost).
    pub axes: Vec<Axis>,
    /// run_id of the block's first point.
    pub first_id: u64,
    /// Points in the block (the product of the axis lengths).
    pub count: u64,
}

impl Block {
    /// The run_ids of this block (valid or not).
    pub fn ids(&self) -> std::ops::Range<u64> {
        self.first_id..self.first_id + self.count
    }

    /// The value index of each axis for the point `offset` of this block.
    fn digits(&self, mut offset: u64, out: &mut Vec<usize>) {
        out.clear();
        out.resize(self.axes.len(), 0);
        for (j, axis) in self.axes.iter().enumerate().rev() {
            let n = axis.values.len() as u64;
            out[j] = (offset % n) as usize;
            offset /= n;
        }
    }
}

/// The validated points of a spec's `[[grid]]` blocks.
#[derive(Debug, Clone)]
pub struct GridDesign {
    base: Params,
    oils: OilCatalog,
    blocks: Vec<Block>,
    total: u64,
    n_invalid: u64,
    /// Bit `id` set = point `id` is invalid. `None` when every point is valid.
    invalid: Option<Vec<u64>>,
    /// With `invalid`: the valid points before each chunk of [`CHUNK`] points (for [`GridDesign::select`]).
    valid_before: Vec<u64>,
}

impl GridDesign {
    /// Build the grid of `spec` and check every point. `yes` lifts the [`MAX_RUNS`] limit.
    pub fn new(spec: &Spec, yes: bool) -> Result<GridDesign, SpecError> {
        let mut blocks = Vec::with_capacity(spec.grids.len());
        let mut total: u64 = 0;
        for g in &spec.grids {
            let count = g.count();
            let next = count.and_then(|c| total.checked_add(c));
            let too_many = |n: String| {
                let per_block: Vec<String> = spec
                    .grids
                    .iter()
                    .map(|g| format!("grid[{}]: {}", g.index, g.count().map(thousands).unwrap_or_else(|| "> 2^64".into())))
                    .collect();
                spec.error(
                    g.line,
                    Some(format!("grid[{}]", g.index)),
                    format!(
                        "the plan has {n} runs ({}), more than the limit of {}; pass `yes` (--yes) to run it anyway",
                        per_block.join(", "),
                        thousands(MAX_RUNS)
                    ),
                )
            };
            match next {
                None => return Err(too_many("more than 2^64".into())),
                Some(n) if n > MAX_RUNS && !yes => {
                    let all = spec.grids.iter().try_fold(0u64, |acc, g| g.count().and_then(|c| acc.checked_add(c)));
                    return Err(too_many(all.map(thousands).unwrap_or_else(|| "more than 2^64".into())));
                }
                Some(n) => {
                    blocks.push(Block { index: g.index, line: g.line, axes: g.axes.clone(), first_id: total, count: n - total });
                    total = n;
                }
            }
        }
        let base = spec.base_params();
        let mut grid = GridDesign { base, oils: spec.oils.clone(), blocks, total, n_invalid: 0, invalid: None, valid_before: Vec::new() };
        grid.check_points(spec)?;
        Ok(grid)
    }

    /// `Params::resolve` on every point, in parallel chunks. Memory is O(chunks) when every point
    /// is valid: a chunk's bitmap words are only kept when it has an invalid point.
    fn check_points(&mut self, spec: &Spec) -> Result<(), SpecError> {
        let n_chunks = self.total.div_ceil(CHUNK);
        let this = &*self;
        let oils = &this.oils;
        let results: Vec<(u64, Vec<(u64, ParamError)>, Option<Vec<u64>>)> = (0..n_chunks)
            .into_par_iter()
            .map(|c| {
                let start = c * CHUNK;
                let end = (start + CHUNK).min(this.total);
                let mut cursor = Cursor::new(this, start);
                let mut bad = 0u64;
                let mut first = Vec::new();
                let mut words: Option<Vec<u64>> = None;
                for id in start..end {
                    if id > start {
                        cursor.advance(this);
                    }
                    if let Err(e) = cursor.params.resolve(oils) {
                        let k = id - start;
                        let w = words.get_or_insert_with(|| vec![0u64; (end - start).div_ceil(64) as usize]);
                        w[(k / 64) as usize] |= 1 << (k % 64);
                        bad += 1;
                        if first.len() < SHOW_INVALID {
                            first.push((id, e));
                        }
                    }
                }
                (bad, first, words)
            })
            .collect();
        let n_invalid: u64 = results.iter().map(|r| r.0).sum();
        if n_invalid == 0 {
            return Ok(());
        }
        let first: Vec<(u64, ParamError)> = results.iter().flat_map(|r| r.1.iter().map(|(id, e)| (*id, e.clone()))).take(SHOW_INVALID).collect();
        if !spec.skip_invalid || n_invalid == self.total {
            let (id, e) = &first[0];
            let head = self.explain(spec, *id, e);
            let mut msg = if self.total == 1 {
                "the plan's only point is invalid".to_string()
            } else if n_invalid == self.total {
                format!("all {} grid points are invalid", thousands(self.total))
            } else {
                format!(
                    "{} of {} grid points are invalid (set `skip_invalid = true` at the top of the spec to drop them)",
                    thousands(n_invalid),
                    thousands(self.total)
                )
            };
            if n_invalid > 1 {
                let _ = write!(msg, "; the first {}:", first.len());
            } else {
                msg.push(':');
            }
            for (id, e) in &first {
                let x = self.explain(spec, *id, e);
                let _ = write!(msg, "\n  line {}, key `{}`: {}", x.line.unwrap_or(0), x.key.as_deref().unwrap_or(""), x.message);
            }
            return Err(SpecError { message: msg, ..head });
        }
        // The full bitmap (one bit per point) and, per chunk, the valid points before it.
        let mut bits = Vec::with_capacity(self.total.div_ceil(64) as usize);
        let mut valid_before = Vec::with_capacity(results.len());
        let mut valid = 0u64;
        for (c, (bad, _, words)) in results.into_iter().enumerate() {
            let start = c as u64 * CHUNK;
            let size = (start + CHUNK).min(self.total) - start;
            valid_before.push(valid);
            valid += size - bad;
            match words {
                Some(w) => bits.extend(w),
                None => bits.extend(std::iter::repeat_n(0u64, size.div_ceil(64) as usize)),
            }
        }
        self.n_invalid = n_invalid;
        self.invalid = Some(bits);
        self.valid_before = valid_before;
        Ok(())
    }

    /// The valid run_id of rank `rank` (the `rank`-th valid id, 0-based), in O(log chunks + chunk/64).
    /// Panics if `rank` is not below the number of valid runs.
    pub fn select(&self, rank: u64) -> u64 {
        let Some(bits) = &self.invalid else {
            assert!(rank < self.total, "rank {rank} is outside the plan ({} runs)", self.total);
            return rank;
        };
        assert!(rank < self.total - self.n_invalid, "rank {rank} is outside the plan ({} valid runs)", self.total - self.n_invalid);
        let c = self.valid_before.partition_point(|&v| v <= rank) - 1;
        let mut left = rank - self.valid_before[c];
        let start = c as u64 * CHUNK;
        let end = (start + CHUNK).min(self.total);
        for w in (start / 64)..end.div_ceil(64) {
            let width = (end - w * 64).min(64);
            let mask = if width == 64 { u64::MAX } else { (1u64 << width) - 1 };
            let mut ok = !bits[w as usize] & mask;
            let n = ok.count_ones() as u64;
            if left < n {
                for _ in 0..left {
                    ok &= ok - 1;
                }
                return w * 64 + ok.trailing_zeros() as u64;
            }
            left -= n;
        }
        unreachable!("the rank index counts every chunk's valid points")
    }

    /// See [`Design::explain`].
    fn explain_point(&self, spec: &Spec, run_id: u64, err: &ParamError) -> SpecError {
        let block = &self.blocks[self.block_of(run_id)];
        let related = err.related_keys();
        let (line, key) = if let Some(a) = related.iter().find_map(|k| block.axes.iter().find(|a| a.key == *k)) {
            (a.line, format!("grid[{}].{}", block.index, a.key))
        } else if let Some(s) = related.iter().find_map(|k| spec.base_setting(k)) {
            (s.line, format!("base.{}", s.key))
        } else {
            (block.line, format!("grid[{}]", block.index))
        };
        let point: Vec<String> = self.point_ref(run_id).iter().map(|(k, v)| format!("{k} = {v}")).collect();
        spec.error(
            line,
            Some(key),
            format!("run {run_id} (grid[{}] at line {}: {}): {err}", block.index, block.line, point.join(", ")),
        )
    }
}

impl GridDesign {
    /// The blocks, in file order.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// The block index of `run_id`. Panics if `run_id >= total()`.
    pub fn block_of(&self, run_id: u64) -> usize {
        assert!(run_id < self.total, "run_id {run_id} is outside the plan (total {})", self.total);
        self.blocks.partition_point(|b| b.first_id + b.count <= run_id)
    }

    /// The swept values of `run_id`, borrowed: (key, value) per axis of its block, in file order.
    fn point_ref(&self, run_id: u64) -> Vec<(&'static str, &Value)> {
        let block = &self.blocks[self.block_of(run_id)];
        let mut digits = Vec::new();
        block.digits(run_id - block.first_id, &mut digits);
        block.axes.iter().zip(&digits).map(|(a, &d)| (a.key, &a.values[d])).collect()
    }
}

impl Design for GridDesign {
    fn kind(&self) -> &'static str {
        "grid"
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn total(&self) -> u64 {
        self.total
    }

    fn n_invalid(&self) -> u64 {
        self.n_invalid
    }

    fn is_valid(&self, run_id: u64) -> bool {
        run_id < self.total && self.invalid.as_ref().is_none_or(|b| b[(run_id / 64) as usize] >> (run_id % 64) & 1 != 1)
    }

    fn point(&self, run_id: u64) -> Vec<(&'static str, Value)> {
        self.point_ref(run_id).into_iter().map(|(k, v)| (k, v.clone())).collect()
    }

    /// Model defaults, then `[base]`, then the block's values.
    fn params(&self, run_id: u64) -> Params {
        let mut p = self.base.clone();
        for (key, value) in self.point_ref(run_id) {
            p.set(key, value.clone()).expect("grid values are validated at parse time");
        }
        p
    }

    /// The file, the line and key that produced a point's error: the offending key's axis in the
    /// point's block, else its `[base]` key, else the block header; with the run_id and values.
    fn explain(&self, spec: &Spec, run_id: u64, err: &ParamError) -> SpecError {
        self.explain_point(spec, run_id, err)
    }

    fn describe(&self, s: &Spec, out: &mut String) {
        let _ = writeln!(
            out,
            "runs: {} valid of {} points in {} block{}",
            thousands(self.total - self.n_invalid),
            thousands(self.total),
            self.blocks.len(),
            if self.blocks.len() == 1 { "" } else { "s" }
        );
        if s.skip_invalid {
            let _ = writeln!(out, "invalid points skipped (skip_invalid = true): {}", thousands(self.n_invalid));
        } else {
            let _ = writeln!(out, "invalid points: none");
        }
        if s.base.is_empty() {
            let _ = writeln!(out, "base: model defaults");
        } else {
            let b: Vec<String> = s.base.iter().map(|x| format!("{} = {}", x.key, x.value)).collect();
            let _ = writeln!(out, "base: {}", b.join(", "));
        }
        for o in &s.custom_oils {
            let _ = writeln!(
                out,
                "oil {:?}: density = {} kg/m^3, viscosity_cst = {} cSt, bulk_modulus = {} Pa",
                o.name, o.density, o.viscosity_cst, o.bulk_modulus
            );
        }
        for b in &self.blocks {
            let sizes: Vec<String> = b.axes.iter().map(|a| a.values.len().to_string()).collect();
            let skipped = match &self.invalid {
                Some(_) => b.ids().filter(|&id| !self.is_valid(id)).count() as u64,
                None => 0,
            };
            let _ = writeln!(
                out,
                "grid[{}] (line {}): {} points{}, run_id {}..={}{}",
                b.index,
                b.line,
                thousands(b.count),
                if sizes.is_empty() { " (no axes: one run of [base])".to_string() } else { format!(" = {}", sizes.join(" x ")) },
                b.first_id,
                b.first_id + b.count - 1,
                if skipped > 0 { format!(", {} skipped as invalid", thousands(skipped)) } else { String::new() }
            );
            let width = b.axes.iter().map(|a| a.key.len()).max().unwrap_or(0);
            for a in &b.axes {
                let gen = match a.generator {
                    Generator::List => String::new(),
                    Generator::Linspace { a, b, n } => format!(" (linspace {a} .. {b}, n = {n})"),
                    Generator::Logspace { a, b, n } => format!(" (logspace {a} .. {b}, n = {n})"),
                    Generator::Range { a, b, step } => format!(" (range {a} .. {b}, step {step})"),
                };
                let _ = writeln!(out, "  {:width$}  {} value{}{gen}: {}", a.key, a.values.len(), if a.values.len() == 1 { "" } else { "s" }, abbreviate(&a.values));
            }
        }
    }
}

/// A walker over consecutive points: only the axes whose digit changed are re-set.
struct Cursor {
    block: usize,
    offset: u64,
    digits: Vec<usize>,
    params: Params,
}

impl Cursor {
    fn new(plan: &GridDesign, run_id: u64) -> Self {
        let mut c = Cursor { block: 0, offset: 0, digits: Vec::new(), params: plan.base.clone() };
        if run_id < plan.total {
            c.block = plan.block_of(run_id);
            c.offset = run_id - plan.blocks[c.block].first_id;
            c.load(plan);
        }
        c
    }

    fn load(&mut self, plan: &GridDesign) {
        let b = &plan.blocks[self.block];
        b.digits(self.offset, &mut self.digits);
        self.params = plan.base.clone();
        for (a, &d) in b.axes.iter().zip(&self.digits) {
            self.params.set(a.key, a.values[d].clone()).expect("validated");
        }
    }

    fn advance(&mut self, plan: &GridDesign) {
        self.offset += 1;
        if self.offset == plan.blocks[self.block].count {
            self.block += 1;
            self.offset = 0;
            if self.block < plan.blocks.len() {
                self.load(plan);
            }
            return;
        }
        let axes = &plan.blocks[self.block].axes;
        for j in (0..axes.len()).rev() {
            self.digits[j] += 1;
            let carry = self.digits[j] == axes[j].values.len();
            if carry {
                self.digits[j] = 0;
            }
            self.params.set(axes[j].key, axes[j].values[self.digits[j]].clone()).expect("validated");
            if !carry {
                break;
            }
        }
    }
}

/// `1234567` → `1,234,567`.
pub fn thousands(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// All values when few, else the first 3, …, the last 3.
fn abbreviate(values: &[Value]) -> String {
    let show = |v: &[Value]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ");
    if values.len() <= 8 {
        show(values)
    } else {
        format!("{}, ..., {}", show(&values[..3]), show(&values[values.len() - 3..]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thousands_separators() {
        assert_eq!(thousands(0), "0");
        assert_eq!(thousands(999), "999");
        assert_eq!(thousands(1000), "1,000");
        assert_eq!(thousands(100_000_000), "100,000,000");
    }
}
