//! Shared helpers of the sweep tests: run the binary, read a dataset back.
#![allow(dead_code)]

use arrow::array::{Array, AsArray};
use arrow::datatypes::{DataType, Float64Type, UInt64Type};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The binary under test: this build's, or `HYDROSWEEP_TEST_BIN` (to show that a test fails
/// on an older build, e.g. the one before a fix).
pub fn bin() -> Command {
    Command::new(std::env::var("HYDROSWEEP_TEST_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_hydrosweep").to_string()))
}

pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("binary runs")
}

pub fn text(o: &Output) -> String {
    format!("stdout:\n{}\nstderr:\n{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

pub fn write_spec(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, body).unwrap();
    p
}

/// The part files of `DIR/sub`, sorted by name.
pub fn parts(dir: &Path, sub: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join(sub))
        .map(|rd| rd.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// Every row of `DIR/sub/*.parquet`, in file order, as exact strings (floats by their bits).
pub fn rows(dir: &Path, sub: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for p in parts(dir, sub) {
        let f = std::fs::File::open(&p).unwrap();
        let reader = ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap();
        for batch in reader {
            let batch = batch.unwrap();
            let cols: Vec<Vec<String>> = batch.columns().iter().map(|c| column_strings(c.as_ref())).collect();
            for i in 0..batch.num_rows() {
                out.push(cols.iter().map(|c| c[i].clone()).collect());
            }
        }
    }
    out
}

/// Every row of one Parquet file, as [`rows`] gives them.
pub fn rows_of_file(p: &Path) -> Vec<Vec<String>> {
    let f = std::fs::File::open(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let reader = ParquetRecordBatchReaderBuilder::try_new(f).unwrap_or_else(|e| panic!("{}: {e}", p.display())).build().unwrap();
    let mut out = Vec::new();
    for batch in reader {
        let batch = batch.unwrap();
        let cols: Vec<Vec<String>> = batch.columns().iter().map(|c| column_strings(c.as_ref())).collect();
        for i in 0..batch.num_rows() {
            out.push(cols.iter().map(|c| c[i].clone()).collect());
        }
    }
    out
}

fn column_strings(c: &dyn Array) -> Vec<String> {
    match c.data_type() {
        DataType::Float64 => c.as_primitive::<Float64Type>().values().iter().map(|x| format!("{:016x}", x.to_bits())).collect(),
        DataType::UInt64 => c.as_primitive::<UInt64Type>().values().iter().map(|x| x.to_string()).collect(),
        DataType::Boolean => c.as_boolean().iter().map(|b| format!("{b:?}")).collect(),
        _ => {
            let s = arrow::compute::cast(c, &DataType::Utf8).unwrap();
            s.as_string::<i32>().iter().map(|x| x.unwrap_or("<null>").to_string()).collect()
        }
    }
}

/// The index of a column in the runs schema.
pub fn col(name: &str) -> usize {
    hydrosweep::dataset::columns().iter().position(|c| c.name == name).unwrap()
}

/// The shared small grid of the sweep, integrity and cluster tests: 240 runs in 12 parts of 20
/// (enough part files to kill a run in the middle; part K belongs to shard K mod 4 of 4).
pub const GRID_240: &str = r#"
name = "grid-240"
[base]
t_end = 8.0
[[grid]]
direction = ["hoist", "lower"]
H = { linspace = [2.0, 8.0, 20] }
oil = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"]
k_l = [0.5, 1.5]
[output]
chunk_runs = 20
"#;

/// The same grid with 800 values of H: 9,600 runs in 96 parts of 100 (24 per shard of 4), a
/// writer that runs for seconds on one thread.
pub const GRID_9600: &str = r#"
name = "grid-9600"
[base]
t_end = 8.0
[[grid]]
direction = ["hoist", "lower"]
H = { linspace = [2.0, 8.0, 800] }
oil = ["ISO VG32", "Skydrol LD-4", "Skydrol 500B-4"]
k_l = [0.5, 1.5]
[output]
chunk_runs = 100
"#;

/// The factors of the shared 64-point Sobol' study of the cylinder (4 factors, no S2: 384 runs,
/// 5 of them depending on a max-steps guard, see tests/analyze.rs), without `[solver]` and
/// `[output]`: a string literal, so a test adds its own tables with `concat!`.
#[macro_export]
macro_rules! sobol_cylinder_64 {
    ($name:literal) => {
        concat!(
            "name = \"", $name, "\"\n",
            r#"
[base]
direction = "hoist"
t_end = 8.0
[sensitivity]
method = "sobol"
n = 64
second_order = false
seed = 11
[factors]
H = { uniform = [0.5, 9.5] }
bore = { uniform = [0.25, 0.35] }
k_delta = { loguniform = [2e3, 4e4] }
bulk_modulus = { normal = [1.25e9, 5e7], truncate = [1.0e9, 1.5e9] }
"#
        )
    };
}

/// 12 runs with time series in 6 parts of 2 (a few hundred kB each): the shared small
/// time-series grid of the sweep and integrity tests.
pub const GRID_TS_12: &str = r#"
name = "grid-ts-12"
[base]
t_end = 8.0
[[grid]]
direction = ["hoist", "lower"]
H = { linspace = [2.0, 8.0, 6] }
[output]
timeseries = true
sample_dt = 0.002
chunk_runs = 2
"#;
