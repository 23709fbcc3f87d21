//! The static solve: the net's equilibrium F(q) = 0 (elements, gravity, point loads,
//! penalty pins, anchors held at their start targets; fixed pins and held components at
//! their targets at `time`), by Newton's method with a backtracking line search.
//!
//! It reuses the implicit integrator's discrete system (solver::implicit::system: the
//! DOF numbering with fixed pins eliminated and partial clamps as identity rows, the
//! force F and its exact tangent K = -dF/dq from the element kernel on dual numbers) and
//! its envelope factorization (solver::implicit::profile); nothing is copied.
//!
//! - Newton: (K + mu M) dq = F(q), q <- q + lambda dq, with lambda halved while the
//!   merit |F|^2 does not fall by the Armijo fraction (c = 1e-4).
//! - mu = 0 normally. Where K is singular or indefinite (a slack tension-only cord, an
//!   unloaded free cable) or the line search fails, mu > 0 adds a multiple of the mass
//!   matrix: pseudo-transient continuation, each step an implicit pseudo-time step of the
//!   overdamped flow M q' = F / mu, taken as it is, with mu scaled by the residual's
//!   ratio (switched evolution relaxation) back to 0, where Newton takes over. The fixed
//!   point is the same, F(q) = 0, since the convergence test is on F itself. A slack
//!   start (the catenary's start parabola is shorter than the cable) needs it: there F is
//!   gravity alone and no line search along K^-1 F can reduce it.
//! - Tension-only: the force has a kink at zero strain; when a full step fails to reduce
//!   the merit the active set (taut / slack per element) is frozen at the current iterate,
//!   as the implicit integrator does, and released again once a step is accepted.
//! - Converged when |F_free|_inf <= tol * F_ref, F_ref the largest force any element or
//!   external load puts on a DOF (the residual is reported relative to it, and in N).

use super::implicit::profile::ProfileMatrix;
use super::implicit::system::{AnchorTargets, System};
use crate::net::model::{NetModel, PinMode};

/// Controls of the static solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaticOptions {
    /// Relative residual |F|_inf / F_ref at which the solve stops.
    pub tol: f64,
    /// Newton iterations at most.
    pub max_iter: u32,
    /// Time at which loads and pin targets are taken [s].
    pub time: f64,
}

impl Default for StaticOptions {
    fn default() -> Self {
        StaticOptions {
            tol: 1e-9,
            max_iter: 200,
            time: 0.0,
        }
    }
}

/// A converged static solve.
#[derive(Clone, Debug)]
pub struct StaticSolution {
    /// Slot values at equilibrium.
    pub q: Vec<[f64; 3]>,
    /// |F_free|_inf / F_ref at the solution.
    pub residual: f64,
    /// |F_free|_inf at the solution [N].
    pub residual_force: f64,
    /// F_ref [N].
    pub force_scale: f64,
    /// Newton iterations (force evaluations after the first).
    pub iterations: u32,
    /// Tangent factorizations.
    pub factorizations: u32,
    /// Iterations that needed the mass shift mu > 0.
    pub shifted: u32,
    /// Iterations with the tension-only active set frozen.
    pub frozen: u32,
    /// Stopped because the Newton correction fell to round-off of the coordinates
    /// (1e-13 of the largest) before the residual reached the tolerance.
    pub at_roundoff: bool,
    /// Mean section force per element at the solution [N].
    pub tensions: Vec<f64>,
}

/// Why a static solve stopped without an equilibrium.
#[derive(Debug, thiserror::Error)]
pub enum StaticError {
    /// An element's force or energy is not finite or beyond the divergence bound.
    #[error("static solve: {0}")]
    BadElement(String),
    /// No equilibrium within the iteration limit.
    #[error(
        "static solve did not converge in {iterations} iterations: residual {residual:.3e} of F_ref (tolerance {tol:.1e})"
    )]
    NotConverged {
        /// Iterations taken.
        iterations: u32,
        /// Last relative residual.
        residual: f64,
        /// Tolerance asked for.
        tol: f64,
    },
}

/// Residual of one iterate: |F|^2 and |F|_inf over the free, unheld DOFs, and F_ref.
struct Residual {
    norm2: f64,
    inf: f64,
    scale: f64,
}

/// The equilibrium of `model` from its initial state.
pub fn solve_static(model: &NetModel, opts: &StaticOptions) -> Result<StaticSolution, StaticError> {
    let mut sys = System::new(model);
    let mut matrix = ProfileMatrix::new(sys.n_dofs(), sys.pattern(), sys.symmetric);
    let n = model.n_slots;
    let t = opts.time;
    let anchors = AnchorTargets {
        targets: model
            .anchors
            .iter()
            .map(|a| (model.q0[a.slot as usize], [0.0; 3]))
            .collect(),
        t0: t,
    };
    let mut q = model.q0.clone();
    for p in model.pins.iter().filter(|p| p.mode == PinMode::Fixed) {
        q[p.slot as usize] = p.target(t).0;
    }
    for h in &model.held {
        q[h.slot as usize][h.comp] = h.target(t).0;
    }
    let v = vec![[0.0; 3]; n];
    let mut f = vec![[0.0; 3]; n];
    let mut rhs = vec![0.0; sys.n_dofs()];
    // The largest squared axial frequency of an element: the scale of the mass shift.
    let omega2 = model
        .elements
        .iter()
        .map(|e| {
            let g = &model.groups[e.group as usize];
            g.ea / (g.rho_a * e.l0 * e.l0)
        })
        .fold(0.0f64, f64::max);
    let (mu_min, mu_start, mu_max) = (1e-8 * omega2, 1e-2 * omega2, 1e4 * omega2);
    let mut mu = 0.0f64;
    let (mut factorizations, mut shifted, mut frozen) = (0u32, 0u32, 0u32);
    let mut res = residual(&mut sys, &q, &v, t, &anchors, &mut f, &mut rhs)?;
    let mut iterations = 0;
    let mut at_roundoff = false;
    let tension_only = model.groups.iter().any(|g| g.tension_only);
    let q_scale = q.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
    while res.inf > opts.tol * res.scale {
        if iterations == opts.max_iter {
            return Err(StaticError::NotConverged {
                iterations,
                residual: res.inf / res.scale,
                tol: opts.tol,
            });
        }
        iterations += 1;
        // rhs holds F of the current iterate; J = mu M + K.
        let q_base = q.clone();
        sys.assemble(&q, &v, mu, 1.0, 0.0, &mut matrix, None);
        factorizations += 1;
        shifted += (mu > 0.0) as u32;
        frozen += sys.frozen.is_some() as u32;
        let mut dq = rhs.clone();
        if matrix.factor().is_err() || {
            matrix.solve(&mut dq);
            dq.iter().any(|x| !x.is_finite())
        } {
            // Singular or indefinite: a pseudo-time step instead.
            mu = if mu == 0.0 { mu_start } else { mu * 10.0 }.min(mu_max);
            continue;
        }
        let order = sys.order.clone();
        let step = |q: &mut [[f64; 3]], lambda: f64| {
            for (k, &s) in order.iter().enumerate() {
                for c in 0..3 {
                    q[s as usize][c] = q_base[s as usize][c] + lambda * dq[3 * k + c];
                }
            }
        };
        if mu > 0.0 {
            // Pseudo-transient continuation: the step is taken as it is (an implicit
            // pseudo-time step of the overdamped flow M q' = F / mu), and mu follows the
            // residual (switched evolution relaxation) until Newton takes over again.
            step(&mut q, 1.0);
            match residual(&mut sys, &q, &v, t, &anchors, &mut f, &mut rhs) {
                Ok(r) => {
                    mu = (mu * (r.norm2 / res.norm2).sqrt()).min(mu_max);
                    if mu < mu_min {
                        mu = 0.0;
                    }
                    res = r;
                }
                Err(_) => {
                    q = q_base;
                    mu = (mu * 10.0).min(mu_max);
                    res = residual(&mut sys, &q, &v, t, &anchors, &mut f, &mut rhs)?;
                }
            }
            continue;
        }
        let largest = dq.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let mut lambda = 1.0;
        let accepted = loop {
            step(&mut q, lambda);
            match residual(&mut sys, &q, &v, t, &anchors, &mut f, &mut rhs) {
                Ok(r) if r.norm2 <= (1.0 - 2e-4 * lambda) * res.norm2 => break Some(r),
                _ if lambda > 1.0 / 1024.0 && largest > 1e-13 * q_scale => lambda *= 0.5,
                _ => break None,
            }
        };
        match accepted {
            Some(r) => {
                res = r;
                sys.frozen = None;
            }
            None => {
                q = q_base;
                if largest <= 1e-13 * q_scale {
                    // The correction is at round-off of the coordinates: nothing left
                    // to gain; the residual reached is reported as it is.
                    at_roundoff = true;
                    break;
                }
                if tension_only && sys.frozen.is_none() {
                    // The kink at zero strain: solve the smooth problem of the current
                    // active set from here.
                    sys.freeze_active_set();
                } else {
                    sys.frozen = None;
                    mu = mu_start;
                }
                res = residual(&mut sys, &q, &v, t, &anchors, &mut f, &mut rhs)?;
            }
        }
    }
    sys.frozen = None;
    let res = residual(&mut sys, &q, &v, t, &anchors, &mut f, &mut rhs)?;
    Ok(StaticSolution {
        residual: res.inf / res.scale,
        residual_force: res.inf,
        force_scale: res.scale,
        iterations,
        factorizations,
        shifted,
        frozen,
        at_roundoff,
        tensions: sys.out.iter().map(|o| o.tension).collect(),
        q,
    })
}

/// Evaluates F at q into `f` and the free, unheld DOFs of `rhs`, with its norms.
fn residual(
    sys: &mut System,
    q: &[[f64; 3]],
    v: &[[f64; 3]],
    t: f64,
    anchors: &AnchorTargets,
    f: &mut [[f64; 3]],
    rhs: &mut [f64],
) -> Result<Residual, StaticError> {
    sys.forces(q, v, t, anchors, f, None)
        .map_err(|(_, why)| StaticError::BadElement(why))?;
    let mut scale = sys
        .out
        .iter()
        .flat_map(|o| o.force.iter().flatten())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    for l in &sys.model.loads {
        if t >= l.start && t < l.end {
            scale = l.force.iter().fold(scale, |m, x| m.max(x.abs()));
        }
    }
    scale = sys
        .model
        .gravity_load
        .iter()
        .flatten()
        .fold(scale, |m, x| m.max(x.abs()));
    let (mut norm2, mut inf) = (0.0, 0.0f64);
    for (k, &s) in sys.order.iter().enumerate() {
        for c in 0..3 {
            let r = if sys.held_dof[3 * k + c] {
                0.0
            } else {
                f[s as usize][c]
            };
            rhs[3 * k + c] = r;
            norm2 += r * r;
            inf = inf.max(r.abs());
        }
    }
    if !norm2.is_finite() {
        return Err(StaticError::BadElement("non-finite residual".into()));
    }
    Ok(Residual {
        norm2,
        inf,
        scale: scale.max(f64::MIN_POSITIVE),
    })
}

/// The `hoopsim static` report: convergence, probes, tension range, largest move.
pub fn report_lines(model: &NetModel, sol: &StaticSolution, opts: &StaticOptions) -> Vec<String> {
    let mut lines = vec![
        format!(
            "{:<20}{:.3e} of F_ref = {:.3e} N ({:.3e} N; tolerance {:.1e}{})",
            "residual",
            sol.residual,
            sol.force_scale,
            sol.residual_force,
            opts.tol,
            if sol.at_roundoff {
                "; stopped at round-off: the Newton correction fell below 1e-13 of the coordinates"
            } else {
                ""
            }
        ),
        format!(
            "{:<20}{} Newton ({} factorizations, {} with mass shift, {} with the slack set frozen)",
            "iterations", sol.iterations, sol.factorizations, sol.shifted, sol.frozen
        ),
    ];
    let moved = model
        .q0
        .iter()
        .zip(&sol.q)
        .take(model.n_nodes)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>().sqrt())
        .fold(0.0f64, f64::max);
    lines.push(format!(
        "{:<20}{moved:.6e} m from the initial shape",
        "largest move"
    ));
    if !sol.tensions.is_empty() {
        let (lo, hi) = sol
            .tensions
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &t| {
                (l.min(t), h.max(t))
            });
        lines.push(format!("{:<20}{lo:.6e} .. {hi:.6e} N", "element tension"));
    }
    for p in &model.probes {
        let x = sol.q[p.node as usize];
        lines.push(format!(
            "{:<20}[{:.9e}, {:.9e}, {:.9e}] m",
            format!("probe {}", p.name),
            x[0],
            x[1],
            x[2]
        ));
    }
    lines
}
