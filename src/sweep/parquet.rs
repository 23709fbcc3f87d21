//! `outcomes.parquet`: the outcomes table ([`super::table::columns`]) as one Parquet row
//! group, for pandas (`pd.read_parquet`), polars (`pl.read_parquet`) and pyarrow users, with
//! the same values as `outcomes.csv`: every empty CSV cell is a null, numbers are the same
//! f64 values (the CSV prints them in Rust's shortest round-trip form), swept values are
//! DOUBLE where every value given is a number and UTF8 text as given otherwise (lists,
//! strings).
//!
//! Written with the `parquet` crate's low-level column writer and no Arrow, compression or
//! async features (`default-features = false`): uncompressed pages (a table of a few
//! thousand rows), and a build cost measured in the README ("Sweeps"). Feature `parquet`
//! (on by default).

use super::table::{TableColumn, Values, given_number};
use crate::error::HoopError;
use parquet::basic::{LogicalType, Repetition, Type as Physical};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;
use std::path::Path;
use std::sync::Arc;

/// How one table column is stored.
enum Stored {
    Int(Vec<i64>),
    /// (definition levels: 1 present, 0 null; the present values).
    Double(Vec<i16>, Vec<f64>),
    Text(Vec<i16>, Vec<ByteArray>),
}

/// Definition levels and present values of optional cells.
fn optional<T, U>(cells: &[T], value: impl Fn(&T) -> Option<U>) -> (Vec<i16>, Vec<U>) {
    let mut levels = Vec::with_capacity(cells.len());
    let mut present = Vec::new();
    for c in cells {
        match value(c) {
            Some(v) => {
                levels.push(1);
                present.push(v);
            }
            None => levels.push(0),
        }
    }
    (levels, present)
}

fn text(cells: &[String]) -> Stored {
    let (d, v) = optional(cells, |s| {
        (!s.is_empty()).then(|| ByteArray::from(s.as_str()))
    });
    Stored::Text(d, v)
}

fn stored(values: &Values) -> Stored {
    match values {
        Values::Int(v) => Stored::Int(v.clone()),
        Values::Float(v) => {
            let (d, x) = optional(v, |x| *x);
            Stored::Double(d, x)
        }
        Values::Text(v) => text(v),
        Values::Given(v) => {
            let numbers: Option<Vec<Option<f64>>> = v
                .iter()
                .map(|s| {
                    if s.is_empty() {
                        Some(None)
                    } else {
                        given_number(s).map(Some)
                    }
                })
                .collect();
            match numbers {
                Some(n) if n.iter().any(Option::is_some) => {
                    let (d, x) = optional(&n, |x| *x);
                    Stored::Double(d, x)
                }
                _ => text(v),
            }
        }
    }
}

fn field(name: &str, s: &Stored) -> Result<Type, parquet::errors::ParquetError> {
    let (physical, repetition, logical) = match s {
        Stored::Int(_) => (Physical::INT64, Repetition::REQUIRED, None),
        Stored::Double(..) => (Physical::DOUBLE, Repetition::OPTIONAL, None),
        Stored::Text(..) => (
            Physical::BYTE_ARRAY,
            Repetition::OPTIONAL,
            Some(LogicalType::String),
        ),
    };
    Type::primitive_type_builder(name, physical)
        .with_repetition(repetition)
        .with_logical_type(logical)
        .build()
}

/// Writes `table` to `path` (through a temporary file and a rename, as the result files).
pub fn write(table: &[TableColumn], path: &Path) -> Result<(), HoopError> {
    let tmp = path.with_extension("parquet.tmp");
    let fail = |e: parquet::errors::ParquetError| HoopError::Io {
        context: format!("cannot write {}", tmp.display()),
        source: std::io::Error::other(e.to_string()),
    };
    let columns: Vec<Stored> = table.iter().map(|c| stored(&c.values)).collect();
    let fields = table
        .iter()
        .zip(&columns)
        .map(|(c, s)| field(&c.name, s).map(Arc::new))
        .collect::<Result<Vec<_>, _>>()
        .map_err(fail)?;
    let schema = Type::group_type_builder("outcomes")
        .with_fields(fields)
        .build()
        .map_err(fail)?;
    let file = std::fs::File::create(&tmp).map_err(|source| HoopError::Io {
        context: format!("cannot create {}", tmp.display()),
        source,
    })?;
    let props = WriterProperties::builder()
        .set_created_by(format!("hoopsim {}", env!("CARGO_PKG_VERSION")))
        .build();
    let mut writer =
        SerializedFileWriter::new(file, Arc::new(schema), Arc::new(props)).map_err(fail)?;
    let mut group = writer.next_row_group().map_err(fail)?;
    let mut k = 0;
    while let Some(mut col) = group.next_column().map_err(fail)? {
        match &columns[k] {
            Stored::Int(v) => col.typed::<Int64Type>().write_batch(v, None, None),
            Stored::Double(d, v) => col.typed::<DoubleType>().write_batch(v, Some(d), None),
            Stored::Text(d, v) => col.typed::<ByteArrayType>().write_batch(v, Some(d), None),
        }
        .map_err(fail)?;
        col.close().map_err(fail)?;
        k += 1;
    }
    group.close().map_err(fail)?;
    writer.close().map_err(fail)?;
    std::fs::rename(&tmp, path).map_err(|source| HoopError::Io {
        context: format!("cannot rename {}", tmp.display()),
        source,
    })
}
