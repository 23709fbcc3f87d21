//! Limits on the work a scenario may ask for: a finite, positive stable bound, and at most
//! [`MAX_STEPS`] substeps for the run and for the fold of an antenna.
//!
//! Without them a step count computed as `(duration / dt).ceil() as u64` saturates at
//! u64::MAX for `--until 1e300`, a subnormal dt or a stiffness of 1e300 (the run then never
//! ends), and a NaN bound lets any dt through (`dt > NaN` is false).

use crate::net::admit::num;
use crate::net::stable_dt::StableStep;
use crate::scenario::ScenarioError;

/// Most substeps one run (or one fold) may take: 1e10, about a day of a small net on one
/// core (~1e5 substeps/s); more means a dt far below what the physics needs or a span far
/// beyond it. The time t = n dt also stays exact to ~1e-6 relative at this count.
pub const MAX_STEPS: u64 = 10_000_000_000;

/// Checks that the stable bound is a positive number or truly infinite (no stiffness).
pub fn check_bound(stable: &StableStep) -> Result<(), ScenarioError> {
    let b = stable.dt_max;
    if b > 0.0 && (b.is_finite() || stable.omega_max == 0.0) {
        return Ok(());
    }
    Err(ScenarioError::new(
        "simulation.dt",
        format!(
            "the stable step bound is {} (omega_max {}, set by {}): a stiffness or damping of the model is out of range",
            num(b),
            num(stable.omega_max),
            stable.limited_by
        ),
    ))
}

/// Number of substeps covering `duration` with step `dt` in macro steps of `k` substeps,
/// refused beyond [`MAX_STEPS`]; the key named is `duration_key` when even the stable
/// bound `dt_max` could not cover the span in that many steps, else `dt_key`.
pub fn substeps(
    duration: f64,
    dt: f64,
    dt_max: f64,
    k: u64,
    dt_key: &str,
    duration_key: &str,
) -> Result<u64, ScenarioError> {
    let k = k.max(1);
    let macro_steps = ((duration / (dt * k as f64)) - 1e-9).ceil().max(1.0);
    let total = macro_steps * k as f64;
    if total.is_finite() && total <= MAX_STEPS as f64 {
        return Ok(macro_steps as u64 * k);
    }
    // The span is to blame if even the stable bound could not cover it; else the dt.
    let at_bound = duration / dt_max.min(f64::MAX);
    let key = if at_bound <= MAX_STEPS as f64 {
        dt_key
    } else {
        duration_key
    };
    Err(ScenarioError::new(
        key,
        format!(
            "{} s with dt = {} s needs {} substeps; at most {MAX_STEPS:e} are allowed (shorten the span or raise dt)",
            num(duration),
            num(dt),
            num(total)
        ),
    ))
}

/// Substeps of the fold of an antenna (drive to theta0 at `rate`, then settle), refused
/// beyond [`MAX_STEPS`] with the key `fold.rate` or `fold.settle`.
pub fn fold_substeps(
    span: f64,
    rate: f64,
    settle: f64,
    h: f64,
    k: u64,
) -> Result<u64, ScenarioError> {
    let fold = (span / rate / h).ceil();
    let rest = (settle / h).ceil();
    let total = (fold + rest) * k.max(1) as f64;
    if total.is_finite() && total <= MAX_STEPS as f64 {
        return Ok(total as u64);
    }
    let key = if !(fold.is_finite()) || fold >= rest {
        "fold.rate"
    } else {
        "fold.settle"
    };
    Err(ScenarioError::new(
        key,
        format!(
            "folding {} rad at {} rad/s and settling {} s with macro step {} s needs {} substeps; at most {MAX_STEPS:e} are allowed",
            num(span),
            num(rate),
            num(settle),
            num(h),
            num(total)
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_counts_never_saturate() {
        // Every finite span/dt pair either counts exactly or is refused: no u64::MAX.
        for (d, dt) in [(1e300, 1e-3), (1.0, 1e-320), (1.0, 5e-324), (1e10, 1e-10)] {
            assert!(substeps(d, dt, 1e-3, 1, "simulation.dt", "simulation.duration").is_err());
        }
        assert_eq!(substeps(1.0, 0.25, 0.3, 1, "a", "b").unwrap(), 4);
        assert_eq!(substeps(1.0, 0.1, 0.3, 3, "a", "b").unwrap(), 12);
        let e = substeps(1.0, 1e-320, 1e-3, 1, "simulation.dt", "simulation.duration");
        assert_eq!(e.unwrap_err().key, "simulation.dt");
        let e = substeps(1e300, 1e-3, 1e-3, 1, "simulation.dt", "--until").unwrap_err();
        assert_eq!(e.key, "--until");
        assert!(e.message.contains("1e300"), "{}", e.message);
    }

    #[test]
    fn fold_counts_are_bounded() {
        let e = fold_substeps(1.0, 1e-300, 0.1, 1e-3, 4).unwrap_err();
        assert_eq!(e.key, "fold.rate");
        let e = fold_substeps(1.0, 1.0, 1e300, 1e-3, 4).unwrap_err();
        assert_eq!(e.key, "fold.settle");
        assert_eq!(fold_substeps(1.0, 1.0, 1.0, 0.5, 2).unwrap(), 8);
    }

    #[test]
    fn nan_or_zero_bounds_are_refused() {
        let mk = |dt_max: f64, omega_max: f64| StableStep {
            omega_max,
            gamma: 0.0,
            dt_max,
            limited_by: "x".into(),
        };
        assert!(check_bound(&mk(f64::NAN, f64::NAN)).is_err());
        assert!(check_bound(&mk(f64::INFINITY, f64::INFINITY)).is_err());
        assert!(check_bound(&mk(0.0, 1.0)).is_err());
        assert!(check_bound(&mk(f64::INFINITY, 0.0)).is_ok());
        assert!(check_bound(&mk(1e-3, 1e3)).is_ok());
    }
}
