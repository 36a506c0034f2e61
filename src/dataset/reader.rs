//! Reading a dataset back: what `status` (and the coming `analyze`) needs.

use super::error::DatasetError;
use std::path::Path;

/// Rows and failures of one runs part file.
pub fn count_part(path: &Path) -> Result<(u64, u64), DatasetError> {
    use arrow::array::{Array, AsArray};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    use parquet::arrow::ProjectionMask;
    let out = |message: String| DatasetError::format(path, message);
    let file = std::fs::File::open(path).map_err(|e| DatasetError::io(path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| out(e.to_string()))?;
    let idx = builder
        .schema()
        .index_of("status")
        .map_err(|_| out("no `status` column: not a hydrosweep runs file".into()))?;
    let mask = ProjectionMask::roots(builder.parquet_schema(), [idx]);
    let reader = builder.with_projection(mask).build().map_err(|e| out(e.to_string()))?;
    let (mut rows, mut failed) = (0u64, 0u64);
    for batch in reader {
        let batch = batch.map_err(|e| out(e.to_string()))?;
        let col = batch.column(0);
        rows += col.len() as u64;
        let strings = arrow::compute::cast(col, &arrow::datatypes::DataType::Utf8).map_err(|e| out(e.to_string()))?;
        failed += strings.as_string::<i32>().iter().filter(|s| *s == Some("failed")).count() as u64;
    }
    Ok((rows, failed))
}


/// Every row of one part file, as one record batch.
pub fn read_part(path: &Path) -> Result<arrow::record_batch::RecordBatch, DatasetError> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let out = |message: String| DatasetError::format(path, message);
    let file = std::fs::File::open(path).map_err(|e| DatasetError::io(path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| out(e.to_string()))?;
    let schema = builder.schema().clone();
    let reader = builder.build().map_err(|e| out(e.to_string()))?;
    let batches = reader.collect::<Result<Vec<_>, _>>().map_err(|e| out(e.to_string()))?;
    arrow::compute::concat_batches(&schema, &batches).map_err(|e| out(e.to_string()))
}
