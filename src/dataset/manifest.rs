//! The manifest, `DIR/hydrosweep.json`: what a dataset directory holds (spec, model version,
//! chunking, shards).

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
}

/// The manifest's file name in a dataset directory.
pub const MANIFEST: &str = "hydrosweep.json";

/// Read the manifest of `out`, if there is one.
pub fn read_manifest(out: &Path) -> Result<Option<Manifest>, DatasetError> {
    let path = out.join(MANIFEST);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| DatasetError::format(path, format!("not a hydrosweep manifest: {e}"))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(DatasetError::io(path, e)),
    }
}

