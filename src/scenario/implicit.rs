//! `simulation.integrator` and `[simulation.implicit]`: which net integrator runs and the
//! implicit one's controls (README "Implicit integrator").

use super::validate::ScenarioError;
use serde::Deserialize;

/// Which net integrator runs.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Symplectic Euler at the stable step (the reference; CPU or GPU).
    #[default]
    Explicit,
    /// Generalized-alpha with Newton (CPU, f64).
    Implicit,
    /// The cheaper of the two by the cost estimate `check` prints.
    Auto,
}

/// The implicit integrator's time scheme (`simulation.implicit.scheme`).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ImplicitScheme {
    /// Generalized-alpha (Chung & Hulbert), numerical damping set by `rho_inf`.
    #[default]
    GeneralizedAlpha,
    /// Energy-momentum: the midpoint form with the elements' discrete-gradient force
    /// (exact energy balance of the axial cords at any step; for stiff tension-only nets).
    EnergyMomentum,
}

/// `[simulation.implicit]`
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ImplicitSpec {
    /// Step of the implicit integrator [s] (`simulation.dt`, when given, takes precedence
    /// for an implicit run).
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Time scheme.
    #[serde(default)]
    pub scheme: ImplicitScheme,
    /// Spectral radius at infinity of generalized-alpha, in [0, 1] (0.8 when not given;
    /// refused with the energy-momentum scheme, which has no such parameter).
    #[serde(default)]
    pub rho_inf: Option<f64>,
    /// Newton tolerance on the largest correction of q, relative to max(1 m, |q|).
    #[serde(default = "default_tol")]
    pub newton_tol: f64,
    /// Newton iterations before a step is declared failed.
    #[serde(default = "default_max_iter")]
    pub newton_max_iter: u32,
    /// Keep the factored tangent across iterations and steps while Newton contracts.
    #[serde(default = "default_reuse")]
    pub reuse_tangent: bool,
}

fn default_dt() -> f64 {
    1e-4
}
/// Generalized-alpha's spectral radius at infinity when `rho_inf` is not given.
pub const DEFAULT_RHO_INF: f64 = 0.8;
fn default_tol() -> f64 {
    1e-10
}
fn default_max_iter() -> u32 {
    25
}
fn default_reuse() -> bool {
    true
}

impl Default for ImplicitSpec {
    fn default() -> Self {
        ImplicitSpec {
            dt: default_dt(),
            scheme: ImplicitScheme::default(),
            rho_inf: None,
            newton_tol: default_tol(),
            newton_max_iter: default_max_iter(),
            reuse_tangent: default_reuse(),
        }
    }
}

impl ImplicitSpec {
    /// Generalized-alpha's spectral radius at infinity (given or the default).
    pub fn rho_inf(&self) -> f64 {
        self.rho_inf.unwrap_or(DEFAULT_RHO_INF)
    }

    /// Every value error, each naming its key.
    pub fn check(&self) -> Vec<ScenarioError> {
        let mut e = Vec::new();
        let k = |n: &str| format!("simulation.implicit.{n}");
        if !(self.dt.is_finite() && self.dt > 0.0) {
            e.push(ScenarioError::new(
                k("dt"),
                format!("value {}; must be a finite number > 0 s", self.dt),
            ));
        }
        match (self.scheme, self.rho_inf) {
            (ImplicitScheme::GeneralizedAlpha, Some(r)) if !(0.0..=1.0).contains(&r) => {
                e.push(ScenarioError::new(
                    k("rho_inf"),
                    format!("value {r}; must lie in [0, 1]"),
                ))
            }
            (ImplicitScheme::EnergyMomentum, Some(r)) => e.push(ScenarioError::new(
                k("rho_inf"),
                format!(
                    "value {r}; the energy-momentum scheme has no numerical damping parameter: remove rho_inf or set scheme = \"generalized_alpha\""
                ),
            )),
            _ => {}
        }
        if !(self.newton_tol.is_finite() && self.newton_tol > 0.0 && self.newton_tol < 1.0) {
            e.push(ScenarioError::new(
                k("newton_tol"),
                format!("value {}; must lie in (0, 1)", self.newton_tol),
            ));
        }
        if !(1..=1000).contains(&self.newton_max_iter) {
            e.push(ScenarioError::new(
                k("newton_max_iter"),
                format!("value {}; must be 1 to 1000", self.newton_max_iter),
            ));
        }
        e
    }
}
