//! The fold procedure (docs/model.md section 5): start from the deployed antenna with its
//! pretensioned net, drive every theta at one identical rate from the lock angle down to
//! theta_0 with heavy damping on the net, let it settle, and take that state as the start
//! of the deployment. Cables pass through each other (no contact).
//!
//! The fold is done about the ring's mass centroid: the root is translated so that the
//! centroid of the truss joints stays where it is in the deployed design state. The net's
//! fold damping acts on absolute velocities, so with the root held still (the earlier
//! procedure) the whole ring drifted sideways under the net while it contracted, the
//! damping dragged the net behind it, and the stowed net ended ~0.2 m off the ring axis:
//! a symmetric design folded to an asymmetric state (theta spread at first lock 14 mrad
//! without friction). About the centroid, a synchronous fold is a pure dihedral-symmetric
//! contraction, the damping forces share that symmetry, and so does the folded net. The
//! folded truss keeps the root translation (`TrussState::base`) at which the fold ended.

use super::build::AntennaModel;
use super::schedule::anchor_motion;
use crate::error::HoopError;
use crate::solver::NetBackend;
use crate::truss::dynamics::{TrussModel, TrussState};
use std::sync::atomic::{AtomicBool, Ordering};

/// Mass centroid of the truss joints of a synchronous state at `theta` with the root at
/// the origin, and its rate per unit d theta / dt (all cells at rate 1) [m, m/s].
pub fn synchronous_centroid(truss: &TrussModel, theta: f64) -> ([f64; 3], [f64; 3]) {
    let n = truss.geom.n;
    let c = truss.geom.configure(&vec![theta; n]);
    let mut s = TrussState::synchronous(n, theta);
    s.theta_dot = vec![1.0; n];
    let total: f64 = truss.mass.iter().sum();
    let (mut p, mut v) = ([0.0; 3], [0.0; 3]);
    for (j, m) in truss.mass.iter().enumerate() {
        let u = c.upper[j];
        // Root velocity is zero in `s`, so this is d U_j / d theta at unit rate.
        let w = truss.joint_velocity(&c, &s, j);
        for i in 0..3 {
            p[i] += m * u[i] / total;
            v[i] += m * w[i] / total;
        }
    }
    (p, v)
}

/// Root translation (and its velocity at fold rate `rate`, theta decreasing) that keeps
/// the joints' centroid of a synchronous state at `theta` where it is at `reference`.
fn centring(truss: &TrussModel, theta: f64, reference: f64, rate: f64) -> ([f64; 3], [f64; 3]) {
    let (c_ref, _) = synchronous_centroid(truss, reference);
    let (c, dc) = synchronous_centroid(truss, theta);
    (
        [0, 1, 2].map(|i| c_ref[i] - c[i]),
        // d/dt (c_ref - c(theta)) = -dc/dtheta * theta_dot, theta_dot = -rate.
        [0, 1, 2].map(|i| dc[i] * rate),
    )
}

/// Runs the fold on `net` (whose model should carry the fold damping), macro step h with
/// `substeps` net substeps each. Returns the folded truss state (at rest, root translated
/// so that the joints' centroid is where it was deployed).
///
/// `stop` is polled before every macro step: a fine net's fold takes minutes, and a
/// signal (Ctrl-C, a scheduler's SIGTERM) must end it as promptly as it ends the run
/// loop, with [`HoopError::Interrupted`] (nothing folded, nothing to cache). A divergence
/// is [`HoopError::Diverged`] with stage "fold".
pub fn fold(
    m: &AntennaModel,
    net: &mut dyn NetBackend,
    (h, substeps): (f64, u64),
    (rate, settle): (f64, f64),
    stop: &AtomicBool,
) -> Result<TrussState, HoopError> {
    let n = m.truss.geom.n;
    let start = m.truss.lock_angle;
    let span = start - m.theta0;
    let fold_time = span / rate;
    let steps = (fold_time / h).ceil() as u64 + (settle / h).ceil() as u64;
    let mut state = TrussState::synchronous(n, start);
    for i in 0..steps {
        let t = i as f64 * h;
        if stop.load(Ordering::Relaxed) {
            return Err(HoopError::Interrupted {
                stage: "fold",
                signal: crate::signals::received().unwrap_or(2),
                time: t,
                total: steps as f64 * h,
            });
        }
        let (theta, rate_now) = if t < fold_time {
            (start - rate * t, rate)
        } else {
            (m.theta0, 0.0)
        };
        state.theta = vec![theta; n];
        state.theta_dot = vec![-rate_now; n];
        if !m.anchor_joints.is_empty() {
            let c = m.truss.geom.configure(&state.theta);
            let (shift, shift_vel) = centring(&m.truss, theta, start, rate_now);
            // `state` has a zero root translation and velocity, so anchor_motion gives
            // the joints relative to the root; the centring moves them all alike.
            let (mut p, mut v) = anchor_motion(m, &c, &state);
            for (pi, vi) in p.iter_mut().zip(v.iter_mut()) {
                for k in 0..3 {
                    pi[k] += shift[k];
                    vi[k] += shift_vel[k];
                }
            }
            net.set_anchor_motion(&p, &v);
            net.advance(substeps)
                .map_err(|divergence| HoopError::Diverged {
                    stage: "fold",
                    divergence,
                })?;
            let _ = net.take_anchor_reactions();
        }
    }
    let mut folded = TrussState::synchronous(n, m.theta0);
    folded.base = centring(&m.truss, m.theta0, start, 0.0).0;
    Ok(folded)
}

/// Version stamp of a fold result: the package version plus the fold procedure's
/// revision, so that a fold cache written by an earlier procedure (root held still) is
/// never reused.
pub fn cache_version() -> String {
    format!("{}+fold-centroid", env!("CARGO_PKG_VERSION"))
}
