//! Net-only runs of prepared scenarios as one GPU batch, each variant ending with the
//! [`Outcomes`] its own `hoopsim run --backend gpu` (no recording) would report.
//!
//! The loop is the run loop's schedule ([`crate::solver::run_loop`]) without recording:
//! advance to the next scalar-output, position or scene boundary (at most 2000 substeps),
//! track each group's peak tension at those chunk ends, and take the energy balance at
//! the end; the energy reference E0 is evaluated before the first step (as `NetSim::new`
//! does). A variant that diverges stops tracking at that chunk, as its run loop would
//! break there. Antenna scenarios go to [`super::antenna`], where each variant runs its
//! own single-run code (the truss on the host) against a view of the batch.

use super::batch::GpuEnsemble;
use crate::error::HoopError;
use crate::gpu::context::{GpuContext, GpuError};
use crate::outcome::{EndState, Outcomes, ProbeValue, RunFacts};
use crate::solver::backend::{Energies, NetBackend};
use crate::solver::ended::Outcome;
use crate::solver::prepare::Prepared;
use std::sync::atomic::{AtomicBool, Ordering};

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

/// (residual E - E0 - W + D, scale), as `NetSim::balance` forms them.
fn balance(e: &Energies, e0: f64) -> (f64, f64) {
    let residual = e.mechanical() - e0 - e.work_loads + e.dissipated;
    let scale = e.kinetic.abs()
        + e.strain.abs()
        + e.work_loads.abs()
        + e.dissipated.abs()
        + e.penalty.abs();
    (residual, scale)
}

/// The end of one variant.
struct End<'a> {
    outcome: Outcome,
    sim_time: f64,
    energies: &'a Energies,
    stats: &'a [crate::solver::backend::GroupStats],
    tensions: &'a [f64],
    state: &'a super::batch::SlotState,
}

fn outcomes_of(prep: &Prepared, e0: f64, peaks: &[f64], end: End<'_>) -> Outcomes {
    let (residual, scale) = balance(end.energies, e0);
    let model = &prep.model;
    let mut o = Outcomes::assemble(
        &RunFacts {
            outcome: &end.outcome,
            sim_time: end.sim_time,
            lock_times: &[],
            peak_tensions: peaks,
            energy_residual: residual,
            energy_scale: scale,
        },
        EndState {
            group_stats: end.stats,
            element_tensions: end.tensions,
            element_groups: &model.elements.iter().map(|e| e.group).collect::<Vec<_>>(),
            groups: &prep.group_breaking_loads(),
            deployment: None,
            surface: None,
            stowage: None,
        },
    );
    o.probes = model
        .probes
        .iter()
        .map(|p| ProbeValue {
            name: p.name.clone(),
            node: p.node,
            position: end.state.0[p.node as usize],
            velocity: end.state.1[p.node as usize],
        })
        .collect();
    o
}

/// Runs `preps` (one dt, one schedule) as one batch on `ctx`: net-only scenarios on the
/// loop below, antenna scenarios each on its own single-run code against a view of the
/// batch ([`super::antenna`]).
pub fn run_batch(
    ctx: GpuContext,
    preps: &[&Prepared],
    interrupt: &AtomicBool,
) -> Result<BatchRun, HoopError> {
    if preps.is_empty() {
        return Err(unsupported("an ensemble needs at least one variant".into()));
    }
    check(preps)?;
    if preps[0].antenna.is_some() {
        return super::antenna::run_antenna_batch(ctx, preps, interrupt);
    }
    let built = std::time::Instant::now();
    let models: Vec<_> = preps.iter().map(|p| &p.model).collect();
    let mut ens = GpuEnsemble::with_context(ctx, &models, preps[0].dt)?;
    let build_wall = built.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let n = preps.len();
    let (total, scalar_every, pos_every, scene_every) = schedule(preps[0]);
    let chunk_cap = 2000u64;
    let e0: Vec<f64> = ens.energies()?.iter().map(Energies::mechanical).collect();
    let mut peaks: Vec<Vec<f64>> = preps
        .iter()
        .map(|p| vec![f64::NEG_INFINITY; p.model.groups.len()])
        .collect();
    let track = |peaks: &mut Vec<Vec<f64>>, ens: &GpuEnsemble| {
        for (j, stats) in ens.group_stats().into_iter().enumerate() {
            if ens.diverged(j).is_none() {
                for (p, g) in peaks[j].iter_mut().zip(stats) {
                    *p = p.max(g.max);
                }
            }
        }
    };
    track(&mut peaks, &ens);
    let mut interrupted = false;
    while ens.steps_taken() < total {
        if interrupt.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        let s = ens.steps_taken();
        let next = |k: u64| (s / k + 1) * k;
        let mut target = next(scalar_every).min(s + chunk_cap).min(total);
        for p in [pos_every, scene_every].into_iter().flatten() {
            target = target.min(next(p));
        }
        ens.advance(target - s)?;
        track(&mut peaks, &ens);
    }
    let energies = ens.energies()?;
    let stats = ens.group_stats();
    let tensions = ens.element_tensions();
    let states = ens.states();
    let mut outcomes = Vec::with_capacity(n);
    for (j, prep) in preps.iter().enumerate() {
        outcomes.push(match ens.diverged(j) {
            Some(d) => Some(outcomes_of(
                prep,
                e0[j],
                &peaks[j],
                End {
                    outcome: Outcome::Diverged(d.divergence.clone()),
                    sim_time: d.divergence.time,
                    energies: &d.energies,
                    stats: &d.group_stats,
                    tensions: &d.tensions,
                    state: &d.state,
                },
            )),
            None if interrupted => None,
            None => Some(outcomes_of(
                prep,
                e0[j],
                &peaks[j],
                End {
                    outcome: Outcome::Completed,
                    sim_time: ens.time(),
                    energies: &energies[j],
                    stats: &stats[j],
                    tensions: &tensions[j],
                    state: &states[j],
                },
            )),
        });
    }
    Ok(BatchRun {
        outcomes,
        failures: vec![None; n],
        steps: ens.steps_taken(),
        wall: start.elapsed().as_secs_f64(),
        build_wall,
        describe: ens.backend().describe(),
        host: None,
    })
}
