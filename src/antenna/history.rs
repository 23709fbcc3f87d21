//! A deployment's time history in memory, sampled every macro step: what the paper-claims
//! tests and `tools/claims.sh` measure (theta per cell, the motor start, lock times, the
//! mean tension of every cable group, the probe speeds, the energy balance), without a
//! recording. It drives the same [`AntennaSim`] the `run` command does.

use super::sim::AntennaSim;
use crate::error::HoopError;
use crate::solver::run::{Prepared, Sim};

/// One sample, taken after a macro step.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    /// Cell angles [rad].
    pub theta: Vec<f64>,
    /// Mean tension of each cable group (model order) [N].
    pub group_mean: Vec<f64>,
    /// Largest element tension of each cable group (model order) [N].
    pub group_max: Vec<f64>,
    /// Velocity of each probe (model order) [m/s].
    pub probe_velocity: Vec<[f64; 3]>,
}

/// The history of a whole deployment run.
#[derive(Clone, Debug)]
pub struct History {
    /// Samples, one per macro step.
    pub samples: Vec<Sample>,
    /// Group names (order of `Sample::group_mean`).
    pub groups: Vec<String>,
    /// Probe names (order of `Sample::probe_velocity`).
    pub probes: Vec<String>,
    /// When the motor started [s].
    pub motor_started: Option<f64>,
    /// Lock time of each cell [s].
    pub lock_times: Vec<Option<f64>>,
    /// Energy residual E - E0 - W + D at the end [J].
    pub residual: f64,
    /// Energy samples (time, residual) [s, J].
    pub residuals: Vec<(f64, f64)>,
    /// Largest |residual| seen at the energy samples [J].
    pub max_abs_residual: f64,
    /// Work done on the antenna (springs, motor cable, loads) at the end [J].
    pub work: f64,
    /// Numerical dissipation of the implicit closure and lock stops (part of D) [J].
    pub stops_numerical: f64,
    /// Energy scale max(|E|, |W|, |D|) at the end [J].
    pub scale: f64,
    /// Macro step [s].
    pub h: f64,
    /// The net backend's own summary at the end (e.g. the implicit solver's Newton
    /// iterations, factorizations and split steps).
    pub backend: String,
}

impl History {
    /// Theta spread (max - min) of a sample [rad].
    pub fn spread(s: &Sample) -> f64 {
        let hi = s.theta.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let lo = s.theta.iter().cloned().fold(f64::INFINITY, f64::min);
        hi - lo
    }

    /// Mirror asymmetry about the cut at vertical 1 (cell k <-> cell n+1-k) of a sample:
    /// max_k |theta_k - theta_(n+1-k)| [rad].
    pub fn mirror(s: &Sample) -> f64 {
        let n = s.theta.len();
        (0..n)
            .map(|k| (s.theta[k] - s.theta[n - 1 - k]).abs())
            .fold(0.0, f64::max)
    }

    /// Time of the first lock [s].
    pub fn first_lock(&self) -> Option<f64> {
        self.lock_times.iter().flatten().cloned().reduce(f64::min)
    }

    /// Time of the last lock, if every cell locked [s].
    pub fn last_lock(&self) -> Option<f64> {
        if self.lock_times.iter().all(|t| t.is_some()) {
            self.lock_times.iter().flatten().cloned().reduce(f64::max)
        } else {
            None
        }
    }

    /// The sample at time `t` (the last one at or before it).
    pub fn at(&self, t: f64) -> &Sample {
        let i = self.samples.partition_point(|s| s.t <= t + 1e-12);
        &self.samples[i.saturating_sub(1)]
    }

    /// Index of a group by name.
    pub fn group(&self, name: &str) -> Option<usize> {
        self.groups.iter().position(|g| g == name)
    }

    /// Cells (0-based) in the order they locked (ties broken by index).
    pub fn lock_order(&self) -> Vec<usize> {
        let mut cells: Vec<usize> = (0..self.lock_times.len()).collect();
        cells.sort_by(|a, b| {
            let ta = self.lock_times[*a].unwrap_or(f64::INFINITY);
            let tb = self.lock_times[*b].unwrap_or(f64::INFINITY);
            ta.total_cmp(&tb).then(a.cmp(b))
        });
        cells
    }
}

/// Runs the deployment of `prep` on the CPU backend for its whole duration (or until
/// `stop_after_last_lock` seconds after every cell has locked), sampling every macro step
/// and taking an energy sample every `energy_every` macro steps.
pub fn deploy_history(
    prep: &Prepared,
    energy_every: u64,
    stop_after_last_lock: Option<f64>,
) -> Result<History, HoopError> {
    deploy_history_from(prep, None, energy_every, stop_after_last_lock)
}

/// [`deploy_history`] from `start` (a fold result or a checkpoint) instead of the
/// scenario's own fold: two runs of one antenna on different integrators can then start
/// from the very same folded state.
pub fn deploy_history_from(
    prep: &Prepared,
    start: Option<&crate::state::SimState>,
    energy_every: u64,
    stop_after_last_lock: Option<f64>,
) -> Result<History, HoopError> {
    let model = prep
        .antenna
        .as_ref()
        .ok_or_else(|| HoopError::Backend("not an antenna scenario".into()))?;
    let mut backend = prep.cpu_backend()?;
    let mut sim = AntennaSim::new(prep, model, backend.as_mut(), start, None)?;
    let groups: Vec<String> = prep.model.groups.iter().map(|g| g.name.clone()).collect();
    let probes: Vec<String> = prep.model.probes.iter().map(|p| p.name.clone()).collect();
    let units = (prep.duration / sim.unit()).round() as u64;
    let mut samples = Vec::with_capacity(units as usize);
    let mut max_abs_residual = 0.0f64;
    let mut residuals = Vec::new();
    for i in 0..units {
        sim.advance(1).map_err(|d| {
            HoopError::Backend(format!("diverged at t = {:.4e} s: {}", d.time, d.reason))
        })?;
        if energy_every > 0 && (i + 1) % energy_every == 0 {
            let r = sim.energy_check().0;
            residuals.push((sim.time(), r));
            max_abs_residual = max_abs_residual.max(r.abs());
        }
        let net = sim.net();
        let stats = net.group_stats();
        samples.push(Sample {
            t: sim.time(),
            theta: sim.truss_run().state.theta.clone(),
            group_mean: stats.iter().map(|g| g.mean).collect(),
            group_max: stats.iter().map(|g| g.max).collect(),
            probe_velocity: prep
                .model
                .probes
                .iter()
                .map(|p| net.slot(p.node as usize).1)
                .collect(),
        });
        if let Some(extra) = stop_after_last_lock {
            let locks = &sim.truss_run().state.lock_time;
            if let Some(last) = locks.iter().copied().collect::<Option<Vec<f64>>>() {
                let last = last.into_iter().fold(0.0, f64::max);
                if sim.time() >= last + extra {
                    break;
                }
            }
        }
    }
    let (residual, scale) = sim.energy_check();
    let run = sim.truss_run();
    let work = run.energy.work_springs + run.energy.work_cable;
    let h = run.h;
    let motor_started = run.motor_started;
    let lock_times = run.state.lock_time.clone();
    let stops_numerical = run.energy.stops_numerical;
    drop(sim);
    Ok(History {
        samples,
        groups,
        probes,
        motor_started,
        lock_times,
        residual,
        residuals,
        max_abs_residual: max_abs_residual.max(residual.abs()),
        work,
        stops_numerical,
        scale,
        h,
        backend: match backend.solver_report() {
            Some(r) => format!("{}; {r}", backend.describe()),
            None => backend.describe(),
        },
    })
}
