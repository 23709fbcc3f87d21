//! Partial clamps (`dofs` component lists): a cantilever clamped in position and in the
//! transverse gradient components y', z', its axial component x' free, on the explicit
//! CPU backend, the implicit integrator and the static solve.

use super::common::*;
use hoopsim::net::model::stretch_for_tension;
use hoopsim::solver::static_solve::{StaticOptions, solve_static};

const FULL: &str = "dofs = \"position+gradient\"";
const PARTIAL: &str = "dofs = [\"x\", \"y\", \"z\", \"y'\", \"z'\"]";

/// The shipped cantilever with its clamp's `dofs` replaced.
fn cantilever(dofs: &str) -> String {
    let text = scenario_text("cantilever.toml");
    assert!(text.contains(FULL));
    text.replace(FULL, dofs)
}

/// The cantilever pulled along its axis by `p` N at the tip instead of the transverse load.
fn axial(dofs: &str, p: f64) -> String {
    cantilever(dofs).replace(
        "force = [0.0, 0.0, -0.01]",
        &format!("force = [{p:e}, 0.0, 0.0]"),
    )
}

/// The clamp's gradient slot and the tip node.
fn root_gradient_and_tip(prep: &hoopsim::solver::run::Prepared) -> (usize, usize) {
    let c = &prep.model.cables[0];
    (
        c.gradient_slots[0] as usize,
        probe_node(prep, "tip") as usize,
    )
}

/// Under a transverse tip load the partial clamp gives the full clamp's deflection: the
/// free axial gradient component can only take up the axial strain at the root, which is
/// N / EA with N <= P = 0.01 N and EA = 1e4 N, a relative change of order 1e-6 at most
/// (measured 1e-10: N ~ P theta is far smaller). Both within 1% of P l^3 / (3 EI) (the
/// discretisation error of 8 cubic elements, as in closed_forms.rs). Static solves: the
/// dynamic paths are checked below.
#[test]
fn partial_clamp_deflects_as_the_full_clamp() {
    let opts = StaticOptions::default();
    let tip = |dofs: &str| {
        let prep = prepare(&cantilever(dofs));
        let node = probe_node(&prep, "tip") as usize;
        let sol = solve_static(&prep.model, &opts).expect("static solve");
        -sol.q[node][2]
    };
    let (full, partial) = (tip(FULL), tip(PARTIAL));
    let exact = 0.01 / 3.0;
    eprintln!(
        "cantilever tip: full clamp {full:.10e} m, partial {partial:.10e} m, closed form {exact:.6e} m"
    );
    assert!(rel(partial, full) < 1e-6, "{partial} vs {full}");
    assert!(rel(partial, exact) < 1e-2);
}

/// The free component really moves, the held ones do not: pulled by P = 100 N along its
/// axis (strain 1e-2), the partially clamped cantilever stretches uniformly, which cubic
/// Hermite elements represent exactly: the root's axial gradient x' becomes the stretch
/// s(P) of the group's strain measure and the tip moves to L s, both to round-off and
/// settling (1e-9 relative; the axial mode, damped at zeta = 0.02, decays by e^-17 over
/// the run, leaving ~1e-10 m). The held y', z' and the position stay at their start
/// values exactly (bitwise 0 and the origin). With the full clamp, x' stays 1 at the root
/// and the root element cannot stretch uniformly: its tip falls short of L s by far more
/// than the tolerance (measured below), so the check can fail. Explicit CPU backend,
/// implicit integrator (h = 2e-3 s) and the static solve.
#[test]
fn free_axial_component_moves_and_held_ones_stay() {
    let p = 100.0;
    let prep = prepare(&axial(PARTIAL, p));
    let g = &prep.model.groups[0];
    let s = stretch_for_tension(p, g.ea, g.strain);
    let (root_g, tip) = root_gradient_and_tip(&prep);
    let implicit_text = axial(PARTIAL, p).replace(
        "[simulation]",
        "[simulation]\nintegrator = \"implicit\"\nimplicit = { dt = 2e-3 }",
    );
    let implicit = prepare(&implicit_text);
    for (what, prep) in [("explicit", &prep), ("implicit", &implicit)] {
        let mut b = prep.cpu_backend().expect("backend");
        b.advance(prep.steps).expect("stable run");
        let (gx, _) = b.slot(root_g);
        let (x, _) = b.slot(tip);
        let (root, _) = b.slot(0);
        eprintln!(
            "{what}: root gradient {gx:?} (stretch {s:.12}), tip x {:.12} m (L s = {s:.12} m)",
            x[0]
        );
        assert!(rel(gx[0], s) < 1e-9, "{what}: x' = {} vs {s}", gx[0]);
        assert!(rel(x[0], s) < 1e-9, "{what}: tip {} vs {s}", x[0]);
        assert_eq!((gx[1], gx[2]), (0.0, 0.0), "{what}: held y', z' moved");
        assert_eq!(root, [0.0; 3], "{what}: held position moved");
    }
    let sol = solve_static(&prep.model, &StaticOptions::default()).expect("static");
    eprintln!(
        "static: root x' {:.12}, tip {:.12} m, {} iterations, residual {:.2e}",
        sol.q[root_g][0], sol.q[tip][0], sol.iterations, sol.residual
    );
    assert!(rel(sol.q[root_g][0], s) < 1e-9 && rel(sol.q[tip][0], s) < 1e-9);
    assert_eq!((sol.q[root_g][1], sol.q[root_g][2]), (0.0, 0.0));

    let full = prepare(&axial(FULL, p));
    let sol = solve_static(&full.model, &StaticOptions::default()).expect("static");
    let short = s - sol.q[tip][0];
    eprintln!(
        "full clamp: root x' {}, tip {:.12} m, short of L s by {short:.3e} m",
        sol.q[root_g][0], sol.q[tip][0]
    );
    assert_eq!(sol.q[root_g][0], 1.0);
    assert!(
        short > 1e-6,
        "the full clamp should hold the root strain at zero"
    );
}
