//! Group-wise selective mass scaling, the explicit-step lever of `simulation.mass_scaling_dt`.
//!
//! Explicit codes let the user buy a larger step with added mass where the step is set
//! (LS-DYNA's DT2MS, which reports the added mass): here the added mass is given per
//! cable group. For a target step T, the factor f on a group's rhoA is the least that puts
//! the whole stable-step bound (net::stable_dt::stable_step) at or above T with that group
//! setting it. The bound takes omega^2 = w + P and gamma = g + a + D: w, g the stiffest
//! element's omega^2 and Kelvin-Voigt rate (docs/model.md 4), a = `simulation.mass_damping`
//! (C = a M, rate a whatever the mass), P, D the penalty springs' k (M^-1)_ii and
//! d (M^-1)_ii. Scaling a group's rhoA by f turns its (w, g) into (w/f, g/f); a stays; and
//! since a heavier M has a smaller M^-1 (Loewner order, so smaller diagonal entries), P and
//! D of the unscaled model bound those of the scaled one. Symplectic Euler is stable for
//! (w/f + P) T^2 + 2 (g/f + a + D) T - 4 <= 0; times f > 0:
//!   f >= (w T^2 + 2 g T) / (4 - P T^2 - 2 (a + D) T),
//! and the factor is that quotient where it exceeds 1 (exact when P, D do not move: tested
//! against the bound recomputed on the scaled model). Where the denominator is <= 0, the
//! springs and mass damping alone bound the step at or below T and no mass on the cables
//! can reach it: the scenario is refused naming `simulation.mass_scaling_dt` (exit 2).
//! Every group is checked, so the groups left unscaled also meet T with P, a and D in.
//!
//! What it costs: the scaled groups are heavier (inertia and, under gravity, weight: the
//! added mass is real mass, as in LS-DYNA), so their waves are slower by sqrt(f). The
//! penalty anchors and pins are not softened: their stiffness stays as given.

use super::mass::MassSolver;
use super::model::NetModel;
use super::stable_dt::{element_frequency, symplectic_euler_bound, unit_element_eigenvalues};
use crate::scenario::ScenarioError;

/// What was added to one group.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupScaling {
    /// Group name.
    pub group: String,
    /// Factor on rhoA (>= 1).
    pub factor: f64,
    /// Group mass before scaling [kg].
    pub mass: f64,
    /// Mass added [kg].
    pub added: f64,
    /// The group's own element bound before scaling [s].
    pub dt_before: f64,
}

/// Per group: (omega^2, gamma) of its stiffest element at the slot values `q` (the
/// stable step's own per-element bound, [`element_frequency`]).
pub fn group_element_bounds(model: &NetModel, q: &[[f64; 3]], margin: f64) -> Vec<(f64, f64)> {
    let lam = unit_element_eigenvalues(model.mass_kind);
    let mut out = vec![(0.0f64, 0.0f64); model.groups.len()];
    for e in &model.elements {
        let w = element_frequency(model, e, q, margin, lam);
        let slot = &mut out[e.group as usize];
        if w.0 > slot.0 {
            *slot = w;
        }
    }
    out
}

/// The penalty springs' and mass damping's share of the bound, from the unscaled model
/// (net::stable_dt::penalty_bounds, `simulation.mass_damping`).
#[derive(Clone, Debug)]
pub struct FixedTerms {
    /// Bound on the springs' k (M^-1)_ii [1/s^2].
    pub penalty: f64,
    /// Bound on the springs' d (M^-1)_ii [1/s].
    pub penalty_damping: f64,
    /// Mass-damping rate a [1/s].
    pub mass_damping: f64,
    /// What sets the penalty term (for the refusal).
    pub limited_by: String,
}

/// The least factor on a group's rhoA that puts the stable bound at `target` with the
/// group's stiffest element at (w, g) and the fixed terms `ft` (module doc); `None` when
/// the fixed terms alone bound the step at or below the target.
pub fn scaling_factor(w: f64, g: f64, ft: &FixedTerms, target: f64) -> Option<f64> {
    let t = target;
    let denom = 4.0 - ft.penalty * t * t - 2.0 * (ft.mass_damping + ft.penalty_damping) * t;
    (denom > 0.0).then(|| (w * t * t + 2.0 * g * t) / denom)
}

/// Scales every group that would keep the stable bound below `target` [s] and returns
/// what was added to each (scaled groups only). Refuses (naming
/// `simulation.mass_scaling_dt`) a target the springs and mass damping alone forbid.
pub fn apply(
    model: &mut NetModel,
    target: f64,
    margin: f64,
    ft: &FixedTerms,
) -> Result<Vec<GroupScaling>, ScenarioError> {
    let bounds = group_element_bounds(model, &model.q0, margin);
    let mut mass = vec![0.0f64; model.groups.len()];
    for e in &model.elements {
        mass[e.group as usize] += model.groups[e.group as usize].rho_a * e.l0;
    }
    let mut out = Vec::new();
    for (gi, &(w2, gamma)) in bounds.iter().enumerate() {
        if w2 <= 0.0 {
            continue; // a group without elements
        }
        let Some(factor) = scaling_factor(w2, gamma, ft, target) else {
            let fixed = symplectic_euler_bound(ft.penalty, ft.mass_damping + ft.penalty_damping);
            return Err(ScenarioError::new(
                "simulation.mass_scaling_dt",
                format!(
                    "value {target:e} s; the {} and mass damping alone bound the step at \
                     {fixed:e} s (k c = {:e} 1/s^2, d c + mass_damping = {:e} 1/s), which no \
                     mass on the cables can lift: must be < {fixed:e} s",
                    ft.limited_by,
                    ft.penalty,
                    ft.mass_damping + ft.penalty_damping
                ),
            ));
        };
        if factor <= 1.0 {
            continue;
        }
        let before = symplectic_euler_bound(w2, gamma);
        let g = &mut model.groups[gi];
        g.rho_a *= factor;
        out.push(GroupScaling {
            group: g.name.clone(),
            factor,
            mass: mass[gi],
            added: (factor - 1.0) * mass[gi],
            dt_before: before,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solver::prepare::Prepared;

    /// Hand-computed case: w = 4e6 1/s^2, g = 100 1/s, P = 1e5 1/s^2, a = 0.5 1/s,
    /// D = 10 1/s, T = 1e-3 s: f = (4 + 0.2) / (4 - 0.1 - 0.021) = 4.2 / 3.879, and the
    /// symplectic-Euler bound at (w/f + P, g/f + a + D) is T (a root of a quadratic with
    /// O(1) coefficients: 1e-12 relative is rounding).
    #[test]
    fn factor_closed_form_puts_the_bound_at_the_target() {
        let ft = FixedTerms {
            penalty: 1e5,
            penalty_damping: 10.0,
            mass_damping: 0.5,
            limited_by: "anchor".into(),
        };
        let f = scaling_factor(4e6, 100.0, &ft, 1e-3).unwrap();
        assert!((f - 4.2 / 3.879).abs() < 1e-14, "{f}");
        let h = symplectic_euler_bound(4e6 / f + 1e5, 100.0 / f + 10.5);
        assert!((h / 1e-3 - 1.0).abs() < 1e-12, "{h:e}");
        // 4 - P T^2 - 2 (a + D) T <= 0: no factor reaches the target.
        assert!(scaling_factor(4e6, 100.0, &ft, 1e-2).is_none());
    }

    fn jiang(extra_sim: &str, bending: bool) -> String {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/jiang2020.toml"),
        )
        .unwrap();
        let text = text.replacen("[simulation]\n", &format!("[simulation]\n{extra_sim}"), 1);
        if bending {
            text.replace(
                "tension_only = true\n",
                "tension_only = true\nbending = true\n",
            )
        } else {
            text
        }
    }

    /// The class of the defect: with anchors (penalty springs) and mass damping on, bending
    /// on and off, the scaled model's own stable bound (recomputed by stable_step on the
    /// scaled mass matrix) reaches the target up to rounding (1e-9 relative: the bound is
    /// a quadratic root recomputed from rescaled sums, ~1e-15 each), the mass added per
    /// group equals the rhoA change summed over its elements, and a target that the
    /// anchors and mass damping alone forbid is refused naming the key.
    #[test]
    fn scaled_bound_reaches_the_target_with_anchors_and_mass_damping() {
        for bending in [false, true] {
            let base = jiang("mass_damping = 0.5\n", bending);
            let p0 = Prepared::from_text(&base, &Default::default()).unwrap();
            assert!(!p0.model.anchors.is_empty());
            let m0 = MassSolver::<f64>::new(&p0.model, p0.model.mass_kind, &p0.model.fixed_mask())
                .unwrap();
            let (pen, pen_d, _) = super::super::stable_dt::penalty_bounds(&p0.model, &m0);
            assert!(pen > 0.0);
            let fixed = symplectic_euler_bound(pen, pen_d + 0.5);
            let d0 = p0.stable.dt_max;
            let targets: Vec<f64> = [1.2, 1.5, 2.5]
                .iter()
                .map(|s| s * d0)
                .filter(|&t| t < 0.95 * fixed)
                .collect();
            assert!(!targets.is_empty(), "d0 {d0:e}, fixed {fixed:e}");
            for t in targets {
                let text = jiang(
                    &format!("mass_damping = 0.5\nmass_scaling_dt = {t:e}\n"),
                    bending,
                );
                let p = Prepared::from_text(&text, &Default::default()).unwrap();
                assert!(!p.mass_scaling.is_empty());
                assert!(
                    p.stable.dt_max >= t * (1.0 - 1e-9),
                    "bending {bending}: bound {:e} < target {t:e} ({})",
                    p.stable.dt_max,
                    p.stable.limited_by
                );
                for a in &p.mass_scaling {
                    let gi = p
                        .model
                        .groups
                        .iter()
                        .position(|g| g.name == a.group)
                        .unwrap();
                    let dr = p.model.groups[gi].rho_a - p0.model.groups[gi].rho_a;
                    let added: f64 = p
                        .model
                        .elements
                        .iter()
                        .filter(|e| e.group as usize == gi)
                        .map(|e| dr * e.l0)
                        .sum();
                    assert!(a.factor > 1.0);
                    assert!((a.added - added).abs() <= 1e-9 * added, "{}", a.group);
                }
            }
            let text = jiang(
                &format!("mass_damping = 0.5\nmass_scaling_dt = {:e}\n", 1.01 * fixed),
                bending,
            );
            let Err(err) = Prepared::from_text(&text, &Default::default()) else {
                panic!("a target above the springs' bound {fixed:e} s was accepted");
            };
            assert!(
                err.to_string().contains("simulation.mass_scaling_dt"),
                "{err}"
            );
        }
    }
}
