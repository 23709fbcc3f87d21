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
