//! The co-simulation schedule (docs/model.md section 4): a macro step H = K dt. The host sends
//! the anchored joints' positions and velocities at the macro-step start; the net backend
//! runs K substeps with the anchors moving linearly and returns the time-averaged anchor
//! reactions; the host then advances theta over H with the springs, the motor cable, the
//! closure, the locks and the net reactions. CPU and GPU backends follow the same schedule.

use super::build::AntennaModel;
use crate::net::generator::Joint;
use crate::solver::{Divergence, NetBackend};
use crate::truss::drive::{DriveOutput, Progress};
use crate::truss::dynamics::TrussState;
use crate::truss::kinematics::Configuration;

/// Energy flows of the truss side, integrated over macro steps [J].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrussEnergy {
    /// Work of the springs' elastic torque.
    pub work_springs: f64,
    /// Work of the drive cable on the truss.
    pub work_cable: f64,
    /// Dissipated by spring, closure and lock damping, and by the implicit integration of
    /// the closure and the lock stops (that share also in `stops_numerical`).
    pub dissipated: f64,
    /// The part of `dissipated` that is the numerical dissipation of the implicitly
    /// integrated closure and lock stops (their work short of their stored-energy change,
    /// less their physical damping).
    pub stops_numerical: f64,
}

/// A discrete event of the deployment.
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    /// Time [s].
    pub time: f64,
    /// Cell (0-based) for lock events.
    pub cell: Option<usize>,
    /// Text.
    pub message: String,
}

/// The host side of a deployment run: truss state, drive phase, clock and bookkeeping.
#[derive(Clone, Debug)]
pub struct AntennaRun {
    /// The truss state.
    pub state: TrussState,
    /// When the motor started.
    pub motor_started: Option<f64>,
    /// Macro steps taken.
    pub macro_steps: u64,
    /// Macro step H [s].
    pub h: f64,
    /// Truss-side energy flows.
    pub energy: TrussEnergy,
    /// Events not yet consumed by the recorder.
    pub pending_events: Vec<Event>,
    /// Drive output at the last macro step (for recording).
    pub last_drive: DriveOutput,
    /// Generalized force of the net's (time-averaged) reactions over the last macro step,
    /// the net's part of the predictor that aims the anchors (see `aim_anchors`).
    pub last_net_force: Vec<f64>,
    /// Deployment progress, for the stall criterion of the motor start.
    pub progress: Progress,
}

/// Positions of the anchored joints and their velocities at a configuration.
pub fn anchor_motion(
    m: &AntennaModel,
    c: &Configuration,
    s: &TrussState,
) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut p = Vec::with_capacity(m.anchor_joints.len());
    let mut v = Vec::with_capacity(m.anchor_joints.len());
    // A dropped anchor point sits on the vertical rod below its joint; verticals stay
    // parallel to z, so it has the joint's velocity and Jacobian (reactions map unchanged).
    let n = m.truss.geom.n;
    for (j, drop) in m.anchor_joints.iter().zip(&m.anchor_drops) {
        let (idx, upper) = match *j {
            Joint::Upper(i) => (i, true),
            Joint::Lower(i) => (i, false),
        };
        let (mut at, vel) = if idx == 0 {
            // Vertical 1 is both ends of the open chain (U_0 and U_n): its anchors follow
            // the midpoint of the two, see `cut_weights`.
            let (a, b) = (
                m.truss.joint_position(c, s, 0, upper),
                m.truss.joint_position(c, s, n, upper),
            );
            let (va, vb) = (
                m.truss.joint_velocity(c, s, 0),
                m.truss.joint_velocity(c, s, n),
            );
            (
                [0, 1, 2].map(|i| 0.5 * (a[i] + b[i])),
                [0, 1, 2].map(|i| 0.5 * (va[i] + vb[i])),
            )
        } else {
            (
                m.truss.joint_position(c, s, idx, upper),
                m.truss.joint_velocity(c, s, idx),
            )
        };
        at[2] -= drop;
        p.push(at);
        v.push(vel);
    }
    (p, v)
}

/// The joints (index into the open chain, 0..=n) an anchor on vertical `idx` follows, with
/// their weights. Vertical 1 is both ends of the open chain, U_0 (the root) and U_n (the
/// free end the closure penalty pulls back onto it). Hanging its net anchors on U_0 alone
/// loaded only one side of the cut: the closure then carried half the net's pull at vertical
/// 1, opened by F / k_c, and broke the mirror symmetry (cell k against cell n + 1 - k) and
/// the synchrony of a frictionless deployment (theta spread at first lock 12.9 mrad with
/// the net against 1.7 mrad for the truss alone). Following the midpoint of U_0 and U_n,
/// with the reaction shared half and half, is the mirror-symmetric choice; it is also
/// consistent (the midpoint's velocity is the weighted sum of the two joints' Jacobians,
/// so the reaction's generalized force has the anchor's power).
pub fn cut_weights(idx: usize, n: usize) -> [(usize, f64); 2] {
    if idx == 0 {
        [(0, 0.5), (n, 0.5)]
    } else {
        [(idx, 1.0), (idx, 0.0)]
    }
}

impl AntennaRun {
    /// A run starting from `state` at time 0 with macro step h.
    pub fn new(state: TrussState, h: f64) -> AntennaRun {
        AntennaRun {
            progress: Progress::start(&state, 0.0),
            state,
            motor_started: None,
            macro_steps: 0,
            h,
            energy: TrussEnergy::default(),
            pending_events: Vec::new(),
            last_drive: DriveOutput::default(),
            last_net_force: Vec::new(),
        }
    }

    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.macro_steps as f64 * self.h
    }

    /// Generalized force of the net reactions (minus the mean anchor forces on the net).
    fn net_forces(m: &AntennaModel, c: &Configuration, reactions: &[[f64; 3]]) -> Vec<f64> {
        let mut q = vec![0.0; m.truss.dofs()];
        for (j, r) in m.anchor_joints.iter().zip(reactions) {
            let idx = match *j {
                Joint::Upper(i) | Joint::Lower(i) => i,
            };
            for (joint, w) in cut_weights(idx, m.truss.geom.n) {
                if w > 0.0 {
                    m.truss
                        .add_point_force(c, joint, [-w * r[0], -w * r[1], -w * r[2]], &mut q);
                }
            }
        }
        q
    }

    /// One macro step: net substeps with moving anchors, then the truss.
    pub fn macro_step(
        &mut self,
        m: &AntennaModel,
        net: &mut dyn NetBackend,
        substeps: u64,
    ) -> Result<(), Divergence> {
        let t = self.time();
        let c = m.truss.geom.configure(&self.state.theta);
        // The anchor targets of this macro step were set from the current state at the end
        // of the previous one (or when the run was set up), see below.
        let q_net = if m.anchor_joints.is_empty() {
            vec![0.0; m.truss.dofs()]
        } else {
            net.advance(substeps)?;
            Self::net_forces(m, &c, &net.take_anchor_reactions())
        };
        let drive = m
            .drive
            .evaluate(&m.truss.geom, &c, &self.state, t, self.motor_started);
        let internal = m.truss.internal_forces(&c, &self.state);
        let q: Vec<f64> = (0..m.truss.dofs())
            .map(|k| drive.q.get(k).copied().unwrap_or(0.0) + internal.q[k] + q_net[k])
            .collect();
        let was_latched = self.state.latched.clone();
        let t_new = t + self.h;
        let v0 = m.truss.generalized_velocity(&self.state);
        let engaged: Vec<bool> = (0..m.truss.geom.n)
            .map(|k| self.state.latched[k] || self.state.theta[k] > m.truss.lock_angle)
            .collect();
        let mass = m.truss.mass_matrix(&c);
        let hv = m.truss.velocity_term(&c, &self.state.theta_dot);
        let acc = m
            .truss
            .step(
                &c,
                &mut self.state,
                &q,
                &drive.damping_coefficient,
                self.h,
                t_new,
            )
            .map_err(|reason| Divergence {
                time: t_new,
                step: self.macro_steps,
                element: 0,
                reason,
            })?;
        self.account(
            m,
            &c,
            &drive,
            &internal,
            &engaged,
            (&v0, &acc),
            (&mass, &hv, &q),
        );
        for k in 0..m.truss.geom.n {
            if self.state.latched[k] && !was_latched[k] {
                self.pending_events.push(Event {
                    time: t_new,
                    cell: Some(k),
                    message: format!("cell {} locked", k + 1),
                });
            }
        }
        if !self.state.theta.iter().all(|x| x.is_finite()) {
            return Err(Divergence {
                time: t_new,
                step: self.macro_steps,
                element: 0,
                reason: "truss state is not finite".into(),
            });
        }
        self.macro_steps += 1;
        self.progress
            .update(&self.state, t_new, m.drive.stall_speed);
        if self.motor_started.is_none() && m.drive.should_start(t_new, &self.progress) {
            self.motor_started = Some(t_new);
            self.pending_events.push(Event {
                time: t_new,
                cell: None,
                message: "motor started".into(),
            });
        }
        self.last_net_force = q_net;
        // Targets for the next macro step, set now so that a record taken between macro
        // steps sees the anchors where the joints are (and the net backend can reuse the
        // force evaluation of that record for its next substep).
        self.aim_anchors(m, net);
        self.last_drive = drive;
        Ok(())
    }

    /// Energy bookkeeping of one truss step from velocity v0 with accelerations `acc`
    /// (state already advanced): every force's work is taken over the step's mean
    /// velocity v = (v0 + v1) / 2, the pairing under which symplectic Euler's kinetic
    /// energy change is exactly h F . v for a constant mass matrix. The closure and the
    /// engaged locks are integrated implicitly: their applied force is recovered from the
    /// step (M a + h_v minus the explicit forces), and what its work falls short of their
    /// stored-energy change is counted as dissipated (physical damping plus the implicit
    /// spring's numerical dissipation, which a lock impact under a strong drive makes
    /// large). Pairing the explicit works with the start velocity instead (the earlier
    /// bookkeeping) left -6.5% of the work unaccounted on the calibrated scenario, all of
    /// it at the lock impacts, where v changes most within a step.
    #[allow(clippy::too_many_arguments)]
    fn account(
        &mut self,
        m: &AntennaModel,
        c: &Configuration,
        drive: &DriveOutput,
        internal: &crate::truss::dynamics::InternalForces,
        engaged: &[bool],
        (v0, acc): (&[f64], &[f64]),
        (mass, hv, q): (&nalgebra::DMatrix<f64>, &[f64], &[f64]),
    ) {
        let h = self.h;
        let n = m.truss.geom.n;
        let dofs = m.truss.dofs();
        let vbar: Vec<f64> = (0..dofs).map(|k| v0[k] + 0.5 * h * acc[k]).collect();
        let dot = |f: &[f64]| -> f64 { f.iter().zip(&vbar).map(|(a, b)| a * b).sum() };
        self.energy.work_springs += h * dot(&drive.elastic_q);
        self.energy.work_cable += h * dot(&drive.cable_q);
        // The hinge and spring damping are taken implicitly (`TrussModel::step`): the
        // torque applied is -c v1 at the new rate, while q holds -c v0.
        let v1: Vec<f64> = (0..dofs).map(|k| v0[k] + h * acc[k]).collect();
        let damping: Vec<f64> = (0..n)
            .map(|k| -(m.truss.joint_damping + drive.damping_coefficient[k]) * v1[k])
            .collect();
        self.energy.dissipated -= h * dot(&damping);
        // The stiff force applied: M a + h_v is the total, minus every other force (q
        // without the internal forces and the springs' start-rate damping, plus the
        // damping as applied).
        let applied = mass * nalgebra::DVector::from_column_slice(acc);
        let stiff: Vec<f64> = (0..dofs)
            .map(|k| {
                let (damping_k, start_k) = if k < n {
                    (damping[k], -drive.damping_coefficient[k] * v0[k])
                } else {
                    (0.0, 0.0)
                };
                applied[k] + hv[k] - (q[k] - internal.q[k] - start_k + damping_k)
            })
            .collect();
        let c_new = m.truss.geom.configure(&self.state.theta);
        let after = m.truss.internal_forces(&c_new, &self.state);
        let stored_change = after.closure_energy + after.lock_energy
            - internal.closure_energy
            - internal.lock_energy;
        let stops = -h * dot(&stiff) - stored_change;
        self.energy.dissipated += stops;
        // Their physical damping at this pairing: C v1 . v over the step.
        let mut physical = 0.0;
        for k in 0..n {
            if engaged[k] {
                physical += h * m.truss.lock_damping * v1[k] * vbar[k];
            }
        }
        let gap_rate = |v: &[f64]| -> [f64; 3] {
            [0, 1, 2].map(|i| (0..n).map(|k| c.a[k][i] * v[k]).sum::<f64>())
        };
        let (g1, gbar) = (gap_rate(&v1), gap_rate(&vbar));
        physical += h * m.truss.closure_damping * (0..3).map(|i| g1[i] * gbar[i]).sum::<f64>();
        self.energy.stops_numerical += stops - physical;
    }

    /// Sets the net's anchor motion for the next macro step: from where the joints are now
    /// to where a predictor step of the truss puts them at the end of the step, along the
    /// chord (constant velocity).
    ///
    /// Why a predictor: the net's anchors must travel over the macro step the way the
    /// truss's joints do, or the anchor springs do work that neither side accounts for.
    /// Sending the joints' velocity at the step start (the earlier schedule) makes the
    /// anchors lag the truss by one velocity update: symplectic Euler moves the joints
    /// by H times the new velocity, so the targets jumped by H (v_new - v_old) at every
    /// reset, and the springs' energy jumped with them. Under a strong drive that was -15%
    /// of the work at 10 substeps (-11% at dt/2, first order in H). The predictor is the
    /// truss step itself with the net's reaction of the previous macro step in place of
    /// the unknown one, so what is left of the jump is H^2 M^-1 J^T times the change of
    /// the averaged reaction between two macro steps, second order; the chord also takes
    /// the joints' curvature out of the anchor path.
    pub fn aim_anchors(&mut self, m: &AntennaModel, net: &mut dyn NetBackend) {
        let t = self.time();
        let c = m.truss.geom.configure(&self.state.theta);
        let drive = m
            .drive
            .evaluate(&m.truss.geom, &c, &self.state, t, self.motor_started);
        let internal = m.truss.internal_forces(&c, &self.state);
        let q: Vec<f64> = (0..m.truss.dofs())
            .map(|k| {
                drive.q.get(k).copied().unwrap_or(0.0)
                    + internal.q[k]
                    + self.last_net_force.get(k).copied().unwrap_or(0.0)
            })
            .collect();
        let mut predicted = self.state.clone();
        // A predictor step that cannot be solved leaves the anchors where they were aimed:
        // the macro step that follows solves the same matrix and reports the failure.
        if m.truss
            .step(
                &c,
                &mut predicted,
                &q,
                &drive.damping_coefficient,
                self.h,
                t + self.h,
            )
            .is_err()
            || m.anchor_joints.is_empty()
        {
            return;
        }
        let (p, _) = anchor_motion(m, &c, &self.state);
        let c_end = m.truss.geom.configure(&predicted.theta);
        let (p_end, _) = anchor_motion(m, &c_end, &predicted);
        let v: Vec<[f64; 3]> = p
            .iter()
            .zip(&p_end)
            .map(|(a, b)| [0, 1, 2].map(|i| (b[i] - a[i]) / self.h))
            .collect();
        net.set_anchor_motion(&p, &v);
    }

    /// Stored truss energy: kinetic, closure and lock penalties [J].
    pub fn stored_energy(&self, m: &AntennaModel) -> (f64, f64, f64) {
        let c = m.truss.geom.configure(&self.state.theta);
        let ke = m.truss.kinetic_energy(&c, &self.state);
        let i = m.truss.internal_forces(&c, &self.state);
        (ke, i.closure_energy, i.lock_energy)
    }

    /// Whether every cell has locked.
    pub fn all_locked(&self) -> bool {
        self.state.latched.iter().all(|l| *l)
    }
}
