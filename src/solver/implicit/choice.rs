//! `simulation.integrator`: which integrator runs, and for `auto` the cost estimate of
//! each that decides it (printed by `check`).
//!
//! Explicit cost: element-steps at its stable step times the measured cost of one
//! element-step. Implicit cost per step: Newton iterations x (a residual: one element
//! evaluation per element, a solve on the envelope) + factorizations x (the tangent on
//! dual numbers per element, an envelope factorization, n b^2). The constants were
//! measured on this project's 2-core machine with the pendulum benchmark
//! (tools/implicit-bench.sh, README "Implicit integrator"); the iteration and
//! refactorization rates are the ones that benchmark reports. They are constants, not a
//! timing taken at run time, so the same scenario always picks the same integrator.

use super::profile::ProfileMatrix;
use super::system::System;
use crate::net::model::NetModel;
use crate::scenario::{Integrator, Scenario, ScenarioError};

/// Wall time of one explicit element-step, f64, one thread [s].
pub const EXPLICIT_ELEMENT_STEP: f64 = 85e-9;
/// Wall time of one scalar element force evaluation in the Newton residual [s].
pub const IMPLICIT_ELEMENT_RESIDUAL: f64 = 300e-9;
/// Wall time of one element Jacobian on 12-direction dual numbers [s].
pub const IMPLICIT_ELEMENT_TANGENT: f64 = 4e-6;
/// Wall time per multiply-add of the envelope factorization and solve [s].
pub const ENVELOPE_FLOP: f64 = 1e-9;
/// Wall time of one sparse (faer) numeric LU per DOF on a net [s] (jiang2020, 11 172 DOFs).
pub const SPARSE_FACTOR_PER_DOF: f64 = 5e-6;
/// Wall time of one sparse solve per DOF [s] (jiang2020).
pub const SPARSE_SOLVE_PER_DOF: f64 = 2e-7;
/// Newton iterations per step assumed (pendulum benchmark: 2 to 3).
pub const ITERATIONS_PER_STEP: f64 = 3.0;
/// Factorizations per step assumed with tangent reuse (pendulum benchmark).
pub const FACTORIZATIONS_PER_STEP: f64 = 0.05;

/// What `integrator` resolved to, with the estimates behind it.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Explicit or Implicit (never Auto).
    pub chosen: Integrator,
    /// The implicit step [s].
    pub implicit_dt: f64,
    /// Estimated wall time of the explicit run [s] (None when its step is refused).
    pub explicit_cost: Option<f64>,
    /// Estimated wall time of the implicit run [s].
    pub implicit_cost: f64,
    /// The explicit step the estimate assumed [s].
    pub explicit_dt: f64,
}

/// Estimated wall time of `duration` simulated seconds on the implicit integrator at
/// step `h` for `model`.
pub fn implicit_cost(model: &NetModel, h: f64, duration: f64, reuse: bool) -> f64 {
    let sys = System::new(model);
    let m = ProfileMatrix::new(sys.n_dofs(), sys.pattern(), sys.symmetric);
    let n = m.n().max(1) as f64;
    let band = m.envelope_len() as f64 / n;
    let elements = model.elements.len() as f64;
    let (factor, solve) = if band <= super::matrix::PROFILE_MAX_BAND as f64 {
        (
            if sys.symmetric { 0.5 } else { 1.0 } * n * band * band * ENVELOPE_FLOP,
            2.0 * n * band * ENVELOPE_FLOP,
        )
    } else {
        (n * SPARSE_FACTOR_PER_DOF, n * SPARSE_SOLVE_PER_DOF)
    };
    let factor = factor + elements * IMPLICIT_ELEMENT_TANGENT;
    let iteration = elements * IMPLICIT_ELEMENT_RESIDUAL + solve;
    let per_step_factorizations = if reuse {
        FACTORIZATIONS_PER_STEP
    } else {
        ITERATIONS_PER_STEP
    };
    let steps = (duration / h).ceil();
    steps * (ITERATIONS_PER_STEP * iteration + per_step_factorizations * factor)
}

/// Estimated wall time of the explicit run at step `dt` [s].
pub fn explicit_cost(model: &NetModel, dt: f64, duration: f64) -> f64 {
    model.elements.len() as f64 * (duration / dt).ceil() * EXPLICIT_ELEMENT_STEP
}

/// Resolves `simulation.integrator` for a scenario whose explicit step would be
/// `explicit_dt` (None when refused: above the bound without force_dt). `dt_given` is
/// the step the user set (`simulation.dt` / `--dt`), which an implicit run takes;
/// `truss_bound` caps the implicit step of an antenna (the macro step's own bound per
/// substep).
pub fn plan(
    s: &Scenario,
    model: &NetModel,
    explicit_dt: Option<f64>,
    dt_given: Option<(f64, &'static str)>,
    truss_bound: f64,
    force: bool,
) -> Result<Plan, ScenarioError> {
    let sim = &s.simulation;
    let (h, key) = match (sim.integrator, dt_given) {
        (Integrator::Implicit, Some((dt, key))) => (dt, key),
        _ => (sim.implicit.dt, "simulation.implicit.dt"),
    };
    let implicit_dt = if h > truss_bound && !force {
        if sim.integrator == Integrator::Implicit {
            return Err(ScenarioError::new(
                key,
                format!(
                    "value {h:.6e} s exceeds the truss macro step's bound per substep {truss_bound:.6e} s (the implicit net does not lift it); lower it, or force it with simulation.force_dt = true / --force-dt"
                ),
            ));
        }
        sim.dt_safety * truss_bound
    } else {
        h
    };
    let duration = sim.duration;
    let explicit_cost = explicit_dt.map(|dt| explicit_cost(model, dt, duration));
    let estimate = sim.integrator != Integrator::Explicit;
    let implicit_cost = if estimate {
        implicit_cost(model, implicit_dt, duration, sim.implicit.reuse_tangent)
    } else {
        f64::NAN
    };
    let chosen = match sim.integrator {
        Integrator::Auto => match explicit_cost {
            Some(e) if e <= implicit_cost => Integrator::Explicit,
            _ => Integrator::Implicit,
        },
        other => other,
    };
    if chosen == Integrator::Implicit && sim.precision != crate::scenario::Precision::F64 {
        return Err(ScenarioError::new(
            "simulation.precision",
            "value \"f32\"; the implicit integrator runs in f64 only: set precision = \"f64\" or integrator = \"explicit\"",
        ));
    }
    Ok(Plan {
        chosen,
        implicit_dt,
        explicit_cost,
        implicit_cost,
        explicit_dt: explicit_dt.unwrap_or(f64::NAN),
    })
}

impl Plan {
    /// The lines `check` prints.
    pub fn report(&self, requested: Integrator) -> String {
        let name = |i: Integrator| match i {
            Integrator::Explicit => "explicit",
            Integrator::Implicit => "implicit",
            Integrator::Auto => "auto",
        };
        let mut s = format!(
            "integrator          {} (requested {})\n",
            name(self.chosen),
            name(requested)
        );
        if requested != Integrator::Explicit {
            let exp = match self.explicit_cost {
                Some(c) => format!("dt {:.3e} s, est. {c:.3e} s wall", self.explicit_dt),
                None => "step refused (above the stable bound)".into(),
            };
            s.push_str(&format!("  explicit estimate {exp}\n"));
            s.push_str(&format!(
                "  implicit estimate h {:.3e} s, est. {:.3e} s wall ({ITERATIONS_PER_STEP} Newton iterations and {FACTORIZATIONS_PER_STEP} factorizations per step assumed)\n",
                self.implicit_dt, self.implicit_cost
            ));
        }
        s
    }
}

/// The implicit backend for `model` with the scenario's `[simulation.implicit]` controls
/// (an error naming the key when the mass matrix is not positive definite).
pub fn backend(
    model: &NetModel,
    h: f64,
    s: &Scenario,
) -> Result<super::ImplicitBackend, crate::scenario::ScenarioError> {
    let i = &s.simulation.implicit;
    super::ImplicitBackend::new(
        model,
        h,
        super::ImplicitOptions {
            rho_inf: i.rho_inf,
            newton: super::NewtonOptions {
                tol: i.newton_tol,
                max_iter: i.newton_max_iter,
                reuse_tangent: i.reuse_tangent,
            },
        },
    )
    .map_err(|e| e.describe(model, s))
}
