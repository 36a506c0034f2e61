//! Before a run writes anything: the dataset directory prepared under the manifest lock (a
//! different plan refused or discarded, shards joined, the manifest written), and every part
//! already there verified before it is trusted.

use super::{extend, lock, Job, RunOptions, Shard};
use crate::dataset::index::{self, Expect};
use crate::dataset::layout::{done_chunks, part_name, private_tmp, PrivateTmp};
use crate::dataset::{read_manifest_unchecked, write_manifest, Manifest, Seal, MANIFEST};
use crate::error::Error;

/// Prepare `out` for a run: refuse a non-empty directory without `--resume`, refuse a different
/// spec without `--force` (which then discards the old parts), write the manifest. A shard of N
/// joins a dataset of the same spec split into the same N shards without `--resume` while none
/// of its own parts is there (shards started by hand at once into one directory).
///
/// It runs under the manifest lock ([`lock`]). A shard never changes the manifest under other
/// running shards (another shard count, or discarding their dataset with `--force`); a
/// directory with part files and no manifest is refused unless `--force` (which discards them).
pub(super) fn prepare_dir(job: &Job<'_>, opts: &RunOptions, manifest: &Manifest, writers: &lock::WriterLock) -> Result<(PrivateTmp, Vec<String>), Error> {
    let out = &opts.out;
    if out.exists() && !out.is_dir() {
        return Err(Error::flag("--out", format!("{} exists and is not a directory", out.display())));
    }
    let _manifest_lock = writers.manifest()?;
    crate::dataset::layout::check_own_dirs(out)?;
    let (non_empty, foreign) = dir_entries(out)?;
    let moved = if non_empty { admit(job, opts, manifest, writers, foreign)? } else { Vec::new() };
    for sub in ["runs", "timeseries"] {
        if sub == "timeseries" && !manifest.timeseries {
            continue;
        }
        crate::dataset::layout::create_real_dir(&out.join(sub))?;
    }
    if opts.resume {
        // Leftovers of killed or interrupted processes of this host (never another host's).
        for stale in crate::dataset::layout::stale_tmp_dirs(out) {
            let _ = std::fs::remove_dir_all(&stale);
        }
    }
    let tmp = private_tmp(out)?;
    // Every shard of a dataset writes the same manifest; rewrite it only when it changes.
    write_manifest(out, tmp.path(), manifest)?;
    Ok((tmp, moved))
}

/// A non-empty `out` ([`prepare_dir`], under the manifest lock): what is there is refused,
/// discarded (`--force`), joined (a shard beside the others), continued (`--resume`) or
/// extended, by the rules of [`prepare_dir`]; `foreign`: it holds entries that are not a
/// dataset's.
fn admit(job: &Job<'_>, opts: &RunOptions, manifest: &Manifest, writers: &lock::WriterLock, foreign: bool) -> Result<Vec<String>, Error> {
    let mut moved = Vec::new();
    let out = &opts.out;
    let existing = read_manifest_unchecked(out)?;
    // A damaged manifest (its seal does not hold, or its stored spec does not rebuild the plan
    // it records) is never rewritten to this spec's unless it describes exactly this dataset
    // (then the parts are verified against it, and it is sealed anew), or --force discards the
    // dataset. A sound manifest equal to this spec's is consistent by construction; one that
    // differs (other criteria, another spec) has its plan rebuilt and checked first.
    let damage = existing.as_ref().and_then(|m| {
        let differs = manifest.differences(m);
        if differs.is_empty() {
            return None;
        }
        let problems = if m.seal() != Seal::Sound {
            format!("the manifest's seal does not hold ({})", m.seal_problems().join("; "))
        } else {
            crate::stored::check(out, m).err()?.to_string()
        };
        Some((problems, differs))
    });
    if let Some((problems, differs)) = damage {
        if !opts.force {
            return Err(crate::dataset::DatasetError::format(
                out.join(MANIFEST),
                format!(
                    "{problems}, and it differs from this spec's in {}: hydrosweep does not rewrite a damaged manifest; \
                     restore it, or discard the dataset with --force",
                    differs.join(", ")
                ),
            )
            .into());
        }
        if !writers.others().is_empty() {
            return Err(Error::flag(
                "--force",
                format!("{} is being written by other shards ({}); it cannot be discarded under them", out.display(), writers.others().join("; ")),
            ));
        }
        return discard(out);
    }
    // Parts without a manifest: whose they are is unknown; never adopted.
    let has_parts = |sub: &str| std::fs::read_dir(out.join(sub)).is_ok_and(|mut rd| rd.next().is_some());
    if existing.is_none() && (has_parts("runs") || has_parts("timeseries")) {
        if !opts.force {
            return Err(Error::flag(
                "--out",
                format!(
                    "{} holds part files but no {MANIFEST}: which spec they belong to is unknown, so they are not adopted; \
                     use another --out, or --force to discard them",
                    out.display()
                ),
            ));
        }
        moved = discard(out)?;
    }
    // Other shards are writing: nothing they rely on may change.
    let others = writers.others();
    if !others.is_empty() {
        if let Some(m) = existing.as_ref().filter(|m| m.shards != opts.shard.count) {
            return Err(Error::flag(
                "--shard",
                format!(
                    "{} is being written by shards of a {}-way split ({}); a shard of a {}-way split would change the manifest they rely on: \
                     wait for them, or use --shard I/{}",
                    out.display(),
                    m.shards,
                    others.join("; "),
                    opts.shard.count,
                    m.shards
                ),
            ));
        }
    }
    // The same spec, cut the same way, by the same model: only then may parts be mixed.
    let same_spec = existing.as_ref().map(|m| (same_plan(job, manifest, m) || extends(manifest, m)) && m.chunk_runs == manifest.chunk_runs && m.model_version == manifest.model_version);
    // Extending n: the earlier runs keep their run ids and values; only a last part that
    // was not full is recomputed (its runs are a prefix of the new, full chunk).
    if let (Some(m), Some(true)) = (&existing, same_spec) {
        if extends(manifest, m) && opts.resume && m.chunk_runs > 0 && m.runs % m.chunk_runs as u64 != 0 {
            let last = part_name((m.runs / m.chunk_runs as u64) as usize);
            for sub in ["runs", "timeseries"] {
                let p = out.join(sub).join(&last);
                if p.exists() {
                    std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
                }
            }
        }
    }
    let extension = match &job.extends {
        extend::Extends::Yes(e) => Some(e),
        _ => None,
    };
    if let (Some(ext), Some(false), true, false) = (extension, same_spec, opts.resume, opts.force) {
        if opts.shard.count > 1 {
            return Err(Error::flag(
                "--shard",
                format!(
                    "this spec's plan contains the {} runs of the dataset in {} and adds more; extending a dataset \
                     is done by one process: run it once without --shard (then shards may --resume it)",
                    ext.carried.len(),
                    out.display()
                ),
            ));
        }
        extend::move_aside(ext, &out.join(".tmp"))?;
    }
    match (same_spec, existing) {
        (Some(false), _) if extension.is_some() && opts.resume && !opts.force => Ok(moved),
        (Some(false), Some(m)) if !opts.force => Err(different_dataset(job, opts, manifest, &m)),
        (Some(false), _) => {
            if !others.is_empty() {
                return Err(Error::flag(
                    "--force",
                    format!("{} is being written by other shards ({}); it cannot be discarded under them", out.display(), others.join("; ")),
                ));
            }
            discard(out)
        }
        (None, _) if foreign && !opts.force => {
            Err(Error::flag("--out", format!("{} is not empty and holds no hydrosweep dataset; use an empty or new directory", out.display())))
        }
        (Some(true), Some(m)) if !opts.resume && !opts.force => join(opts, &m).map(|()| moved),
        _ => Ok(moved),
    }
}

/// Whether the dataset of manifest `m` has this job's plan: by its canonical text (so a comment
/// edit is the same plan), or by the spec text for manifests older than that.
fn same_plan(job: &Job<'_>, manifest: &Manifest, m: &Manifest) -> bool {
    if m.plan_sha256.is_empty() {
        m.spec_sha256 == job.spec_sha256
    } else {
        m.plan_sha256 == manifest.plan_sha256
    }
}

/// Whether this job's plan (`manifest`) extends the Sobol' design of manifest `m` to a larger n.
fn extends(manifest: &Manifest, m: &Manifest) -> bool {
    !m.extend_sha256.is_empty() && m.extend_sha256 == manifest.extend_sha256 && matches!((m.sobol_n, manifest.sobol_n), (Some(old), Some(new)) if new > old)
}

/// The refusal of a dataset of another spec or model (manifest `m`) in `--out`, with how this
/// plan relates to it.
fn different_dataset(job: &Job<'_>, opts: &RunOptions, manifest: &Manifest, m: &Manifest) -> Error {
    let relation = match &job.extends {
        extend::Extends::Yes(e) => format!("This spec's plan contains all {} of its runs: --resume keeps them and computes only the new ones. ", e.carried.len()),
        extend::Extends::No(why) => format!("It cannot be extended to this plan: {why}. "),
        extend::Extends::NotApplicable => String::new(),
    };
    Error::flag(
        "--out",
        format!(
            "{} holds a dataset of a different spec or model ({} with sha256 {}, model version {}, \
             {} runs per part); this spec has sha256 {} (model version {}, {} runs per part). \
             {relation}Use another --out, or --force to discard the old dataset",
            opts.out.display(),
            m.spec_name,
            m.spec_sha256,
            m.model_version,
            m.chunk_runs,
            job.spec_sha256,
            manifest.model_version,
            manifest.chunk_runs
        ),
    )
}

/// A dataset of this spec (manifest `m`) without `--resume`: a shard may start beside the other
/// shards of the same split (shards started by hand at once) as long as none of its own parts
/// is there yet; anything else is refused.
fn join(opts: &RunOptions, m: &Manifest) -> Result<(), Error> {
    let out = &opts.out;
    let own = done_chunks(out)?.into_iter().filter(|&k| opts.shard.owns(k)).count();
    let split = m.shards == opts.shard.count;
    if opts.shard.count > 1 && split && own == 0 {
        return Ok(());
    }
    let why = if opts.shard.count > 1 && split {
        format!("already holds {own} part(s) of shard {}/{} of this spec", opts.shard.index, opts.shard.count)
    } else if opts.shard.count > 1 {
        format!("already holds a dataset of this spec split into {} shard(s), not {}", m.shards, opts.shard.count)
    } else {
        "already holds a dataset of this spec".to_string()
    };
    Err(Error::flag("--out", format!("{} {why}; use --resume to continue it", out.display())))
}

/// Entries a dataset (or a shard starting beside us) may have; anything else is the user's.
fn ours(name: &str) -> bool {
    matches!(name, MANIFEST | "runs" | "timeseries" | ".tmp" | extend::PREVIOUS | lock::LOCK_DIR | index::INDEX | index::DAMAGED) || crate::dataset::audit::is_audit_file(name)
}

/// Whether `out` has entries, and whether any of them is not a dataset's.
pub(super) fn dir_entries(out: &std::path::Path) -> Result<(bool, bool), Error> {
    let (mut non_empty, mut foreign) = (false, false);
    if out.is_dir() {
        for e in std::fs::read_dir(out).map_err(|e| Error::io(out, e))? {
            let e = e.map_err(|e| Error::io(out, e))?;
            non_empty = true;
            foreign |= !ours(&e.file_name().to_string_lossy());
        }
    }
    Ok((non_empty, foreign))
}

/// Discard a dataset (under the exclusive lock, or no other shard running): only what the
/// dataset's own records name is deleted (a part with its checksum record, a record, the
/// manifest of an extension's earlier dataset); everything else in its directories (a file of
/// the user's, a part without a record) is moved to `out/.damaged/` and named in the returned
/// lines. Then the temporary directories of dead processes of this host (each proven by its
/// owner file).
fn discard(out: &std::path::Path) -> Result<Vec<String>, Error> {
    let mut moved = Vec::new();
    // Nothing is deleted through a link: the dataset's directories (and those of .previous)
    // must be real ones.
    crate::dataset::layout::check_own_dirs(out)?;
    let prev = out.join(extend::PREVIOUS);
    if prev.is_dir() {
        crate::dataset::layout::check_own_dirs(&prev)?;
    }
    // The audit files (and their records) are hydrosweep's: the audit of the old dataset goes.
    for name in std::fs::read_dir(out).map_err(|e| Error::io(out, e))?.flatten().map(|e| e.file_name().to_string_lossy().to_string()) {
        let path = out.join(&name);
        if crate::dataset::audit::is_audit_file(&name) && std::fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_file()) {
            std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
            let rec = crate::dataset::audit::record_path(&path);
            if std::fs::symlink_metadata(&rec).is_ok_and(|m| m.file_type().is_file()) {
                std::fs::remove_file(&rec).map_err(|e| Error::io(&rec, e))?;
            }
        }
    }
    discard_in(out, out, "", &mut moved)?;
    if prev.is_dir() {
        discard_in(out, &prev, "previous-", &mut moved)?;
        let m = prev.join(MANIFEST);
        if std::fs::symlink_metadata(&m).is_ok_and(|t| t.file_type().is_file()) {
            std::fs::remove_file(&m).map_err(|e| Error::io(&m, e))?;
        }
        aside_rest(out, &prev, "previous", &mut moved)?;
    }
    for stale in crate::dataset::layout::stale_tmp_dirs(out) {
        let _ = std::fs::remove_dir_all(&stale);
    }
    Ok(moved)
}

/// [`discard`] of the tables and records under `root` (the dataset, or its `.previous`): what
/// is not hydrosweep's goes to `out/.damaged/<prefix><table>/`.
fn discard_in(out: &std::path::Path, root: &std::path::Path, prefix: &str, moved: &mut Vec<String>) -> Result<(), Error> {
    use crate::dataset::layout::parse_part_name;
    let is_file = |p: &std::path::Path| std::fs::symlink_metadata(p).is_ok_and(|m| m.file_type().is_file());
    for table in index::TABLES {
        let dir = root.join(table);
        if !dir.is_dir() {
            continue;
        }
        for e in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
            let e = e.map_err(|e| Error::io(&dir, e))?;
            let (path, name) = (e.path(), e.file_name().to_string_lossy().to_string());
            let chunk = parse_part_name(&name).filter(|&k| part_name(k) == name);
            let record = chunk.map(|k| index::record_path(root, table, k));
            match record.filter(|r| is_file(r) && is_file(&path)) {
                Some(r) => {
                    std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
                    std::fs::remove_file(&r).map_err(|e| Error::io(&r, e))?;
                }
                None => {
                    let to = index::move_aside(out, &format!("{prefix}{table}"), &path)?;
                    moved.push(format!("{prefix}{table}/{name}: not named by the dataset's records (not hydrosweep's), kept as {}", to.display()));
                }
            }
        }
        let _ = std::fs::remove_dir(&dir);
    }
    // The records left (of parts no longer there) are hydrosweep's; anything else is moved aside.
    for table in index::TABLES {
        let dir = root.join(index::INDEX).join(table);
        if !dir.is_dir() {
            continue;
        }
        for e in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
            let e = e.map_err(|e| Error::io(&dir, e))?;
            let (path, name) = (e.path(), e.file_name().to_string_lossy().to_string());
            let record = name.strip_suffix(".json").and_then(parse_part_name).is_some_and(|k| format!("{}.json", part_name(k)) == name);
            if record && is_file(&path) {
                std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
            } else {
                let to = index::move_aside(out, &format!("{prefix}index-{table}"), &path)?;
                moved.push(format!("{prefix}{}/{table}/{name}: not a record of the dataset, kept as {}", index::INDEX, to.display()));
            }
        }
        let _ = std::fs::remove_dir(&dir);
    }
    aside_rest(out, &root.join(index::INDEX), &format!("{prefix}index"), moved)
}

/// Move whatever is left in `dir` (after [`discard_in`] took hydrosweep's own files) to
/// `out/.damaged/<what>/`, then remove the empty `dir`.
fn aside_rest(out: &std::path::Path, dir: &std::path::Path, what: &str, moved: &mut Vec<String>) -> Result<(), Error> {
    if !dir.is_dir() {
        return Ok(());
    }
    for e in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let e = e.map_err(|e| Error::io(dir, e))?;
        let name = e.file_name().to_string_lossy().to_string();
        let to = index::move_aside(out, what, &e.path())?;
        moved.push(format!("{what}/{name}: not hydrosweep's, kept as {}", to.display()));
    }
    std::fs::remove_dir(dir).map_err(|e| Error::io(dir, e))
}

/// Verify before trusting: every part in `out` outside the plan (a stray) is moved to
/// `out/.damaged/`; every present part of this shard's chunks is checked against its record
/// (sha256, size, rows, run_id range, plan), and a chunk whose runs or time-series part fails is
/// moved aside whole, so it is recomputed. One line per moved file.
pub(super) fn repair(out: &std::path::Path, manifest: &Manifest, ids: &(dyn Fn(u64, u64) -> Vec<u64> + Sync), chunk: usize, shard: Shard) -> Result<Vec<String>, Error> {
    let n_chunks = manifest.chunks;
    let mut moved = Vec::new();
    let tables: &[&str] = if manifest.timeseries { &index::TABLES } else { &index::TABLES[..1] };
    for &table in tables {
        for p in index::strays(out, table, n_chunks)? {
            let name = p.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            index::move_aside(out, table, &p)?;
            moved.push(format!("{table}/{name}: not a part of this plan"));
        }
    }
    for k in (0..n_chunks).filter(|&k| shard.owns(k)) {
        let name = part_name(k);
        let (runs, series) = (out.join("runs").join(&name), out.join("timeseries").join(&name));
        if !runs.exists() {
            continue; // to do anyway; an orphan time-series part is overwritten
        }
        let these = ids(k as u64 * chunk as u64, chunk as u64);
        let span = these.first().zip(these.last()).map(|(a, b)| (*a, *b));
        let expect = Expect { plan_sha256: &manifest.plan_sha256, extend_sha256: &manifest.extend_sha256, spec_sha256: &manifest.spec_sha256, rows: Some(these.len() as u64), ids: span };
        let mut why = index::check_part(out, "runs", k, &expect, true).err().map(|w| format!("runs/{name}: {w}"));
        if why.is_none() && manifest.timeseries {
            let expect = Expect { rows: None, ..expect };
            why = if !series.exists() {
                Some(format!("timeseries/{name}: missing while its runs part is there"))
            } else {
                index::check_part(out, "timeseries", k, &expect, true).err().map(|w| format!("timeseries/{name}: {w}"))
            };
        }
        if let Some(why) = why {
            index::move_aside(out, "runs", &runs)?;
            if series.exists() {
                index::move_aside(out, "timeseries", &series)?;
            }
            moved.push(why);
        }
    }
    Ok(moved)
}
