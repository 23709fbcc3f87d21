//! Chebyshev iteration for the consistent mass (shaders/chebyshev.wgsl): pipelines,
//! dispatch, CPU twin, and the host side: spectrum bounds and coefficients.
//!
//! architecture.md: M is constant and well conditioned once Jacobi-scaled (kappa ~ 29 for
//! a Hermite chain), so a fixed number of Jacobi-preconditioned Chebyshev iterations,
//! which need no dot products (no global reductions inside a substep), reaches a fixed
//! tolerance; each iteration is one mass matvec (the force gather's incidence list) and
//! one per-slot update. The bounds of the spectrum of D^-1 M_ff are computed once on the
//! host in f64: the largest by power iteration (widened 5%, capped by Gershgorin, since
//! Chebyshev diverges above it), the smallest by inverse iteration with the exact
//! skyline factor of the CPU backend.

use super::buffers::DynamicUniform;
use super::context::{GpuContext, GpuError};
use super::kernel::{Kernel, Spec, bindings};
use super::layout::*;
use crate::net::mass::{MassSolver, assemble};
use crate::net::model::NetModel;
use crate::scenario::MassKind;

/// Init stage: r = b - M x0, d = D^-1 r / theta.
pub const STAGE_INIT: u32 = 0;
/// Iteration stage.
pub const STAGE_ITERATE: u32 = 1;
/// Synchronised velocity for the kinetic energy (into r).
pub const STAGE_SYNC: u32 = 2;

bindings! {
    /// The buffers of the solve (group 0, in binding order).
    pub struct ChebyshevBuffers {
        /// Net parameters (1 / theta, dt / 2, alpha).
        params: Uniform<Params>,
        /// Slot data (Jacobi inverse in `inv_mass`).
        slots: Read<SlotInfo>,
        /// Right-hand side (forces with penalties and anchors).
        b: Read<f32>,
        /// The last matvec: M x0 (init) or M d (iteration).
        mx: Read<f32>,
        /// Rates (for the synchronised velocity).
        v: Read<f32>,
        /// The solution (accelerations), warm-started from the last substep.
        x: ReadWrite<f32>,
        /// Residual.
        r: ReadWrite<f32>,
        /// Direction.
        d: ReadWrite<f32>,
    }
}

/// The iteration records (group 2).
pub type IterUniform = DynamicUniform<IterRec>;

/// The Chebyshev pipelines (one per stage, the `STAGE` override), a thread per slot.
pub type ChebyshevKernel = Kernel<ChebyshevBuffers<'static>>;

impl ChebyshevKernel {
    /// Compiles the three stages.
    pub fn new(ctx: &GpuContext, iter: &IterUniform) -> Result<ChebyshevKernel, GpuError> {
        Kernel::compile(
            ctx,
            Spec {
                name: "chebyshev",
                // Group 1 (the step records) is not used: the layout leaves it empty.
                groups: &[None, Some(&iter.layout)],
                variants: Some(("STAGE", &[STAGE_INIT, STAGE_ITERATE, STAGE_SYNC])),
                per_workgroup: WG,
            },
        )
    }
}

/// CPU twin of one stage.
#[allow(clippy::too_many_arguments)]
pub fn cpu_twin(
    params: &Params,
    slots: &[SlotInfo],
    b: &[f32],
    mx: &[f32],
    v: &[f32],
    x: &mut [f32],
    r: &mut [f32],
    d: &mut [f32],
    it: &IterRec,
    stage: u32,
) {
    for (s, info) in slots.iter().enumerate().take(params.n_slots as usize) {
        let dinv = info.inv_mass;
        for c in 0..3 {
            let i = 3 * s + c;
            match stage {
                STAGE_INIT => {
                    let res = b[i] - mx[i];
                    r[i] = res;
                    d[i] = (res * dinv) * params.inv_theta;
                }
                STAGE_ITERATE => {
                    x[i] += d[i];
                    let res = r[i] - mx[i];
                    r[i] = res;
                    d[i] = it.c1 * d[i] + it.c2 * (res * dinv);
                }
                _ => {
                    r[i] = if dinv != 0.0 {
                        v[i] + params.half_dt * (x[i] - params.alpha * v[i])
                    } else {
                        v[i]
                    };
                }
            }
        }
    }
}

/// The host side of the solve: spectrum bounds of D^-1 M_ff and the iteration plan.
#[derive(Clone, Debug)]
pub struct ChebyshevPlan {
    /// Lower spectrum bound used.
    pub lambda_min: f64,
    /// Upper spectrum bound used.
    pub lambda_max: f64,
    /// Iterations per solve.
    pub iterations: u32,
    /// The guaranteed reduction of the error (Chebyshev bound) after `iterations`.
    pub reduction: f64,
    /// Per-iteration coefficients.
    pub records: Vec<IterRec>,
    /// theta = (lambda_max + lambda_min) / 2.
    pub theta: f64,
}

/// Relative error the solve is planned to (from a zero start; warm starts do better).
pub const SOLVE_TOLERANCE: f64 = 1e-6;

/// Bounds and coefficients for `model`'s free slots; `diag` is M's diagonal.
/// Fails (naming the slot) when M_ff is not positive definite.
pub fn plan(
    model: &NetModel,
    diag: &[f64],
    fixed: &[bool],
) -> Result<ChebyshevPlan, crate::net::mass::MassNotPositive> {
    let n = model.n_slots;
    let m = assemble(model, MassKind::Consistent);
    // Symmetric CSR-free product over the assembled lower triangle, free rows only.
    let matvec = |x: &[f64], y: &mut [f64]| {
        y.iter_mut().for_each(|v| *v = 0.0);
        for (&(i, j), &v) in &m {
            let (i, j) = (i as usize, j as usize);
            if fixed[i] || fixed[j] {
                continue;
            }
            y[i] += v * x[j];
            if i != j {
                y[j] += v * x[i];
            }
        }
    };
    let free: Vec<usize> = (0..n).filter(|&s| !fixed[s]).collect();
    // Gershgorin bound of D^-1 M_ff (rows of |M| over the diagonal).
    let mut row_abs = vec![0.0f64; n];
    for (&(i, j), &v) in &m {
        let (i, j) = (i as usize, j as usize);
        if fixed[i] || fixed[j] {
            continue;
        }
        row_abs[i] += v.abs();
        if i != j {
            row_abs[j] += v.abs();
        }
    }
    let gersh = free
        .iter()
        .map(|&s| row_abs[s] / diag[s])
        .fold(0.0, f64::max);
    // Power iteration for lambda_max (D-weighted), from a deterministic start.
    let mut x: Vec<f64> = (0..n)
        .map(|s| {
            if fixed[s] {
                0.0
            } else {
                1.0 + ((s * 7919) % 13) as f64 * 0.01
            }
        })
        .collect();
    let mut y = vec![0.0; n];
    let mut lmax = 1.0;
    for _ in 0..300 {
        matvec(&x, &mut y);
        let (mut num, mut den) = (0.0, 0.0);
        for &s in &free {
            let z = y[s] / diag[s];
            num += z * z * diag[s];
            den += x[s] * x[s] * diag[s];
            y[s] = z;
        }
        lmax = (num / den).sqrt();
        let norm = num.sqrt();
        for &s in &free {
            x[s] = y[s] / norm;
        }
    }
    let lambda_max = (1.05 * lmax).min(gersh.max(lmax));
    // Inverse iteration for lambda_min: the largest eigenvalue of M_ff^-1 D.
    let solver = MassSolver::<f64>::new(model, MassKind::Consistent, fixed)?;
    let mut xv: Vec<[f64; 3]> = (0..n)
        .map(|s| {
            if fixed[s] {
                [0.0; 3]
            } else {
                [1.0 + (s % 5) as f64 * 0.1, 0.0, 0.0]
            }
        })
        .collect();
    let mut out = vec![[0.0; 3]; n];
    let mut mu = 1.0;
    for _ in 0..100 {
        let rhs: Vec<[f64; 3]> = (0..n).map(|s| [xv[s][0] * diag[s], 0.0, 0.0]).collect();
        solver.solve(&rhs, &mut out);
        let (mut num, mut den) = (0.0, 0.0);
        for &s in &free {
            num += out[s][0] * out[s][0] * diag[s];
            den += xv[s][0] * xv[s][0] * diag[s];
        }
        mu = (num / den).sqrt();
        let norm = num.sqrt();
        for &s in &free {
            xv[s] = [out[s][0] / norm, 0.0, 0.0];
        }
    }
    // Power iteration converges from below: shrink lambda_min 5% to stay below it.
    let lambda_min = 0.95 / mu;
    let theta = 0.5 * (lambda_max + lambda_min);
    let delta = 0.5 * (lambda_max - lambda_min);
    let sigma = theta / delta;
    let kappa = lambda_max / lambda_min;
    let rho = (kappa.sqrt() - 1.0) / (kappa.sqrt() + 1.0);
    let iterations = ((2.0 / SOLVE_TOLERANCE).ln() / (1.0 / rho).ln())
        .ceil()
        .clamp(1.0, 400.0) as u32;
    let mut records = Vec::with_capacity(iterations as usize);
    let mut r_prev = 1.0 / sigma;
    for _ in 0..iterations {
        let r_next = 1.0 / (2.0 * sigma - r_prev);
        records.push(IterRec {
            c1: (r_next * r_prev) as f32,
            c2: (2.0 * r_next / delta) as f32,
            ..Default::default()
        });
        r_prev = r_next;
    }
    Ok(ChebyshevPlan {
        lambda_min,
        lambda_max,
        iterations,
        reduction: 2.0 * rho.powi(iterations as i32),
        records,
        theta,
    })
}
