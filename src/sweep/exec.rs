//! Running a sweep: the variants of one shard on worker threads (one variant per thread,
//! each single-threaded), each result written as its own JSON file the moment it finishes
//! (so a killed sweep loses only the variants in flight, and a rerun skips the finished
//! ones), failures recorded as results, and the table assembled from the files in variant
//! order (so it does not depend on the core count or the order of finishing).

use super::spec::{Sweep, Variant};
use crate::error::HoopError;
use crate::outcome::Outcomes;
use crate::scenario::SetOverride;
use crate::solver::run::{Overrides, Prepared, RunOptions, execute_with};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// The stored result of one variant.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct VariantResult {
    /// Variant number.
    pub id: usize,
    /// The swept values.
    pub swept: Vec<SetOverride>,
    /// "ok" (ran; the outcome says how it ended) or "invalid" (refused before running).
    pub status: String,
    /// Error message of an invalid variant.
    pub error: Option<String>,
    /// The outcome of a variant that ran.
    pub outcomes: Option<Outcomes>,
    /// Wall time [s] (not in the table: it would differ between runs).
    pub wall_s: f64,
}

/// How to run a sweep.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Directory of the results (`variants/`, `outcomes.csv`, `mcap/`).
    pub out: PathBuf,
    /// Worker threads (>= 1).
    pub workers: usize,
    /// Shard (index, count): runs the variants with id % count == index.
    pub shard: (usize, usize),
    /// Record every variant to `mcap/variant_<id>.mcap`.
    pub mcap: bool,
    /// Print a line per finished variant on stderr.
    pub progress: bool,
}

/// Path of a variant's result file.
pub fn result_path(out: &Path, id: usize) -> PathBuf {
    out.join("variants").join(format!("{id:06}.json"))
}

fn io(context: String) -> impl FnOnce(std::io::Error) -> HoopError {
    move |source| HoopError::Io { context, source }
}

/// Writes `text` to `path` through a temporary file and a rename, so a result file is
/// either complete or absent.
fn write_atomic(path: &Path, text: &str) -> Result<(), HoopError> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(io(format!("cannot write {}", tmp.display())))?;
    std::fs::rename(&tmp, path).map_err(io(format!("cannot rename {}", tmp.display())))
}

/// Runs one variant to its result; never fails (errors become an "invalid" result), except
/// when interrupted (None: not finished, to be rerun).
fn run_variant(
    sweep: &Sweep,
    v: &Variant,
    opts: &SweepOptions,
    interrupt: &AtomicBool,
) -> Option<VariantResult> {
    let start = std::time::Instant::now();
    let mut sets = sweep.fixed.clone();
    sets.extend(v.swept.iter().cloned());
    let ov = Overrides {
        threads: Some(1),
        sets,
        ..Overrides::default()
    };
    let result = (|| -> Result<Option<Outcomes>, HoopError> {
        let prep =
            Prepared::from_text_at(&sweep.base.display().to_string(), &sweep.base_text, &ov)?;
        let mut backend = prep.cpu_backend()?;
        let mcap = opts.mcap.then(|| {
            opts.out
                .join("mcap")
                .join(format!("variant_{:06}.mcap", v.id))
        });
        let s = execute_with(
            &prep,
            backend.as_mut(),
            mcap.as_deref(),
            interrupt,
            false,
            &RunOptions::default(),
        )?;
        Ok(match s.outcome {
            crate::solver::run::Outcome::Interrupted => None,
            _ => Some(s.outcomes),
        })
    })();
    let wall_s = start.elapsed().as_secs_f64();
    match result {
        Ok(None) => None,
        Ok(Some(o)) => Some(VariantResult {
            id: v.id,
            swept: v.swept.clone(),
            status: "ok".into(),
            error: None,
            outcomes: Some(o),
            wall_s,
        }),
        Err(e) if interrupt.load(Ordering::Relaxed) => {
            let _ = e;
            None
        }
        Err(e) => Some(VariantResult {
            id: v.id,
            swept: v.swept.clone(),
            status: "invalid".into(),
            error: Some(e.to_string()),
            outcomes: None,
            wall_s,
        }),
    }
}

/// What a sweep call did.
#[derive(Clone, Debug, Default)]
pub struct SweepReport {
    /// Variants of this shard.
    pub shard_variants: usize,
    /// Skipped: already finished by an earlier call.
    pub skipped: usize,
    /// Run now.
    pub ran: usize,
    /// Left unfinished by an interrupt.
    pub unfinished: usize,
    /// Wall time [s].
    pub wall: f64,
}

/// Runs the variants of `opts.shard` not finished yet.
pub fn run_sweep(
    sweep: &Sweep,
    opts: &SweepOptions,
    interrupt: &AtomicBool,
) -> Result<SweepReport, HoopError> {
    let start = std::time::Instant::now();
    let dir = opts.out.join("variants");
    std::fs::create_dir_all(&dir).map_err(io(format!("cannot create {}", dir.display())))?;
    if opts.mcap {
        let m = opts.out.join("mcap");
        std::fs::create_dir_all(&m).map_err(io(format!("cannot create {}", m.display())))?;
    }
    let (index, count) = opts.shard;
    let mine: Vec<&Variant> = sweep
        .variants
        .iter()
        .filter(|v| v.id % count == index)
        .collect();
    let todo: Vec<&Variant> = mine
        .iter()
        .copied()
        .filter(|v| !result_path(&opts.out, v.id).exists())
        .collect();
    let mut report = SweepReport {
        shard_variants: mine.len(),
        skipped: mine.len() - todo.len(),
        ..Default::default()
    };
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failure: Mutex<Option<HoopError>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..opts.workers.max(1).min(todo.len().max(1)) {
            scope.spawn(|| {
                loop {
                    if interrupt.load(Ordering::Relaxed) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(v) = todo.get(i) else { break };
                    let Some(r) = run_variant(sweep, v, opts, interrupt) else {
                        continue;
                    };
                    let text = serde_json::to_string_pretty(&r).expect("result serialises");
                    if let Err(e) = write_atomic(&result_path(&opts.out, v.id), &text) {
                        *failure.lock().expect("no poisoned lock") = Some(e);
                        break;
                    }
                    let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if opts.progress {
                        let what = match &r.outcomes {
                            Some(o) => o.completion_line(),
                            None => format!("invalid: {}", r.error.as_deref().unwrap_or("")),
                        };
                        eprintln!(
                            "[{k}/{}] variant {} ({:.2} s): {what}",
                            todo.len(),
                            v.id,
                            r.wall_s
                        );
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().expect("no poisoned lock") {
        return Err(e);
    }
    report.ran = done.into_inner();
    report.unfinished = todo.len() - report.ran;
    report.wall = start.elapsed().as_secs_f64();
    Ok(report)
}

/// Reads the result files of `sweep`'s variants found in any of `dirs` (the first holding
/// a variant wins), in variant order; missing variants are listed.
pub fn collect(
    sweep: &Sweep,
    dirs: &[PathBuf],
) -> Result<(Vec<VariantResult>, Vec<usize>), HoopError> {
    let mut found = Vec::new();
    let mut missing = Vec::new();
    for v in &sweep.variants {
        let Some(p) = dirs
            .iter()
            .map(|d| result_path(d, v.id))
            .find(|p| p.exists())
        else {
            missing.push(v.id);
            continue;
        };
        let text =
            std::fs::read_to_string(&p).map_err(io(format!("cannot read {}", p.display())))?;
        let r: VariantResult = serde_json::from_str(&text).map_err(|e| HoopError::Io {
            context: format!("{} is not a variant result", p.display()),
            source: std::io::Error::other(e.to_string()),
        })?;
        found.push(r);
    }
    Ok((found, missing))
}
