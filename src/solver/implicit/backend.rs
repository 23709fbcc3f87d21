//! The implicit net backend: generalized-alpha steps solved by Newton (newton.rs) behind
//! the same [`NetBackend`] contract as the explicit CPU and GPU backends, so the run
//! loop, the antenna schedule, the recorder and the state files drive it unchanged.
//!
//! Bookkeeping: the kinetic energy uses v_n (the scheme's velocity is synchronous, no
//! half-step correction needed); the work of point loads per step is F(t_af) . (q_{n+1} -
//! q_n); the physical dissipation per step is h times the damping power at the alpha_f
//! instant. The scheme's own numerical dissipation (rho_inf < 1) is not in either term,
//! so it shows up in the energy balance residual; see README "Implicit integrator".

use super::newton::{Newton, NewtonOptions, NewtonStats, SchemeState, StepFailure};
use super::scheme::GeneralizedAlpha;
use super::system::{AnchorTargets, System};
use crate::net::mass::MassSolver;
use crate::net::model::{NetModel, PinMode};
use crate::solver::backend::{Divergence, Energies, GroupStats, NetBackend, SchemeSnapshot};

/// The scheme and Newton controls.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImplicitOptions {
    /// The time scheme: [`GeneralizedAlpha::new`] (rho_inf) or
    /// [`GeneralizedAlpha::energy_momentum`].
    pub scheme: GeneralizedAlpha,
    /// Newton controls.
    pub newton: NewtonOptions,
}

/// The implicit CPU net integrator (f64, one thread).
pub struct ImplicitBackend {
    sys: System,
    newton: Newton,
    scheme: GeneralizedAlpha,
    opts: ImplicitOptions,
    st: SchemeState,
    mass: MassSolver<f64>,
    h: f64,
    t: f64,
    steps: u64,
    /// Time from the step count (a handed-over state's origin kept).
    clock: crate::solver::clock::StepClock,
    anchors: AnchorTargets,
    anchor_sum: Vec<[f64; 3]>,
    anchor_count: u64,
    work_loads: f64,
    dissipated: f64,
    /// Set when the scheme was (re)started at the current state (`new`, `set_state`) and
    /// no step, no checkpoint's acceleration has followed: the start acceleration a_0 is
    /// then recomputed whenever the host moves the anchors (see `set_anchor_motion`).
    fresh_start: bool,
}

impl ImplicitBackend {
    /// Sets up the system from the model's initial state, with step `h`; fails (naming the
    /// slot) when the mass matrix is not positive definite.
    pub fn new(
        model: &NetModel,
        h: f64,
        opts: ImplicitOptions,
    ) -> Result<ImplicitBackend, crate::net::mass::MassNotPositive> {
        let sys = System::new(model);
        let newton = Newton::new(&sys);
        let n = model.n_slots;
        let mass = MassSolver::<f64>::new(model, model.mass_kind, &sys.fixed)?;
        let anchors = AnchorTargets {
            targets: model
                .anchors
                .iter()
                .map(|a| (model.q0[a.slot as usize], [0.0; 3]))
                .collect(),
            t0: 0.0,
        };
        let mut b = ImplicitBackend {
            st: SchemeState {
                q: model.q0.clone(),
                v: model.v0.clone(),
                a: vec![[0.0; 3]; n],
            },
            anchor_sum: vec![[0.0; 3]; model.anchors.len()],
            anchor_count: 0,
            sys,
            newton,
            scheme: opts.scheme,
            opts,
            mass,
            h,
            t: 0.0,
            steps: 0,
            clock: crate::solver::clock::StepClock::ZERO,
            anchors,
            work_loads: 0.0,
            dissipated: 0.0,
            fresh_start: true,
        };
        b.start_accelerations();
        Ok(b)
    }

    /// Solver counters.
    pub fn stats(&self) -> NewtonStats {
        self.newton.stats
    }

    /// Stored off-diagonal entries of the Newton factor (per triangle).
    pub fn factor_len(&self) -> usize {
        self.newton.matrix.stored()
    }

    /// The scheme's start: a_0 from M_ff a_f = F_f(q, v, t) - M_fp a_p (the accelerations
    /// the equations of motion give; prescribed slots take their motion's).
    fn start_accelerations(&mut self) {
        let n = self.sys.model.n_slots;
        let mut a = vec![[0.0; 3]; n];
        for p in &self.sys.model.pins {
            if p.mode == PinMode::Fixed {
                a[p.slot as usize] = p.target(self.t).2;
            }
        }
        let mut f = vec![[0.0; 3]; n];
        if self
            .sys
            .forces(&self.st.q, &self.st.v, self.t, &self.anchors, &mut f, None)
            .is_ok()
        {
            self.mass.subtract_coupling(&a, &mut f);
            let model = &self.sys.model;
            crate::net::held_solve::HeldSolve::new(model, &self.mass)
                .apply(&mut f, |k| model.held[k].target(self.t).2);
            let mut out = a.clone();
            self.mass.solve(&f, &mut out);
            for s in 0..n {
                if !self.sys.fixed[s] {
                    a[s] = out[s];
                }
            }
        }
        self.st.a = a;
    }

    fn step(&mut self) -> Result<(), Divergence> {
        let (t, h) = (self.t, self.h);
        self.solve_span(t, h, 0).map_err(|e| Divergence {
            time: t + h,
            step: self.steps,
            element: e.element,
            reason: e.reason,
        })?;
        for (sum, f) in self.anchor_sum.iter_mut().zip(&self.sys.anchor_last) {
            for c in 0..3 {
                sum[c] += f[c];
            }
        }
        self.anchor_count += 1;
        self.steps += 1;
        self.t = self.clock.at(self.steps, h);
        self.fresh_start = false;
        Ok(())
    }

    /// Advances the scheme over [t, t + h] with the energy bookkeeping of each solved
    /// step. A step whose Newton solve fails (no convergence in `newton_max_iter`, an
    /// iterate past the element energy limit, a singular pivot) is retried as two steps
    /// of h/2, down to h / 2^MAX_SPLIT, before the failure is reported: the stiff
    /// tension-only cords' residual is only piecewise smooth, and a shorter step starts
    /// Newton closer to its solution. The factor of another step size is dropped, so the
    /// next step at h refactors (deterministically: a resumed run does the same).
    fn solve_span(&mut self, t: f64, h: f64, depth: u32) -> Result<(), StepFailure> {
        let q_old = self.st.q.clone();
        let r = match self.newton.step(
            &mut self.sys,
            &self.scheme,
            &self.opts.newton,
            &mut self.st,
            t,
            h,
            &self.anchors,
        ) {
            Ok(r) => r,
            Err(e) if depth >= MAX_SPLIT => return Err(e),
            Err(_) => {
                if depth == 0 {
                    self.newton.stats.split_steps += 1;
                }
                self.newton.factor_valid = false;
                self.newton.factor_point = None;
                self.solve_span(t, 0.5 * h, depth + 1)?;
                self.solve_span(t + 0.5 * h, 0.5 * h, depth + 1)?;
                self.newton.factor_valid = false;
                self.newton.factor_point = None;
                return Ok(());
            }
        };
        let t_a = t + (1.0 - self.scheme.alpha_f) * h;
        for l in &self.sys.model.loads {
            if t_a >= l.start && t_a < l.end {
                let s = l.slot as usize;
                for c in 0..3 {
                    self.work_loads += l.force[c] * (self.st.q[s][c] - q_old[s][c]);
                }
            }
        }
        let alpha = self.sys.model.mass_damping;
        let mut diss = r.powers.dissipation;
        if alpha > 0.0 {
            diss += alpha * 2.0 * self.sys.kinetic_energy(&self.st.v, true);
        }
        self.dissipated += diss * h;
        Ok(())
    }
}

/// Halvings of a failed step before its failure is reported (h / 64 at most).
const MAX_SPLIT: u32 = 6;

impl NetBackend for ImplicitBackend {
    fn advance(&mut self, steps: u64) -> Result<(), Divergence> {
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn steps_taken(&self) -> u64 {
        self.steps
    }
    fn dt(&self) -> f64 {
        self.h
    }
    fn positions(&self) -> Vec<[f64; 3]> {
        self.st.q[..self.sys.model.n_nodes].to_vec()
    }
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]) {
        (self.st.q[slot], self.st.v[slot])
    }
    fn state(&self) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        (self.st.q.clone(), self.st.v.clone())
    }
    fn energies(&mut self) -> Energies {
        let t = self.t;
        let mut f = vec![[0.0; 3]; self.sys.model.n_slots];
        let _ = self
            .sys
            .forces(&self.st.q, &self.st.v, t, &self.anchors, &mut f, None);
        let strain = self.sys.out.iter().map(|o| o.energy).sum();
        let q = &self.st.q;
        let model = &self.sys.model;
        let mut gravity = 0.0;
        for (s, g) in model.gravity_load.iter().enumerate() {
            gravity -= g[0] * q[s][0] + g[1] * q[s][1] + g[2] * q[s][2];
        }
        let mut penalty = 0.0;
        for p in &model.pins {
            if let PinMode::Penalty { stiffness, .. } = p.mode {
                let (x, _, _) = p.target(t);
                let s = p.slot as usize;
                let d: f64 = (0..3).map(|c| (x[c] - q[s][c]).powi(2)).sum();
                penalty += 0.5 * stiffness * d;
            }
        }
        for (i, an) in model.anchors.iter().enumerate() {
            let (p, pv) = self.anchors.targets[i];
            let s = an.slot as usize;
            let d: f64 = (0..3)
                .map(|c| (p[c] + pv[c] * (t - self.anchors.t0) - q[s][c]).powi(2))
                .sum();
            penalty += 0.5 * an.stiffness * d;
        }
        Energies {
            kinetic: self.sys.kinetic_energy(&self.st.v, false),
            strain,
            gravity,
            penalty,
            work_loads: self.work_loads,
            dissipated: self.dissipated,
        }
    }
    fn group_stats(&self) -> Vec<GroupStats> {
        let model = &self.sys.model;
        let mut acc = vec![(0.0f64, f64::NEG_INFINITY, f64::INFINITY, 0usize); model.groups.len()];
        for (e, o) in model.elements.iter().zip(&self.sys.out) {
            let a = &mut acc[e.group as usize];
            a.0 += o.tension;
            a.1 = a.1.max(o.tension);
            a.2 = a.2.min(o.tension);
            a.3 += 1;
        }
        acc.iter()
            .map(|a| {
                if a.3 == 0 {
                    GroupStats::default()
                } else {
                    GroupStats {
                        mean: a.0 / a.3 as f64,
                        max: a.1,
                        min: a.2,
                    }
                }
            })
            .collect()
    }
    fn element_tensions(&self) -> Vec<f64> {
        self.sys.out.iter().map(|o| o.tension).collect()
    }
    fn describe(&self) -> String {
        let scheme = if self.scheme.energy_momentum {
            "energy-momentum".to_string()
        } else {
            format!("generalized-alpha, rho_inf {}", self.scheme.rho_inf)
        };
        format!(
            "cpu f64 implicit ({scheme}, h = {:e} s, {} mass, {})",
            self.h,
            match self.sys.model.mass_kind {
                crate::scenario::MassKind::Consistent => "consistent",
                crate::scenario::MassKind::Lumped => "lumped",
            },
            self.newton.matrix.kind()
        )
    }
    fn solver_report(&self) -> Option<String> {
        let s = self.newton.stats;
        Some(format!(
            "{} steps, {} Newton iterations ({:.2} per step, at most {}), {} factorizations of {} DOFs ({} entries stored), {} steps with a frozen tension-only set, {} split",
            s.steps,
            s.iterations,
            s.iterations as f64 / s.steps.max(1) as f64,
            s.max_iterations,
            s.factorizations,
            self.newton.matrix.n(),
            self.newton.matrix.stored(),
            s.frozen_steps,
            s.split_steps
        ))
    }
    /// New anchor targets. Right after a (re)start the scheme's a_0 is recomputed with
    /// them: generalized-alpha carries a as state (Newmark's update uses a_n), and an
    /// antenna run calls `set_state` with the folded net before the host aims the
    /// anchors at the folded joints, so a_0 had been taken with the anchors where the
    /// new backend had them (the deployed design). Those anchor springs (1e4 N/m x
    /// metres) gave a_0 of 1e4-1e5 m/s^2 at the anchored slots, and the first step
    /// turned it into 2.35 J of net kinetic energy and 2.8 J of damping in 10 ms from
    /// nowhere: all of the +5.1 J (+4.3 %) residual of the coarse jiang2020 (README
    /// "Implicit integrator"). Mid-run (targets reset every macro step) a_n stays the
    /// scheme's own, as the uninterrupted and the resumed run both keep it.
    fn set_anchor_motion(&mut self, positions: &[[f64; 3]], velocities: &[[f64; 3]]) {
        for (i, t) in self.anchors.targets.iter_mut().enumerate() {
            *t = (positions[i], velocities[i]);
        }
        self.anchors.t0 = self.t;
        if self.fresh_start {
            self.start_accelerations();
        }
    }
    fn take_anchor_reactions(&mut self) -> Vec<[f64; 3]> {
        let k = self.anchor_count.max(1) as f64;
        let out = self.anchor_sum.iter().map(|f| f.map(|x| x / k)).collect();
        self.anchor_sum.iter_mut().for_each(|f| *f = [0.0; 3]);
        self.anchor_count = 0;
        out
    }
    /// Replaces (q, v) and restarts the scheme from the equations' acceleration at that
    /// state, with no factor held; a checkpoint's own acceleration and factor follow
    /// through [`NetBackend::restore_scheme`].
    fn set_state(&mut self, q: &[[f64; 3]], v: &[[f64; 3]], time: f64, steps: u64) {
        self.st.q = q.to_vec();
        self.st.v = v.to_vec();
        self.t = time;
        self.steps = steps;
        self.clock = crate::solver::clock::StepClock::handed(time, steps, self.h);
        self.anchors.t0 = time;
        self.newton.factor_valid = false;
        self.newton.factor_point = None;
        self.fresh_start = true;
        self.start_accelerations();
    }
    fn scheme_snapshot(&self) -> Option<SchemeSnapshot> {
        let s = self.newton.stats;
        Some(SchemeSnapshot {
            a: self.st.a.clone(),
            tangent: if self.newton.factor_valid {
                self.newton.factor_point.clone()
            } else {
                None
            },
            counters: [
                s.steps,
                s.iterations,
                s.factorizations,
                s.max_iterations as u64,
                s.frozen_steps,
                s.split_steps,
            ],
        })
    }
    /// Takes a checkpoint's algorithmic acceleration, counters and factor (rebuilt where
    /// the interrupted run assembled it), so the resumed run repeats the uninterrupted
    /// one bit for bit. None (a fold result) keeps the start of `set_state`.
    fn restore_scheme(&mut self, snapshot: Option<&SchemeSnapshot>) -> Result<(), String> {
        let Some(sc) = snapshot else { return Ok(()) };
        if sc.a.len() != self.st.q.len() {
            return Err("the state's scheme acceleration does not match this model".into());
        }
        self.st.a = sc.a.clone();
        self.fresh_start = false;
        let [
            steps,
            iterations,
            factorizations,
            max_iterations,
            frozen_steps,
            split_steps,
        ] = sc.counters;
        self.newton.stats = NewtonStats {
            steps,
            iterations,
            factorizations,
            max_iterations: max_iterations.min(u32::MAX as u64) as u32,
            frozen_steps,
            split_steps,
        };
        match &sc.tangent {
            Some(p) => self
                .newton
                .refactor_at(&mut self.sys, &self.scheme, self.h, p.clone()),
            None => Ok(()),
        }
    }
    fn accumulators(&self) -> (f64, f64) {
        (self.work_loads, self.dissipated)
    }
    fn set_accumulators(&mut self, work_loads: f64, dissipated: f64) {
        self.work_loads = work_loads;
        self.dissipated = dissipated;
    }
}
