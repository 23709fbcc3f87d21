//! Figures of a deployment that need every macro step, not only the chunk ends the run loop
//! sees: the motor's peak force, the theta spread at the first lock, the largest lock-stop
//! torque, and the recent angle history that tells a jam from a run that ran out of time.
//!
//! Progress of a cell is new ground toward its lock: how far the largest angle it reached in
//! the last [`JAM_WINDOW`] exceeds the largest it had reached before. A ring that oscillates
//! or is pulled back by its net without advancing makes none (<= 0), a slowly deploying one
//! makes some; a run with unlocked cells and no progress above [`JAM_TOLERANCE`] is jammed.

use crate::truss::dynamics::{TrussModel, TrussState};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// How long the unlocked cells must have made no progress for a run to count as jammed [s].
/// A deploying cell of jiang2020 moves ~1 rad over a few seconds; JAM_TOLERANCE over this
/// window is a rate 500x smaller, and 0.5 s spans many truss oscillation periods.
pub const JAM_WINDOW: f64 = 0.5;

/// Largest new ground of an unlocked cell over [`JAM_WINDOW`] that still counts as no
/// progress [rad].
pub const JAM_TOLERANCE: f64 = 1e-3;

/// Per-macro-step extremes of a deployment, updated by the antenna simulation.
#[derive(Clone, Debug, Default)]
pub struct DeploymentTracker {
    /// Largest motor force seen [N].
    pub motor_peak_force: f64,
    /// max - min theta at the macro step the first cell locked [rad].
    pub spread_at_first_lock: Option<f64>,
    /// Largest |lock-stop torque| of any cell at a macro-step end [N m].
    pub peak_lock_torque: f64,
    /// (time, theta) of the macro steps within the last [`JAM_WINDOW`] (and one before).
    pub(crate) history: VecDeque<(f64, Vec<f64>)>,
    /// Largest angle of each cell over the macro steps dropped from `history`.
    pub(crate) best_before: Vec<f64>,
}

impl DeploymentTracker {
    /// Takes the state at the end of a macro step at time `t` with motor force `motor`.
    pub fn observe(&mut self, truss: &TrussModel, s: &TrussState, t: f64, motor: f64) {
        self.motor_peak_force = self.motor_peak_force.max(motor.abs());
        if self.spread_at_first_lock.is_none() && s.latched.iter().any(|l| *l) {
            self.spread_at_first_lock = Some(spread(&s.theta));
        }
        for k in 0..s.theta.len() {
            let over = s.theta[k] - truss.lock_angle;
            if s.latched[k] || over > 0.0 {
                let torque = truss.lock_stiffness * over + truss.lock_damping * s.theta_dot[k];
                self.peak_lock_torque = self.peak_lock_torque.max(torque.abs());
            }
        }
        self.history.push_back((t, s.theta.clone()));
        while self.history.len() > 2 && self.history[1].0 <= t - JAM_WINDOW {
            let (_, old) = self.history.pop_front().expect("len > 2");
            self.best_before.resize(old.len(), f64::NEG_INFINITY);
            for (b, th) in self.best_before.iter_mut().zip(old) {
                *b = b.max(th);
            }
        }
    }

    /// Largest progress of an unlocked cell over the last [`JAM_WINDOW`] (see the module
    /// docs; negative: every unlocked cell stayed below its earlier best), if the run is
    /// longer than the window [rad].
    pub fn recent_progress(&self, latched: &[bool]) -> Option<f64> {
        if self.best_before.is_empty() {
            return None;
        }
        let n = self.best_before.len();
        let progress = (0..n).filter(|&k| !latched[k]).map(|k| {
            let recent = self
                .history
                .iter()
                .map(|(_, th)| th[k])
                .fold(f64::NEG_INFINITY, f64::max);
            recent - self.best_before[k]
        });
        Some(progress.fold(f64::NEG_INFINITY, f64::max))
    }
}

/// max - min of the cell angles [rad].
pub fn spread(theta: &[f64]) -> f64 {
    theta.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
        - theta.iter().cloned().fold(f64::INFINITY, f64::min)
}

/// What the antenna simulation reports for the outcome at the end of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeploymentFigures {
    /// Cell angles at the end [rad].
    pub theta: Vec<f64>,
    /// Which cells are latched.
    pub latched: Vec<bool>,
    /// Largest angle change of an unlocked cell over the last JAM_WINDOW [rad], if the run
    /// lasted that long.
    pub recent_progress: Option<f64>,
    /// Largest motor force [N].
    pub motor_peak_force: f64,
    /// Work of the drive cable on the truss [J].
    pub motor_work: f64,
    /// Theta spread at the first lock [rad].
    pub spread_at_first_lock: Option<f64>,
    /// Largest lock-stop torque [N m].
    pub peak_lock_torque: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn truss() -> TrussModel {
        // Only the lock parameters matter here.
        let geom = crate::truss::kinematics::TrussGeometry {
            n: 3,
            l1: 1.0,
            l2: 1.0,
            psi1: 0.0,
            base: [0.0; 3],
        };
        TrussModel {
            geom,
            mass: vec![1.0; 4],
            total_mass: 4.0,
            closure_stiffness: 0.0,
            closure_damping: 0.0,
            joint_damping: 0.0,
            lock_angle: 1.0,
            floating: false,
            lock_stiffness: 100.0,
            lock_damping: 2.0,
        }
    }

    fn state(theta: [f64; 3], rate: [f64; 3], latched: [bool; 3]) -> TrussState {
        let mut s = TrussState::synchronous(3, 0.0);
        s.theta = theta.to_vec();
        s.theta_dot = rate.to_vec();
        s.latched = latched.to_vec();
        s
    }

    #[test]
    fn extremes_by_hand() {
        let t = truss();
        let mut d = DeploymentTracker::default();
        d.observe(&t, &state([0.5, 0.6, 0.9], [1.0; 3], [false; 3]), 0.1, 3.0);
        assert_eq!(d.spread_at_first_lock, None);
        assert_eq!(d.peak_lock_torque, 0.0);
        // Cell 3 latched 0.01 rad past the stop at 0.5 rad/s: 100 * 0.01 + 2 * 0.5 = 2 N m.
        d.observe(
            &t,
            &state([0.7, 0.8, 1.01], [1.0, 1.0, 0.5], [false, false, true]),
            0.2,
            -5.0,
        );
        assert!((d.spread_at_first_lock.unwrap() - 0.31).abs() < 1e-15);
        assert!((d.peak_lock_torque - 2.0).abs() < 1e-12);
        assert_eq!(d.motor_peak_force, 5.0);
    }

    #[test]
    fn progress_over_the_window() {
        let t = truss();
        let mut d = DeploymentTracker::default();
        let latched = [false, false, true];
        for i in 0..=100 {
            let time = 0.01 * i as f64;
            // Cell 1 creeps at 1 mrad/s, cell 2 stands still, cell 3 (latched) moves fast.
            let s = state([0.5 + 1e-3 * time, 0.6, 0.2 * time], [0.0; 3], latched);
            d.observe(&t, &s, time, 0.0);
        }
        // Cell 1 creeps at 1 mrad/s: its best of the last 0.5 s (t = 1.0) exceeds its best
        // before the window (the samples dropped, up to t = 0.49) by 0.51 mrad.
        let p = d.recent_progress(&latched).unwrap();
        assert!((p - 5.1e-4).abs() < 1e-12, "{p}");
        // A ring swinging back and forth by 0.1 rad without advancing makes no progress.
        let mut swing = DeploymentTracker::default();
        for i in 0..=200 {
            let time = 0.01 * i as f64;
            let th = 0.6 + 0.1 * (2.0 * std::f64::consts::PI * time / 0.3).sin();
            swing.observe(&t, &state([th, th, th], [0.0; 3], [false; 3]), time, 0.0);
        }
        let p = swing.recent_progress(&[false; 3]).unwrap();
        assert!(p <= 1e-12, "{p}");
        let mut short = DeploymentTracker::default();
        short.observe(&t, &state([0.0; 3], [0.0; 3], latched), 0.0, 0.0);
        short.observe(&t, &state([0.0; 3], [0.0; 3], latched), 0.2, 0.0);
        assert_eq!(short.recent_progress(&latched), None);
    }
}
