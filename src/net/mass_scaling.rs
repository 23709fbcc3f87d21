//! Group-wise selective mass scaling, the explicit-step lever of `simulation.mass_scaling_dt`.
//!
//! Explicit codes let the user buy a larger step with added mass where the step is set
//! (LS-DYNA's DT2MS, which reports the added mass): here the added mass is given per
//! cable group. For a target step T, every group whose own element bound (docs/model.md 4:
//! omega^2 = lambda_a k_a / (rhoA L0^2) (+ bending), damping rate gamma = beta omega^2) lies
//! below T has its rhoA multiplied by the least factor f that lifts the bound to T. Both
//! omega^2 and gamma scale as 1/f, and the symplectic-Euler bound
//! h = (-gamma + sqrt(gamma^2 + 4 omega^2)) / omega^2 becomes
//! h(f) = (-gamma + sqrt(gamma^2 + 4 f omega^2)) / omega^2, so h(f) = T at
//! f = T^2 omega^2 / 4 + T gamma / 2 (exact; tested against the bound recomputed).
//!
//! What it costs: the scaled groups are heavier (inertia and, under gravity, weight: the
//! added mass is real mass, as in LS-DYNA), so their waves are slower by sqrt(f). The
//! penalty anchors and pins are not scaled: where they set the step, the bound after
//! scaling says so.

use super::model::NetModel;
use super::stable_dt::{element_frequency, symplectic_euler_bound, unit_element_eigenvalues};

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

/// Scales the groups whose element bound lies below `target` [s] and returns what was
/// added to each group (scaled groups only).
pub fn apply(model: &mut NetModel, target: f64, margin: f64) -> Vec<GroupScaling> {
    let bounds = group_element_bounds(model, &model.q0, margin);
    let mut mass = vec![0.0f64; model.groups.len()];
    for e in &model.elements {
        mass[e.group as usize] += model.groups[e.group as usize].rho_a * e.l0;
    }
    let mut out = Vec::new();
    for (gi, &(w2, gamma)) in bounds.iter().enumerate() {
        let before = symplectic_euler_bound(w2, gamma);
        if before >= target {
            continue;
        }
        let factor = target * target * w2 / 4.0 + target * gamma / 2.0;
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
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// After scaling, each scaled group's own bound equals the target (the closed-form
    /// factor inverts the bound exactly up to rounding, 1e-12 relative), unscaled groups
    /// are untouched, and the added mass is (f - 1) times the group mass.
    #[test]
    fn scaled_groups_reach_the_target_exactly() {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/jiang2020.toml"),
        )
        .unwrap();
        let p = crate::solver::prepare::Prepared::from_text(&text, &Default::default()).unwrap();
        let mut model = p.model.clone();
        let before = group_element_bounds(&model, &model.q0, 0.0);
        let dts: Vec<f64> = before
            .iter()
            .map(|&(w, g)| symplectic_euler_bound(w, g))
            .collect();
        let (lo, hi) = dts
            .iter()
            .fold((f64::INFINITY, 0.0f64), |a, &d| (a.0.min(d), a.1.max(d)));
        assert!(
            hi > 1.1 * lo,
            "the groups' bounds must differ for the test: {dts:?}"
        );
        let target = (lo * hi).sqrt();
        let added = apply(&mut model, target, 0.0);
        assert!(!added.is_empty() && added.len() < model.groups.len());
        let after = group_element_bounds(&model, &model.q0, 0.0);
        for (gi, g) in model.groups.iter().enumerate() {
            let dt = symplectic_euler_bound(after[gi].0, after[gi].1);
            match added.iter().find(|a| a.group == g.name) {
                Some(a) => {
                    assert!(
                        (dt / target - 1.0).abs() < 1e-12,
                        "{}: {dt:e} vs {target:e}",
                        g.name
                    );
                    assert!(a.factor > 1.0);
                    assert!((a.added - (a.factor - 1.0) * a.mass).abs() <= 1e-12 * a.added);
                    assert!(
                        (p.model.groups[gi].rho_a * a.factor - g.rho_a).abs() <= 1e-15 * g.rho_a
                    );
                }
                None => {
                    assert_eq!(g.rho_a, p.model.groups[gi].rho_a);
                    assert!(dts[gi] >= target);
                }
            }
        }
    }
}
