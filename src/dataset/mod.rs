//! The dataset: the output columns, the directory layout and manifest, the one atomic writer,
//! the Parquet sink, and a reader.
//!
//! - [`columns`](mod@columns): every output column (name, unit, type) and how to read it from a [`Record`];
//! - [`layout`]: part names, done chunks, each process's temporary directory;
//! - [`manifest`]: the manifest, `hydrosweep.json`, sealed by its own checksum;
//! - [`atomic`]: write, fsync, rename;
//! - [`index`]: the checksum record of every part, and the checks against it;
//! - [`parquet`]: Arrow schemas with units, record batches, Parquet files;
//! - [`reader`]: counts of a part file.

pub mod atomic;
pub mod audit;
pub mod columns;
pub mod error;
pub mod index;
pub mod layout;
pub mod manifest;
pub mod parquet;
pub mod reader;

pub use columns::{columns, Cell, ColType, Column, Record};
pub use error::DatasetError;
pub use manifest::{read_manifest, read_manifest_unchecked, write_manifest, Manifest, Seal, MANIFEST};
pub use parquet::{TimeSeries, MODEL_VERSION};
