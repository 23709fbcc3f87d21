//! Runs of prepared scenarios as one GPU batch, each variant ending with the
//! [`Outcomes`] its own `hoopsim run --backend gpu` (no recording) would report: every
//! variant, antenna or net-only, runs its own single-run code (`execute_with`: the run
//! loop's schedule, the records-on-the-grid chunking, the peaks, the energy balance)
//! against a view of the batch ([`super::antenna`]). An earlier net-only loop here kept a
//! copy of the run loop's schedule, and it drifted from the real one when the loop began
//! ending chunks on the output grid: one schedule, the run loop's, now serves both.

use crate::error::HoopError;
use crate::gpu::context::{GpuContext, GpuError};
use crate::outcome::Outcomes;
use crate::solver::prepare::Prepared;
use std::sync::atomic::AtomicBool;

/// What one batch run produced.
pub struct BatchRun {
    /// Each variant's outcome, in order (None: interrupted before the end, or failed).
    pub outcomes: Vec<Option<Outcomes>>,
    /// Each variant's error when its run failed before its loop (antenna batches: a fold
    /// that diverged, a start state that could not be made), in order.
    pub failures: Vec<Option<String>>,
    /// Substeps the batch took.
    pub steps: u64,
    /// Wall time of the loop (the upload and the pipelines not included) [s].
    pub wall: f64,
    /// Wall time of building the batch (union model, buffers, pipelines) [s].
    pub build_wall: f64,
    /// The batch's backend description.
    pub describe: String,
    /// Antenna batches: where the wall time went (folds, GPU, the variants' host work).
    pub host: Option<super::antenna::HostShare>,
}

fn unsupported(msg: String) -> HoopError {
    HoopError::Gpu(GpuError::Unsupported(msg))
}

/// The run loop's chunk schedule of `p`: (total, scalar, positions, scene) in substeps.
fn schedule(p: &Prepared) -> (u64, u64, Option<u64>, Option<u64>) {
    let unit = p.dt;
    let every = |interval: f64| ((interval / unit).round() as u64).max(1);
    let o = &p.scenario.output;
    (
        ((p.duration / unit) - 1e-9).ceil().max(1.0) as u64,
        every(o.interval),
        (o.positions_interval > 0.0).then(|| every(o.positions_interval)),
        (o.scene_interval > 0.0).then(|| every(o.scene_interval)),
    )
}

/// Refuses variants one batch cannot run as their single runs.
fn check(preps: &[&Prepared]) -> Result<(), HoopError> {
    let first = preps[0];
    for (i, p) in preps.iter().enumerate() {
        if p.antenna.is_some() != first.antenna.is_some() {
            return Err(unsupported(format!(
                "variant {i} ({}): antenna and net-only scenarios in one batch; a batch runs one kind",
                p.path
            )));
        }
        let substeps = |p: &Prepared| p.antenna.as_ref().map(|a| a.substeps);
        if substeps(p) != substeps(first) {
            return Err(unsupported(format!(
                "variant {i}: coupling.substeps differs from variant 0's; a batch runs one macro step"
            )));
        }
        if p.plan.chosen == crate::scenario::Integrator::Implicit {
            return Err(unsupported(format!(
                "variant {i}: simulation.integrator chose implicit; GPU ensembles are explicit (set integrator = \"explicit\")"
            )));
        }
        if p.dt.to_bits() != first.dt.to_bits() {
            return Err(unsupported(format!(
                "variant {i}: dt {:e} s differs from variant 0's {:e} s; a batch steps every variant at one dt",
                p.dt, first.dt
            )));
        }
        if schedule(p) != schedule(first) {
            return Err(unsupported(format!(
                "variant {i}: simulation.duration or output.interval / positions_interval / scene_interval differ from variant 0's; a batch runs one schedule"
            )));
        }
    }
    Ok(())
}

/// Runs `preps` (one dt, one schedule) as one batch on `ctx`, each variant on its own
/// single-run code against a view of the batch ([`super::antenna`]).
pub fn run_batch(
    ctx: GpuContext,
    preps: &[&Prepared],
    interrupt: &AtomicBool,
) -> Result<BatchRun, HoopError> {
    if preps.is_empty() {
        return Err(unsupported("an ensemble needs at least one variant".into()));
    }
    check(preps)?;
    super::antenna::run_antenna_batch(ctx, preps, interrupt)
}
