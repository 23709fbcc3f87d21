//! `hoopsim ensemble SWEEP.toml`: a sweep file's net-only variants run as GPU batches,
//! written as the same per-variant result files and `outcomes.csv` as `hoopsim sweep`
//! (so `sweep merge`, the figures and a resumed call work on them alike).
//!
//! One batch steps every variant at one dt: the smallest of the steps the variants would
//! choose alone (each within its own stable bound), i.e. every variant is run as
//! `hoopsim run VARIANT --dt <batch dt> --backend gpu` would run it; the table's
//! `dt` column is absent, the summary line says which dt. Variants the scenario
//! validation refuses are recorded as invalid (as the sweep does); a sweep the batch
//! cannot run as single runs (consistent mass, swept mass damping, swept duration,
//! output cadence or coupling substeps) is refused as a whole, naming the key. Antenna
//! variants run as antenna batches (each its own truss on the host, see
//! [`super::antenna`]); one whose run fails before its loop (a fold that diverged) is
//! recorded as `invalid` with its error, as the sweep records it.

use super::runner::run_batch;
use crate::error::HoopError;
use crate::gpu::context::GpuContext;
use crate::solver::prepare::{Overrides, Prepared};
use crate::sweep::exec::{VariantResult, result_path};
use crate::sweep::spec::{Sweep, Variant};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// How to run an ensemble sweep.
#[derive(Clone, Debug)]
pub struct EnsembleOptions {
    /// Results directory (`variants/`, `outcomes.csv`).
    pub out: PathBuf,
    /// Variants per batch (0: all in one batch).
    pub batch: usize,
    /// A line per batch on stderr.
    pub progress: bool,
}

/// What an ensemble call did.
#[derive(Clone, Debug, Default)]
pub struct EnsembleReport {
    /// Variants in the sweep.
    pub variants: usize,
    /// Already finished by an earlier call.
    pub skipped: usize,
    /// Refused by validation (recorded as invalid).
    pub invalid: usize,
    /// Run in batches now.
    pub ran: usize,
    /// Batches run.
    pub batches: usize,
    /// The common step [s] (0 when nothing ran).
    pub dt: f64,
    /// Wall time [s].
    pub wall: f64,
}

fn io(context: String) -> impl FnOnce(std::io::Error) -> HoopError {
    move |source| HoopError::Io { context, source }
}

fn write_result(out: &Path, r: &VariantResult) -> Result<(), HoopError> {
    let path = result_path(out, r.id);
    let tmp = path.with_extension("json.tmp");
    let text = serde_json::to_string_pretty(r).expect("result serialises");
    std::fs::write(&tmp, text).map_err(io(format!("cannot write {}", tmp.display())))?;
    std::fs::rename(&tmp, &path).map_err(io(format!("cannot rename {}", tmp.display())))
}

fn prepare(sweep: &Sweep, v: &Variant, dt: Option<f64>) -> Result<Prepared, HoopError> {
    let mut sets = sweep.fixed.clone();
    sets.extend(v.swept.iter().cloned());
    let ov = Overrides {
        dt,
        threads: Some(1),
        sets,
        ..Overrides::default()
    };
    Prepared::from_text_at(&sweep.base.display().to_string(), &sweep.base_text, &ov)
}

/// Runs the sweep's unfinished variants in GPU batches.
pub fn run_ensemble(
    sweep: &Sweep,
    opts: &EnsembleOptions,
    interrupt: &AtomicBool,
) -> Result<EnsembleReport, HoopError> {
    let start = std::time::Instant::now();
    let dir = opts.out.join("variants");
    std::fs::create_dir_all(&dir).map_err(io(format!("cannot create {}", dir.display())))?;
    let mut report = EnsembleReport {
        variants: sweep.variants.len(),
        ..Default::default()
    };
    let mut valid: Vec<(&Variant, Prepared)> = Vec::new();
    for v in &sweep.variants {
        if result_path(&opts.out, v.id).exists() {
            report.skipped += 1;
            continue;
        }
        match prepare(sweep, v, None) {
            Ok(p) => valid.push((v, p)),
            Err(e) => {
                report.invalid += 1;
                write_result(
                    &opts.out,
                    &VariantResult {
                        id: v.id,
                        swept: v.swept.clone(),
                        status: "invalid".into(),
                        error: Some(e.to_string()),
                        outcomes: None,
                        wall_s: 0.0,
                    },
                )?;
            }
        }
    }
    let Some(dt) = valid.iter().map(|(_, p)| p.dt).reduce(f64::min) else {
        report.wall = start.elapsed().as_secs_f64();
        return Ok(report);
    };
    report.dt = dt;
    for (v, p) in valid.iter_mut() {
        if p.dt.to_bits() != dt.to_bits() {
            *p = prepare(sweep, v, Some(dt))?;
        }
    }
    let size = if opts.batch == 0 {
        valid.len()
    } else {
        opts.batch
    };
    for chunk in valid.chunks(size) {
        let preps: Vec<&Prepared> = chunk.iter().map(|(_, p)| p).collect();
        let run = run_batch(GpuContext::new()?, &preps, interrupt)?;
        report.batches += 1;
        let each = (run.build_wall + run.wall) / chunk.len() as f64;
        for (((v, _), o), failure) in chunk.iter().zip(run.outcomes).zip(run.failures) {
            if let Some(e) = failure {
                // As `hoopsim sweep` records a run that failed before its loop.
                write_result(
                    &opts.out,
                    &VariantResult {
                        id: v.id,
                        swept: v.swept.clone(),
                        status: "invalid".into(),
                        error: Some(e),
                        outcomes: None,
                        wall_s: each,
                    },
                )?;
                report.invalid += 1;
                continue;
            }
            let Some(o) = o else { continue };
            write_result(
                &opts.out,
                &VariantResult {
                    id: v.id,
                    swept: v.swept.clone(),
                    status: "ok".into(),
                    error: None,
                    outcomes: Some(o),
                    wall_s: each,
                },
            )?;
            report.ran += 1;
        }
        if opts.progress {
            eprintln!(
                "ensemble: batch {} ({} variants, {} substeps of {dt:.3e} s): build {:.2} s, run {:.2} s ({:.3e} element-steps/s); {}",
                report.batches,
                chunk.len(),
                run.steps,
                run.build_wall,
                run.wall,
                preps.iter().map(|p| p.model.elements.len()).sum::<usize>() as f64
                    * run.steps as f64
                    / run.wall.max(1e-9),
                run.describe
            );
            if let Some(h) = &run.host {
                eprintln!(
                    "ensemble: folds and start {:.2} s; {} collective rounds, {:.2} s in GPU operations; variants' host work {:.2} s wall, {:.2} s CPU summed ({:.1} us CPU per variant and round)",
                    h.startup,
                    h.rounds,
                    h.gpu,
                    h.variant_busy,
                    h.variant_cpu,
                    1e6 * h.variant_cpu / (h.rounds.max(1) as f64 * chunk.len() as f64)
                );
            }
        }
        if interrupt.load(std::sync::atomic::Ordering::Relaxed) {
            break;
        }
    }
    report.wall = start.elapsed().as_secs_f64();
    Ok(report)
}
