//! One generalized-alpha step solved by Newton's method on the exact tangent.
//!
//! Unknown: the free slots' algorithmic acceleration a_{n+1} (q and v follow from
//! Newmark's update). Residual R = M ((1 - am) a_{n+1} + am a_n) - F(q_af, v_af, t_af);
//! its Jacobian is J = (1 - am) M + (1 - af) (beta h^2 K + gamma h C), K = -dF/dq,
//! C = -dF/dv, assembled exactly (system.rs) and factored on a fixed envelope.
//!
//! The factor is kept while Newton contracts fast: with `reuse_tangent` it carries over
//! iterations and steps and is refreshed at the current iterate as soon as one
//! correction shrinks by less than `REFRESH_RATIO` (a tension-only element switching, a
//! large rotation). Without reuse it is refreshed every iteration (full Newton). Either
//! way the converged step satisfies the same residual tolerance; the tangent only sets
//! how fast it gets there. Each residual is judged by the line search (line_search.rs):
//! solve from the iterate, or retreat towards the last accepted one with a fresh tangent
//! (and, for the energy-momentum scheme, its watchdog step). A failed step is split by
//! the backend (backend.rs `solve_span`).

use super::line_search::{LineSearch, Verdict};
use super::matrix::NewtonMatrix;
use super::scheme::GeneralizedAlpha;
use super::system::{AnchorTargets, Powers, System};
use crate::net::model::PinMode;
use crate::solver::TangentPoint;

/// A reused factor is refreshed when a Newton correction is larger than this fraction
/// of the previous one (linear contraction slower than 4x per iteration).
const REFRESH_RATIO: f64 = 0.25;

/// Newton controls (`[simulation.implicit]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonOptions {
    /// Converged when the largest correction of q is below tol * max(1 m, |q|_inf).
    pub tol: f64,
    /// Iterations before the step is declared failed.
    pub max_iter: u32,
    /// Keep the factor across iterations and steps while it contracts.
    pub reuse_tangent: bool,
}

/// Solver counters, reported in the run summary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NewtonStats {
    /// Steps taken.
    pub steps: u64,
    /// Newton iterations in all (each one force evaluation and one solve).
    pub iterations: u64,
    /// Tangent assemblies and factorizations.
    pub factorizations: u64,
    /// Most iterations one step needed.
    pub max_iterations: u32,
    /// Steps whose tension-only active set was frozen (newton.rs).
    pub frozen_steps: u64,
    /// Steps retried as two halves after their Newton solve failed (backend.rs).
    pub split_steps: u64,
}

/// The state the scheme carries: q, v and the algorithmic acceleration a per slot.
#[derive(Clone, Debug)]
pub struct SchemeState {
    /// Slot values.
    pub q: Vec<[f64; 3]>,
    /// Slot rates.
    pub v: Vec<[f64; 3]>,
    /// Algorithmic accelerations.
    pub a: Vec<[f64; 3]>,
}

/// Why a step failed: time, slot with the largest residual or the bad element, reason.
pub struct StepFailure {
    /// Element concerned.
    pub element: usize,
    /// What happened.
    pub reason: String,
}

/// What a converged step leaves for the bookkeeping.
pub struct StepResult {
    /// Powers of the last force evaluation (at the alpha_f instant).
    pub powers: Powers,
    /// Iterations this step took.
    pub iterations: u32,
}

/// Work buffers and the factor of the Newton matrix.
pub struct Newton {
    /// The Newton matrix (pattern fixed at setup).
    pub matrix: NewtonMatrix,
    /// Whether `matrix` holds a valid factor.
    pub factor_valid: bool,
    /// Where the factor in `matrix` was assembled (kept for state files: a resumed run
    /// rebuilds the same factor there, see [`Newton::refactor_at`]).
    pub factor_point: Option<TangentPoint>,
    f: Vec<[f64; 3]>,
    qa: Vec<[f64; 3]>,
    va: Vec<[f64; 3]>,
    rhs: Vec<f64>,
    /// Counters.
    pub stats: NewtonStats,
}

impl Newton {
    /// Buffers for `sys`, with the envelope analysed once.
    pub fn new(sys: &System) -> Newton {
        let n = sys.model.n_slots;
        Newton {
            matrix: NewtonMatrix::new(sys.n_dofs(), sys.pattern(), sys.symmetric),
            factor_valid: false,
            factor_point: None,
            f: vec![[0.0; 3]; n],
            qa: vec![[0.0; 3]; n],
            va: vec![[0.0; 3]; n],
            rhs: vec![0.0; sys.n_dofs()],
            stats: NewtonStats::default(),
        }
    }

    /// Advances `st` from t to t + h. On failure `st` is left at t.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        sys: &mut System,
        scheme: &GeneralizedAlpha,
        opts: &NewtonOptions,
        st: &mut SchemeState,
        t: f64,
        h: f64,
        anchors: &AnchorTargets,
    ) -> Result<StepResult, StepFailure> {
        let GeneralizedAlpha {
            alpha_m: am,
            alpha_f: af,
            beta,
            gamma,
            ..
        } = *scheme;
        let n = sys.model.n_slots;
        let t_new = t + h;
        let t_a = t + (1.0 - af) * h;
        let mut qn = vec![[0.0; 3]; n];
        let mut vn = vec![[0.0; 3]; n];
        let mut an = st.a.clone();
        // Predictor. Generalized-alpha: a_{n+1} = a_n. Energy-momentum (alpha_m = alpha_f =
        // 1/2, so M (a_n + a_{n+1}) / 2 = M (v_{n+1} - v_n) / h): a_{n+1} = -a_n, i.e.
        // v_{n+1} = v_n and q_{n+1} = q_n + h v_n. Its algorithmic accelerations alternate
        // in sign on the modes the step does not resolve (the trapezoidal rule's
        // acceleration oscillation) and extrapolating them put the first iterate of a
        // taut Kevlar net 7 mm off (residual 235 N); measured on the Kevlar antenna from
        // its fold (examples/implicit_antenna_speed, 0.2 s, subdivision 2): 2.63 Newton
        // iterations and 0.05 factorizations per step against 3.23 and 0.09 (a_{n+1} = 0:
        // 2.69 and 0.09); after its last lock at h = 1e-3 s, 22.7 against 31.2. On the
        // resolved soft cable of the coarse jiang2020 it costs iterations (3.19 per step
        // against 2.75), not measurably time (deployment 14.6-15.6 s wall either way).
        // Prescribed slots take their motion at t_{n+1}.
        let constant_velocity = scheme.energy_momentum;
        for s in 0..n {
            for c in 0..3 {
                if constant_velocity {
                    an[s][c] = -st.a[s][c];
                    qn[s][c] = st.q[s][c] + h * st.v[s][c];
                    vn[s][c] = st.v[s][c];
                } else {
                    qn[s][c] = st.q[s][c] + h * st.v[s][c] + h * h * 0.5 * st.a[s][c];
                    vn[s][c] = st.v[s][c] + h * st.a[s][c];
                }
            }
        }
        for p in &sys.model.pins {
            if p.mode == PinMode::Fixed {
                let (x, xd, xdd) = p.target(t_new);
                let s = p.slot as usize;
                qn[s] = x;
                vn[s] = xd;
                an[s] = xdd;
            }
        }
        // Held components (partial clamps): the acceleration whose Newmark update puts q
        // on the target at t_{n+1}; their Newton rows are the identity (system.rs), so
        // the iterations keep it.
        for held in &sys.model.held {
            let (s, c) = (held.slot as usize, held.comp);
            let base_q = st.q[s][c] + h * st.v[s][c] + h * h * (0.5 - beta) * st.a[s][c];
            an[s][c] = (held.target(t_new).0 - base_q) / (beta * h * h);
            qn[s][c] = base_q + beta * h * h * an[s][c];
            vn[s][c] = st.v[s][c] + h * (1.0 - gamma) * st.a[s][c] + gamma * h * an[s][c];
        }
        let scale = st.q.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
        let m_coef = 1.0 - am;
        let (cq, cv) = ((1.0 - af) * beta * h * h, (1.0 - af) * gamma * h);
        let mut prev = f64::INFINITY;
        let mut search = LineSearch::new(scheme.energy_momentum);
        let mut refresh = !self.factor_valid || !opts.reuse_tangent;
        sys.frozen = None;
        let order = sys.order.clone();
        let set_qv = |an: &[[f64; 3]], qn: &mut [[f64; 3]], vn: &mut [[f64; 3]]| {
            for &s in &order {
                let s = s as usize;
                for c in 0..3 {
                    let base_q = st.q[s][c] + h * st.v[s][c] + h * h * (0.5 - beta) * st.a[s][c];
                    let base_v = st.v[s][c] + h * (1.0 - gamma) * st.a[s][c];
                    qn[s][c] = base_q + beta * h * h * an[s][c];
                    vn[s][c] = base_v + gamma * h * an[s][c];
                }
            }
        };
        // an = base.a + lambda base.d on the free slots (a line-search retreat).
        let retreat = |search: &LineSearch, lambda: f64, an: &mut [[f64; 3]]| {
            let b = search.base();
            for (k, &s) in order.iter().enumerate() {
                let s = s as usize;
                for c in 0..3 {
                    an[s][c] = b.a[s][c] + lambda * b.d[3 * k + c];
                }
            }
        };
        for it in 1..=opts.max_iter {
            for s in 0..n {
                for c in 0..3 {
                    self.qa[s][c] = (1.0 - af) * qn[s][c] + af * st.q[s][c];
                    self.va[s][c] = (1.0 - af) * vn[s][c] + af * st.v[s][c];
                }
            }
            let powers = match sys.forces(
                &self.qa,
                &self.va,
                t_a,
                anchors,
                &mut self.f,
                scheme.element_step(h),
            ) {
                Ok(p) => p,
                // An iterate past the element energy limit after a correction: with a
                // reused tangent taken where stiff cords were slack, one correction can
                // stretch a cord that has gone taut by orders of magnitude (the Kevlar
                // net's implicit fold failed so at t = 8 ms). Not a divergence of the
                // motion: halve the correction back towards the last accepted iterate,
                // with a fresh tangent, down to 1/1024; only then is the step failed.
                Err((element, reason)) => match search.energy_limit() {
                    Some(lambda) => {
                        retreat(&search, lambda, &mut an);
                        set_qv(&an, &mut qn, &mut vn);
                        refresh = true;
                        continue;
                    }
                    None => return Err(StepFailure { element, reason }),
                },
            };
            // R = M a_{1-am} - F on the free rows (a includes the prescribed slots).
            let mut amix = an.clone();
            for s in 0..n {
                for c in 0..3 {
                    amix[s][c] = (1.0 - am) * an[s][c] + am * st.a[s][c];
                }
            }
            let mut bad = None;
            let mut norm2 = 0.0;
            for (k, &s) in sys.order.iter().enumerate() {
                let ma = sys.mass_row(s as usize, &amix, false);
                for c in 0..3 {
                    let r = if sys.held_dof[3 * k + c] {
                        0.0
                    } else {
                        ma[c] - self.f[s as usize][c]
                    };
                    self.rhs[3 * k + c] = -r;
                    norm2 += r * r;
                    if !r.is_finite() && bad.is_none() {
                        bad = Some(s as usize);
                    }
                }
            }
            if let Some(s) = bad {
                return Err(StepFailure {
                    element: element_of_slot(sys, s),
                    reason: format!("non-finite Newton residual at slot {s}"),
                });
            }
            self.stats.iterations += 1;
            // Line search (line_search.rs): solve from this iterate, or retreat towards
            // the last accepted one with a fresh tangent.
            match search.judge(norm2, sys.frozen.is_some()) {
                Verdict::Solve { refresh: r } => refresh |= r,
                verdict => {
                    let lambda = match verdict {
                        Verdict::Retreat { lambda } => lambda,
                        _ => {
                            sys.freeze_active_set();
                            self.stats.frozen_steps += 1;
                            0.0
                        }
                    };
                    retreat(&search, lambda, &mut an);
                    set_qv(&an, &mut qn, &mut vn);
                    refresh = true;
                    continue;
                }
            }
            let fresh_now = refresh;
            if refresh {
                let point = TangentPoint {
                    q: self.qa.clone(),
                    v: self.va.clone(),
                    frozen: sys.frozen.clone(),
                };
                self.factor_at(sys, point, m_coef, cq, cv, scheme.element_step(h))?;
                self.stats.factorizations += 1;
                refresh = false;
            }
            self.matrix.solve(&mut self.rhs);
            let dq = self
                .rhs
                .iter()
                .fold(0.0f64, |m, da| m.max((beta * h * h * da).abs()));
            if !dq.is_finite() {
                return Err(StepFailure {
                    element: 0,
                    reason: "non-finite Newton correction".into(),
                });
            }
            search.accepted(an.clone(), norm2, self.rhs.clone(), fresh_now);
            for (k, &s) in sys.order.iter().enumerate() {
                let s = s as usize;
                for c in 0..3 {
                    an[s][c] += self.rhs[3 * k + c];
                }
            }
            set_qv(&an, &mut qn, &mut vn);
            if dq <= opts.tol * scale {
                sys.frozen = None;
                st.q = qn;
                st.v = vn;
                st.a = an;
                self.stats.steps += 1;
                self.stats.max_iterations = self.stats.max_iterations.max(it);
                return Ok(StepResult {
                    powers,
                    iterations: it,
                });
            }
            if !opts.reuse_tangent || dq > REFRESH_RATIO * prev {
                refresh = true;
            }
            prev = dq;
        }
        sys.frozen = None;
        Err(StepFailure {
            element: 0,
            reason: format!(
                "Newton did not converge in {} iterations (last correction above {:e} x {scale:.3e} m)",
                opts.max_iter, opts.tol
            ),
        })
    }
}

impl Newton {
    /// Assembles and factors the Newton matrix at `point` (its frozen set applied).
    fn factor_at(
        &mut self,
        sys: &mut System,
        point: TangentPoint,
        m_coef: f64,
        cq: f64,
        cv: f64,
        step: Option<f64>,
    ) -> Result<(), StepFailure> {
        self.factor_valid = false;
        self.factor_point = None;
        let step_frozen = std::mem::replace(&mut sys.frozen, point.frozen.clone());
        sys.assemble(&point.q, &point.v, m_coef, cq, cv, &mut self.matrix, step);
        sys.frozen = step_frozen;
        if let Err(p) = self.matrix.factor() {
            return Err(StepFailure {
                element: element_of_slot(sys, sys.order[p.row / 3] as usize),
                reason: format!(
                    "Newton matrix singular (pivot {:e} at DOF {})",
                    p.value, p.row
                ),
            });
        }
        self.factor_valid = true;
        self.factor_point = Some(point);
        Ok(())
    }

    /// Rebuilds the factor a state file recorded (`point`), bit for bit the one the
    /// interrupted run held: assembly and factorization are deterministic. Not counted
    /// as a factorization (the interrupted run counted it).
    pub fn refactor_at(
        &mut self,
        sys: &mut System,
        scheme: &GeneralizedAlpha,
        h: f64,
        point: TangentPoint,
    ) -> Result<(), String> {
        if point.q.len() != sys.model.n_slots
            || point.v.len() != sys.model.n_slots
            || point
                .frozen
                .as_ref()
                .is_some_and(|f| f.len() != sys.model.elements.len())
        {
            return Err("the state's Newton factor point does not match this model".into());
        }
        let GeneralizedAlpha {
            alpha_m: am,
            alpha_f: af,
            beta,
            gamma,
            ..
        } = *scheme;
        let (cq, cv) = ((1.0 - af) * beta * h * h, (1.0 - af) * gamma * h);
        self.factor_at(sys, point, 1.0 - am, cq, cv, scheme.element_step(h))
            .map_err(|f| format!("cannot rebuild the state's Newton factor: {}", f.reason))
    }
}

/// The first element touching `slot` (for divergence messages).
fn element_of_slot(sys: &System, slot: usize) -> usize {
    sys.model
        .elements
        .iter()
        .position(|e| e.slots.contains(&(slot as u32)))
        .unwrap_or(0)
}
