//! `simulation.integrator`: which integrator runs, and for `auto` the cost estimate of
//! each that decides it (printed by `check`).
//!
//! Explicit cost: element-steps at its stable step times the measured cost of one
//! element-step. Implicit cost per step: Newton iterations x (a residual: one element
//! evaluation per element, a solve) + factorizations x (the tangent on dual numbers per
//! element, a factorization). They are constants, not a timing taken at run time, so the
//! same scenario always picks the same integrator.
//!
//! How they were measured: `cargo run --release --example implicit_costs -- SCENARIO`
//! (examples/implicit_costs.rs) times each part by itself in process CPU time, on this
//! project's 2-core machine (load 17 from seven other engineers' builds: CPU time, not
//! wall, is the figure), on the pendulum of tools/implicit-bench.sh at 64 and 1024
//! elements (bending, envelope matrix) and on jiang2020 at subdivision 2 and 6 and
//! jiang2020_kevlar (axial cords, sparse matrix of 1380 and 11 172 DOFs). Measured per
//! element: explicit step 77 / 82 ns (pendulum 64 / 1024), 54 / 61 / 51 ns (nets);
//! residual 225 / 218 ns (pendulum), 108 / 106 / 104 ns (nets); tangent 4.2 / 5.0 us
//! (pendulum), 3.4 / 4.5 us (nets). Envelope: factor 1.0e-9 s per n b^2 (pendulum 1024,
//! b = 8.5), solve 1.6-1.7e-9 s per n b. Sparse (faer LU): factor 3.5 / 3.3 us per DOF at
//! 1380 / 11 172 DOFs; solve 0.090 / 0.179 us per DOF, which grows as n^(1/3) (fill of a
//! two-dimensional net), hence the n^(4/3) law below. The iteration rate is the mean
//! of the coarse jiang2020 deployments (2.06 per step at h = 1e-4 s, 2.65 at 2e-4 s; the
//! pendulum benchmark: 2 to 3); the factorization rate is the pendulum's (0.05 per
//! step; the antenna's is 3e-4: the swinging pendulum refreshes its tangent most).

use super::profile::ProfileMatrix;
use super::system::System;
use crate::net::model::NetModel;
use crate::scenario::{ImplicitScheme, Integrator, Scenario, ScenarioError};

/// CPU time of one explicit element-step, f64, one thread, without / with bending [s].
pub const EXPLICIT_ELEMENT_STEP: [f64; 2] = [55e-9, 80e-9];
/// CPU time of one element force evaluation in the Newton residual, without / with
/// bending [s].
pub const IMPLICIT_ELEMENT_RESIDUAL: [f64; 2] = [105e-9, 220e-9];
/// CPU time of one element Jacobian on 12-direction dual numbers [s].
pub const IMPLICIT_ELEMENT_TANGENT: f64 = 4.5e-6;
/// CPU time per multiply-add of the envelope factorization [s].
pub const ENVELOPE_FLOP: f64 = 1.0e-9;
/// CPU time per multiply-add of the envelope solve [s].
pub const ENVELOPE_SOLVE_FLOP: f64 = 0.8e-9;
/// CPU time of one sparse (faer) numeric LU per DOF on a net [s].
pub const SPARSE_FACTOR_PER_DOF: f64 = 3.4e-6;
/// CPU time of one sparse solve: this times n^(4/3) [s] (0.090 us per DOF at 1380 DOFs,
/// 0.179 at 11 172).
pub const SPARSE_SOLVE_COEFF: f64 = 8.1e-9;
/// Newton iterations per step assumed (coarse jiang2020: 2.06 and 2.65).
pub const ITERATIONS_PER_STEP: f64 = 2.5;
/// Factorizations per step assumed with tangent reuse (pendulum benchmark).
pub const FACTORIZATIONS_PER_STEP: f64 = 0.05;

/// The elements' mean of a per-kind cost `[without, with]` bending.
fn per_element(model: &NetModel, cost: [f64; 2]) -> f64 {
    model
        .elements
        .iter()
        .map(|e| cost[model.groups[e.group as usize].bending as usize])
        .sum()
}

/// What `integrator` resolved to, with the estimates behind it.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// Explicit or Implicit (never Auto).
    pub chosen: Integrator,
    /// The implicit step [s].
    pub implicit_dt: f64,
    /// Estimated CPU time of the explicit run [s] (None when its step is refused).
    pub explicit_cost: Option<f64>,
    /// Estimated CPU time of the implicit run [s].
    pub implicit_cost: f64,
    /// The explicit step the estimate assumed [s].
    pub explicit_dt: f64,
    /// The net has tension-only elements and the implicit step exceeds the explicit one:
    /// `auto` then keeps the explicit integrator whatever the estimates say (see
    /// [`plan`]).
    pub tension_only_above: bool,
}

/// Estimated CPU time of `duration` simulated seconds on the implicit integrator at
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
            2.0 * n * band * ENVELOPE_SOLVE_FLOP,
        )
    } else {
        (
            n * SPARSE_FACTOR_PER_DOF,
            n.powf(4.0 / 3.0) * SPARSE_SOLVE_COEFF,
        )
    };
    let factor = factor + elements * IMPLICIT_ELEMENT_TANGENT;
    let iteration = per_element(model, IMPLICIT_ELEMENT_RESIDUAL) + solve;
    let per_step_factorizations = if reuse {
        FACTORIZATIONS_PER_STEP
    } else {
        ITERATIONS_PER_STEP
    };
    let steps = (duration / h).ceil();
    steps * (ITERATIONS_PER_STEP * iteration + per_step_factorizations * factor)
}

/// Estimated CPU time of the explicit run at step `dt` [s].
pub fn explicit_cost(model: &NetModel, dt: f64, duration: f64) -> f64 {
    per_element(model, EXPLICIT_ELEMENT_STEP) * (duration / dt).ceil()
}

/// Resolves `simulation.integrator` for a scenario whose explicit step would be
/// `explicit_dt` (None when refused: above the bound without force_dt). `dt_given` is
/// the step the user set (`simulation.dt` / `--dt`), which an implicit run takes;
/// `truss_bound` caps the implicit step of an antenna (the macro step's own bound per
/// substep).
///
/// `auto` never takes the implicit integrator for a net with tension-only elements at a
/// step above the explicit one, however the costs compare. On generalized-alpha the
/// solution gains energy there. The energy-momentum scheme
/// (`simulation.implicit.scheme = "energy_momentum"`) stays stable, but its Newton
/// solves stagnate at the kink and split steps, far beyond the estimate's 2.5 iterations
/// per step: measured on the Kevlar antenna from one fold (examples/implicit_antenna_speed),
/// 6.0x slower than explicit at subdivision 2 and 13x slower at subdivision 8 with h =
/// 277 explicit steps (7.4x and 30x before Newton's watchdog step and constant-velocity
/// predictor), where the estimate had it cheaper; so the estimate is not trusted there
/// either. Measured on scenarios/jiang2020_kevlar.toml (Kevlar cords, explicit step
/// 2.44e-5 s): at h = 2e-4 s the largest net velocity of the fold grew from 0.11 m/s
/// (0.2 ms) to 1.1 (1.2 ms), 16 (3 ms) and 1e4 m/s (10 ms) and the fold diverged at
/// 8.6 ms (rho_inf 0: the same growth by 30 ms), while at h = 2e-5 s it stayed at the
/// fold's own 0.5 m/s. Below the explicit step the implicit costs more per simulated
/// second than the explicit (an implicit step is ~60-90 explicit element-steps per
/// element), so auto never picks it for such nets; and there too it is no reliable
/// alternative: the full jiang2020 at h = 0.8 x its explicit bound gained 1.5e4 J and
/// jammed (README "Implicit integrator"), only the coarse one agrees with the explicit
/// run. An explicit `integrator = "implicit"` is still run as asked.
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
    let tension_only_above = explicit_dt.is_some_and(|dt| {
        implicit_dt > dt
            && model
                .elements
                .iter()
                .any(|e| model.groups[e.group as usize].tension_only)
    });
    let chosen = match sim.integrator {
        Integrator::Auto => match explicit_cost {
            Some(_) if tension_only_above => Integrator::Explicit,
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
        tension_only_above,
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
                Some(c) => format!("dt {:.3e} s, est. {c:.3e} s CPU", self.explicit_dt),
                None => "step refused (above the stable bound)".into(),
            };
            s.push_str(&format!("  explicit estimate {exp}\n"));
            s.push_str(&format!(
                "  implicit estimate h {:.3e} s, est. {:.3e} s CPU ({ITERATIONS_PER_STEP} Newton iterations and {FACTORIZATIONS_PER_STEP} factorizations per step assumed)\n",
                self.implicit_dt, self.implicit_cost
            ));
            if self.tension_only_above {
                s.push_str(&format!(
                    "  implicit not taken by auto: tension-only cords at h {:.3e} s above the explicit step {:.3e} s, where generalized-alpha gains energy and the energy-momentum scheme's Newton needs far more iterations than estimated (README \"Energy-momentum scheme\")\n",
                    self.implicit_dt, self.explicit_dt
                ));
            }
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
            scheme: match i.scheme {
                ImplicitScheme::EnergyMomentum => super::GeneralizedAlpha::energy_momentum(),
                ImplicitScheme::GeneralizedAlpha => super::GeneralizedAlpha::new(i.rho_inf()),
            },
            newton: super::NewtonOptions {
                tol: i.newton_tol,
                max_iter: i.newton_max_iter,
                reuse_tangent: i.reuse_tangent,
            },
        },
    )
    .map_err(|e| e.describe(model, s))
}
