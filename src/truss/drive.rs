//! The drive (docs/model.md section 2): torsional springs, the motor-driven cable and the
//! pulley-by-pulley friction attenuation.
//!
//! Springs: tau_k = K (alpha_0 - theta_k) - c theta-dot_k while theta_k < spring_end, two per
//! cell (Q_k += 2 tau_k; the paper's "+c" sign adds energy and is corrected). The
//! equivalent diagonal force F = 2 tau d / (L1 L2 sin theta) (paper Eq. 21) is logged.
//! Cable: the motor pulls the U_1 end with F_m; along the zig-zag U_1 -> D_2 -> U_3 ... each
//! pulley at a shared joint attenuates F_{k+1} = (R - f cos(beta/2)) / (R + f cos(beta/2)) F_k
//! (paper Eq. 31, f = u d), beta the angle between the two cable branches from the current
//! geometry. The tension F_k in diagonal k gives Q_k += F_k L1 L2 sin theta_k / d_k.

use super::dynamics::TrussState;
use super::kinematics::{Configuration, TrussGeometry};
use crate::scenario::antenna::MotorSpec;

/// Static drive parameters.
#[derive(Clone, Debug)]
pub struct DriveModel {
    /// Spring stiffness K [N m/rad].
    pub spring_stiffness: f64,
    /// Spring free angle alpha_0 [rad].
    pub spring_free_angle: f64,
    /// Spring damping c [N m s/rad].
    pub spring_damping: f64,
    /// Springs act while theta < spring_end [rad].
    pub spring_end: f64,
    /// Motor profile.
    pub motor: MotorSpec,
    /// Fixed motor start time [s], if any.
    pub motor_start_time: Option<f64>,
    /// Stall speed [rad/s].
    pub stall_speed: f64,
    /// Earliest stall check [s].
    pub stall_after: f64,
    /// Persistence of the stall criterion [s].
    pub stall_hold: f64,
    /// Pulley radius R [m].
    pub pulley_radius: f64,
    /// Bearing friction coefficient f = u d [m].
    pub friction: f64,
    /// Per-pulley factor on f (pulley k between diagonals k and k+1); empty: all 1.
    pub pulley_friction_scale: Vec<f64>,
}

/// Deployment progress for the stall criterion: the largest mean cell angle reached and
/// the last time a new maximum was reached at a mean rate of at least `stall_speed`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Largest mean cell angle so far [rad].
    pub max_mean_angle: f64,
    /// Last time of progress [s].
    pub time: f64,
}

impl Progress {
    /// Progress at the start of a run from `s` at time t.
    pub fn start(s: &TrussState, t: f64) -> Progress {
        Progress {
            max_mean_angle: s.theta.iter().sum::<f64>() / s.theta.len().max(1) as f64,
            time: t,
        }
    }

    /// Updates with the state `s` at time t.
    pub fn update(&mut self, s: &TrussState, t: f64, stall_speed: f64) {
        let n = s.theta.len().max(1) as f64;
        let mean = s.theta.iter().sum::<f64>() / n;
        if mean > self.max_mean_angle {
            self.max_mean_angle = mean;
            if s.theta_dot.iter().sum::<f64>() / n >= stall_speed {
                self.time = t;
            }
        }
    }
}

/// What the drive does at one instant.
#[derive(Clone, Debug, Default)]
pub struct DriveOutput {
    /// Generalized drive force per cell [N m].
    pub q: Vec<f64>,
    /// Torque of one spring per cell [N m] (0 outside the active range).
    pub spring_torque: Vec<f64>,
    /// Equivalent diagonal force of the two springs, Eq. 21 [N].
    pub equivalent_force: Vec<f64>,
    /// Cable tension in each diagonal [N].
    pub cable_tension: Vec<f64>,
    /// Attenuation factor of each pulley (between diagonal k and k+1), n-1 values.
    pub attenuation: Vec<f64>,
    /// Motor force F_m [N].
    pub motor_force: f64,
    /// Power of the springs' elastic torque [W].
    pub spring_power: f64,
    /// Power dissipated by the springs' damping [W].
    pub spring_dissipation: f64,
    /// Power of the cable tensions on the truss [W].
    pub cable_power: f64,
    /// Generalized force of the springs' elastic torque per cell [N m].
    pub elastic_q: Vec<f64>,
    /// The springs' damping coefficient per cell, 2c while the spring acts, else 0
    /// [N m s/rad]. `q` (and `spring_torque`, `equivalent_force`) hold the damping torque
    /// at the step-start rate, -coefficient x theta-dot; `TrussModel::step` takes the
    /// damping implicitly, so the torque it applies is that of the new rate.
    pub damping_coefficient: Vec<f64>,
    /// Generalized force of the cable per cell [N m].
    pub cable_q: Vec<f64>,
}

fn angle_between(u: [f64; 3], v: [f64; 3]) -> f64 {
    let d = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
    let nu = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
    let nv = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    (d / (nu * nv)).clamp(-1.0, 1.0).acos()
}

impl DriveModel {
    /// Per-pulley factor of Eq. 31 for branch angle beta.
    pub fn pulley_factor(&self, beta: f64) -> f64 {
        let fc = self.friction * (0.5 * beta).cos();
        (self.pulley_radius - fc) / (self.pulley_radius + fc)
    }

    /// [`Self::pulley_factor`] of pulley `k` (0-based), with its friction scale.
    pub fn pulley_factor_at(&self, k: usize, beta: f64) -> f64 {
        let scale = self.pulley_friction_scale.get(k).copied().unwrap_or(1.0);
        let fc = self.friction * scale * (0.5 * beta).cos();
        (self.pulley_radius - fc) / (self.pulley_radius + fc)
    }

    /// Branch angle at the pulley joining diagonals k and k+1.
    pub fn branch_angle(&self, g: &TrussGeometry, c: &Configuration, k: usize) -> f64 {
        let (s0, p) = g.diagonal_ends(c, k);
        let (_, e1) = g.diagonal_ends(c, k + 1);
        angle_between(
            [s0[0] - p[0], s0[1] - p[1], s0[2] - p[2]],
            [e1[0] - p[0], e1[1] - p[1], e1[2] - p[2]],
        )
    }

    /// Rate at which the cable is reeled in: minus the rate of the summed diagonal lengths [m/s].
    pub fn reel_speed(&self, g: &TrussGeometry, s: &TrussState) -> f64 {
        -(0..g.n)
            .map(|k| g.diagonal_rate(s.theta[k]) * s.theta_dot[k])
            .sum::<f64>()
    }

    /// Motor force at time t given when the motor started.
    pub fn motor_force(&self, t: f64, started: Option<f64>, reel_speed: f64) -> f64 {
        let Some(t0) = started else { return 0.0 };
        match self.motor {
            MotorSpec::Constant { force } => force,
            MotorSpec::Ramp { force, ramp_time } => force * ((t - t0) / ramp_time).clamp(0.0, 1.0),
            MotorSpec::Speed {
                speed,
                force_limit,
                gain,
            } => (gain * (speed - reel_speed)).clamp(0.0, force_limit),
        }
    }

    /// Whether the motor should start at time t (fixed time, or the spring phase has
    /// stalled), given the deployment progress `p` recorded so far.
    ///
    /// Stalled means: the ring has made no progress for `stall_hold` seconds, progress being
    /// a new maximum of the mean cell angle reached while the mean rate is at least
    /// `stall_speed` (creeping slower than that does not count). The earlier criterion,
    /// every |theta-dot| below `stall_speed` at one macro step, also held at a turning
    /// point, where a taut net stops the ring and pulls it back; whether a macro step fell
    /// into that short window depended on dt (at dt/2 the motor started at the turning
    /// point and the ring jammed). The progress time is where a smooth function of the state
    /// crosses a threshold, so the start time moves by O(H) with the step.
    pub fn should_start(&self, t: f64, p: &Progress) -> bool {
        match self.motor_start_time {
            Some(t0) => t >= t0,
            None => t >= self.stall_after && t - p.time >= self.stall_hold,
        }
    }

    /// Evaluates springs, motor and pulleys.
    pub fn evaluate(
        &self,
        g: &TrussGeometry,
        c: &Configuration,
        s: &TrussState,
        t: f64,
        started: Option<f64>,
    ) -> DriveOutput {
        let n = g.n;
        let mut out = DriveOutput {
            q: vec![0.0; n],
            spring_torque: vec![0.0; n],
            equivalent_force: vec![0.0; n],
            cable_tension: vec![0.0; n],
            attenuation: vec![1.0; n.saturating_sub(1)],
            elastic_q: vec![0.0; n],
            damping_coefficient: vec![0.0; n],
            cable_q: vec![0.0; n],
            ..Default::default()
        };
        for k in 0..n {
            let (th, w) = (s.theta[k], s.theta_dot[k]);
            if th < self.spring_end {
                let elastic = self.spring_stiffness * (self.spring_free_angle - th);
                let tau = elastic - self.spring_damping * w;
                out.spring_torque[k] = tau;
                out.q[k] += 2.0 * tau;
                out.equivalent_force[k] =
                    2.0 * tau * g.diagonal_length(th) / (g.l1 * g.l2 * th.sin());
                out.spring_power += 2.0 * elastic * w;
                out.elastic_q[k] = 2.0 * elastic;
                out.damping_coefficient[k] = 2.0 * self.spring_damping;
                out.spring_dissipation += 2.0 * self.spring_damping * w * w;
            }
        }
        out.motor_force = self.motor_force(t, started, self.reel_speed(g, s));
        let mut tension = out.motor_force;
        for k in 0..n {
            if k > 0 {
                let eta = self.pulley_factor_at(k - 1, self.branch_angle(g, c, k - 1));
                out.attenuation[k - 1] = eta;
                tension *= eta;
            }
            out.cable_tension[k] = tension;
            let th = s.theta[k];
            let qk = tension * g.l1 * g.l2 * th.sin() / g.diagonal_length(th);
            out.q[k] += qk;
            out.cable_q[k] = qk;
            out.cable_power += qk * s.theta_dot[k];
        }
        out
    }
}
