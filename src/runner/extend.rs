//! Extending a grid dataset: a spec whose plan contains every run of the dataset's plan (a value
//! added to an axis, a new `[[grid]]` block, a wider range) continues with `--resume` by
//! computing only the runs that are new, and keeping the rest.
//!
//! **Run identity** is the canonical case: the resolved inputs of a run (every key of the key
//! table, the oil's properties filled in), compared exactly. The solver settings, the time-series
//! setting and sample step, the resonance bands and the model version must be the same too,
//! otherwise nothing carries over and the dataset is a different plan (`--force` or another
//! `--out`).
//!
//! **run_ids are reassigned:** the extended dataset is laid out exactly as a fresh run of the
//! new spec: the new plan's run_ids, chunks and part files. A kept run gets the run_id of its
//! case in the new plan, with every other column (results, status, message, time series) carried
//! over unchanged, value for value. A case that appears k times in both plans (a grid that
//! repeats a point) is matched k times, in run_id order.
//!
//! **How, crash-safely:** the earlier dataset is first moved aside, whole, into `DIR/.previous`
//! (its manifest copied there first, then `runs/` and `timeseries/` renamed), and the new
//! manifest is written. Each chunk of the new plan is then written like any other: its kept rows
//! read from `.previous`, its new runs simulated, merged in run_id order, one atomic part file.
//! When every chunk of the new plan is in place, `.previous` is removed. An interrupted
//! extension leaves a consistent dataset of the new plan (some parts in place) plus
//! `.previous`; `--resume` with the same spec continues it, and `status` says so.
//! The extension runs in one process (not `--shard`): shards of the extended plan can take
//! over once it is finished, or started, with `--resume`.

use crate::dataset::layout::{done_chunks, part_name};
use crate::dataset::{read_manifest_unchecked, write_manifest, DatasetError, Manifest, Seal, MANIFEST};
use crate::error::Error;
use crate::study::{Plan, Spec};
use arrow::array::{ArrayRef, AsArray, UInt64Array};
use arrow::datatypes::UInt64Type;
use arrow::record_batch::RecordBatch;
use std::collections::{BTreeSet, HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Where an extension keeps the earlier dataset while the extended one is written.
pub const PREVIOUS: &str = ".previous";

/// The identity of a run: its resolved inputs, every key, exactly (`{:?}` of an `f64` is its
/// shortest round-trip form, so equal text is equal bits).
pub fn case_key(case: &crate::model::Cylinder) -> String {
    format!("{:?}", case.inputs)
}

/// Which keys make `old` (a run of the dataset) differ from its nearest case of `plan` (the
/// fewest differing keys among up to 100,000 runs), as `; the key that differs: t_end (15 in the
/// dataset, 20 in this spec)`; empty when nothing is found.
fn differing_keys(old: &crate::model::Cylinder, plan: &Plan) -> String {
    use crate::model::{KeyValue, KEYS};
    let ov: Vec<KeyValue<'_>> = old.inputs.values().collect();
    let mut best: Option<(Vec<usize>, crate::model::Cylinder)> = None;
    for id in plan.run_ids().take(100_000) {
        let Ok(c) = plan.case(id) else { continue };
        let diff: Vec<usize> = c.inputs.values().zip(&ov).enumerate().filter(|(_, (a, b))| a != *b).map(|(i, _)| i).collect();
        if best.as_ref().is_none_or(|(d, _)| diff.len() < d.len()) {
            let stop = diff.len() <= 1;
            best = Some((diff, c));
            if stop {
                break;
            }
        }
    }
    let Some((diff, new)) = best else { return String::new() };
    if diff.is_empty() {
        return String::new();
    }
    let show = |v: KeyValue<'_>| match v {
        KeyValue::Num(x) => format!("{x}"),
        KeyValue::Str(s) => format!("{s:?}"),
    };
    let nv: Vec<KeyValue<'_>> = new.inputs.values().collect();
    let parts: Vec<String> = diff.iter().take(4).map(|&i| format!("{} ({} in the dataset, {} in this spec)", KEYS[i].key, show(ov[i]), show(nv[i]))).collect();
    format!("; {} that differ{}: {}", if diff.len() == 1 { "the key" } else { "the keys" }, if diff.len() == 1 { "s" } else { "" }, parts.join(", "))
}

/// A new plan that contains every run of the dataset's plan.
#[derive(Debug)]
pub struct Extension {
    /// The dataset directory.
    pub out: PathBuf,
    /// The earlier dataset's manifest.
    pub previous: Manifest,
    /// For each run_id of the new plan that was a run of the earlier plan: its earlier run_id
    /// and the earlier chunk that holds it.
    pub carried: HashMap<u64, (u64, usize)>,
}

/// Whether a new plan extends the dataset in a directory.
#[derive(Debug)]
pub enum Extends {
    /// It does: the runs it keeps.
    Yes(Box<Extension>),
    /// It does not, and why (for the refusal message).
    No(String),
    /// There is no dataset, or it is of this very plan (and no extension is under way).
    NotApplicable,
}

fn prev_dir(out: &Path) -> PathBuf {
    out.join(PREVIOUS)
}

/// Whether an extension is under way in `out` (its earlier dataset waits in `out/.previous`).
pub fn in_progress(out: &Path) -> bool {
    prev_dir(out).join(MANIFEST).is_file()
}

/// Compare `plan` with the dataset in `out` (or, while an extension is under way, with the
/// earlier dataset in `out/.previous`).
pub fn check(out: &Path, plan: &Plan, plan_sha256: &str) -> Result<Extends, Error> {
    if !out.is_dir() {
        return Ok(Extends::NotApplicable);
    }
    // A main manifest whose seal does not hold is `prepare`'s to refuse or discard.
    let main = read_manifest_unchecked(out)?;
    if main.as_ref().is_some_and(|m| m.seal() != Seal::Sound) {
        return Ok(Extends::NotApplicable);
    }
    let prev = read_manifest_unchecked(&prev_dir(out))?;
    if let Some(p) = prev.as_ref().filter(|p| p.seal() != Seal::Sound) {
        return Ok(Extends::No(format!(
            "the earlier dataset's manifest in {} cannot be vouched for ({})",
            prev_dir(out).display(),
            p.seal_problems().join("; ")
        )));
    }
    let source = match (&main, prev) {
        (_, Some(p)) => {
            let main_is = |sha: &str| main.as_ref().is_some_and(|m| m.plan_sha256 == sha);
            // The main manifest is either the new plan (resuming the extension) or still the
            // earlier one (the move aside was interrupted).
            if !(main.is_none() || main_is(plan_sha256) || main_is(&p.plan_sha256)) {
                return Ok(Extends::No(format!(
                    "an extension of this dataset to another plan is not finished ({} holds the earlier runs); \
                     finish it with the spec it was started with (--resume), or discard everything with --force",
                    prev_dir(out).display()
                )));
            }
            p
        }
        (Some(m), None) if m.plan_sha256 != plan_sha256 => m.clone(),
        _ => return Ok(Extends::NotApplicable),
    };
    if plan.grid().is_none() || plan.spec().model != crate::study::spec::ModelKind::Cylinder {
        if let Some(why) = sensitivity_difference(&source, plan) {
            return Ok(Extends::No(why));
        }
        return Ok(Extends::No("only a grid of cylinder runs can be extended".into()));
    }
    if source.model_version != crate::dataset::parquet::MODEL_VERSION {
        return Ok(Extends::No(format!(
            "its runs come from model version {}, this hydrosweep is model version {}",
            source.model_version,
            crate::dataset::parquet::MODEL_VERSION
        )));
    }
    let Ok(mut old_spec) = Spec::parse(&source.spec_toml, &source.spec_file) else {
        return Ok(Extends::No("its spec no longer parses".into()));
    };
    old_spec.allow_implausible = true;
    let Ok(old) = Plan::new(old_spec, true) else {
        return Ok(Extends::No("its spec no longer makes a plan".into()));
    };
    if old.grid().is_none() || old.spec().model != crate::study::spec::ModelKind::Cylinder {
        return Ok(Extends::No("it is not a grid of cylinder runs".into()));
    }
    if old.solver() != plan.solver() {
        return Ok(Extends::No("the solver settings differ".into()));
    }
    let (a, b) = (old.output(), plan.output());
    if a.timeseries != b.timeseries || (a.timeseries && a.sample_dt != b.sample_dt) {
        return Ok(Extends::No("the time-series settings differ".into()));
    }
    if old.spec().resonance != plan.spec().resonance {
        return Ok(Extends::No("the resonance bands differ".into()));
    }
    // The new plan's run_ids of each case, in run_id order.
    let mut new_ids: HashMap<String, VecDeque<u64>> = HashMap::new();
    for id in plan.run_ids() {
        let case = plan.case(id).map_err(|e| Error::Spec(plan.explain(id, &e)))?;
        new_ids.entry(case_key(&case)).or_default().push_back(id);
    }
    let mut carried = HashMap::new();
    let mut missing: Vec<u64> = Vec::new();
    for (pos, id) in old.run_ids().enumerate() {
        let Ok(case) = old.case(id) else { continue };
        match new_ids.get_mut(&case_key(&case)).and_then(|q| q.pop_front()) {
            Some(new) => {
                carried.insert(new, (id, pos / source.chunk_runs.max(1)));
            }
            None => missing.push(id),
        }
    }
    if !missing.is_empty() {
        let example = old.point(missing[0]).iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ");
        let differs = old.case(missing[0]).map(|c| differing_keys(&c, plan)).unwrap_or_default();
        return Ok(Extends::No(format!(
            "{} of its {} runs are not in this spec's plan (run {}: {example}){differs}",
            missing.len(),
            old.len(),
            missing[0]
        )));
    }
    Ok(Extends::Yes(Box::new(Extension { out: out.to_path_buf(), previous: source, carried })))
}

/// For a sensitivity plan against a dataset of a sensitivity spec: what differs, in words (a
/// Sobol' design extends only to a larger n with everything else the same).
fn sensitivity_difference(source: &Manifest, plan: &Plan) -> Option<String> {
    use crate::study::spec::SaMethod;
    let new = plan.spec();
    let new_sa = new.sensitivity.as_ref()?;
    let mut old = Spec::parse(&source.spec_toml, &source.spec_file).ok()?;
    old.allow_implausible = true;
    let Some(old_sa) = old.sensitivity.as_ref() else {
        return Some("the dataset is not a sensitivity study (it has no [sensitivity] table), this spec is".into());
    };
    let kind = |m: &SaMethod| match m {
        SaMethod::Sobol { .. } => "sobol",
        SaMethod::Morris { .. } => "morris",
        SaMethod::Local { .. } => "local",
        SaMethod::Pce { .. } => "pce",
    };
    let mut diffs: Vec<String> = Vec::new();
    match (&old_sa.method, &new_sa.method) {
        (SaMethod::Sobol { n: n0, second_order: o0, seed: s0, replicates: r0 }, SaMethod::Sobol { n: n1, second_order: o1, seed: s1, replicates: r1 }) => {
            if n1 < n0 {
                diffs.push(format!("n = {n1} is smaller than the dataset's n = {n0} (a Sobol' design only grows: a larger power of 2 keeps every run)"));
            }
            if s0 != s1 {
                diffs.push(format!("seed = {s1} differs from the dataset's seed = {s0} (another scramble: no run carries over)"));
            }
            if r0 != r1 {
                diffs.push(format!("replicates = {r1} differs from the dataset's replicates = {r0} (other scrambles: no run carries over)"));
            }
            if o0 != o1 {
                diffs.push(format!("second_order = {o1} differs from the dataset's second_order = {o0} (another row layout)"));
            }
        }
        (a, b) if kind(a) != kind(b) => diffs.push(format!("method = {:?} differs from the dataset's method = {:?}", kind(b), kind(a))),
        (a, b) if a != b => diffs.push(format!("the [sensitivity] settings differ ({b:?} here, {a:?} in the dataset)")),
        _ => {}
    }
    let names = |sa: &crate::study::spec::SensitivitySpec| sa.factors.iter().map(|f| f.key.clone()).collect::<Vec<_>>();
    if names(old_sa) != names(new_sa) {
        diffs.push(format!("the factors differ ({} here, {} in the dataset)", names(new_sa).join(", "), names(old_sa).join(", ")));
    } else {
        for (a, b) in old_sa.factors.iter().zip(&new_sa.factors) {
            if a.factor.dist() != b.factor.dist() {
                diffs.push(format!("factor `{}` has another distribution ({:?} here, {:?} in the dataset)", a.key, b.factor.dist(), a.factor.dist()));
            }
        }
    }
    if old_sa.groups != new_sa.groups {
        diffs.push(format!("the groups differ ({:?} here, {:?} in the dataset)", new_sa.groups, old_sa.groups));
    }
    // Everything else (model, [base], solver, output, resonance): the canonical plan text
    // without the [sensitivity] lines.
    let rest = |s: &Spec| s.canonical(true).lines().filter(|l| !l.starts_with("sensitivity ") && !l.starts_with("  ")).map(str::to_string).collect::<Vec<_>>();
    let (ro, rn) = (rest(&old), rest(plan.spec()));
    if let Some((a, b)) = ro.iter().zip(&rn).find(|(a, b)| a != b) {
        diffs.push(format!("the settings outside [sensitivity] differ (`{b}` here, `{a}` in the dataset)"));
    } else if ro.len() != rn.len() {
        diffs.push("the settings outside [sensitivity] differ".into());
    }
    if diffs.is_empty() {
        return matches!(new_sa.method, SaMethod::Sobol { .. })
            .then(|| "a Sobol' design with a larger power-of-2 n and everything else the same extends it with --resume".into());
    }
    Some(format!("{} (a sensitivity design extends only to a larger Sobol' n)", diffs.join("; ")))
}

/// Move the earlier dataset aside into `out/.previous`: the manifest first (from then on the
/// move can be finished after a crash), then `runs/` and `timeseries/`. Idempotent.
pub fn move_aside(ext: &Extension, tmp: &Path) -> Result<(), Error> {
    let prev = prev_dir(&ext.out);
    crate::dataset::layout::create_real_dir(tmp)?;
    if !in_progress(&ext.out) {
        if prev.exists() {
            std::fs::remove_dir_all(&prev).map_err(|e| Error::io(&prev, e))?;
        }
        crate::dataset::layout::create_real_dir(&prev)?;
        // Through a private directory of its own under the shared `tmp` (never a fixed name there).
        let private = tempfile::Builder::new().prefix("extend-").tempdir_in(tmp).map_err(|e| Error::io(tmp, e))?;
        write_manifest(&prev, private.path(), &ext.previous)?;
    }
    for sub in ["runs", "timeseries", crate::dataset::index::INDEX] {
        let (from, to) = (ext.out.join(sub), prev.join(sub));
        if from.exists() && !to.exists() {
            std::fs::rename(&from, &to).map_err(|e| Error::io(&from, e))?;
        }
    }
    Ok(())
}

/// Remove `out/.previous` once every chunk of the extended plan is in place.
pub fn finish(out: &Path) -> Result<(), Error> {
    let prev = prev_dir(out);
    if prev.exists() {
        std::fs::remove_dir_all(&prev).map_err(|e| Error::io(&prev, e))?;
    }
    Ok(())
}

/// Reads the kept rows out of the earlier dataset's parts (a few parts cached).
pub struct Carry<'e> {
    ext: &'e Extension,
    present: BTreeSet<usize>,
    runs: Cache,
    series: Cache,
}

/// The last few part files read, each with its rows by run_id.
#[derive(Default)]
struct Cache {
    parts: VecDeque<(usize, Arc<Part>)>,
}

struct Part {
    batch: RecordBatch,
    /// Rows of each run_id, in file order.
    rows: HashMap<u64, Vec<u32>>,
}

const CACHED_PARTS: usize = 8;

impl Cache {
    fn get(&mut self, path: &Path, chunk: usize) -> Result<Arc<Part>, Error> {
        if let Some((_, p)) = self.parts.iter().find(|(k, _)| *k == chunk) {
            return Ok(p.clone());
        }
        let batch = crate::dataset::reader::read_part(path)?;
        let ids = run_ids(&batch, path)?;
        let mut rows: HashMap<u64, Vec<u32>> = HashMap::new();
        for (i, id) in ids.values().iter().enumerate() {
            rows.entry(*id).or_default().push(i as u32);
        }
        let part = Arc::new(Part { batch, rows });
        if self.parts.len() == CACHED_PARTS {
            self.parts.pop_front();
        }
        self.parts.push_back((chunk, part.clone()));
        Ok(part)
    }
}

fn run_ids<'b>(batch: &'b RecordBatch, path: &Path) -> Result<&'b UInt64Array, Error> {
    batch
        .column_by_name("run_id")
        .and_then(|c| c.as_primitive_opt::<UInt64Type>())
        .ok_or_else(|| DatasetError::format(path, "no u64 `run_id` column").into())
}

impl<'e> Carry<'e> {
    /// Open the earlier dataset in `out/.previous`. Only its parts that match their checksum
    /// records are carried over (with their time series, when the dataset has them); the runs
    /// of a damaged or unrecorded earlier part are simulated again.
    pub fn open(ext: &'e Extension) -> Result<Self, Error> {
        use crate::dataset::index::{check_part, Expect};
        let prev = prev_dir(&ext.out);
        let m = &ext.previous;
        let expect = Expect { plan_sha256: &m.plan_sha256, extend_sha256: &m.extend_sha256, spec_sha256: &m.spec_sha256, rows: None, ids: None };
        let present = done_chunks(&prev)?
            .into_iter()
            .filter(|&k| check_part(&prev, "runs", k, &expect, true).is_ok() && (!m.timeseries || check_part(&prev, "timeseries", k, &expect, true).is_ok()))
            .collect();
        Ok(Carry { ext, present, runs: Cache::default(), series: Cache::default() })
    }

    /// Whether run `id` of the new plan is kept: it was a run of the earlier plan and its part
    /// is there.
    pub fn keeps(&self, id: u64) -> bool {
        self.ext.carried.get(&id).is_some_and(|(_, chunk)| self.present.contains(chunk))
    }

    /// The kept rows of the new plan's `ids` (each kept), under their new run_ids, in the order
    /// of `ids`: the runs rows and, with time series, their samples.
    pub fn rows(&mut self, ids: &[u64], timeseries: bool) -> Result<(Option<RecordBatch>, Option<RecordBatch>), Error> {
        if ids.is_empty() {
            return Ok((None, None));
        }
        let prev = prev_dir(&self.ext.out);
        let pick = |cache: &mut Cache, sub: &str| -> Result<RecordBatch, Error> {
            // One `take` per run of consecutive ids from the same earlier part.
            let mut pieces: Vec<RecordBatch> = Vec::new();
            let mut cur: Option<(usize, Arc<Part>, PathBuf)> = None;
            let (mut idx, mut new_ids): (Vec<u32>, Vec<u64>) = (Vec::new(), Vec::new());
            let flush = |cur: &Option<(usize, Arc<Part>, PathBuf)>, idx: &mut Vec<u32>, new_ids: &mut Vec<u64>, pieces: &mut Vec<RecordBatch>| -> Result<(), Error> {
                if let Some((_, part, path)) = cur {
                    let taken = arrow::compute::take_record_batch(&part.batch, &arrow::array::UInt32Array::from(std::mem::take(idx)))
                        .map_err(|e| DatasetError::format(path, e.to_string()))?;
                    pieces.push(renumber(taken, std::mem::take(new_ids), path)?);
                }
                Ok(())
            };
            for &id in ids {
                let (old, chunk) = self.ext.carried[&id];
                if cur.as_ref().is_none_or(|c| c.0 != chunk) {
                    flush(&cur, &mut idx, &mut new_ids, &mut pieces)?;
                    let path = prev.join(sub).join(part_name(chunk));
                    cur = Some((chunk, cache.get(&path, chunk)?, path));
                }
                let (_, part, path) = cur.as_ref().expect("set above");
                let rows = part.rows.get(&old).ok_or_else(|| {
                    Error::from(DatasetError::format(path, format!("run {old} of its chunk is missing")))
                })?;
                idx.extend_from_slice(rows);
                new_ids.extend(std::iter::repeat_n(id, rows.len()));
            }
            flush(&cur, &mut idx, &mut new_ids, &mut pieces)?;
            let schema = pieces[0].schema();
            arrow::compute::concat_batches(&schema, &pieces).map_err(|e| DatasetError::format(&prev, e.to_string()).into())
        };
        let runs = pick(&mut self.runs, "runs")?;
        let series = if timeseries { Some(pick(&mut self.series, "timeseries")?) } else { None };
        Ok((Some(runs), series))
    }
}

/// `batch` with its run_id column replaced by `ids`.
fn renumber(batch: RecordBatch, ids: Vec<u64>, path: &Path) -> Result<RecordBatch, Error> {
    let i = batch.schema().index_of("run_id").map_err(|_| DatasetError::format(path, "no `run_id` column"))?;
    let mut cols: Vec<ArrayRef> = batch.columns().to_vec();
    cols[i] = Arc::new(UInt64Array::from(ids));
    RecordBatch::try_new(batch.schema(), cols).map_err(|e| DatasetError::format(path, e.to_string()).into())
}

/// `computed` and `kept` rows of one chunk as one batch in run_id order (rows of one run keep
/// their order: time series stay in time order). The schema is `computed`'s when there is one.
pub fn merge(computed: Option<RecordBatch>, kept: Option<RecordBatch>, what: &Path) -> Result<RecordBatch, Error> {
    let bad = |e: arrow::error::ArrowError| Error::from(DatasetError::format(what, e.to_string()));
    let both = match (computed, kept) {
        (Some(c), None) => return Ok(c),
        (None, Some(k)) => return Ok(k),
        (None, None) => unreachable!("a chunk has rows"),
        (Some(c), Some(k)) => {
            if c.schema().fields().len() != k.schema().fields().len()
                || c.schema().fields().iter().zip(k.schema().fields()).any(|(a, b)| a.name() != b.name() || a.data_type() != b.data_type())
            {
                return Err(DatasetError::format(what, "the earlier dataset's columns differ from this plan's").into());
            }
            let k = RecordBatch::try_new(c.schema(), k.columns().to_vec()).map_err(bad)?;
            arrow::compute::concat_batches(&c.schema(), &[c, k]).map_err(bad)?
        }
    };
    let ids = run_ids(&both, what)?;
    // A stable order by run_id: sort (run_id, row) pairs.
    let mut order: Vec<u32> = (0..both.num_rows() as u32).collect();
    order.sort_by_key(|&r| (ids.value(r as usize), r));
    arrow::compute::take_record_batch(&both, &arrow::array::UInt32Array::from(order)).map_err(bad)
}
