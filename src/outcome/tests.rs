//! The outcome assembled from hand-made run figures: every field against its value worked
//! out by hand.

use super::deployment::DeploymentFigures;
use super::*;
use crate::solver::backend::Divergence;

fn stats(means: &[f64]) -> Vec<GroupStats> {
    means
        .iter()
        .map(|&m| GroupStats {
            mean: m,
            max: m,
            min: m,
        })
        .collect()
}

fn figures(latched: [bool; 3], progress: Option<f64>) -> DeploymentFigures {
    DeploymentFigures {
        theta: vec![1.2, 0.9, 1.1],
        latched: latched.to_vec(),
        recent_progress: progress,
        motor_peak_force: 40.0,
        motor_work: 12.5,
        spread_at_first_lock: Some(0.02),
        peak_lock_torque: 3.0,
    }
}

fn assemble(outcome: &Outcome, locks: &[Option<f64>], dep: Option<DeploymentFigures>) -> Outcomes {
    let groups = vec![("front".to_string(), Some(10.0)), ("tie".to_string(), None)];
    Outcomes::assemble(
        &RunFacts {
            outcome,
            sim_time: 5.0,
            lock_times: locks,
            peak_tensions: &[2.5, 4.0],
            energy_residual: -0.5,
            energy_scale: 50.0,
        },
        EndState {
            group_stats: &stats(&[0.25, 1.0]),
            // Group 0: 1 N and -0.5 N (one slack of two); group 1: 0 N (slack) and 2 N.
            element_tensions: &[1.0, -0.5, 0.0, 2.0],
            element_groups: &[0, 0, 1, 1],
            groups: &groups,
            deployment: dep,
            surface: None,
            stowage: None,
        },
    )
}

#[test]
fn all_locked_deployment_by_hand() {
    let locks = [Some(0.3), Some(0.1), Some(0.2)];
    let o = assemble(&Outcome::Completed, &locks, Some(figures([true; 3], None)));
    assert_eq!(o.completion, Completion::AllLocked);
    assert!(o.unlocked_cells.is_empty());
    assert_eq!(o.deployment_time_s, Some(0.3));
    assert_eq!(o.lock_order, vec![2, 3, 1]);
    assert_eq!(o.theta_spread_at_first_lock_rad, Some(0.02));
    assert_eq!(o.motor_peak_force_n, Some(40.0));
    assert_eq!(o.motor_work_j, Some(12.5));
    assert_eq!(o.peak_lock_torque_nm, Some(3.0));
    assert_eq!(o.energy_residual_relative, -0.01);
    assert_eq!(o.groups[0].slack_fraction, 0.5);
    assert_eq!(o.groups[1].slack_fraction, 0.5);
    assert_eq!(o.groups[0].final_mean_tension_n, 0.25);
    assert_eq!(o.groups[0].peak_tension_n, 2.5);
    // Safety factor 10 N / 2.5 N.
    assert_eq!(o.groups[0].breaking_margin, Some(4.0));
    assert_eq!(o.groups[1].breaking_margin, None);
    assert_eq!(o.completion_line(), "all_locked");
}

#[test]
fn unlocked_cells_are_jammed_or_incomplete_by_their_recent_progress() {
    let locks = [Some(0.3), None, Some(0.2)];
    let latched = [true, false, true];
    let jammed = assemble(
        &Outcome::Completed,
        &locks,
        Some(figures(latched, Some(5e-4))),
    );
    assert_eq!(jammed.completion, Completion::Jammed);
    assert_eq!(
        jammed.unlocked_cells,
        vec![UnlockedCell {
            cell: 2,
            theta_rad: 0.9
        }]
    );
    assert_eq!(jammed.deployment_time_s, None);
    assert_eq!(jammed.lock_order, vec![3, 1]);
    assert_eq!(
        jammed.completion_line(),
        "jammed: cells not locked 2 (0.9000 rad)"
    );
    let moving = assemble(
        &Outcome::Completed,
        &locks,
        Some(figures(latched, Some(0.1))),
    );
    assert_eq!(moving.completion, Completion::Incomplete);
    let short = assemble(&Outcome::Completed, &locks, Some(figures(latched, None)));
    assert_eq!(short.completion, Completion::Incomplete);
}

#[test]
fn diverged_interrupted_and_net_only_runs() {
    let d = Outcome::Diverged(Divergence {
        time: 0.5,
        step: 7,
        element: 3,
        reason: "strain".into(),
    });
    let o = assemble(&d, &[], None);
    assert_eq!(o.completion, Completion::Diverged);
    assert_eq!(o.run, "diverged");
    assert!(o.divergence.as_deref().unwrap().contains("step 7"));
    let i = assemble(&Outcome::Interrupted, &[], None);
    assert_eq!(i.completion, Completion::Interrupted);
    let n = assemble(&Outcome::Completed, &[], None);
    assert_eq!(n.completion, Completion::Finished);
    assert_eq!(n.motor_peak_force_n, None);
    assert_eq!(n.deployment_time_s, None);
    // The JSON round-trips.
    let back: Outcomes = serde_json::from_str(&n.to_json()).unwrap();
    assert_eq!(back, n);
}
