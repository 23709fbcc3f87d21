//! `hoopsim export RUN.mcap --csv DIR`: one CSV file per flat JSON topic of a recording.
//!
//! - File name: the topic without its leading '/', '/' replaced by '.', plus ".csv"
//!   ("/truss/theta" gives "truss.theta.csv").
//! - Header: the field names in schema order, each followed by its unit from the schema
//!   description in brackets: `t [s],cell_1 [rad],...`.
//! - Numbers in Rust's shortest round-trip form ([`format_f64`]), so parsing a cell gives
//!   the very `f64` that was recorded; a JSON null (a non-finite value) is an empty cell.
//! - String fields (the level and message of `/events`) are quoted where needed (RFC 4180).
//!
//! Topics that are not flat (node positions, the 3D scene, foxglove.Log) are skipped.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::error::HoopError;
use crate::record::read::{Column, ReadError, Recording};

/// One CSV file written by [`export_csv`].
#[derive(Clone, Debug)]
pub struct Exported {
    /// The topic it came from.
    pub topic: String,
    /// The file written.
    pub path: PathBuf,
    /// Data rows (messages).
    pub rows: usize,
}

/// The CSV file name of a topic: "/truss/theta" gives "truss.theta.csv".
pub fn csv_name(topic: &str) -> String {
    format!("{}.csv", topic.trim_matches('/').replace('/', "."))
}

/// `x` in Rust's shortest round-trip form: plain decimal for moderate magnitudes
/// (`0.1`, `-3`, `1234.5`), scientific otherwise (`1e-300`, `6.02e23`).
pub fn format_f64(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// Writes one CSV per flat topic of the recording `mcap` into `dir` (created if needed).
pub fn export_csv(mcap: &Path, dir: &Path) -> Result<Vec<Exported>, HoopError> {
    export_csv_on_grid(mcap, dir, None)
}

/// As [`export_csv`]; with `grid = Some(step)` every all-numeric topic is interpolated
/// onto t = k step ([`crate::resample`]); `/events` keeps its own times.
pub fn export_csv_on_grid(
    mcap: &Path,
    dir: &Path,
    grid: Option<f64>,
) -> Result<Vec<Exported>, HoopError> {
    let rec = Recording::open(mcap).map_err(ReadError::into_hoop)?;
    std::fs::create_dir_all(dir).map_err(|source| HoopError::Io {
        context: format!("cannot create {}", dir.display()),
        source,
    })?;
    let mut written = Vec::new();
    for (topic, data, columns) in rec.flat_topics() {
        let rows: Vec<Value> = data
            .messages
            .iter()
            .map(|(_, p)| data.decode(p).unwrap_or(Value::Null))
            .collect();
        let rows = match grid {
            Some(step) if columns.iter().all(|c| c.numeric) => {
                let span = rows
                    .last()
                    .and_then(|r| r.get("t")?.as_f64())
                    .unwrap_or(0.0);
                if span / step > crate::resample::MAX_GRID_ROWS {
                    return Err(crate::scenario::ScenarioError::new(
                        "--grid",
                        format!(
                            "value {step} s gives {:.3e} rows for {topic} ({span} s recorded); at most {:.0e}",
                            span / step,
                            crate::resample::MAX_GRID_ROWS
                        ),
                    )
                    .into());
                }
                let names: Vec<String> = columns.iter().map(|c| c.name.clone()).collect();
                crate::resample::onto_grid(&rows, &names, step)
            }
            _ => rows,
        };
        let n_rows = rows.len();
        let text = topic_csv(&columns, rows.into_iter());
        let path = dir.join(csv_name(topic));
        std::fs::write(&path, text).map_err(|source| HoopError::Io {
            context: format!("cannot write {}", path.display()),
            source,
        })?;
        written.push(Exported {
            topic: topic.to_string(),
            path,
            rows: n_rows,
        });
    }
    Ok(written)
}

/// The CSV text of one topic: header with units, then one row per message.
/// `rows` are the messages as JSON ([`crate::record::read::TopicData::decode`]).
pub fn topic_csv(columns: &[Column], rows: impl Iterator<Item = Value>) -> String {
    let mut out = String::new();
    let header: Vec<String> = columns
        .iter()
        .map(|c| match &c.unit {
            Some(u) => quote(&format!("{} [{u}]", c.name)),
            None => quote(&c.name),
        })
        .collect();
    out.push_str(&header.join(","));
    out.push('\n');
    for value in rows {
        for (i, c) in columns.iter().enumerate() {
            if i > 0 {
                out.push(',');
            }
            match value.get(&c.name) {
                Some(Value::Number(n)) => {
                    if let Some(k) = n.as_i64() {
                        let _ = write!(out, "{k}");
                    } else if let Some(k) = n.as_u64() {
                        let _ = write!(out, "{k}");
                    } else if let Some(x) = n.as_f64() {
                        out.push_str(&format_f64(x));
                    }
                }
                Some(Value::String(s)) => out.push_str(&quote(s)),
                _ => {}
            }
        }
        out.push('\n');
    }
    out
}

/// A CSV cell: quoted (with doubled quotes) when it holds a comma, quote or line break.
fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shortest_round_trip_formatting() {
        for x in [
            0.0,
            -0.0,
            0.1,
            1.0 / 3.0,
            -2.5e-7,
            1e-300,
            5e-324,
            f64::MAX,
            123456789.125,
            1e16,
            9.999999999999998e15,
        ] {
            let s = format_f64(x);
            assert_eq!(s.parse::<f64>().unwrap().to_bits(), x.to_bits(), "{s}");
        }
        assert_eq!(format_f64(0.1), "0.1");
        assert_eq!(format_f64(2.0), "2");
        assert_eq!(format_f64(1e-300), "1e-300");
    }

    #[test]
    fn names_and_quoting() {
        assert_eq!(csv_name("/truss/theta"), "truss.theta.csv");
        assert_eq!(csv_name("/energy"), "energy.csv");
        assert_eq!(quote("a,b"), "\"a,b\"");
        assert_eq!(quote("say \"hi\""), "\"say \"\"hi\"\"\"");
    }
}
