//! A backend's clock: the time after n steps of a fixed dt.
//!
//! Why a type: each backend computes its time from its step count (t = n dt, no drift
//! from summing dt), which is right only while the count and the time belong to one step
//! size. A state handed over by a run at another step (the explicit net's fold or
//! deployment continued on the implicit net, h = 8-280 explicit steps) carries that run's
//! count; t = n h then put the implicit net hundreds of seconds ahead (6 s into a
//! deployment became 245 s), and with it the anchors' linear targets p + v (t - t0),
//! which pulled the net by metres. The clock keeps the time it was handed as its origin
//! whenever that time is not its own n dt, and counts from there.

/// t = origin_t + (n - origin_n) dt; the origin is (0, 0) unless a state set it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepClock {
    origin_t: f64,
    origin_n: u64,
}

impl StepClock {
    /// Counting from t = 0 at step 0.
    pub const ZERO: StepClock = StepClock {
        origin_t: 0.0,
        origin_n: 0,
    };

    /// The clock of a backend at step `dt` handed `time` after `steps` steps: (0, 0) when
    /// `time` is exactly `steps` x `dt` (a state this step size wrote: a resume then
    /// repeats the uninterrupted run's clock bit for bit), else `time` at `steps`.
    pub fn handed(time: f64, steps: u64, dt: f64) -> StepClock {
        if steps as f64 * dt == time {
            StepClock::ZERO
        } else {
            StepClock {
                origin_t: time,
                origin_n: steps,
            }
        }
    }

    /// The time after `steps` steps of `dt`.
    /// At the origin (0, 0) this is exactly n dt (0.0 + x is x).
    pub fn at(&self, steps: u64, dt: f64) -> f64 {
        self.origin_t + steps.saturating_sub(self.origin_n) as f64 * dt
    }
}

#[cfg(test)]
mod tests {
    use super::StepClock;

    #[test]
    fn a_clock_counts_from_zero_and_keeps_a_foreign_origin() {
        let dt = 2.443e-5;
        assert_eq!(StepClock::ZERO.at(1000, dt), 1000.0 * dt);
        // A state this step size wrote: the same clock as the uninterrupted run.
        let own = StepClock::handed(245_536.0 * dt, 245_536, dt);
        assert_eq!(own, StepClock::ZERO);
        assert_eq!(own.at(245_537, dt), 245_537.0 * dt);
        // The explicit run's state at t = 5.99996 s (245 536 steps of 2.443e-5 s) on a
        // backend at h = 1e-3 s: one step later it is t + h, not 245.537 s.
        let t = 245_536.0 * dt;
        let foreign = StepClock::handed(t, 245_536, 1e-3);
        assert_eq!(foreign.at(245_536, 1e-3), t);
        assert!((foreign.at(245_537, 1e-3) - (t + 1e-3)).abs() < 1e-15);
        assert!((foreign.at(245_536 + 1000, 1e-3) - (t + 1.0)).abs() < 1e-12);
    }
}
