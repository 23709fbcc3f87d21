//! The generated antenna net as built for a run: counts, anchoring, and the form-found
//! deployed state being an exact equilibrium.

use super::common::*;
use hoopsim::net::assembly::internal_forces;
use hoopsim::net::generator::expected_counts;
use hoopsim::solver::run::{Overrides, Prepared};

/// With form-finding, the deployed design state is an equilibrium: the internal force at
/// every free node (all but the anchored corners) vanishes. The force-density solve is a
/// Cholesky solve of an M-matrix (backward stable), so the residual is rounding, ~1e-14 of
/// the tensions; the bound is 1e-9 of the largest tension. Without form-finding the same
/// check fails (the generated paraboloids are not an equilibrium), which the second half
/// asserts so the first half cannot pass vacuously.
#[test]
fn form_found_net_is_in_equilibrium() {
    for (form_finding, expect_equilibrium) in [(true, true), (false, false)] {
        let text = scenario_text("jiang2020.toml").replace(
            "anchor_stiffness = 1.0e4",
            &format!("anchor_stiffness = 1.0e4\nform_finding = {form_finding}"),
        );
        let prep = Prepared::from_text(&text, &Overrides::default()).unwrap();
        let m = &prep.model;
        let counts = expected_counts(12, 6, 1);
        assert_eq!(m.elements.len(), counts.total_elements);
        assert_eq!(
            m.anchors.len(),
            24,
            "12 upper and 12 lower corners anchored"
        );
        let anchored: Vec<u32> = m.anchors.iter().map(|a| a.slot).collect();
        let (f, _) = internal_forces(m, &m.q0, &vec![[0.0; 3]; m.n_slots]);
        // Largest design tension of the scenario (the boundary cables, 3 N).
        let tmax = 3.0;
        let worst = (0..m.n_nodes as u32)
            .filter(|s| !anchored.contains(s))
            .map(|s| f[s as usize].iter().fold(0.0f64, |a, x| a.max(x.abs())))
            .fold(0.0f64, f64::max);
        eprintln!("form_finding = {form_finding}: worst free-node force {worst:.3e} N");
        if expect_equilibrium {
            assert!(worst < 1e-9 * tmax);
        } else {
            assert!(worst > 1e-3, "the raw design should not be an equilibrium");
        }
    }
}

/// An offset reflector (net.offset = 0.3 m, standoffs up to 0.25 m): the form-found design
/// state is still an exact equilibrium (same bound and argument as above), every front
/// corner sits its standoff below its upper joint in the built model, and the antenna
/// deploys from the fold to all cells locked, with the standoff anchors moving with the
/// verticals (their reactions mapped through the joints' Jacobians).
#[test]
fn offset_reflector_form_finds_and_deploys() {
    use hoopsim::solver::run::execute;
    use std::sync::atomic::AtomicBool;
    let text = scenario_text("jiang2020.toml").replace(
        "anchor_stiffness = 1.0e4",
        "anchor_stiffness = 1.0e4\noffset = 0.3",
    );
    let prep = Prepared::from_text(&text, &Overrides::default()).unwrap();
    let m = &prep.model;
    let a = prep.antenna.as_ref().unwrap();
    let anchored: Vec<u32> = m.anchors.iter().map(|a| a.slot).collect();
    let (f, _) = internal_forces(m, &m.q0, &vec![[0.0; 3]; m.n_slots]);
    let worst = (0..m.n_nodes as u32)
        .filter(|s| !anchored.contains(s))
        .map(|s| f[s as usize].iter().fold(0.0f64, |a, x| a.max(x.abs())))
        .fold(0.0f64, f64::max);
    eprintln!("offset net: worst free-node force {worst:.3e} N");
    assert!(worst < 1e-9 * 3.0);
    let max_drop = a.anchor_drops.iter().cloned().fold(0.0f64, f64::max);
    let r = a.truss.geom.l2 / (2.0 * (std::f64::consts::PI / 12.0).sin());
    assert!(
        max_drop > 0.2 && max_drop <= 0.3 * r / 2.32 + 1e-12,
        "{max_drop}"
    );
    let deployed = a.truss.geom.configure(&[a.truss.lock_angle; 12]);
    for (anchor, (joint, drop)) in m
        .anchors
        .iter()
        .zip(a.anchor_joints.iter().zip(&a.anchor_drops))
    {
        let p = m.q0[anchor.slot as usize];
        let u = match *joint {
            hoopsim::net::generator::Joint::Upper(j) => deployed.upper[j],
            hoopsim::net::generator::Joint::Lower(j) => deployed.lower[j],
        };
        assert!((p[0] - u[0]).abs() < 1e-9 && (p[1] - u[1]).abs() < 1e-9);
        assert!(
            (p[2] - (u[2] - drop)).abs() < 1e-9,
            "anchor {} not {drop} below its joint",
            anchor.slot
        );
    }
    let mut backend = prep.cpu_backend().unwrap();
    let s = execute(
        &prep,
        backend.as_mut(),
        None,
        &AtomicBool::new(false),
        false,
    )
    .unwrap();
    eprintln!("offset antenna lock times {:.3?}", s.lock_times);
    assert!(s.lock_times.iter().all(|t| t.is_some()), "every cell locks");
}
