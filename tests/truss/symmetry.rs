//! Symmetry of the truss alone without friction, from a synchronous start.
//!
//! The floating chain cut at vertical 1 is mirror-symmetric (cell k <-> cell n+1-k), so
//! theta_k = theta_{n+1-k} must hold to rounding (bound 1e-9 rad) at any closure stiffness.
//! Full synchrony (all theta equal) is a property of the closed ring: synchronous expansion
//! needs a hoop force through every vertical, and the compliant closure at the cut carries
//! it only by opening by about F_hoop / k_c, which breaks the cyclic symmetry by O(1/k_c).
//! The closure is integrated implicitly (Woodbury, no ill-conditioning), so a near-rigid
//! ring is affordable at the same step: at k_c = 2e12 N/m all theta stay equal to 1e-9 rad
//! through the whole deployment, and the spread falls as 1/k_c (a hundredfold stiffer
//! closure: spread 100x smaller within a factor 2), i.e. the model converges to the ideal
//! closed ring and the spread at the scenario's k_c (stated: < 5e-3 rad, gap < 1e-3 m) is
//! the closure's compliance, not a bug.

use super::common::*;
use hoopsim::antenna::schedule::AntennaRun;
use hoopsim::solver::run::{Overrides, Prepared};
use hoopsim::truss::dynamics::TrussState;

/// (max mirror asymmetry, max spread, max closure gap, lock time) of a frictionless run.
fn run(kc: &str) -> (f64, f64, f64, f64) {
    let text = truss_alone(&[
        ("friction_factor = 0.015", "friction_factor = 0.0"),
        (
            "closure_stiffness = 2.0e6",
            &format!("closure_stiffness = {kc}"),
        ),
    ]);
    let prep = Prepared::from_text(&text, &Overrides::default()).unwrap();
    let a = prep.antenna.as_ref().unwrap();
    let n = a.truss.geom.n;
    let mut net = prep.cpu_backend().unwrap();
    let mut run = AntennaRun::new(
        TrussState::synchronous(n, a.theta0),
        prep.dt * a.substeps as f64,
    );
    let (mut mirror, mut spread_max, mut gap_max) = (0.0f64, 0.0f64, 0.0f64);
    while !run.all_locked() && run.time() < 30.0 {
        run.macro_step(a, net.as_mut(), a.substeps as u64).unwrap();
        let th = &run.state.theta;
        for k in 0..n {
            mirror = mirror.max((th[k] - th[n - 1 - k]).abs());
        }
        let spread = th.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - th.iter().cloned().fold(f64::INFINITY, f64::min);
        spread_max = spread_max.max(spread);
        let g = a.truss.geom.closure_gap(&a.truss.geom.configure(th));
        gap_max = gap_max.max((g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt());
    }
    assert!(run.all_locked(), "the ring must reach full deployment");
    assert!(
        run.motor_started.is_some(),
        "the motor phase must be exercised"
    );
    (mirror, spread_max, gap_max, run.time())
}

#[test]
fn frictionless_synchronous_start_keeps_the_symmetries() {
    let (mirror, spread, gap, t) = run("2.0e6");
    let (mirror_10, spread_10, gap_10, _) = run("2.0e10");
    let (mirror_12, spread_12, gap_12, _) = run("2.0e12");
    eprintln!(
        "k_c 2e6: locked at {t:.3} s, mirror {mirror:.2e} rad, spread {spread:.2e} rad, gap {gap:.2e} m; \
         k_c 2e10: mirror {mirror_10:.2e}, spread {spread_10:.2e}, gap {gap_10:.2e}; \
         k_c 2e12: mirror {mirror_12:.2e}, spread {spread_12:.2e}, gap {gap_12:.2e}"
    );
    assert!(mirror < 1e-9 && mirror_10 < 1e-9 && mirror_12 < 1e-9);
    assert!(
        spread < 5e-3 && gap < 1e-3,
        "scenario closure: stated bounds"
    );
    assert!(
        spread_12 < 1e-9,
        "near-rigid ring: all theta equal to 1e-9 rad"
    );
    // The hoop force is a few newtons: the gap of a 2e12 N/m closure is ~1e-12 m.
    assert!(gap_12 < 1e-10, "near-rigid ring: closure gap");
    let order = spread_10 / spread_12;
    assert!(
        (50.0..200.0).contains(&order),
        "spread must fall as 1/k_c: ratio {order:.1} for 100x k_c"
    );
}

/// Stability of the mirror symmetry, truss alone: a mirror-antisymmetric seed of 1e-8 rad
/// (cell 2 up, cell n-1 down) in a frictionless synchronous start. The antenna with its
/// net amplifies a rounding-level seed exponentially during the spring phase (README
/// "Frictionless symmetry"); this measures whether the truss by itself does.
#[test]
fn truss_alone_mirror_seed() {
    let text = truss_alone(&[("friction_factor = 0.015", "friction_factor = 0.0")]);
    let prep = Prepared::from_text(&text, &Overrides::default()).unwrap();
    let a = prep.antenna.as_ref().unwrap();
    let n = a.truss.geom.n;
    let mut net = prep.cpu_backend().unwrap();
    let mut run = AntennaRun::new(
        TrussState::synchronous(n, a.theta0),
        prep.dt * a.substeps as f64,
    );
    let seed = 1e-8;
    run.state.theta[1] += seed;
    run.state.theta[n - 2] -= seed;
    let mirror = |th: &[f64]| {
        (0..n)
            .map(|k| (th[k] - th[n - 1 - k]).abs())
            .fold(0.0, f64::max)
    };
    let mut samples = Vec::new();
    let mut next = 0.5;
    while !run.all_locked() && run.time() < 30.0 {
        run.macro_step(a, net.as_mut(), a.substeps as u64).unwrap();
        if run.time() >= next {
            samples.push((next, mirror(&run.state.theta)));
            next += 0.5;
        }
    }
    let motor = run.motor_started.expect("motor phase");
    let end = mirror(&run.state.theta);
    let at: Vec<String> = samples
        .iter()
        .map(|(t, m)| format!("{m:.2e} at {t} s"))
        .collect();
    eprintln!(
        "truss alone, mirror seed {:.1e} rad: {}; motor at {motor:.3} s; at the end {end:.2e} rad",
        2.0 * seed,
        at.join(", ")
    );
    let peak = samples.iter().map(|s| s.1).fold(end, f64::max);
    // Stated: the truss alone does not amplify the seed by more than 10x.
    assert!(
        peak < 10.0 * 2.0 * seed,
        "truss-alone mirror growth: {samples:?}"
    );
}
