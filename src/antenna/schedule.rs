//! The co-simulation schedule (model.md section 4): a macro step H = K dt. The host sends
//! the anchored joints' positions and velocities at the macro-step start; the net backend
//! runs K substeps with the anchors moving linearly and returns the time-averaged anchor
//! reactions; the host then advances theta over H with the springs, the motor cable, the
//! closure, the locks and the net reactions. CPU and GPU backends follow the same schedule.

use super::build::AntennaModel;
use crate::net::generator::Joint;
use crate::solver::{Divergence, NetBackend};
use crate::truss::drive::DriveOutput;
use crate::truss::dynamics::TrussState;
use crate::truss::kinematics::Configuration;

/// Energy flows of the truss side, integrated over macro steps [J].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrussEnergy {
    /// Work of the springs' elastic torque.
    pub work_springs: f64,
    /// Work of the drive cable on the truss.
    pub work_cable: f64,
    /// Dissipated by spring, closure and lock damping.
    pub dissipated: f64,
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
    for (j, drop) in m.anchor_joints.iter().zip(&m.anchor_drops) {
        let (idx, upper) = match *j {
            Joint::Upper(i) => (i, true),
            Joint::Lower(i) => (i, false),
        };
        let mut at = m.truss.joint_position(c, s, idx, upper);
        at[2] -= drop;
        p.push(at);
        v.push(m.truss.joint_velocity(c, s, idx));
    }
    (p, v)
}

impl AntennaRun {
    /// A run starting from `state` at time 0 with macro step h.
    pub fn new(state: TrussState, h: f64) -> AntennaRun {
        AntennaRun {
            state,
            motor_started: None,
            macro_steps: 0,
            h,
            energy: TrussEnergy::default(),
            pending_events: Vec::new(),
            last_drive: DriveOutput::default(),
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
            m.truss
                .add_point_force(c, idx, [-r[0], -r[1], -r[2]], &mut q);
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
        self.energy.work_springs += drive.spring_power * self.h;
        self.energy.work_cable += drive.cable_power * self.h;
        self.energy.dissipated += (drive.spring_dissipation + internal.dissipation) * self.h;
        let was_latched = self.state.latched.clone();
        let t_new = t + self.h;
        m.truss.step(&c, &mut self.state, &q, self.h, t_new);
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
        if !m.anchor_joints.is_empty() {
            // Targets for the next macro step, set now so that a record taken between
            // macro steps sees the anchors where the joints are (and the net backend can
            // reuse the force evaluation of that record for its next substep).
            let c_new = m.truss.geom.configure(&self.state.theta);
            let (p, v) = anchor_motion(m, &c_new, &self.state);
            net.set_anchor_motion(&p, &v);
        }
        if self.motor_started.is_none() && m.drive.should_start(t_new, &self.state) {
            self.motor_started = Some(t_new);
            self.pending_events.push(Event {
                time: t_new,
                cell: None,
                message: "motor started".into(),
            });
        }
        self.last_drive = drive;
        Ok(())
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
