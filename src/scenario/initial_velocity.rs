//! `[[initial_velocity]]`: the velocity of a node or of a whole cable at t = 0, a constant
//! or a linear field v(x) = velocity + velocity_gradient (x - origin).
//!
//! A linear field is exactly representable by the cubic Hermite interpolation, so it is
//! applied slot by slot: a position slot at x gets v(x), a gradient slot r_x gets the
//! field's material derivative W r_x (W = velocity_gradient). A skew W is a rigid rotation
//! (omega x (x - origin)), which is how a free-flight benchmark is launched.

use super::validate::ScenarioError;
use serde::Deserialize;

/// One `[[initial_velocity]]` entry.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialVelocitySpec {
    /// Node whose position slot (and the gradient slots of every cable at it) it sets.
    pub node: Option<String>,
    /// Cable whose every node and gradient slot it sets.
    pub cable: Option<String>,
    /// Constant part v0 [m/s].
    #[serde(default)]
    pub velocity: [f64; 3],
    /// W [1/s], rows: W[i][j] = d v_i / d x_j.
    #[serde(default)]
    pub velocity_gradient: [[f64; 3]; 3],
    /// Point where the field equals `velocity` [m].
    #[serde(default)]
    pub origin: [f64; 3],
}

impl InitialVelocitySpec {
    /// The field at position x.
    pub fn at_position(&self, x: [f64; 3]) -> [f64; 3] {
        let d = [0, 1, 2].map(|j| x[j] - self.origin[j]);
        [0, 1, 2].map(|i| {
            self.velocity[i]
                + (0..3)
                    .map(|j| self.velocity_gradient[i][j] * d[j])
                    .sum::<f64>()
        })
    }

    /// The rate of a gradient slot r_x under the field: W r_x.
    pub fn at_gradient(&self, g: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|i| {
            (0..3)
                .map(|j| self.velocity_gradient[i][j] * g[j])
                .sum::<f64>()
        })
    }
}

/// Value checks: exactly one target, every number finite, and no antenna (an antenna
/// starts at rest from its fold).
pub fn validate_initial_velocities(
    specs: &[InitialVelocitySpec],
    is_antenna: bool,
    errors: &mut Vec<ScenarioError>,
) {
    for (i, v) in specs.iter().enumerate() {
        let k = format!("initial_velocity[{i}]");
        if is_antenna {
            errors.push(ScenarioError::new(
                k.clone(),
                "initial velocities apply to plain cable structures; an antenna ([truss]) starts at rest from its fold",
            ));
        }
        match (&v.node, &v.cable) {
            (Some(_), None) | (None, Some(_)) => {}
            (Some(_), Some(_)) => errors.push(ScenarioError::new(
                format!("{k}.cable"),
                "give `node` or `cable`, not both",
            )),
            (None, None) => errors.push(ScenarioError::new(
                format!("{k}.node"),
                "missing; give `node = \"name\"` (one node) or `cable = \"name\"` (the whole cable)",
            )),
        }
        let mut vector = |key: String, x: [f64; 3]| {
            for (c, y) in x.iter().enumerate() {
                if !y.is_finite() {
                    errors.push(ScenarioError::new(
                        format!("{key}[{c}]"),
                        format!("value {y} is not a finite number"),
                    ));
                }
            }
        };
        vector(format!("{k}.velocity"), v.velocity);
        vector(format!("{k}.origin"), v.origin);
        for (r, row) in v.velocity_gradient.iter().enumerate() {
            vector(format!("{k}.velocity_gradient[{r}]"), *row);
        }
    }
}
