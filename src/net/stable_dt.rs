//! The stable time-step bound of the explicit scheme (docs/model.md section 4).
//!
//! Element eigenvalue theorem: the largest eigenvalue of the assembled M^-1 K is at most
//! the largest element eigenvalue. For one element,
//! lambda <= lambda_a k_a / (rhoA L0^2) plus lambda_b EI / (rhoA L0^4),
//! with lambda_a, lambda_b the largest generalized eigenvalues
//! of the unit Hermite element's axial and bending stiffness against its mass (consistent
//! or lumped), and k_a the axial tangent stiffness at the current strain plus a margin
//! (Green strain: EA (1 + 3 eps); engineering strain: EA). Penalty springs add
//! k (M_ff^-1)_ii. Damping shrinks the bound: for symplectic Euler on
//! x'' + gamma x' + omega^2 x = 0 the step must satisfy
//! omega^2 h^2 + 2 gamma h - 4 < 0.

use super::element::{GAUSS_W, GAUSS_XI, StrainMeasure, gauss_point_strains};
use super::mass::MassSolver;
use super::model::{NetModel, PinMode};
use crate::scenario::MassKind;
use nalgebra::{Matrix4, SymmetricEigen};

/// Shape-function derivatives of the unit element (L0 = 1).
fn unit_derivatives(xi: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let s = super::element::shape_functions(xi, 1.0);
    let d1 = [
        6.0 * xi * xi - 6.0 * xi,
        1.0 - 4.0 * xi + 3.0 * xi * xi,
        6.0 * xi - 6.0 * xi * xi,
        3.0 * xi * xi - 2.0 * xi,
    ];
    let d2 = [
        12.0 * xi - 6.0,
        6.0 * xi - 4.0,
        6.0 - 12.0 * xi,
        6.0 * xi - 2.0,
    ];
    (s, d1, d2)
}

/// Largest generalized eigenvalue of (K, M) for symmetric K and SPD M.
fn max_generalized_eigenvalue(k: Matrix4<f64>, m: Matrix4<f64>) -> f64 {
    let l = m.cholesky().expect("element mass is SPD").l();
    let linv = l.try_inverse().expect("invertible");
    let a = linv * k * linv.transpose();
    let a = (a + a.transpose()) * 0.5;
    SymmetricEigen::new(a).eigenvalues.max()
}

/// (lambda_axial, lambda_bending) of the unit element for a mass option.
pub fn unit_element_eigenvalues(kind: MassKind) -> (f64, f64) {
    let mut m = Matrix4::zeros();
    let mut ka = Matrix4::zeros();
    let mut kb = Matrix4::zeros();
    for (&xi, &w) in GAUSS_XI.iter().zip(GAUSS_W.iter()) {
        let (s, d1, d2) = unit_derivatives(xi);
        for i in 0..4 {
            for j in 0..4 {
                m[(i, j)] += w * s[i] * s[j];
                ka[(i, j)] += w * d1[i] * d1[j];
                kb[(i, j)] += w * d2[i] * d2[j];
            }
        }
    }
    if kind == MassKind::Lumped {
        m = Matrix4::from_diagonal(&nalgebra::Vector4::new(0.5, 1.0 / 78.0, 0.5, 1.0 / 78.0));
    }
    (
        max_generalized_eigenvalue(ka, m),
        max_generalized_eigenvalue(kb, m),
    )
}

/// The element eigenvalue bound of one element at the slot values `q`: (omega^2, gamma),
/// the squared highest angular frequency and the Kelvin-Voigt damping rate at it.
/// `lam` is [`unit_element_eigenvalues`] of the model's mass option; `strain_margin` is
/// added to the element's largest Gauss-point strain (Green strain stiffens as
/// EA (1 + 3 eps)). The one formula the stable step and mass scaling both use.
pub fn element_frequency(
    model: &NetModel,
    e: &super::model::Element,
    q: &[[f64; 3]],
    strain_margin: f64,
    lam: (f64, f64),
) -> (f64, f64) {
    let (lam_a, lam_b) = lam;
    let g = &model.groups[e.group as usize];
    let ex = [0, 1, 2, 3].map(|k| q[e.slots[k] as usize]);
    let strain = gauss_point_strains(&ex, e.l0, g.strain)
        .iter()
        .map(|s| s.0)
        .fold(0.0f64, f64::max)
        + strain_margin;
    let ka = match g.strain {
        StrainMeasure::Green => g.ea * (1.0 + 3.0 * strain),
        StrainMeasure::Engineering => g.ea,
    };
    let w_axial = lam_a * ka / (g.rho_a * e.l0 * e.l0);
    let w_bend = if g.bending {
        lam_b * g.ei / (g.rho_a * e.l0.powi(4))
    } else {
        0.0
    };
    (
        w_axial + w_bend,
        g.beta_axial * w_axial + g.beta_bending * w_bend,
    )
}

/// The symplectic-Euler step bound for (omega^2, gamma): the positive root of
/// omega^2 h^2 + 2 gamma h - 4 = 0; infinite without stiffness.
pub fn symplectic_euler_bound(omega2: f64, gamma: f64) -> f64 {
    if omega2 > 0.0 {
        (-gamma + (gamma * gamma + 4.0 * omega2).sqrt()) / omega2
    } else {
        f64::INFINITY
    }
}

/// The bound and what sets it.
#[derive(Clone, Debug)]
pub struct StableStep {
    /// Bound on the highest angular frequency [rad/s].
    pub omega_max: f64,
    /// Bound on the damping rate gamma at that frequency [1/s].
    pub gamma: f64,
    /// Largest stable step [s].
    pub dt_max: f64,
    /// What limits it (an element of a group, or a penalty pin).
    pub limited_by: String,
}

/// Upper bounds on the penalty springs' share of the stable-step bound for the mass matrix
/// `mass`: (max k (M^-1)_ii, max d (M^-1)_ii, what sets the first) over the penalty pins
/// and anchors. [`stable_step`] adds k c and d c of the stiffest spring; the damping maximum
/// is taken on its own here, so it bounds that spring's damping term too (mass scaling
/// needs bounds that hold whichever spring ends up stiffest once masses change).
pub fn penalty_bounds<T: super::real::Scalar>(
    model: &NetModel,
    mass: &MassSolver<T>,
) -> (f64, f64, String) {
    let mut out = (0.0f64, 0.0f64, String::new());
    let springs = model
        .pins
        .iter()
        .filter_map(|p| match p.mode {
            PinMode::Penalty { stiffness, damping } => {
                Some((p.slot, stiffness, damping, "penalty pin"))
            }
            _ => None,
        })
        .chain(
            model
                .anchors
                .iter()
                .map(|a| (a.slot, a.stiffness, a.damping, "anchor")),
        );
    for (slot, k, d, kind) in springs {
        let c = mass.inverse_diagonal(slot, model.n_slots);
        if k * c > out.0 {
            out.0 = k * c;
            out.2 = format!("{kind} on slot {slot}");
        }
        out.1 = out.1.max(d * c);
    }
    out
}

/// Computes the bound at the slot values `q` (usually the initial state).
pub fn stable_step<T: super::real::Scalar>(
    model: &NetModel,
    q: &[[f64; 3]],
    mass: &MassSolver<T>,
    strain_margin: f64,
) -> StableStep {
    let lam = unit_element_eigenvalues(model.mass_kind);
    let mut best = (0.0f64, 0.0f64, String::new());
    for (ei, e) in model.elements.iter().enumerate() {
        let (omega2, gamma) = element_frequency(model, e, q, strain_margin, lam);
        // A NaN frequency (overflowed section) wins, so the bound becomes NaN and is refused.
        if omega2 > best.0 || (omega2.is_nan() && !best.0.is_nan()) {
            let g = &model.groups[e.group as usize];
            best = (
                omega2,
                gamma,
                format!("element {ei} (group \"{}\")", g.name),
            );
        }
    }
    let mut omega2 = best.0;
    let mut gamma = best.1 + model.mass_damping;
    let mut limited_by = best.2;
    let mut pen = (0.0f64, 0.0f64, String::new());
    for p in &model.pins {
        if let PinMode::Penalty { stiffness, damping } = p.mode {
            let c = mass.inverse_diagonal(p.slot, model.n_slots);
            if stiffness * c > pen.0 {
                pen = (
                    stiffness * c,
                    damping * c,
                    format!("penalty pin on slot {}", p.slot),
                );
            }
        }
    }
    for an in &model.anchors {
        let c = mass.inverse_diagonal(an.slot, model.n_slots);
        if an.stiffness * c > pen.0 {
            pen = (
                an.stiffness * c,
                an.damping * c,
                format!("anchor on slot {}", an.slot),
            );
        }
    }
    if pen.0 > 0.0 {
        if pen.0 > omega2 {
            limited_by = pen.2;
        }
        omega2 += pen.0;
        gamma += pen.1;
    }
    let dt_max = if omega2.is_nan() || omega2 < 0.0 {
        f64::NAN // an overflowed stiffness: refused by the run's bound check
    } else {
        symplectic_euler_bound(omega2, gamma) // infinite for truly no stiffness
    };
    StableStep {
        omega_max: omega2.sqrt(),
        gamma,
        dt_max,
        limited_by,
    }
}
