//! Truss dynamics in reduced coordinates: M(theta) theta-ddot = Q - h (docs/model.md section 1).
//!
//! Rod masses are lumped half to each end joint. Lower joints move with their upper joint
//! (verticals stay parallel to z), so vertical j carries one combined mass m_j and
//! M = sum_j m_j J_j^T J_j, with J_j = [a_0 .. a_{j-1}, 0 ..]: M_kl = (a_k . a_l) S_{max(k,l)+1},
//! S_i = sum_{j >= i} m_j. The quadratic-velocity term is exact:
//! h_k = a_k . sum_{j > k} m_j c_j with c_j = sum_{i < j} b_i theta-dot_i^2.
//!
//! Root: `fixed` holds U_1 still (a spacecraft much heavier than the ring); `floating`
//! adds the root translation x as three more coordinates (U_j = x + ...), so the ring moves
//! freely with its total momentum conserved. Only the floating ring keeps the dihedral
//! symmetry that lets a frictionless synchronous start stay synchronous; with a fixed root
//! the joints far from the root carry more inertia and the cells drift apart.

use super::kinematics::{Configuration, TrussGeometry};
use nalgebra::{DMatrix, DVector};

/// Static truss: geometry, masses, ring closure and lock parameters.
#[derive(Clone, Debug)]
pub struct TrussModel {
    /// Geometry.
    pub geom: TrussGeometry,
    /// Combined (upper + lower) lumped mass of vertical j, j = 0..=n [kg]; vertical 0 is the fixed root.
    pub mass: Vec<f64>,
    /// Total rod and joint mass [kg].
    pub total_mass: f64,
    /// Closure penalty stiffness [N/m].
    pub closure_stiffness: f64,
    /// Closure damping [N s/m].
    pub closure_damping: f64,
    /// Hinge damping on every cell [N m s/rad].
    pub joint_damping: f64,
    /// Lock angle [rad].
    pub lock_angle: f64,
    /// Whether the root translates freely (three extra coordinates).
    pub floating: bool,
    /// Lock stiffness [N m/rad].
    pub lock_stiffness: f64,
    /// Lock damping [N m s/rad].
    pub lock_damping: f64,
}

/// Dynamic truss state.
#[derive(Clone, Debug, PartialEq)]
pub struct TrussState {
    /// Cell angles [rad].
    pub theta: Vec<f64>,
    /// Cell angular rates [rad/s].
    pub theta_dot: Vec<f64>,
    /// Whether each cell's latch has engaged.
    pub latched: Vec<bool>,
    /// Time each cell locked [s].
    pub lock_time: Vec<Option<f64>>,
    /// Root translation from its initial position (floating root) [m].
    pub base: [f64; 3],
    /// Root velocity (floating root) [m/s].
    pub base_vel: [f64; 3],
}

impl TrussState {
    /// A synchronous state at rest.
    pub fn synchronous(n: usize, theta: f64) -> TrussState {
        TrussState {
            theta: vec![theta; n],
            theta_dot: vec![0.0; n],
            latched: vec![false; n],
            lock_time: vec![None; n],
            base: [0.0; 3],
            base_vel: [0.0; 3],
        }
    }
}

/// Generalized forces of the closure and the locks, with their energy terms.
#[derive(Clone, Debug, Default)]
pub struct InternalForces {
    /// Generalized force [N m].
    pub q: Vec<f64>,
    /// Closure penalty energy [J].
    pub closure_energy: f64,
    /// Lock stop energy [J].
    pub lock_energy: f64,
    /// Power dissipated by closure, lock and hinge damping at the current velocities [W]
    /// (the run's energy balance accounts the step itself, `AntennaRun::account`).
    pub dissipation: f64,
}

impl TrussModel {
    /// Number of generalized coordinates: n angles (+3 root translations if floating).
    pub fn dofs(&self) -> usize {
        self.geom.n + if self.floating { 3 } else { 0 }
    }

    /// Mass matrix M(theta) over [theta, x]: M_kl = (a_k . a_l) S_{max(k,l)+1}; with a
    /// floating root also M_xx = m_tot I and M_x,k = a_k S_{k+1}.
    pub fn mass_matrix(&self, c: &Configuration) -> DMatrix<f64> {
        let n = self.geom.n;
        let suffix = self.suffix_mass();
        let mut m = DMatrix::from_fn(self.dofs(), self.dofs(), |k, l| {
            if k < n && l < n {
                let a = c.a[k];
                let b = c.a[l];
                (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) * suffix[k.max(l) + 1]
            } else {
                0.0
            }
        });
        if self.floating {
            for i in 0..3 {
                m[(n + i, n + i)] = suffix[0];
                for k in 0..n {
                    m[(n + i, k)] = c.a[k][i] * suffix[k + 1];
                    m[(k, n + i)] = c.a[k][i] * suffix[k + 1];
                }
            }
        }
        m
    }

    /// S_i = sum_{j >= i} m_j for i = 0..=n+1.
    fn suffix_mass(&self) -> Vec<f64> {
        let n = self.geom.n;
        let mut s = vec![0.0; n + 2];
        for j in (0..=n).rev() {
            s[j] = s[j + 1] + self.mass[j];
        }
        s
    }

    /// Quadratic-velocity term h(theta, theta-dot).
    pub fn velocity_term(&self, c: &Configuration, theta_dot: &[f64]) -> Vec<f64> {
        let n = self.geom.n;
        // c_j for j = 0..=n, then the suffix sums of m_j c_j.
        let mut cj = vec![[0.0; 3]; n + 1];
        for j in 1..=n {
            let w = theta_dot[j - 1] * theta_dot[j - 1];
            let b = c.b[j - 1];
            cj[j] = [
                cj[j - 1][0] + b[0] * w,
                cj[j - 1][1] + b[1] * w,
                cj[j - 1][2] + b[2] * w,
            ];
        }
        let mut tail = [0.0; 3];
        let mut h = vec![0.0; self.dofs()];
        for k in (0..n).rev() {
            for i in 0..3 {
                tail[i] += self.mass[k + 1] * cj[k + 1][i];
            }
            let a = c.a[k];
            h[k] = a[0] * tail[0] + a[1] * tail[1] + a[2] * tail[2];
        }
        if self.floating {
            // The root translation sees sum_j m_j c_j (c_0 = 0, so `tail` already is it).
            h[n..n + 3].copy_from_slice(&tail);
        }
        h
    }

    /// The generalized velocity [theta-dot, root velocity if floating].
    pub fn generalized_velocity(&self, s: &TrussState) -> Vec<f64> {
        s.theta_dot
            .iter()
            .copied()
            .chain(self.floating.then_some(s.base_vel).into_iter().flatten())
            .collect()
    }

    /// Velocity of joint j (upper or lower, they move together), root velocity included.
    pub fn joint_velocity(&self, c: &Configuration, s: &TrussState, j: usize) -> [f64; 3] {
        let mut v = if self.floating { s.base_vel } else { [0.0; 3] };
        for k in 0..j {
            for i in 0..3 {
                v[i] += c.a[k][i] * s.theta_dot[k];
            }
        }
        v
    }

    /// Position of upper (or lower) joint j, root translation included.
    pub fn joint_position(
        &self,
        c: &Configuration,
        s: &TrussState,
        j: usize,
        upper: bool,
    ) -> [f64; 3] {
        let p = if upper { c.upper[j] } else { c.lower[j] };
        [p[0] + s.base[0], p[1] + s.base[1], p[2] + s.base[2]]
    }

    /// Adds the generalized force of a force `f` applied at joint j: Q_k += a_k . f for
    /// k < j, and Q_x += f with a floating root.
    pub fn add_point_force(&self, c: &Configuration, j: usize, f: [f64; 3], q: &mut [f64]) {
        let n = self.geom.n;
        for k in 0..j.min(n) {
            let a = c.a[k];
            q[k] += a[0] * f[0] + a[1] * f[1] + a[2] * f[2];
        }
        if self.floating {
            for i in 0..3 {
                q[n + i] += f[i];
            }
        }
    }

    /// Kinetic energy 1/2 sum m_j |v_j|^2 [J].
    pub fn kinetic_energy(&self, c: &Configuration, s: &TrussState) -> f64 {
        (0..=self.geom.n)
            .map(|j| {
                let v = self.joint_velocity(c, s, j);
                0.5 * self.mass[j] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            })
            .sum()
    }

    /// Closure penalty and lock stops.
    pub fn internal_forces(&self, c: &Configuration, s: &TrussState) -> InternalForces {
        let n = self.geom.n;
        let mut out = InternalForces {
            q: vec![0.0; self.dofs()],
            ..Default::default()
        };
        let g = self.geom.closure_gap(c);
        let v_end = self.joint_velocity(c, s, n);
        let v_root = self.joint_velocity(c, s, 0);
        let gd = [0, 1, 2].map(|i| v_end[i] - v_root[i]);
        let f = [0, 1, 2].map(|i| -self.closure_stiffness * g[i] - self.closure_damping * gd[i]);
        // The closure is internal: +f on the open end, -f on the root.
        self.add_point_force(c, n, f, &mut out.q);
        self.add_point_force(c, 0, f.map(|x| -x), &mut out.q);
        out.closure_energy =
            0.5 * self.closure_stiffness * (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        out.dissipation += self.closure_damping * (gd[0] * gd[0] + gd[1] * gd[1] + gd[2] * gd[2]);
        for k in 0..n {
            out.q[k] -= self.joint_damping * s.theta_dot[k];
            out.dissipation += self.joint_damping * s.theta_dot[k] * s.theta_dot[k];
            let over = s.theta[k] - self.lock_angle;
            if s.latched[k] || over > 0.0 {
                out.q[k] -= self.lock_stiffness * over + self.lock_damping * s.theta_dot[k];
                out.lock_energy += 0.5 * self.lock_stiffness * over * over;
                out.dissipation += self.lock_damping * s.theta_dot[k] * s.theta_dot[k];
            }
        }
        out
    }

    /// Advances theta by one symplectic-Euler step of size h under the generalized force
    /// `q_total` (everything: internal, drive, net reactions), latching cells that reach
    /// the lock angle at time `t_new`. Returns the accelerations used, or why the step's
    /// matrices could not be solved (the state is then left partly updated: a failed step
    /// ends the run).
    ///
    /// The closure penalty and the engaged lock stops are the stiff internal springs; they
    /// are taken linearly implicitly so that their stiffness does not bound the step: with
    /// the new-time forces -K (x + h v_new) - C v_new linearised about the step start,
    /// (M + h C + h^2 K) dv = h (q - h_v) - h^2 K v. The hinge damping and the drive
    /// springs' damping (`spring_damping`, per cell, the coefficient of the damping torque
    /// already in `q_total` at the start rate) enter C the same way: a damping-dominated
    /// truss (a slow motor deployment, hinge damping of 1e4-1e5 N m s/rad) would otherwise
    /// bound the macro step at 2 / (c (M^-1)_kk), tens of microseconds (astromesh12m),
    /// instead of by the lock stop's resolution. The other forces (the springs' elastic
    /// torque, the cable, the net) stay explicit, and with K = C = 0 this is plain
    /// symplectic Euler. The lock stops are diagonal (cell k:
    /// k_l, c_l while engaged); the closure is w J^T J with w = h^2 k_c + h c_c and J = dg/dq
    /// (3 rows). That rank-3 part is applied through the Woodbury identity,
    /// dv = y - Y (I/w + J Y)^-1 J y with A y = r, A Y = J^T, so a near-rigid closure
    /// (w / m up to ~1e10 and beyond) costs no accuracy to ill-conditioning; the 3 x 3
    /// system stays regular at full deployment, where the in-plane rows of J vanish, because
    /// of the I/w term (the compliance).
    pub fn step(
        &self,
        c: &Configuration,
        s: &mut TrussState,
        q_total: &[f64],
        spring_damping: &[f64],
        h: f64,
        t_new: f64,
    ) -> Result<Vec<f64>, String> {
        let dofs = self.dofs();
        let n = self.geom.n;
        let hv = self.velocity_term(c, &s.theta_dot);
        let v = DVector::from_iterator(
            dofs,
            s.theta_dot
                .iter()
                .copied()
                .chain(self.floating.then_some(s.base_vel).into_iter().flatten()),
        );
        // The gap does not depend on the root translation: zero columns there.
        let j = DMatrix::from_fn(3, dofs, |r, k| if k < n { c.a[k][r] } else { 0.0 });
        let mut a = self.mass_matrix(c);
        let mut rhs =
            DVector::from_iterator(dofs, q_total.iter().zip(&hv).map(|(q, hh)| h * (q - hh)));
        for k in 0..n {
            a[(k, k)] += h * (self.joint_damping + spring_damping[k]);
            if s.latched[k] || s.theta[k] > self.lock_angle {
                a[(k, k)] += h * self.lock_damping + h * h * self.lock_stiffness;
                rhs[k] -= h * h * self.lock_stiffness * v[k];
            }
        }
        let gdot = &j * &v;
        rhs -= j.transpose() * gdot * (h * h * self.closure_stiffness);
        // M is positive definite for any finite theta (the joint velocities are partial
        // sums of a_k theta-dot_k with |a_k| = L2), and the lock terms add to its diagonal;
        // the factorization fails only when the entries overflow or round to a singular
        // matrix (the scale checks of `antenna::build` refuse such trusses before a run, so
        // this is the run's guard, reported as a divergence, never a panic).
        let Some(a) = a.cholesky() else {
            return Err(format!(
                "the truss step matrix M + h C_l + h^2 K_l is not positive definite at theta = [{}] rad",
                brief(&s.theta)
            ));
        };
        let y = a.solve(&rhs);
        let w = h * h * self.closure_stiffness + h * self.closure_damping;
        let dv = if w > 0.0 {
            let yj = a.solve(&j.transpose());
            let schur = DMatrix::<f64>::identity(3, 3) / w + &j * &yj;
            let Some(mu) = schur.lu().solve(&(&j * &y)) else {
                return Err(format!(
                    "the closure's 3 x 3 system I/w + J A^-1 J^T is singular (w = {})",
                    crate::net::admit::num(w)
                ));
            };
            &y - yj * mu
        } else {
            y
        };
        let acc = dv / h;
        for k in 0..n {
            s.theta_dot[k] += h * acc[k];
            s.theta[k] += h * s.theta_dot[k];
            if !s.latched[k] && s.theta[k] >= self.lock_angle {
                s.latched[k] = true;
                s.lock_time[k] = Some(t_new);
            }
        }
        if self.floating {
            for i in 0..3 {
                s.base_vel[i] += h * acc[n + i];
                s.base[i] += h * s.base_vel[i];
            }
        }
        Ok(acc.iter().copied().collect())
    }
}

/// The first values of a list in scientific notation, for messages.
fn brief(xs: &[f64]) -> String {
    let mut s: Vec<String> = xs
        .iter()
        .take(4)
        .map(|&x| crate::net::admit::num(x))
        .collect();
    if xs.len() > 4 {
        s.push(format!("... ({} cells)", xs.len()));
    }
    s.join(", ")
}
