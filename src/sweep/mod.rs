//! `hoopsim sweep`: parameter studies and Monte Carlo over one base scenario (README
//! "Sweeps"). [`spec`] expands the sweep file into variants, [`exec`] runs them on worker
//! threads with resumable per-variant results, [`table`] writes the outcomes CSV,
//! [`figures`] draws each outcome against each swept parameter and a tornado chart,
//! [`distributions`] the histograms and ECDFs with the jam probability from [`stats`],
//! both on [`axes`] (the outcomes shown, axis ranges and tick formats);
//! `parquet` (feature `parquet`, on by default) writes the same table as Parquet;
//! [`slurm`] writes and submits the sweep as a Slurm job array.

pub mod axes;
pub mod distributions;
pub mod exec;
pub mod figures;
#[cfg(feature = "parquet")]
pub mod parquet;
pub mod slurm;
pub mod spec;
pub mod stats;
pub mod table;

use crate::error::HoopError;
use std::path::{Path, PathBuf};

/// Parses `I/N` (0 <= I < N).
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: expected I/N, e.g. 0/4"))?;
    let (i, n): (usize, usize) = (
        i.trim()
            .parse()
            .map_err(|_| format!("`{s}`: I is not a whole number"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("`{s}`: N is not a whole number"))?,
    );
    if n == 0 || i >= n {
        return Err(format!("`{s}`: need 0 <= I < N"));
    }
    Ok((i, n))
}

/// Writes `outcomes.csv` (and, with the `parquet` feature, `outcomes.parquet`: the same
/// values) in `out` from the results found in `dirs`; returns (rows, missing variant ids).
pub fn write_table(
    sweep: &spec::Sweep,
    dirs: &[PathBuf],
    out: &Path,
) -> Result<(usize, Vec<usize>), HoopError> {
    let (results, missing) = exec::collect(sweep, dirs)?;
    let path = out.join("outcomes.csv");
    std::fs::write(&path, table::csv(sweep, &results)).map_err(|source| HoopError::Io {
        context: format!("cannot write {}", path.display()),
        source,
    })?;
    #[cfg(feature = "parquet")]
    parquet::write(
        &table::columns(sweep, &results),
        &out.join("outcomes.parquet"),
    )?;
    Ok((results.len(), missing))
}

/// The table files [`write_table`] writes in `out`, for messages.
pub fn table_files(out: &Path) -> String {
    let csv = out.join("outcomes.csv").display().to_string();
    if cfg!(feature = "parquet") {
        format!("{csv} and {}", out.join("outcomes.parquet").display())
    } else {
        csv
    }
}
