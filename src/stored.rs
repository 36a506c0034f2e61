//! A dataset as stored, opened for reading: its manifest read with its seal checked
//! ([`crate::dataset::read_manifest`]), its spec parsed from the manifest's own text, and the plan
//! rebuilt from that spec compared with what the manifest records (plan hash, run and part
//! counts, a Sobol' design's n). Every reader of a dataset goes through here: `status`,
//! `analyze`, `envelope`, the verified runs reader; `run --resume` checks the same against the
//! spec it is given (`runner::prepare`). The parts are then checked against their records,
//! which name the same plan hash (`dataset::index`).
//!
//! It sits above `dataset` and `study` (it needs both) and below the commands.

use crate::dataset::{read_manifest, DatasetError, Manifest, MANIFEST};
use crate::study::{Plan, Spec};
use std::path::Path;

/// The manifest of the dataset in `dir` (its seal checked) and its spec, parsed from the
/// manifest's text with `allow_implausible` (its values were accepted when it was written).
/// No manifest, a broken seal or a stored spec that does not parse is an error (exit 1).
pub fn read(dir: &Path) -> Result<(Manifest, Spec), DatasetError> {
    let m = read_manifest(dir)?.ok_or_else(|| {
        DatasetError::format(dir, format!("no {MANIFEST}: not a hydrosweep dataset (is this the --out of `hydrosweep run`?)"))
    })?;
    let spec = spec_of(dir, &m)?;
    Ok((m, spec))
}

/// The spec stored in manifest `m` of `dir`, parsed with `allow_implausible`.
pub fn spec_of(dir: &Path, m: &Manifest) -> Result<Spec, DatasetError> {
    let mut spec = Spec::parse(&m.spec_toml, &m.spec_file)
        .map_err(|e| DatasetError::format(dir.join(MANIFEST), format!("the spec stored in the manifest does not parse: {e}")))?;
    spec.allow_implausible = true;
    Ok(spec)
}

/// Whether manifest `m` of `dir` (already read, its seal checked by the caller) is consistent:
/// its spec parses and rebuilds the plan it records ([`check_plan`]).
pub fn check(dir: &Path, m: &Manifest) -> Result<Plan, DatasetError> {
    let plan = plan_of(dir, spec_of(dir, m)?)?;
    check_plan(dir, m, &plan)?;
    Ok(plan)
}

/// The plan of a parsed stored spec (a plan of any size: it was accepted when it was written).
pub fn plan_of(dir: &Path, spec: Spec) -> Result<Plan, DatasetError> {
    Plan::new(spec, true).map_err(|e| DatasetError::format(dir.join(MANIFEST), format!("the spec stored in the manifest makes no plan: {e}")))
}

/// Compare the plan rebuilt from the manifest's spec with what the manifest records: its plan
/// hash (and the hash without n of a Sobol' design), the runs, the part count and n. Each
/// mismatch is named in one error (exit 1).
pub fn check_plan(dir: &Path, m: &Manifest, plan: &Plan) -> Result<(), DatasetError> {
    let spec = plan.spec();
    let mut why = Vec::new();
    if !m.plan_sha256.is_empty() {
        let rebuilt = spec.plan_sha256(false);
        if rebuilt != m.plan_sha256 {
            why.push(format!("its spec's plan hashes to {rebuilt}, but plan_sha256 says {}", m.plan_sha256));
        }
        let ext = if spec.sobol_n().is_some() { spec.plan_sha256(true) } else { String::new() };
        if ext != m.extend_sha256 {
            why.push(format!("its spec's plan without n hashes to {ext:?}, but extend_sha256 says {:?}", m.extend_sha256));
        }
    }
    if m.runs != plan.len() {
        why.push(format!("its spec plans {} runs, but runs says {}", plan.len(), m.runs));
    }
    if m.chunk_runs == 0 || m.chunks as u64 != m.runs.div_ceil(m.chunk_runs.max(1) as u64) {
        why.push(format!("{} parts of {} runs do not hold {} runs", m.chunks, m.chunk_runs, m.runs));
    }
    if m.sobol_n != spec.sobol_n() {
        why.push(format!("its spec's Sobol' n is {:?}, but sobol_n says {:?}", spec.sobol_n(), m.sobol_n));
    }
    if why.is_empty() {
        return Ok(());
    }
    Err(DatasetError::format(
        dir.join(MANIFEST),
        format!("inconsistent manifest: {}; nothing in the dataset can be vouched for", why.join("; ")),
    ))
}

/// [`read`], [`plan_of`] and [`check_plan`]: the manifest and the plan of the dataset in `dir`,
/// each checked against the other.
pub fn open(dir: &Path) -> Result<(Manifest, Plan), DatasetError> {
    let (m, spec) = read(dir)?;
    let plan = plan_of(dir, spec)?;
    check_plan(dir, &m, &plan)?;
    Ok((m, plan))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = "name = \"t\"\n[base]\ndirection = \"hoist\"\nt_end = 8.0\n[[grid]]\nH = [2.0, 5.0]\nrod = [0.12, 0.14]\n[criteria]\nx_amplitude = { max = 3e-3 }\n";

    fn manifest_of(text: &str) -> Manifest {
        let spec = Spec::parse(text, "t.toml").unwrap();
        let plan = Plan::new(spec.clone(), true).unwrap();
        Manifest {
            hydrosweep_version: "test".into(),
            model_version: crate::dataset::MODEL_VERSION.into(),
            spec_name: "t".into(),
            spec_file: "t.toml".into(),
            spec_sha256: spec.sha256.clone(),
            spec_toml: text.into(),
            shards: 1,
            runs: plan.len(),
            chunk_runs: 2,
            chunks: plan.len().div_ceil(2) as usize,
            timeseries: false,
            plan_sha256: spec.plan_sha256(false),
            extend_sha256: String::new(),
            sobol_n: None,
            manifest_sha256: String::new(),
        }
        .sealed()
    }

    #[test]
    fn a_consistent_manifest_rebuilds_its_plan() {
        let m = manifest_of(SPEC);
        assert_eq!(m.seal(), crate::dataset::Seal::Sound);
        let plan = check(Path::new("D"), &m).unwrap();
        assert_eq!(plan.len(), 4);
    }

    #[test]
    fn a_resealed_manifest_whose_spec_plans_other_runs_is_inconsistent() {
        // An edit that also fixes spec_sha256 and the seal: only the rebuilt plan finds it.
        let mut m = manifest_of(SPEC);
        m.spec_toml = SPEC.replace("0.14", "0.16");
        m.spec_sha256 = Spec::parse(&m.spec_toml, "t.toml").unwrap().sha256;
        let m = m.sealed();
        assert_eq!(m.seal(), crate::dataset::Seal::Sound);
        let e = check(Path::new("D"), &m).unwrap_err().to_string();
        assert!(e.contains("inconsistent manifest") && e.contains("plan_sha256"), "{e}");
        // Criteria are outside the plan hash: the same edit of them is consistent.
        let mut m = manifest_of(SPEC);
        m.spec_toml = SPEC.replace("3e-3", "3e-2");
        m.spec_sha256 = Spec::parse(&m.spec_toml, "t.toml").unwrap().sha256;
        assert!(check(Path::new("D"), &m.sealed()).is_ok());
    }

    #[test]
    fn the_seal_finds_an_edit_of_the_criteria() {
        let mut m = manifest_of(SPEC);
        m.spec_toml = SPEC.replace("3e-3", "3e-2");
        assert_eq!(m.seal(), crate::dataset::Seal::Broken);
        let mut m = manifest_of(SPEC);
        m.shards = 3;
        assert_eq!(m.seal(), crate::dataset::Seal::Broken);
        m.manifest_sha256.clear();
        assert_eq!(m.seal(), crate::dataset::Seal::Missing);
    }
}
