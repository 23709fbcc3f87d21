//! Outcome metrics of a run: one serde struct ([`Outcomes`]) that `run --json` prints, the
//! MCAP run-summary metadata carries (key "outcomes") and a sweep tabulates. Other parts of
//! the project add their figures as fields here rather than inventing their own JSON.

pub mod deployment;
pub mod stowage;
pub mod surface;

use crate::solver::backend::GroupStats;
use crate::solver::ended::Outcome;
use deployment::DeploymentFigures;
use serde::{Deserialize, Serialize};
use surface::SurfaceAccuracy;

/// How a deployment ended (docs/model.md; README "Outcome of a run"). A simulated failure is a
/// result, not an error: `run` exits 0 for all but `diverged` and `interrupted`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Completion {
    /// Not an antenna: the run reached its end time.
    Finished,
    /// Every cell locked.
    AllLocked,
    /// Cells unlocked at the end while still moving (the run ran out of time).
    Incomplete,
    /// Cells unlocked at the end and none moved more than JAM_TOLERANCE over the last
    /// JAM_WINDOW.
    Jammed,
    /// The integration stopped on an unphysical step.
    Diverged,
    /// Stopped by a signal before the end.
    Interrupted,
}

impl Completion {
    /// The word used in the summary, the log and the tables.
    pub fn name(self) -> &'static str {
        match self {
            Completion::Finished => "finished",
            Completion::AllLocked => "all_locked",
            Completion::Incomplete => "incomplete",
            Completion::Jammed => "jammed",
            Completion::Diverged => "diverged",
            Completion::Interrupted => "interrupted",
        }
    }
}

/// A cell that did not lock, with its final angle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnlockedCell {
    /// Cell number (1-based, as in the paper).
    pub cell: usize,
    /// Angle at the end [rad].
    pub theta_rad: f64,
}

/// Tension figures of one cable group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupOutcome {
    /// Group name.
    pub name: String,
    /// Largest element tension seen at the chunk ends [N].
    pub peak_tension_n: f64,
    /// Mean element tension at the end [N].
    pub final_mean_tension_n: f64,
    /// Fraction of the group's elements with tension <= 0 at the end [-].
    pub slack_fraction: f64,
    /// The material's breaking load, if given [N].
    pub breaking_load_n: Option<f64>,
    /// breaking_load / peak tension: the safety factor against breaking [-].
    pub breaking_margin: Option<f64>,
}

/// A probe's node at the end of a run (whether or not it recorded).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProbeValue {
    /// Probe name (`[[probe]] name`, or `outer` / `inner` on an antenna).
    pub name: String,
    /// Node index (its position slot; see README "Node numbering").
    pub node: u32,
    /// Position [m].
    pub position: [f64; 3],
    /// Velocity [m/s].
    pub velocity: [f64; 3],
}

/// Every outcome metric of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Outcomes {
    /// How the run loop ended: completed, interrupted or diverged.
    pub run: String,
    /// How the deployment ended.
    pub completion: Completion,
    /// Cells that did not lock (antenna runs).
    pub unlocked_cells: Vec<UnlockedCell>,
    /// Divergence message, if it diverged.
    pub divergence: Option<String>,
    /// Simulated time reached [s].
    pub sim_time_s: f64,
    /// When the last cell locked, if all did [s].
    pub deployment_time_s: Option<f64>,
    /// Lock time of each cell (null: never) [s].
    pub lock_times_s: Vec<Option<f64>>,
    /// Cells (1-based) in the order they locked.
    pub lock_order: Vec<usize>,
    /// max - min theta when the first cell locked [rad].
    pub theta_spread_at_first_lock_rad: Option<f64>,
    /// Tension figures per group.
    pub groups: Vec<GroupOutcome>,
    /// Largest motor force [N].
    pub motor_peak_force_n: Option<f64>,
    /// Work of the drive cable on the truss [J].
    pub motor_work_j: Option<f64>,
    /// Largest lock-stop torque at a macro-step end (the lock impact) [N m].
    pub peak_lock_torque_nm: Option<f64>,
    /// Energy balance residual E - E0 - W + D at the end [J].
    pub energy_residual_j: f64,
    /// Largest energy scale seen [J].
    pub energy_scale_j: f64,
    /// Residual over scale [-].
    pub energy_residual_relative: f64,
    /// Front-net surface accuracy at the end (antenna runs with a net).
    pub surface: Option<SurfaceAccuracy>,
    /// Every probe's node at the end (filled by the run from its end state).
    pub probes: Vec<ProbeValue>,
    /// Stowability: the stowed strain per group and its geometric lower bound (antenna
    /// runs with a net; see [`stowage`]).
    #[serde(default)]
    pub stowage: Option<stowage::Stowage>,
}

/// The run loop's figures the outcome is built from.
pub struct RunFacts<'a> {
    /// How the loop ended.
    pub outcome: &'a Outcome,
    /// Simulated time reached [s].
    pub sim_time: f64,
    /// Lock time of each cell (antenna runs).
    pub lock_times: &'a [Option<f64>],
    /// Largest element tension per group at the chunk ends [N].
    pub peak_tensions: &'a [f64],
    /// Energy balance residual [J].
    pub energy_residual: f64,
    /// Energy scale [J].
    pub energy_scale: f64,
}

/// What the run knows at the end besides the loop's figures.
pub struct EndState<'a> {
    /// Tension statistics per group at the end.
    pub group_stats: &'a [GroupStats],
    /// Tension of every element at the end [N].
    pub element_tensions: &'a [f64],
    /// Group of every element.
    pub element_groups: &'a [u32],
    /// Group names and the breaking load of their material.
    pub groups: &'a [(String, Option<f64>)],
    /// Deployment figures (antenna runs).
    pub deployment: Option<DeploymentFigures>,
    /// Front-net surface accuracy (antenna runs with a net).
    pub surface: Option<SurfaceAccuracy>,
    /// Stowability figures (antenna runs with a net).
    pub stowage: Option<stowage::Stowage>,
}

impl Outcomes {
    /// Assembles the outcome of a run from its summary and end state.
    pub fn assemble(summary: &RunFacts<'_>, end: EndState<'_>) -> Outcomes {
        let locks = summary.lock_times;
        let mut order: Vec<usize> = (0..locks.len()).filter(|&k| locks[k].is_some()).collect();
        // Stable sort: cells locking in the same macro step keep their index order. Lock
        // times are finite (step times, or checked on a state's load), and total_cmp
        // orders even a NaN without a panic.
        let at = |k: usize| locks[k].unwrap_or(f64::INFINITY);
        order.sort_by(|&a, &b| at(a).total_cmp(&at(b)));
        let dep = end.deployment.as_ref();
        let unlocked_cells: Vec<UnlockedCell> = dep
            .map(|d| {
                (0..d.latched.len())
                    .filter(|&k| !d.latched[k])
                    .map(|k| UnlockedCell {
                        cell: k + 1,
                        theta_rad: d.theta[k],
                    })
                    .collect()
            })
            .unwrap_or_default();
        let completion = match (summary.outcome, dep) {
            (Outcome::Diverged(_), _) => Completion::Diverged,
            (Outcome::Interrupted, _) => Completion::Interrupted,
            (Outcome::Completed, None) => Completion::Finished,
            (Outcome::Completed, Some(_)) if unlocked_cells.is_empty() => Completion::AllLocked,
            (Outcome::Completed, Some(d)) => match d.recent_progress {
                Some(p) if p <= deployment::JAM_TOLERANCE => Completion::Jammed,
                _ => Completion::Incomplete,
            },
        };
        let groups = end
            .groups
            .iter()
            .enumerate()
            .map(|(g, (name, breaking))| {
                let peak = summary.peak_tensions.get(g).copied().unwrap_or(f64::NAN);
                let (mut n, mut slack) = (0usize, 0usize);
                for (t, eg) in end.element_tensions.iter().zip(end.element_groups) {
                    if *eg as usize == g {
                        n += 1;
                        slack += usize::from(*t <= 0.0);
                    }
                }
                GroupOutcome {
                    name: name.clone(),
                    peak_tension_n: peak,
                    final_mean_tension_n: end.group_stats.get(g).map_or(f64::NAN, |s| s.mean),
                    slack_fraction: if n == 0 { 0.0 } else { slack as f64 / n as f64 },
                    breaking_load_n: *breaking,
                    breaking_margin: breaking.map(|b| b / peak),
                }
            })
            .collect();
        Outcomes {
            run: summary.outcome.name().to_string(),
            completion,
            unlocked_cells,
            divergence: match summary.outcome {
                Outcome::Diverged(d) => Some(format!(
                    "at t = {:.6e} s (step {}): {}",
                    d.time, d.step, d.reason
                )),
                _ => None,
            },
            sim_time_s: summary.sim_time,
            deployment_time_s: deployment_time(locks),
            lock_times_s: locks.to_vec(),
            lock_order: order.into_iter().map(|k| k + 1).collect(),
            theta_spread_at_first_lock_rad: dep.and_then(|d| d.spread_at_first_lock),
            groups,
            motor_peak_force_n: dep.map(|d| d.motor_peak_force),
            motor_work_j: dep.map(|d| d.motor_work),
            peak_lock_torque_nm: dep.map(|d| d.peak_lock_torque),
            energy_residual_j: summary.energy_residual,
            energy_scale_j: summary.energy_scale,
            energy_residual_relative: summary.energy_residual / summary.energy_scale.max(1e-300),
            surface: end.surface,
            probes: Vec::new(),
            stowage: end.stowage,
        }
    }

    /// One line for the summary and the log: the completion, and the unlocked cells with
    /// their angles.
    pub fn completion_line(&self) -> String {
        let mut s = self.completion.name().to_string();
        if !self.unlocked_cells.is_empty() {
            let cells: Vec<String> = self
                .unlocked_cells
                .iter()
                .map(|c| format!("{} ({:.4} rad)", c.cell, c.theta_rad))
                .collect();
            s.push_str(&format!(": cells not locked {}", cells.join(", ")));
        }
        s
    }

    /// The outcome as one JSON object.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("outcomes serialise")
    }
}

/// When the last cell locked, if every cell did (None for no cells).
pub fn deployment_time(locks: &[Option<f64>]) -> Option<f64> {
    if locks.is_empty() {
        return None;
    }
    locks
        .iter()
        .try_fold(f64::NEG_INFINITY, |m, t| t.map(|t| m.max(t)))
}

#[cfg(test)]
mod tests;
