//! The static solve beyond the closed forms (closed_forms.rs compares it with the settled
//! catenary and cantilever): the form-found antenna net is already an equilibrium, and a
//! solve that cannot reach the tolerance says so instead of returning a shape.

use super::common::*;
use hoopsim::solver::static_solve::{StaticError, StaticOptions, solve_static};

/// The form-finding check: jiang2020's deployed net after force-density form finding,
/// built as the ANCF model the run integrates (tension-only cords, no gravity), with its
/// anchored corners held where the force-density solve fixed them, is a static
/// equilibrium of that model: the static solve finds it at once (zero or one Newton
/// iterations) and moves no node by more than 1e-9 m (the force-density solve is exact
/// to ~1e-12 relative; its sparse Cholesky and the element kernel's round-off leave
/// ~1e-13 of the tension, far inside 1e-9). With the corners on their penalty anchors
/// (stiffness k_a) instead, the net pulls each corner off its joint by reaction / k_a: a
/// move > 0 and below (sum of all tensions) / k_a, a loose bound (a corner's reaction is
/// at most the sum of the tensions of the cords meeting there).
#[test]
fn form_found_antenna_net_is_a_static_equilibrium() {
    use hoopsim::net::model::{Motion, Pin, PinMode};
    let prep = prepare(&scenario_text("jiang2020.toml"));
    let n = prep.model.n_nodes;
    let mut held = prep.model.clone();
    for a in std::mem::take(&mut held.anchors) {
        held.pins.push(Pin {
            slot: a.slot,
            mode: PinMode::Fixed,
            origin: held.q0[a.slot as usize],
            motion: Motion::Still,
        });
    }
    let sol = solve_static(&held, &StaticOptions::default()).expect("static solve");
    let moved = max_diff(&sol.q[..n], &held.q0[..n]);
    eprintln!(
        "jiang2020 form-found net, corners held: {} iterations, residual {:.2e} of {:.3e} N, largest move {moved:.2e} m",
        sol.iterations, sol.residual, sol.force_scale
    );
    assert!(sol.iterations <= 1, "{} iterations", sol.iterations);
    assert!(moved < 1e-9, "moved {moved} m");

    let sol = solve_static(&prep.model, &StaticOptions::default()).expect("static solve");
    let moved = max_diff(&sol.q[..n], &prep.model.q0[..n]);
    let k_a = prep.model.anchors[0].stiffness;
    let total: f64 = sol.tensions.iter().sum();
    eprintln!(
        "jiang2020 on its anchors: {} iterations, largest move {moved:.3e} m (k_a {k_a:.3e} N/m)",
        sol.iterations
    );
    assert!(moved > 0.0 && moved < total / k_a);
}

/// A solve held to no iterations from a start that is not an equilibrium (the catenary's
/// start parabola) reports the residual and the tolerance instead of a shape.
#[test]
fn unconverged_static_solve_is_an_error() {
    let prep = prepare(&scenario_text("catenary.toml"));
    let opts = StaticOptions {
        max_iter: 0,
        ..StaticOptions::default()
    };
    match solve_static(&prep.model, &opts) {
        Err(e @ StaticError::NotConverged { .. }) => {
            let msg = e.to_string();
            assert!(
                msg.contains("did not converge") && msg.contains("1.0e-9"),
                "{msg}"
            );
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
}
