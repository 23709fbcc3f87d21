//! The fold procedure (model.md section 5): start from the deployed antenna with its
//! pretensioned net, drive every theta at one identical rate from the lock angle down to
//! theta_0 with heavy damping on the net, let it settle, and take that state as the start
//! of the deployment. Cables pass through each other (no contact).

use super::build::AntennaModel;
use super::schedule::anchor_motion;
use crate::solver::{Divergence, NetBackend};
use crate::truss::dynamics::TrussState;

/// Runs the fold on `net` (whose model should carry the fold damping), macro step h with
/// `substeps` net substeps each. Returns the folded truss state (at rest).
pub fn fold(
    m: &AntennaModel,
    net: &mut dyn NetBackend,
    h: f64,
    substeps: u64,
    rate: f64,
    settle: f64,
) -> Result<TrussState, Divergence> {
    let n = m.truss.geom.n;
    let start = m.truss.lock_angle;
    let span = start - m.theta0;
    let fold_time = span / rate;
    let steps = (fold_time / h).ceil() as u64 + (settle / h).ceil() as u64;
    let mut state = TrussState::synchronous(n, start);
    for i in 0..steps {
        let t = i as f64 * h;
        let (theta, rate_now) = if t < fold_time {
            (start - rate * t, -rate)
        } else {
            (m.theta0, 0.0)
        };
        state.theta = vec![theta; n];
        state.theta_dot = vec![rate_now; n];
        if !m.anchor_joints.is_empty() {
            let c = m.truss.geom.configure(&state.theta);
            let (p, v) = anchor_motion(m, &c, &state);
            net.set_anchor_motion(&p, &v);
            net.advance(substeps)?;
            let _ = net.take_anchor_reactions();
        }
    }
    Ok(TrussState::synchronous(n, m.theta0))
}
