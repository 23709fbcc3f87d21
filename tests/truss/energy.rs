//! Energy of the truss alone: undamped springs conserve kinetic + spring + closure energy;
//! with damping the balance residual stays under 1% of the work done.

use super::common::*;
use hoopsim::antenna::schedule::AntennaRun;
use hoopsim::solver::run::{Overrides, Prepared};
use hoopsim::truss::dynamics::TrussState;

fn run_truss(
    text: &str,
    until: f64,
    dt_scale: f64,
    mut each: impl FnMut(&AntennaRun, &hoopsim::antenna::AntennaModel),
) -> AntennaRun {
    let base = Prepared::from_text(text, &Overrides::default()).unwrap();
    let ov = Overrides {
        dt: Some(base.dt * dt_scale),
        ..Overrides::default()
    };
    let prep = Prepared::from_text(text, &ov).unwrap();
    let a = prep.antenna.as_ref().unwrap();
    let mut net = prep.cpu_backend().unwrap();
    let mut run = AntennaRun::new(
        TrussState::synchronous(a.truss.geom.n, a.theta0),
        prep.dt * a.substeps as f64,
    );
    // A slightly asynchronous start so the closure and the coupling between cells work.
    for k in 0..a.truss.geom.n {
        run.state.theta_dot[k] = 0.02 * (k as f64 * 0.7).sin();
    }
    while run.time() < until {
        run.macro_step(a, net.as_mut(), a.substeps as u64).unwrap();
        each(&run, a);
    }
    run
}

/// Undamped: springs always active, no motor, stopped before any cell locks. Symplectic
/// Euler keeps the energy error bounded and first order in H (the kinetic energy uses the
/// mid-step rates): stated bound 2% of the spring work at the default step, and halving
/// the step must shrink the error at least 1.6x (first order), which separates
/// discretisation error from an energy leak. (The closure is integrated linearly
/// implicitly, which damps the closure mode numerically by O(H); that too is first order
/// and inside the bound: measured 1.5% of the work, ratio 1.87 on halving H.)
#[test]
fn undamped_springs_conserve_energy() {
    let (w1, e1) = undamped_error(1.0);
    let (w2, e2) = undamped_error(0.5);
    eprintln!(
        "undamped truss: spring work {w1:.3} J, max |E - E0| {e1:.3e} J; at H/2 {e2:.3e} J (ratio {:.2}, work {w2:.3} J)",
        e1 / e2
    );
    assert!(e1 < 2e-2 * w1, "energy error {e1} J against {w1} J of work");
    assert!(
        e1 / e2 >= 1.6,
        "error does not shrink with the step: {e1} vs {e2}"
    );
}

fn undamped_error(dt_scale: f64) -> (f64, f64) {
    let text = truss_alone(&[
        ("spring_damping = 1.0", "spring_damping = 0.0"),
        ("joint_damping = 15.0", "joint_damping = 0.0"),
        ("closure_damping = 200.0", "closure_damping = 0.0"),
        ("spring_end = 1.15", "spring_end = 3.0"),
        (
            "stall_after = 0.2",
            "stall_after = 1.0e9\nmotor_start_time = 1.0e9",
        ),
    ]);
    let (truss, drive) = models(&text);
    let spring_energy = |th: &[f64]| {
        th.iter()
            .map(|t| drive.spring_stiffness * (drive.spring_free_angle - t).powi(2))
            .sum::<f64>()
    };
    let mut worst: f64 = 0.0;
    let mut e0 = None;
    let mut max_theta: f64 = 0.0;
    let run = run_truss(&text, 1.2, dt_scale, |r, a| {
        let (ke, closure, lock) = r.stored_energy(a);
        let e = ke + closure + lock + spring_energy(&r.state.theta);
        let e0v = *e0.get_or_insert(e);
        worst = worst.max((e - e0v).abs());
        max_theta = max_theta.max(r.state.theta.iter().cloned().fold(0.0, f64::max));
    });
    let work = run.energy.work_springs;
    assert!(
        max_theta < truss.lock_angle,
        "no cell may reach the lock in this test"
    );
    assert!(work > 1.0);
    (work, worst)
}

/// Damped (springs, hinges, closure damping, the motor and the locks all active): stored
/// + dissipated - work stays under 1% of the work done over a full deployment.
#[test]
fn damped_deployment_balances_energy() {
    let mut residual_max: f64 = 0.0;
    let mut e0 = None;
    let run = run_truss(&truss_alone(&[]), 8.0, 1.0, |r, a| {
        let (ke, closure, lock) = r.stored_energy(a);
        let stored = ke + closure + lock;
        let e0v = *e0.get_or_insert(stored);
        let res = stored - e0v - r.energy.work_springs - r.energy.work_cable + r.energy.dissipated;
        residual_max = residual_max.max(res.abs());
    });
    let work = run.energy.work_springs + run.energy.work_cable;
    eprintln!(
        "damped truss: work {work:.3} J, dissipated {:.3} J, max residual {residual_max:.3e} J",
        run.energy.dissipated
    );
    assert!(run.all_locked(), "full deployment expected in 8 s");
    assert!(residual_max < 1e-2 * work);
}
