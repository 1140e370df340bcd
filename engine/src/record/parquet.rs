//! The Parquet tables of a segment: the particle table, one row per (step,
//! particle), and in grid-coupled runs the fluid table, one row per (step,
//! cell). zstd level 1, statistics per page, dictionary encoding only for the
//! columns each table names (the particles' integer columns: on their floats
//! it was slower for no gain; the cells' indices and centres, which repeat
//! every recorded step). A file is written as `<name>.partial` and renamed
//! when closed, so a file with its final name is always whole.

use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, UInt16Array, UInt32Array, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::schema::types::ColumnPath;

use super::columns::{Column, Values, LEADING_COLUMNS};
use super::{layout, RecordError};

/// Rows per row group: bounded so that a 10 000-particle run buffers a few
/// tens of MB at most.
const ROW_GROUP_ROWS: usize = 1 << 20;

pub struct SegmentTable {
    writer: ArrowWriter<File>,
    schema: Arc<Schema>,
    /// A column of nulls as long as the last step's rows, shared by every
    /// missing column (arrays are immutable, so one serves them all).
    nulls: Option<ArrayRef>,
    partial: PathBuf,
    path: PathBuf,
}

fn data_type(values: &Values) -> DataType {
    match values {
        Values::U16(_) => DataType::UInt16,
        Values::U32(_) => DataType::UInt32,
        Values::F64(_) | Values::Missing => DataType::Float64,
    }
}

impl SegmentTable {
    /// Open a particle-table segment whose schema is `step`, `time`, then
    /// `columns`.
    pub fn create(path: &Path, columns: &[Column]) -> Result<SegmentTable, RecordError> {
        SegmentTable::create_with_dictionary(path, columns, &["step", "id", "species"])
    }

    /// Open a segment whose schema is `step`, `time`, then `columns`, with
    /// dictionary encoding on the `dictionary` columns only.
    pub fn create_with_dictionary(
        path: &Path,
        columns: &[Column],
        dictionary: &[&str],
    ) -> Result<SegmentTable, RecordError> {
        let fail = |e: &dyn std::fmt::Display| RecordError::write(path, e);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir).map_err(|e| fail(&e))?;
        }
        let unit = |unit: &str| std::collections::HashMap::from([("unit".to_string(), unit.to_string())]);
        let [(step, step_unit), (time, time_unit)] = LEADING_COLUMNS;
        let mut fields = vec![
            Field::new(step, DataType::UInt64, false).with_metadata(unit(step_unit)),
            Field::new(time, DataType::Float64, false).with_metadata(unit(time_unit)),
        ];
        for c in columns {
            let nullable = matches!(c.values, Values::Missing);
            fields.push(Field::new(&c.name, data_type(&c.values), nullable).with_metadata(unit(c.unit)));
        }
        let schema = Arc::new(Schema::new(fields));
        let mut props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::try_new(1).map_err(|e| fail(&e))?))
            .set_statistics_enabled(EnabledStatistics::Page)
            .set_dictionary_enabled(false)
            .set_max_row_group_row_count(Some(ROW_GROUP_ROWS));
        for &name in dictionary {
            props = props.set_column_dictionary_enabled(ColumnPath::from(name), true);
        }
        let partial = PathBuf::from(format!("{}{}", path.display(), layout::PARTIAL));
        let file = File::create(&partial).map_err(|e| fail(&e))?;
        let writer = ArrowWriter::try_new(file, Arc::clone(&schema), Some(props.build())).map_err(|e| fail(&e))?;
        Ok(SegmentTable {
            writer,
            schema,
            nulls: None,
            partial,
            path: path.to_path_buf(),
        })
    }

    /// Append the rows of one recorded step; the columns' values become
    /// the table's arrays without a copy.
    pub fn append(&mut self, step: u64, time: f64, columns: Vec<Column>) -> Result<(), RecordError> {
        let fail = |e: &dyn std::fmt::Display| RecordError::write(&self.path, e);
        let n = columns.iter().find_map(|c| match &c.values {
            Values::U16(v) => Some(v.len()),
            Values::U32(v) => Some(v.len()),
            Values::F64(v) => Some(v.len()),
            Values::Missing => None,
        });
        let n = n.unwrap_or(0);
        if columns.len() + 2 != self.schema.fields().len() {
            return Err(fail(&"the table's columns changed within a run"));
        }
        if self.nulls.as_ref().is_some_and(|a| a.len() != n) {
            self.nulls = None;
        }
        let mut arrays: Vec<ArrayRef> = vec![
            Arc::new(UInt64Array::from(vec![step; n])),
            Arc::new(Float64Array::from(vec![time; n])),
        ];
        for c in columns {
            let array: ArrayRef = match c.values {
                Values::U16(v) => Arc::new(UInt16Array::from(v)),
                Values::U32(v) => Arc::new(UInt32Array::from(v)),
                Values::F64(v) => Arc::new(Float64Array::from(v)),
                Values::Missing => Arc::clone(self.nulls.get_or_insert_with(|| Arc::new(Float64Array::new_null(n)))),
            };
            arrays.push(array);
        }
        let batch = RecordBatch::try_new(Arc::clone(&self.schema), arrays).map_err(|e| fail(&e))?;
        self.writer.write(&batch).map_err(|e| fail(&e))
    }

    /// Write the footer, flush, and give the file its final name.
    pub fn finish(self) -> Result<PathBuf, RecordError> {
        let fail = |e: &dyn std::fmt::Display| RecordError::write(&self.path, e);
        let writer = self.writer;
        // `into_inner` flushes, writes the footer once, and returns the file.
        let file = writer.into_inner().map_err(|e| fail(&e))?;
        file.sync_all().map_err(|e| fail(&e))?;
        drop(file);
        std::fs::rename(&self.partial, &self.path).map_err(|e| fail(&e))?;
        Ok(self.path)
    }
}
