//! The discrete system the implicit integrator solves: DOF numbering of the free slots,
//! the slot-level mass matrix, and the net force F(q, v, t) with everything the explicit
//! path applies (elements, gravity, point loads, penalty pins, host anchors) and its exact
//! Jacobian assembled into the Newton matrix.
//!
//! Fixed pins are eliminated: their rows are dropped and their prescribed values enter
//! the residual through the full-vector products (M a includes M_fp a_p), exactly as the
//! explicit mass solve moves the coupling to the right-hand side.

use super::dual::Dual;
use super::matrix::MatrixTarget;
use crate::net::element::{ElementOutput, ElementParams, StrainMeasure, element_forces_dyn};
use crate::net::element_dg::element_forces_dg;
use crate::net::model::{NetModel, PinMode};

/// Anchor targets set by the host: (position at `t0`, velocity) per anchor.
#[derive(Clone, Debug)]
pub struct AnchorTargets {
    /// Target position and velocity per anchor.
    pub targets: Vec<([f64; 3], [f64; 3])>,
    /// Time the positions refer to [s].
    pub t0: f64,
}

/// Powers of one force evaluation [W].
#[derive(Clone, Copy, Debug, Default)]
pub struct Powers {
    /// Dissipated by Kelvin-Voigt damping, penalty-pin and anchor dampers.
    pub dissipation: f64,
}

/// What went wrong in a force evaluation: element and reason.
pub type BadElement = (usize, String);

/// The static part of the implicit system, built once.
pub struct System {
    /// The model.
    pub model: NetModel,
    /// Prescribed (fixed-pin) slots.
    pub fixed: Vec<bool>,
    /// Slot -> position in the solve order (`u32::MAX` for fixed slots).
    pub pos: Vec<u32>,
    /// Free slots in solve order.
    pub order: Vec<u32>,
    /// Per DOF (3 pos + c): held by a partial clamp (net::pins::HeldComponent); its row
    /// and column of the Newton matrix are the identity, so its correction is zero.
    pub held_dof: Vec<bool>,
    mass_start: Vec<usize>,
    mass_col: Vec<u32>,
    mass_val: Vec<f64>,
    params: Vec<ElementParams<f64>>,
    kinds: Vec<(StrainMeasure, bool)>,
    energy_limit: Vec<f64>,
    /// Element outputs of the last force evaluation (model order).
    pub out: Vec<ElementOutput<f64>>,
    /// Anchor forces on the net of the last force evaluation [N].
    pub anchor_last: Vec<[f64; 3]>,
    /// Whether every group is free of Kelvin-Voigt damping (symmetric tangent).
    pub symmetric: bool,
    /// A frozen active set for the tension-only elements (true: taut, held bilateral;
    /// false: slack, no axial force), set by Newton for the rest of a step whose active
    /// set cycles; None: every Gauss point switches on its own strain.
    pub frozen: Option<Vec<bool>>,
}

impl System {
    /// Numbers the DOFs and assembles the mass matrix.
    pub fn new(model: &NetModel) -> System {
        let model = model.clone();
        let n = model.n_slots;
        let fixed = model.fixed_mask();
        let free: Vec<bool> = fixed.iter().map(|f| !f).collect();
        let mut adj = vec![Vec::new(); n];
        for e in &model.elements {
            for &a in &e.slots {
                for &b in &e.slots {
                    if a != b {
                        adj[a as usize].push(b);
                    }
                }
            }
        }
        for l in &mut adj {
            l.sort_unstable();
            l.dedup();
        }
        let order = crate::net::mass::rcm_order(n, &free, &adj);
        let mut pos = vec![u32::MAX; n];
        for (k, &s) in order.iter().enumerate() {
            pos[s as usize] = k as u32;
        }
        let m = crate::net::mass::assemble(&model, model.mass_kind);
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        for (&(i, j), &v) in &m {
            rows[i as usize].push((j, v));
            if i != j {
                rows[j as usize].push((i, v));
            }
        }
        let mut mass_start = vec![0];
        let (mut mass_col, mut mass_val) = (Vec::new(), Vec::new());
        for r in &mut rows {
            r.sort_by_key(|x| x.0);
            for &(c, v) in r.iter() {
                mass_col.push(c);
                mass_val.push(v);
            }
            mass_start.push(mass_col.len());
        }
        let params = model
            .elements
            .iter()
            .map(|e| {
                let g = &model.groups[e.group as usize];
                ElementParams {
                    l0: e.l0,
                    ea: g.ea,
                    ei: if g.bending { g.ei } else { 0.0 },
                    beta_axial: g.beta_axial,
                    beta_bending: g.beta_bending,
                    tension_only: if g.tension_only { 1.0 } else { 0.0 },
                    material_curvature: g.curvature.flag(),
                }
            })
            .collect();
        let kinds = model
            .elements
            .iter()
            .map(|e| {
                let g = &model.groups[e.group as usize];
                (g.strain, g.bending)
            })
            .collect();
        // The explicit backend's divergence test: energy above 50 EA L0 is a strain of
        // order 10, the step has blown up.
        let energy_limit = model
            .elements
            .iter()
            .map(|e| {
                let g = &model.groups[e.group as usize];
                50.0 * (g.ea * e.l0 + g.ei / e.l0)
            })
            .collect();
        let symmetric = model
            .groups
            .iter()
            .all(|g| g.beta_axial == 0.0 && (g.beta_bending == 0.0 || !g.bending));
        let zero = ElementOutput {
            force: [[0.0; 3]; 4],
            tension: 0.0,
            energy: 0.0,
            dissipation: 0.0,
        };
        let mut held_dof = vec![false; 3 * order.len()];
        for h in &model.held {
            held_dof[3 * pos[h.slot as usize] as usize + h.comp] = true;
        }
        System {
            held_dof,
            out: vec![zero; model.elements.len()],
            anchor_last: vec![[0.0; 3]; model.anchors.len()],
            fixed,
            pos,
            order,
            mass_start,
            mass_col,
            mass_val,
            params,
            kinds,
            energy_limit,
            symmetric,
            frozen: None,
            model,
        }
    }

    /// Element parameters with the frozen active set applied.
    fn params_of(&self, ie: usize) -> ElementParams<f64> {
        let p = self.params[ie];
        match &self.frozen {
            Some(f) if p.tension_only > 0.0 => {
                if f[ie] {
                    ElementParams {
                        tension_only: 0.0,
                        ..p
                    }
                } else {
                    ElementParams { ea: 0.0, ..p }
                }
            }
            _ => p,
        }
    }

    /// Freezes the active set at the last force evaluation: an element is taut when its
    /// mean section force is positive.
    pub fn freeze_active_set(&mut self) {
        self.frozen = Some(self.out.iter().map(|o| o.tension > 0.0).collect());
    }

    /// Free DOFs (three per free slot).
    pub fn n_dofs(&self) -> usize {
        3 * self.order.len()
    }

    /// (M x)_s for slot s; `free_only` restricts the sum to free columns.
    #[inline]
    pub fn mass_row(&self, s: usize, x: &[[f64; 3]], free_only: bool) -> [f64; 3] {
        let mut acc = [0.0; 3];
        for k in self.mass_start[s]..self.mass_start[s + 1] {
            let c = self.mass_col[k] as usize;
            if free_only && self.fixed[c] {
                continue;
            }
            let m = self.mass_val[k];
            for i in 0..3 {
                acc[i] += m * x[c][i];
            }
        }
        acc
    }

    /// 1/2 v^T M v over all slots [J].
    pub fn kinetic_energy(&self, v: &[[f64; 3]], free_only: bool) -> f64 {
        let mut ke = 0.0;
        for s in 0..v.len() {
            if free_only && self.fixed[s] {
                continue;
            }
            let mv = self.mass_row(s, v, free_only);
            ke += 0.5 * (mv[0] * v[s][0] + mv[1] * v[s][1] + mv[2] * v[s][2]);
        }
        ke
    }

    /// The net force F(q, v, t) on every slot into `f` (elements, gravity, loads, penalty
    /// pins, anchors, mass-proportional damping), element outputs into `self.out`.
    ///
    /// `step`: None evaluates the elements at (q, v); Some(h) gives the energy-momentum
    /// scheme's discrete-gradient element force over a step of h whose midpoint is
    /// (q, v): the step's ends are q -+ h/2 v (exactly (q_n, q_{n+1}) in exact arithmetic,
    /// the trapezoidal update making v_mid = (q_{n+1} - q_n) / h).
    pub fn forces(
        &mut self,
        q: &[[f64; 3]],
        v: &[[f64; 3]],
        t: f64,
        anchors: &AnchorTargets,
        f: &mut [[f64; 3]],
        step: Option<f64>,
    ) -> Result<Powers, BadElement> {
        f.copy_from_slice(&self.model.gravity_load);
        let mut dissipation = 0.0;
        for (ie, e) in self.model.elements.iter().enumerate() {
            let eq = e.slots.map(|s| q[s as usize]);
            let ev = e.slots.map(|s| v[s as usize]);
            let (strain, bending) = self.kinds[ie];
            let o = match step {
                None => element_forces_dyn(&eq, &ev, &self.params_of(ie), strain, bending),
                Some(h) => {
                    let (e0, e1) = step_ends(&eq, &ev, h);
                    element_forces_dg(&e0, &e1, &ev, &self.params_of(ie), strain, bending, 1.0 / h)
                }
            };
            let en = o.energy;
            let f0 = o.force[0][0] + o.force[3][2];
            if !(en.is_finite() && f0.is_finite() && en <= self.energy_limit[ie]) {
                let g = &self.model.groups[e.group as usize];
                let why = if en.is_finite() && f0.is_finite() {
                    format!("strain energy {en:.3e} J exceeds 50 EA L0 (strain of order 10)")
                } else {
                    "non-finite force or energy".to_string()
                };
                return Err((ie, format!("element {ie} (group \"{}\"): {why}", g.name)));
            }
            for (k, &s) in e.slots.iter().enumerate() {
                for c in 0..3 {
                    f[s as usize][c] += o.force[k][c];
                }
            }
            dissipation += o.dissipation;
            self.out[ie] = o;
        }
        for l in &self.model.loads {
            if t >= l.start && t < l.end {
                for c in 0..3 {
                    f[l.slot as usize][c] += l.force[c];
                }
            }
        }
        for p in &self.model.pins {
            if let PinMode::Penalty { stiffness, damping } = p.mode {
                let s = p.slot as usize;
                let (x, xd, _) = p.target(t);
                for c in 0..3 {
                    let rel_v = xd[c] - v[s][c];
                    f[s][c] += stiffness * (x[c] - q[s][c]) + damping * rel_v;
                    dissipation += damping * rel_v * rel_v;
                }
            }
        }
        let dt_anchor = t - anchors.t0;
        for (i, an) in self.model.anchors.iter().enumerate() {
            let s = an.slot as usize;
            let (p, pv) = anchors.targets[i];
            let mut force = [0.0; 3];
            for c in 0..3 {
                let rel_v = pv[c] - v[s][c];
                force[c] = an.stiffness * (p[c] + pv[c] * dt_anchor - q[s][c]) + an.damping * rel_v;
                f[s][c] += force[c];
                dissipation += an.damping * rel_v * rel_v;
            }
            self.anchor_last[i] = force;
        }
        let alpha = self.model.mass_damping;
        if alpha > 0.0 {
            for s in 0..f.len() {
                if !self.fixed[s] {
                    let mv = self.mass_row(s, v, true);
                    for c in 0..3 {
                        f[s][c] -= alpha * mv[c];
                    }
                }
            }
        }
        Ok(Powers { dissipation })
    }

    /// The nonzero pattern of the Newton matrix (free DOF pairs), for the envelope.
    pub fn pattern(&self) -> Vec<(usize, usize)> {
        let mut nz = Vec::new();
        for e in &self.model.elements {
            for &a in &e.slots {
                for &b in &e.slots {
                    let (pa, pb) = (self.pos[a as usize], self.pos[b as usize]);
                    if pa != u32::MAX && pb != u32::MAX && pa >= pb {
                        for c in 0..3 {
                            nz.push((3 * pa as usize + c, 3 * pb as usize));
                        }
                    }
                }
            }
        }
        nz
    }

    /// Assembles J = m_coef M - dF along the combined directions (dq = cq, dv = cv per
    /// unit DOF), i.e. m_coef M + cq K + cv C with K = -dF/dq, C = -dF/dv, at (q, v):
    /// elements through the kernel on dual numbers (exact), penalty pins and anchors
    /// (k and c on the diagonal), mass-proportional damping (alpha M in C). `step` as in
    /// [`System::forces`]: Some(h) differentiates the discrete-gradient force, whose
    /// step end q_{n+1} moves by 2 cq per unit DOF (the midpoint by cq).
    #[allow(clippy::too_many_arguments)]
    pub fn assemble(
        &self,
        q: &[[f64; 3]],
        v: &[[f64; 3]],
        m_coef: f64,
        cq: f64,
        cv: f64,
        j: &mut impl MatrixTarget,
        step: Option<f64>,
    ) {
        j.zero();
        let dof = |s: u32, c: usize| -> Option<usize> {
            let p = self.pos[s as usize];
            (p != u32::MAX)
                .then_some(3 * p as usize + c)
                .filter(|&i| !self.held_dof[i])
        };
        for (ie, e) in self.model.elements.iter().enumerate() {
            let (eq, ev) = (
                e.slots.map(|s| q[s as usize]),
                e.slots.map(|s| v[s as usize]),
            );
            let jac = match step {
                None => element_jacobian(&eq, &ev, &self.params_of(ie), self.kinds[ie], cq, cv),
                Some(h) => {
                    let (e0, e1) = step_ends(&eq, &ev, h);
                    element_jacobian_dg(
                        &e0,
                        &e1,
                        &ev,
                        &self.params_of(ie),
                        self.kinds[ie],
                        h,
                        cq,
                        cv,
                    )
                }
            };
            for (r, &sr) in e.slots.iter().enumerate() {
                for cr in 0..3 {
                    let Some(i) = dof(sr, cr) else { continue };
                    for (k, &sk) in e.slots.iter().enumerate() {
                        for ck in 0..3 {
                            if let Some(col) = dof(sk, ck) {
                                j.add(i, col, jac[3 * r + cr][3 * k + ck]);
                            }
                        }
                    }
                }
            }
        }
        let mass_damp = cv * self.model.mass_damping;
        for (s, &ps) in self.pos.iter().enumerate() {
            if ps == u32::MAX {
                continue;
            }
            for k in self.mass_start[s]..self.mass_start[s + 1] {
                let pc = self.pos[self.mass_col[k] as usize];
                if pc == u32::MAX {
                    continue;
                }
                let m = (m_coef + mass_damp) * self.mass_val[k];
                for c in 0..3 {
                    let (r, col) = (3 * ps as usize + c, 3 * pc as usize + c);
                    if !self.held_dof[r] && !self.held_dof[col] {
                        j.add(r, col, m);
                    }
                }
            }
        }
        let mut diag = |s: u32, k: f64, d: f64| {
            for c in 0..3 {
                if let Some(i) = dof(s, c) {
                    j.add(i, i, cq * k + cv * d);
                }
            }
        };
        for p in &self.model.pins {
            if let PinMode::Penalty { stiffness, damping } = p.mode {
                diag(p.slot, stiffness, damping);
            }
        }
        for an in &self.model.anchors {
            diag(an.slot, an.stiffness, an.damping);
        }
        for (i, _) in self.held_dof.iter().enumerate().filter(|(_, h)| **h) {
            j.add(i, i, 1.0);
        }
    }
}

/// The ends (q_n, q_{n+1}) of a step of h with midpoint coordinates `e` and velocity `ed`.
pub fn step_ends(e: &[[f64; 3]; 4], ed: &[[f64; 3]; 4], h: f64) -> ([[f64; 3]; 4], [[f64; 3]; 4]) {
    let end = |sign: f64| {
        std::array::from_fn(|k| std::array::from_fn(|c| e[k][c] + sign * 0.5 * h * ed[k][c]))
    };
    (end(-1.0), end(1.0))
}

/// Dual-number copy of element parameters (constants).
fn dual_params(p: &ElementParams<f64>) -> ElementParams<Dual<12>> {
    type D = Dual<12>;
    ElementParams {
        l0: D::constant(p.l0),
        ea: D::constant(p.ea),
        ei: D::constant(p.ei),
        beta_axial: D::constant(p.beta_axial),
        beta_bending: D::constant(p.beta_bending),
        tension_only: D::constant(p.tension_only),
        material_curvature: D::constant(p.material_curvature),
    }
}

/// Coordinates as duals, coordinate k,c seeded with `scale` in direction 3 k + c.
fn seeded(x: &[[f64; 3]; 4], scale: f64) -> [[Dual<12>; 3]; 4] {
    std::array::from_fn(|k| {
        std::array::from_fn(|c| {
            let mut d = [0.0; 12];
            d[3 * k + c] = scale;
            Dual { v: x[k][c], d }
        })
    })
}

/// -dF_alg of the discrete-gradient force along the 12 combined directions: the step's
/// end e1 moves by 2 cq, its start e0 stays, the midpoint velocity moves by cv (for a
/// Newton unknown a_{n+1} of the trapezoidal update: cq = beta h^2 / 2, cv = gamma h / 2).
#[allow(clippy::too_many_arguments)]
pub fn element_jacobian_dg(
    e0: &[[f64; 3]; 4],
    e1: &[[f64; 3]; 4],
    ed_mid: &[[f64; 3]; 4],
    p: &ElementParams<f64>,
    kind: (StrainMeasure, bool),
    h: f64,
    cq: f64,
    cv: f64,
) -> [[f64; 12]; 12] {
    let o = element_forces_dg(
        &seeded(e0, 0.0),
        &seeded(e1, 2.0 * cq),
        &seeded(ed_mid, cv),
        &dual_params(p),
        kind.0,
        kind.1,
        Dual::constant(1.0 / h),
    );
    minus_derivatives(&o.force)
}

/// -dF from a dual-number force: row 3 r + c_r, column the seeded direction.
fn minus_derivatives(force: &[[Dual<12>; 3]; 4]) -> [[f64; 12]; 12] {
    let mut jac = [[0.0; 12]; 12];
    for r in 0..4 {
        for c in 0..3 {
            for k in 0..12 {
                jac[3 * r + c][k] = -force[r][c].d[k];
            }
        }
    }
    jac
}

/// The element's -dF along the 12 combined directions (coordinate k,c moved by cq with its
/// rate moved by cv): row 3 r + c_r, column 3 k + c_k. Exact (forward-mode duals through
/// the same kernel the explicit path runs).
pub fn element_jacobian(
    e: &[[f64; 3]; 4],
    ed: &[[f64; 3]; 4],
    p: &ElementParams<f64>,
    kind: (StrainMeasure, bool),
    cq: f64,
    cv: f64,
) -> [[f64; 12]; 12] {
    let o = element_forces_dyn(
        &seeded(e, cq),
        &seeded(ed, cv),
        &dual_params(p),
        kind.0,
        kind.1,
    );
    minus_derivatives(&o.force)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each column j of `jac` against central differences of -`force(j, +-eps)` (the
    /// force with direction j moved by +-eps), within 1e-7 of the largest entry.
    fn assert_matches_differences(
        jac: &[[f64; 12]; 12],
        force: impl Fn(usize, f64) -> [[f64; 3]; 4],
        what: &str,
    ) {
        let big = jac.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        let eps = 1e-6;
        for j in 0..12 {
            let (fp, fm) = (force(j, eps), force(j, -eps));
            for r in 0..12 {
                let fd = -(fp[r / 3][r % 3] - fm[r / 3][r % 3]) / (2.0 * eps);
                assert!(
                    (fd - jac[r][j]).abs() < 1e-7 * big,
                    "{what}: J[{r}][{j}] = {} vs FD {fd}",
                    jac[r][j]
                );
            }
        }
    }

    /// The dual-number Jacobian equals central finite differences of the element force
    /// for every kernel variant (strain measure x bending), with Kelvin-Voigt damping and
    /// tension-only switching on, at a stretched, bent, moving configuration.
    ///
    /// Tolerance: central differences with step eps = 1e-6 (coordinates are O(1)) carry a
    /// truncation error ~ eps^2 |F'''| ~ 1e-12 |J| and a rounding error ~ 1e-16 |F| / eps ~
    /// 1e-10 |J|; 1e-7 of the largest entry leaves a wide margin, while a wrong term (a
    /// missing factor, a sign) is an O(1) error of some entry.
    #[test]
    fn element_jacobian_matches_finite_differences() {
        let e = [
            [0.0, 0.0, 0.0],
            [1.02, 0.1, -0.05],
            [0.98, 0.2, 0.1],
            [0.95, 0.25, 0.12],
        ];
        let ed = [
            [0.1, -0.2, 0.05],
            [0.02, 0.3, -0.1],
            [-0.05, 0.1, 0.2],
            [0.1, 0.0, -0.3],
        ];
        // Both curvature measures (frenet 0, material 1): the tangent must be exact for each.
        for material_curvature in [0.0, 1.0] {
            let p = ElementParams {
                l0: 1.0,
                ea: 1.0e3,
                ei: 2.0,
                beta_axial: 0.01,
                beta_bending: 0.02,
                tension_only: 1.0,
                material_curvature,
            };
            let (cq, cv) = (0.7, 0.3);
            for strain in [StrainMeasure::Green, StrainMeasure::Engineering] {
                for bending in [true, false] {
                    let jac = element_jacobian(&e, &ed, &p, (strain, bending), cq, cv);
                    let force = |j: usize, step: f64| {
                        let (mut a, mut b) = (e, ed);
                        a[j / 3][j % 3] += step * cq;
                        b[j / 3][j % 3] += step * cv;
                        element_forces_dyn(&a, &b, &p, strain, bending).force
                    };
                    let what =
                        format!("{strain:?} bending {bending} material {material_curvature}");
                    assert_matches_differences(&jac, force, &what);
                }
            }
        }
    }

    /// The discrete-gradient force's dual-number Jacobian equals central differences
    /// moving the step's end by 2 cq and the midpoint velocity by cv, for both strain
    /// measures, with and without bending, tension-only with damping, at a step that takes
    /// some Gauss points from taut to slack. Tolerance as above.
    #[test]
    fn discrete_gradient_jacobian_matches_finite_differences() {
        let (e0, e1) = crate::net::element_dg::ends(0.3);
        let h = 1e-3;
        let ed: [[f64; 3]; 4] =
            std::array::from_fn(|n| std::array::from_fn(|i| (e1[n][i] - e0[n][i]) / h));
        let p = ElementParams {
            l0: 0.8,
            ea: 1.0e3,
            ei: 2.0,
            beta_axial: 1e-3,
            beta_bending: 0.02,
            tension_only: 1.0,
            material_curvature: 0.0,
        };
        let (cq, cv) = (0.7, 0.3);
        for strain in [StrainMeasure::Green, StrainMeasure::Engineering] {
            for bending in [true, false] {
                let jac = element_jacobian_dg(&e0, &e1, &ed, &p, (strain, bending), h, cq, cv);
                let force = |j: usize, step: f64| {
                    let (mut a, mut b) = (e1, ed);
                    a[j / 3][j % 3] += step * 2.0 * cq;
                    b[j / 3][j % 3] += step * cv;
                    element_forces_dg(&e0, &a, &b, &p, strain, bending, 1.0 / h).force
                };
                assert_matches_differences(&jac, force, &format!("{strain:?} bending {bending}"));
            }
        }
    }
}
