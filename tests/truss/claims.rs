//! The paper's claims (issue 9's Must-show) on the full jiang2020 and jiang2020_calibrated
//! antennas (about 3 s of wall time per run, 8 runs). Bounds and why:
//! - 3 mrad: the bound for a frictionless synchronous start; the slack stowed net
//!   leaves a ~2 mrad noise floor (docs/model.md 5), so this is not tuned below that.
//! - 1% of the work: the energy bound.
//! - motor start within two macro steps at dt and dt/2: the bound.

use super::common::*;
use hoopsim::antenna::history::{History, deploy_history};
use hoopsim::solver::run::{Overrides, Prepared};

fn history(text: &str, dt_scale: f64) -> History {
    let base = Prepared::from_text(text, &Overrides::default()).unwrap();
    let ov = Overrides {
        dt: Some(base.dt * dt_scale),
        ..Default::default()
    };
    let prep = Prepared::from_text(text, &ov).unwrap();
    deploy_history(&prep, 50, Some(0.5)).unwrap()
}

fn with_friction(f: f64) -> String {
    let t = scenario_text("jiang2020.toml");
    assert!(t.contains("friction_factor = 0.015"));
    t.replacen(
        "friction_factor = 0.015",
        &format!("friction_factor = {f}"),
        1,
    )
}

fn spread_at_first_lock(h: &History) -> f64 {
    History::spread(h.at(h.first_lock().expect("a cell locks") - 0.5 * h.h))
}

#[test]
fn friction_causes_the_asynchrony() {
    let frictions = [0.0, 0.0075, 0.015, 0.0225, 0.03];
    let mut spreads = Vec::new();
    for f in frictions {
        let h = history(&with_friction(f), 1.0);
        let s = spread_at_first_lock(&h);
        let motor = h.motor_started.expect("motor starts");
        // Spring phase: no friction acts (the cable is idle), so it is synchronous.
        let spring_max = h
            .samples
            .iter()
            .filter(|x| x.t <= motor)
            .map(History::spread)
            .fold(0.0, f64::max);
        let order: Vec<usize> = h.lock_order().iter().map(|k| k + 1).collect();
        eprintln!(
            "friction {f}: spring-phase spread <= {spring_max:.2e} rad, spread at first lock {s:.3e} rad, lock order {order:?}"
        );
        assert!(spring_max < 3e-3, "spring phase synchronous");
        assert_eq!(h.lock_order()[0], 0, "cell 1 locks first");
        if f == 0.0 {
            // Mirror symmetry about the cut (cell k <-> n+1-k). The fold leaves a
            // rounding-level asymmetry (stowed net mirror-symmetric to ~1e-4 m, theta
            // mirror ~4e-8 rad at 0.05 s); the spring phase amplifies it exponentially
            // (the truss alone does not, `symmetry::truss_alone_mirror_seed`) until it
            // saturates at the level of the spread. Stated bounds: below 1e-6 rad at
            // 0.1 s (the fold's seed), at least 30x growth from 0.2 s to 2 s (measured
            // ~600x: the amplification is real, not a bias), and at the first lock within
            // the 3 mrad frictionless bound (mirror <= spread by definition).
            let m = |t: f64| History::mirror(h.at(t));
            let lock = m(h.first_lock().unwrap() - 0.5 * h.h);
            eprintln!(
                "frictionless mirror |theta_k - theta_(n+1-k)|: {:.2e} rad at 0.1 s, {:.2e} at 0.2 s, {:.2e} at 1 s, {:.2e} at 2 s, {:.2e} at the motor start, {lock:.2e} at the first lock",
                m(0.1),
                m(0.2),
                m(1.0),
                m(2.0),
                m(motor)
            );
            assert!(m(0.1) < 1e-6, "the fold's mirror seed");
            assert!(m(2.0) > 30.0 * m(0.2), "spring-phase amplification");
            assert!(lock <= 3e-3, "mirror at the first lock");
        }
        spreads.push(s);
    }
    assert!(spreads[0] <= 3e-3, "frictionless spread {:.3e}", spreads[0]);
    for w in spreads.windows(2) {
        assert!(w[1] > w[0], "spread must rise with friction: {spreads:?}");
    }
}

#[test]
fn calibrated_final_phase_and_energy() {
    let text = scenario_text("jiang2020_calibrated.toml");
    let h = history(&text, 1.0);
    let motor = h.motor_started.expect("motor starts");
    let end = h.last_lock().expect("all cells lock");
    assert_eq!(h.lock_order()[0], 0, "cell 1 locks first");
    let front = h.group("front").unwrap();
    let series: Vec<(f64, f64)> = h
        .samples
        .iter()
        .map(|s| (s.t, s.group_mean[front]))
        .collect();
    let mean_in = |a: f64, b: f64| {
        let v: Vec<f64> = series
            .iter()
            .filter(|x| x.0 >= a && x.0 <= b)
            .map(|x| x.1)
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    // Oscillation: RMS about a 0.1 s centred moving average.
    let rms_in = |a: f64, b: f64| {
        let w = (0.05 / h.h).round() as usize;
        let mut acc = (0.0, 0);
        for i in w..series.len().saturating_sub(w) {
            if series[i].0 < a || series[i].0 > b {
                continue;
            }
            let avg = series[i - w..=i + w].iter().map(|x| x.1).sum::<f64>() / (2 * w + 1) as f64;
            acc.0 += (series[i].1 - avg).powi(2);
            acc.1 += 1;
        }
        (acc.0 / acc.1 as f64).sqrt()
    };
    // Spring phase synchronous on the calibrated scenario too (the 3 mrad).
    let spring_max = h
        .samples
        .iter()
        .filter(|x| x.t <= motor)
        .map(History::spread)
        .fold(0.0, f64::max);
    eprintln!("calibrated: spring-phase spread <= {spring_max:.2e} rad");
    assert!(spring_max < 3e-3, "calibrated spring phase synchronous");
    // The outer probe shakes more than the inner one: RMS over the deployment of the
    // velocity about its 0.1 s centred moving average, three components.
    let shake = |p: usize| {
        let w = (0.05 / h.h).round() as usize;
        let v: Vec<[f64; 3]> = h
            .samples
            .iter()
            .filter(|x| x.t <= end)
            .map(|x| x.probe_velocity[p])
            .collect();
        let (mut sum, mut count) = (0.0, 0usize);
        for i in w..v.len().saturating_sub(w) {
            for c in 0..3 {
                let avg = v[i - w..=i + w].iter().map(|x| x[c]).sum::<f64>() / (2 * w + 1) as f64;
                sum += (v[i][c] - avg).powi(2);
            }
            count += 1;
        }
        (sum / count.max(1) as f64).sqrt()
    };
    let probe = |name: &str| h.probes.iter().position(|p| p == name).expect("probe");
    let (outer, inner) = (shake(probe("outer")), shake(probe("inner")));
    eprintln!("calibrated probe shake: outer {outer:.4} m/s, inner {inner:.4} m/s");
    assert!(outer > inner, "the outer probe shakes more");
    let mid = 0.5 * (motor + end);
    let half = 0.1 * (end - motor);
    let mid_mean = mean_in(mid - half, mid + half);
    let last = (0.8 * end, end);
    let peak_last = series
        .iter()
        .filter(|x| x.0 >= last.0 && x.0 <= last.1)
        .map(|x| x.1)
        .fold(0.0, f64::max);
    let (rms_mid, rms_last) = (rms_in(mid - half, mid + half), rms_in(last.0, last.1));
    eprintln!(
        "calibrated: motor {motor:.3} s, last lock {end:.3} s, front mid-phase mean {mid_mean:.3} N, \
         peak in the last 20% {peak_last:.3} N (x{:.2}), oscillation RMS mid {rms_mid:.3e} N, last {rms_last:.3e} N",
        peak_last / mid_mean
    );
    assert!(peak_last >= 3.0 * mid_mean, "final-phase rise >= 3x");
    assert!(rms_last > rms_mid, "larger oscillation in the final phase");
    eprintln!(
        "calibrated energy: residual {:.3e} J of work {:.3e} J ({:.3}%), implicit stops {:.3e} J",
        h.residual,
        h.work,
        100.0 * h.residual / h.work,
        h.stops_numerical
    );
    assert!(
        h.residual.abs() <= 0.01 * h.work,
        "energy within 1% of the work"
    );
}

#[test]
fn motor_start_does_not_depend_on_dt() {
    for name in ["jiang2020.toml", "jiang2020_calibrated.toml"] {
        let text = scenario_text(name);
        let a = history(&text, 1.0);
        let b = history(&text, 0.5);
        let (ta, tb) = (a.motor_started.unwrap(), b.motor_started.unwrap());
        eprintln!(
            "{name}: motor start {ta:.4} s at dt, {tb:.4} s at dt/2; energy residual {:.3}% / {:.3}% of the work",
            100.0 * a.residual / a.work,
            100.0 * b.residual / b.work
        );
        assert!((ta - tb).abs() <= 2.0 * a.h, "within two macro steps");
        assert!(
            a.last_lock().is_some() && b.last_lock().is_some(),
            "deploys at dt and dt/2"
        );
        assert!(
            a.residual.abs() <= 0.01 * a.work,
            "energy within 1% at the default substeps"
        );
    }
}

/// The energy residual converges with the substep count K (macro step H = K dt, dt fixed)
/// on a coarse calibrated net (subdivision 2, CI-sized; the full net's table is in the
/// README, "Energy balance and substeps"). What is left of the residual is first order in
/// H: the implicit lock stops' numerical dissipation (counted, `stops_numerical`) and the
/// explicit truss forces over the step. The coarse net's elements are longer, so its dt is
/// 2.8x the full net's and its H at K = 10 (14 ms) is 4x the full calibrated net's
/// (3.6 ms): there the residual is -2.7 % (measured), above the 1 % that the full
/// scenarios meet at their default K (`motor_start_does_not_depend_on_dt`). Stated: |residual|
/// shrinks at least as fast as H from K = 10 to 5 to 2 to 1 (first order; a 10 % allowance,
/// the few lock impacts being discrete events, measured ratios 0.45, 0.29, 0.08 against H
/// ratios 0.5, 0.4, 0.5); within 1 % of the work at K <= 2 (H <= 2.8 ms, below the full
/// net's default H); the stops' numerical dissipation falls with every reduction of K.
#[test]
fn energy_residual_converges_with_the_substeps() {
    let text = scenario_text("jiang2020_calibrated.toml");
    let mut rows = Vec::new();
    for k in [10usize, 5, 2, 1] {
        let ov = Overrides {
            sets: vec![
                "net.subdivision=2".parse().unwrap(),
                format!("coupling.substeps={k}").parse().unwrap(),
            ],
            ..Overrides::default()
        };
        let prep = Prepared::from_text(&text, &ov).unwrap();
        let h = deploy_history(&prep, 50, Some(0.5)).unwrap();
        let rel = h.residual / h.work;
        let stops = h.stops_numerical / h.work;
        eprintln!(
            "calibrated m = 2, K = {k}: dt {:.4e} s, H {:.4e} s, residual / work {:+.4}%, stops numerical / work {:.3}%, last lock {:?}",
            prep.dt,
            h.h,
            100.0 * rel,
            100.0 * stops,
            h.last_lock()
        );
        assert!(h.last_lock().is_some(), "K = {k}: deploys");
        rows.push((k, rel, stops));
    }
    for w in rows.windows(2) {
        let h_ratio = w[1].0 as f64 / w[0].0 as f64;
        assert!(
            w[1].1.abs() <= 1.1 * h_ratio * w[0].1.abs(),
            "residual must shrink at least as H does: {rows:?}"
        );
        assert!(
            w[1].2 < w[0].2,
            "stops' numerical dissipation must fall with K: {rows:?}"
        );
    }
    for &(k, rel, _) in rows.iter().filter(|r| r.0 <= 2) {
        assert!(rel.abs() <= 0.01, "K = {k}: residual {rel:e} of the work");
    }
}
