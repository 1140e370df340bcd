//! The analysis table: one Parquet row per recorded step, the columns of `docs/analysis.md`.
//! Written uncompressed-metadata-stable (fixed writer properties, no timestamps), so the same
//! analysis gives the same bytes.

use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray, UInt64Array};
use arrow_schema::{DataType, Field, Schema};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;

use crate::metrics::Row;

/// (name, unit) of every float column after `step`, in order.
pub const FLOAT_COLUMNS: [(&str, &str); 15] = [
    ("time", "s"),
    ("phi", "1"),
    ("phi_over_phimax", "1"),
    ("beta_deg", "deg"),
    ("v_p", "m/s"),
    ("v_f", "m/s"),
    ("phi_smooth", "1"),
    ("beta_deg_smooth", "deg"),
    ("v_p_smooth", "m/s"),
    ("v_f_smooth", "m/s"),
    ("alpha", "1"),
    ("A", "1"),
    ("U_T", "m/s"),
    ("x", "1"),
    ("y", "1"),
];

fn float_values(row: &Row) -> [f64; 15] {
    [
        row.time,
        row.phi,
        row.phi_over_phimax,
        row.beta_deg,
        row.v_p,
        row.v_f,
        row.phi_smooth,
        row.beta_deg_smooth,
        row.v_p_smooth,
        row.v_f_smooth,
        row.alpha,
        row.lubrication_coefficient,
        row.terminal_speed_scale,
        row.x,
        row.y,
    ]
}

/// The Parquet bytes of the analysis table of `rows`; a NaN becomes a null, `dominant` is null
/// where the theory does not apply.
pub fn table_bytes(rows: &[Row]) -> Result<Vec<u8>, String> {
    let fail = |e: &dyn std::fmt::Display| format!("cannot encode the analysis table ({e})");
    let unit = |u: &str| std::collections::HashMap::from([("unit".to_string(), u.to_string())]);
    let mut fields = vec![Field::new("step", DataType::UInt64, false)];
    for (name, u) in FLOAT_COLUMNS {
        fields.push(Field::new(name, DataType::Float64, true).with_metadata(unit(u)));
    }
    fields.push(Field::new("dominant", DataType::Utf8, true));
    let schema = Arc::new(Schema::new(fields));
    let mut arrays: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from(
        rows.iter().map(|r| r.step).collect::<Vec<_>>(),
    ))];
    for k in 0..FLOAT_COLUMNS.len() {
        let values: Vec<Option<f64>> = rows
            .iter()
            .map(|r| {
                let v = float_values(r)[k];
                v.is_finite().then_some(v)
            })
            .collect();
        arrays.push(Arc::new(Float64Array::from(values)));
    }
    arrays.push(Arc::new(StringArray::from(
        rows.iter().map(|r| r.dominant.map(|d| d.name())).collect::<Vec<_>>(),
    )));
    let batch = RecordBatch::try_new(Arc::clone(&schema), arrays).map_err(|e| fail(&e))?;
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).map_err(|e| fail(&e))?))
        .build();
    let mut writer = ArrowWriter::try_new(Vec::new(), schema, Some(props)).map_err(|e| fail(&e))?;
    writer.write(&batch).map_err(|e| fail(&e))?;
    writer.into_inner().map_err(|e| fail(&e))
}
