//! The manifest, `DIR/hydrosweep.json`: what a dataset directory holds (spec, model version,
//! chunking, shards), sealed by its own checksum.
//!
//! The manifest is the root of trust of a dataset: the parts' records are checked against its
//! plan hash, and `analyze` and `envelope` read their criteria from its spec text. So it carries
//! [`Manifest::manifest_sha256`], the sha256 of everything else in it, and every reader checks
//! it ([`read_manifest`]): an edit by anything but hydrosweep (a criterion's limit, a flipped
//! byte in the spec, a changed hash) is found. The readers above this layer also rebuild the plan
//! from the stored spec and compare its hash with the recorded one (`crate::stored`).

use super::error::DatasetError;
use std::path::Path;

/// The manifest stored as `DIR/hydrosweep.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// The hydrosweep that wrote it.
    pub hydrosweep_version: String,
    /// [`super::MODEL_VERSION`] of the data.
    pub model_version: String,
    /// The spec's `name`.
    pub spec_name: String,
    /// The spec's file name.
    pub spec_file: String,
    /// sha256 of the spec text.
    pub spec_sha256: String,
    /// The spec text.
    pub spec_toml: String,
    /// The shard count of the last `run` that wrote here (1 without `--shard`).
    pub shards: usize,
    /// Valid runs of the plan.
    pub runs: u64,
    /// Runs per part file.
    pub chunk_runs: usize,
    /// Part files of the whole plan.
    pub chunks: usize,
    /// Whether the dataset has time series.
    pub timeseries: bool,
    /// sha256 of the spec's canonical plan (`Spec::plan_sha256`): the dataset's identity, so a
    /// comment or layout edit of the spec does not change it. Empty in manifests written before
    /// it existed (then `spec_sha256` is compared).
    #[serde(default)]
    pub plan_sha256: String,
    /// The same without a Sobol' design's `n` (extending n keeps the earlier runs).
    #[serde(default)]
    pub extend_sha256: String,
    /// A Sobol' design's base samples n.
    #[serde(default)]
    pub sobol_n: Option<u64>,
    /// sha256 (hex) of this manifest's JSON with this field empty ([`Manifest::content_sha256`]):
    /// the seal every reader checks. Empty in manifests written before it existed: such a
    /// manifest cannot be vouched for until `run SPEC --resume` with its own spec seals it.
    #[serde(default)]
    pub manifest_sha256: String,
}

/// Whether a manifest's seal holds ([`read_manifest_unchecked`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seal {
    /// `manifest_sha256` is the checksum of the content, and `spec_sha256` that of `spec_toml`.
    Sound,
    /// Written before manifests were sealed (no `manifest_sha256`).
    Missing,
    /// The checksum or the spec's hash does not match: edited or damaged after it was written.
    Broken,
}

impl Manifest {
    /// sha256 (hex) of the manifest's compact JSON with `manifest_sha256` empty: the fields in
    /// their declared order, so the value does not depend on how the file was laid out.
    pub fn content_sha256(&self) -> String {
        let mut c = self.clone();
        c.manifest_sha256.clear();
        hex_sha256(serde_json::to_string(&c).expect("a manifest serialises").as_bytes())
    }

    /// The manifest with its seal set.
    pub fn sealed(mut self) -> Manifest {
        self.manifest_sha256 = self.content_sha256();
        self
    }

    /// Whether the seal holds, and the spec text is the one `spec_sha256` names.
    pub fn seal(&self) -> Seal {
        if self.manifest_sha256.is_empty() {
            Seal::Missing
        } else if self.manifest_sha256 != self.content_sha256() || self.spec_sha256 != hex_sha256(self.spec_toml.as_bytes()) {
            Seal::Broken
        } else {
            Seal::Sound
        }
    }

    /// What does not hold in a manifest whose seal is not [`Seal::Sound`], for messages: the
    /// spec text against its hash, and the checksum against the content.
    pub fn seal_problems(&self) -> Vec<String> {
        let mut why = Vec::new();
        let spec = hex_sha256(self.spec_toml.as_bytes());
        if spec != self.spec_sha256 {
            why.push(format!("spec_toml hashes to {spec}, but spec_sha256 says {}", self.spec_sha256));
        }
        if self.manifest_sha256.is_empty() {
            why.push("it has no manifest_sha256 (written by a hydrosweep before manifests were sealed)".into());
        } else if self.manifest_sha256 != self.content_sha256() {
            why.push(format!("its content hashes to {}, but manifest_sha256 says {}", self.content_sha256(), self.manifest_sha256));
        }
        why
    }

    /// The fields in which `self` and `other` describe different datasets (everything but the
    /// writer's version, the file name, the shard count and the seal), by name.
    pub fn differences(&self, other: &Manifest) -> Vec<&'static str> {
        let mut d = Vec::new();
        let mut cmp = |name: &'static str, same: bool| {
            if !same {
                d.push(name);
            }
        };
        cmp("model_version", self.model_version == other.model_version);
        cmp("spec_name", self.spec_name == other.spec_name);
        cmp("spec_sha256", self.spec_sha256 == other.spec_sha256);
        cmp("spec_toml", self.spec_toml == other.spec_toml);
        cmp("runs", self.runs == other.runs);
        cmp("chunk_runs", self.chunk_runs == other.chunk_runs);
        cmp("chunks", self.chunks == other.chunks);
        cmp("timeseries", self.timeseries == other.timeseries);
        cmp("plan_sha256", self.plan_sha256 == other.plan_sha256);
        cmp("extend_sha256", self.extend_sha256 == other.extend_sha256);
        cmp("sobol_n", self.sobol_n == other.sobol_n);
        d
    }
}

/// sha256 of `bytes`, lowercase hex.
fn hex_sha256(bytes: &[u8]) -> String {
    use sha2::{Digest, Sha256};
    Sha256::digest(bytes).iter().map(|b| format!("{b:02x}")).collect()
}

/// The manifest's file name in a dataset directory.
pub const MANIFEST: &str = "hydrosweep.json";

/// Read the manifest of `out`, if there is one, and check its seal: a manifest whose seal does
/// not hold is an error naming what does not match (exit 1); `run SPEC --resume` with the
/// dataset's own spec seals one written before seals existed.
pub fn read_manifest(out: &Path) -> Result<Option<Manifest>, DatasetError> {
    let Some(m) = read_manifest_unchecked(out)? else { return Ok(None) };
    match m.seal() {
        Seal::Sound => Ok(Some(m)),
        seal => Err(broken(out, &m, seal)),
    }
}

/// The error of a manifest whose seal does not hold.
pub fn broken(out: &Path, m: &Manifest, seal: Seal) -> DatasetError {
    let hint = match seal {
        Seal::Missing => format!(
            "it cannot be vouched for: `hydrosweep run SPEC --out {} --resume` with the dataset's own spec checks the parts against it and seals it",
            out.display()
        ),
        _ => "it was edited or damaged after hydrosweep wrote it, so nothing in the dataset can be vouched for: restore it, \
              or discard the dataset with `hydrosweep run SPEC --out DIR --force`"
            .to_string(),
    };
    DatasetError::format(out.join(MANIFEST), format!("the manifest's seal does not hold: {}; {hint}", m.seal_problems().join("; ")))
}

/// Read the manifest of `out`, if there is one, without checking its seal (the runner, which
/// decides what to do with a broken one; everything else reads through [`read_manifest`]).
pub fn read_manifest_unchecked(out: &Path) -> Result<Option<Manifest>, DatasetError> {
    let path = out.join(MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| DatasetError::format(path, format!("not a hydrosweep manifest: {e}"))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(DatasetError::io(path, e)),
    }
}

/// Write `manifest`, sealed, to `out/hydrosweep.json` through the writer's private temporary
/// directory `tmp`, unless the file already holds exactly that text.
pub fn write_manifest(out: &Path, tmp: &Path, manifest: &Manifest) -> Result<(), DatasetError> {
    let text = serde_json::to_string_pretty(&manifest.clone().sealed()).expect("manifest serialises");
    let dest = out.join(MANIFEST);
    if std::fs::read_to_string(&dest).ok().as_deref() == Some(text.as_str()) {
        return Ok(());
    }
    super::atomic::write_bytes(&tmp.join(MANIFEST), &dest, text.as_bytes())
}

