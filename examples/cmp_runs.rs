//! Compare two datasets' `runs/` parts column by column, by value (f64 bit for bit, NaN = NaN):
//! every column of the old part must be in the new part with identical values. New columns are
//! listed, not compared. Used to show that the paper model's outputs are unchanged by a model
//! version that adds keys (so new input columns) and a new `model_version` metadata string.
//!
//!     cargo run --release --example cmp_runs -- OLD_DIR/runs NEW_DIR/runs

use arrow::array::{Array, Float64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::fs::File;
use std::path::Path;

fn read(path: &Path) -> Vec<arrow::record_batch::RecordBatch> {
    let f = File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ParquetRecordBatchReaderBuilder::try_new(f).unwrap().build().unwrap().map(|b| b.unwrap()).collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (old, new) = (Path::new(&args[1]), Path::new(&args[2]));
    let mut parts: Vec<_> = std::fs::read_dir(old).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "parquet")).collect();
    parts.sort();
    let (mut rows, mut cells, mut bad) = (0usize, 0usize, 0usize);
    for p in &parts {
        let q = new.join(p.file_name().unwrap());
        let (a, b) = (read(p), read(&q));
        assert_eq!(a.len(), b.len(), "{}: batch count", p.display());
        for (ba, bb) in a.iter().zip(&b) {
            assert_eq!(ba.num_rows(), bb.num_rows());
            rows += ba.num_rows();
            for (i, field) in ba.schema().fields().iter().enumerate() {
                let ca = ba.column(i);
                let cb = bb.column_by_name(field.name()).unwrap_or_else(|| panic!("column {} missing in new", field.name()));
                let same = match (ca.as_any().downcast_ref::<Float64Array>(), cb.as_any().downcast_ref::<Float64Array>()) {
                    (Some(x), Some(y)) => x.len() == y.len() && x.values().iter().zip(y.values().iter()).all(|(u, v)| u.to_bits() == v.to_bits()) && x.nulls() == y.nulls(),
                    _ => ca.to_data() == cb.to_data(),
                };
                cells += ca.len();
                if !same {
                    bad += 1;
                    eprintln!("{}: column {} differs", p.display(), field.name());
                }
            }
            if parts.first() == Some(p) && std::ptr::eq(ba, &a[0]) {
                let extra: Vec<_> = bb.schema().fields().iter().map(|f| f.name().clone()).filter(|n| ba.schema().field_with_name(n).is_err()).collect();
                println!("new columns (not compared): {}", extra.join(", "));
            }
        }
    }
    println!("{} parts, {rows} rows, {cells} cells compared: {}", parts.len(), if bad == 0 { "all identical".to_string() } else { format!("{bad} columns differ") });
    std::process::exit(if bad == 0 { 0 } else { 1 });
}
