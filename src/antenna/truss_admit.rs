//! The truss's scale check (issue 13, "extreme finite values"): a `[truss]` whose every
//! value is finite and in range can still give a mass matrix that overflows (a horizontal
//! rod of 1e160 m: entries L2^2 m ~ 1e320) or rounds to a singular one (masses 1e300 apart),
//! which the run's step could not factor. Refused before anything runs, naming the most
//! extreme of the values that set the matrix.

use crate::net::admit::num;
use crate::scenario::ScenarioError;
use crate::scenario::antenna::TrussSpec;
use crate::truss::dynamics::TrussModel;

/// Angles at which the mass matrix is factored: the range the run covers (theta0 to the
/// lock angle, as `truss_stable_step` samples it) and a margin past the lock (the stops
/// let the cells overshoot).
fn sample_angles(t: &TrussSpec) -> Vec<f64> {
    let span = t.lock_angle - t.theta0;
    (0..=8)
        .map(|i| t.theta0 + span * i as f64 / 8.0)
        .chain([t.lock_angle + 0.5 * (std::f64::consts::PI - t.lock_angle)])
        .collect()
}

/// Refuses a truss whose masses or mass matrix are not finite, or whose mass matrix is not
/// numerically positive definite over the deployment (Cholesky, as the run's step uses).
pub fn check_truss_scale(truss: &TrussModel, t: &TrussSpec) -> Result<(), ScenarioError> {
    let inputs = [
        ("truss.horizontal_length", t.horizontal_length),
        ("truss.vertical_length", t.vertical_length),
        ("truss.rod_density", t.rod_density),
        ("truss.rod_diameter", t.rod_diameter),
        ("truss.joint_mass", t.joint_mass),
    ];
    // The responsible key: the value farthest from 1 in ratio (zero joint mass is normal).
    let (key, value) = inputs
        .iter()
        .filter(|(_, v)| *v > 0.0)
        .max_by(|a, b| a.1.ln().abs().total_cmp(&b.1.ln().abs()))
        .copied()
        .unwrap_or(inputs[0]);
    let refuse = |why: String| {
        ScenarioError::new(
            key,
            format!(
                "value {}; {why}: the truss's scale is out of range (lengths {} and {} m, rod density {} kg/m^3, rod diameter {} m, joint mass {} kg)",
                num(value),
                num(t.horizontal_length),
                num(t.vertical_length),
                num(t.rod_density),
                num(t.rod_diameter),
                num(t.joint_mass)
            ),
        )
    };
    if !(truss.total_mass.is_finite() && truss.total_mass > 0.0)
        || truss.mass.iter().any(|m| !(m.is_finite() && *m > 0.0))
    {
        return Err(refuse(format!(
            "the truss mass is {} kg",
            num(truss.total_mass)
        )));
    }
    for th in sample_angles(t) {
        let c = truss.geom.configure(&vec![th; t.cells]);
        let m = truss.mass_matrix(&c);
        if let Some(bad) = m.iter().find(|x| !x.is_finite()) {
            return Err(refuse(format!(
                "the truss mass matrix has an entry {} at theta = {} rad",
                num(*bad),
                num(th)
            )));
        }
        if m.cholesky().is_none() {
            return Err(refuse(format!(
                "the truss mass matrix is not numerically positive definite at theta = {} rad",
                num(th)
            )));
        }
    }
    Ok(())
}
