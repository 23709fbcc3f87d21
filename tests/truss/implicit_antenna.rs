//! The antenna with the implicit net against the explicit one (issue 15): the coarse
//! jiang2020 (subdivision 2, 193 elements) deployed from one and the same folded state by
//! the explicit net (dt = 1e-4 s, 10 substeps) and by the implicit net (generalized-alpha,
//! rho_inf 0.8, and the energy-momentum scheme; h = 2e-4 s, 5 substeps), so that all have
//! the macro step H = 1e-3 s and differ only in how the net is integrated. Measured with
//! the energy-momentum scheme: lock times within 0.117 s, front / rear peaks 4.90 / 6.00 N
//! (explicit 5.30 / 5.40 N), residual -0.026 % of the work (explicit -0.022 %).
//!
//! The bounds come from the explicit run's own discretization spread, measured with
//! `hoopsim run scenarios/jiang2020.toml --set net.subdivision=2` at `--dt 1e-4` against
//! `--dt 5e-5 --set coupling.substeps=20` (same H; README "Implicit integrator"): halving
//! the explicit step moves single lock times by up to 0.105 s (the final phase amplifies
//! any small perturbation of the net: README "Mirror symmetry") and reorders 8 of the 12
//! cells, while the last lock moves by 0.003 s. Changing the integrator is a perturbation
//! of the same kind, so the same resolution applies to it.

use crate::common::scenario_text;
use hoopsim::antenna::history::{History, deploy_history_from};
use hoopsim::antenna::sim::fold_state;
use hoopsim::scenario::Integrator;
use hoopsim::solver::run::{Overrides, Prepared};

fn prepared(sets: &[&str], dt: Option<f64>) -> Prepared {
    let ov = Overrides {
        dt,
        sets: sets.iter().map(|s| s.parse().unwrap()).collect(),
        ..Overrides::default()
    };
    Prepared::from_text(&scenario_text("jiang2020.toml"), &ov).unwrap_or_else(|e| panic!("{e}"))
}

fn lock_times(h: &History) -> Vec<f64> {
    h.lock_times
        .iter()
        .enumerate()
        .map(|(k, t)| t.unwrap_or_else(|| panic!("cell {} did not lock", k + 1)))
        .collect()
}

/// Largest element tension of group `g` over the run.
fn peak(h: &History, g: usize) -> f64 {
    h.samples
        .iter()
        .map(|s| s.group_max[g])
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Standard deviation of group `g`'s largest element tension over the samples in [a, b].
fn fluctuation(h: &History, g: usize, (a, b): (f64, f64)) -> f64 {
    let x: Vec<f64> = h
        .samples
        .iter()
        .filter(|s| s.t >= a && s.t <= b)
        .map(|s| s.group_max[g])
        .collect();
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Implicit and explicit nets give the same deployment within the explicit run's own
/// resolution, with the energy balanced:
/// - every cell locks in both; every lock time within 0.15 s (the explicit dt-halving
///   spread, 0.105 s, with a margin); measured 0.128 s (generalized-alpha), 0.117 s (energy-momentum);
/// - lock order: every pair of cells whose explicit lock times are more than 0.15 s apart
///   locks in the same order, and the first two cells to lock are the same two (the
///   cut's neighbours, cells 1 and 2, in every run measured); an exact order is not
///   asked for, as the explicit run at dt/2 does not keep it either;
/// - peak tensions: the tie and boundary peaks come from the release of the folded net
///   (t ~ 0.1 s, the same start state, a resolved transient): within 1 % (measured
///   3e-5); the front and rear peaks are extremes of a fluctuating signal (their largest
///   element tension varies by sigma ~ 0.57 N about 3.5 N in the final phase): two runs
///   whose fluctuations decorrelate differ in their extremes by about one to two sigma,
///   so the bound is 3 sigma of the explicit run's own fluctuation over the last 1.2 s
///   before its last lock (measured 0.07 and 0.20 N);
/// - the energy residual within 0.2 % of the work (explicit at this H: -0.02 %; it was
///   +4.3 % before the start acceleration was taken with the aimed anchors; measured
///   +0.002 %).
#[test]
fn implicit_net_deploys_like_the_explicit_one() {
    let exp = prepared(&["net.subdivision=2"], Some(1e-4));
    let model = exp.antenna.as_ref().unwrap();
    let start = fold_state(&exp, model, exp.dt * 10.0, 10, 0).unwrap();
    let e = deploy_history_from(&exp, Some(&start), 1000, Some(0.05)).unwrap();
    for scheme in ["generalized_alpha", "energy_momentum"] {
        let set = format!("simulation.implicit.scheme=\"{scheme}\"");
        let imp = prepared(
            &[
                "net.subdivision=2",
                "simulation.integrator=\"implicit\"",
                "simulation.implicit.dt=2e-4",
                "coupling.substeps=5",
                &set,
            ],
            None,
        );
        assert_eq!(imp.plan.chosen, Integrator::Implicit);
        assert_eq!(exp.plan.chosen, Integrator::Explicit);
        let model = exp.antenna.as_ref().unwrap();
        let (h_e, h_i) = (exp.dt * 10.0, imp.dt * 5.0);
        assert!(
            (h_e - h_i).abs() < 1e-15 && model.substeps == 10,
            "same macro step"
        );
        let i = deploy_history_from(&imp, Some(&start), 1000, Some(0.05)).unwrap();
        eprintln!("scheme {scheme}");
        compare(&e, &i);
    }
}

/// The bounds of [`implicit_net_deploys_like_the_explicit_one`] on explicit run `e` and
/// implicit run `i`.
fn compare(e: &History, i: &History) {
    let (te, ti) = (lock_times(e), lock_times(i));
    eprintln!("explicit lock times {te:.3?}\nimplicit lock times {ti:.3?}");
    const BOUND: f64 = 0.15;
    for k in 0..te.len() {
        assert!(
            (te[k] - ti[k]).abs() <= BOUND,
            "cell {}: lock at {:.3} s implicit vs {:.3} s explicit",
            k + 1,
            ti[k],
            te[k]
        );
        for j in 0..te.len() {
            if te[j] > te[k] + BOUND {
                assert!(
                    ti[j] > ti[k],
                    "cells {} and {} lock in swapped order",
                    k + 1,
                    j + 1
                );
            }
        }
    }
    let first_two = |h: &History| {
        let order = h.lock_order();
        let mut two = [order[0], order[1]];
        two.sort_unstable();
        two
    };
    assert_eq!(first_two(e), first_two(i), "the first two cells to lock");
    let last = te.iter().copied().fold(0.0, f64::max);
    for (g, name) in e.groups.iter().enumerate() {
        let (pe, pi) = (peak(e, g), peak(i, g));
        let bound = if name == "tie" || name == "boundary" {
            0.01 * pe
        } else {
            3.0 * fluctuation(e, g, (last - 1.2, last))
        };
        eprintln!("{name}: peak {pe:.4} N explicit, {pi:.4} N implicit, bound {bound:.3} N");
        assert!((pe - pi).abs() <= bound, "{name}: peak {pi} N vs {pe} N");
    }
    eprintln!(
        "energy residual / work: explicit {:+.4}%, implicit {:+.4}%",
        100.0 * e.residual / e.work,
        100.0 * i.residual / i.work
    );
    assert!(
        i.residual.abs() <= 2e-3 * i.work,
        "implicit residual {} J of work {} J",
        i.residual,
        i.work
    );
}

/// `fold.net_integrator = "explicit"` folds an implicit run's antenna on the explicit net:
/// the start state is bit for bit the fold of the explicit integrator prepared at k
/// substeps of the implicit run's macro step H (dt = H / k, k = ceil(H / (dt_safety x the
/// explicit stable bound))), and the energy-momentum deployment runs from it with its
/// energy balanced (|residual| below 1e-3 of the energy scale over 0.05 s: the explicit
/// run's own residual there is ~1e-6 of it, the 5 Newton-tolerance-limited steps per ms
/// add ~1e-9 J each). On the Kevlar net this is the difference between a fold of 121 s
/// CPU on the energy-momentum scheme and 1 s (README "Energy-momentum scheme").
#[test]
fn an_implicit_run_folds_on_the_explicit_net_when_asked() {
    let text = scenario_text("jiang2020_kevlar.toml");
    let prep = |sets: &[String]| {
        let ov = Overrides {
            sets: sets.iter().map(|s| s.parse().unwrap()).collect(),
            ..Overrides::default()
        };
        Prepared::from_text(&text, &ov).unwrap_or_else(|e| panic!("{e}"))
    };
    let imp = prep(&[
        "simulation.integrator=\"implicit\"".into(),
        "simulation.implicit.scheme=\"energy_momentum\"".into(),
        "fold.net_integrator=\"explicit\"".into(),
        "simulation.duration=0.05".into(),
    ]);
    assert_eq!(imp.plan.chosen, Integrator::Implicit);
    let model = imp.antenna.as_ref().unwrap();
    let h = imp.dt * model.substeps as f64;
    let start = fold_state(&imp, model, h, model.substeps as u64, 0).unwrap();
    let dt_e = imp.scenario.simulation.dt_safety * imp.stable.dt_max;
    let k = (h / dt_e).ceil() as u64;
    assert!(
        k > model.substeps as u64,
        "the explicit fold takes more substeps ({k})"
    );
    let exp = prep(&[
        "simulation.integrator=\"explicit\"".into(),
        format!("simulation.dt={:e}", h / k as f64),
        format!("coupling.substeps={k}"),
    ]);
    assert_eq!(exp.plan.chosen, Integrator::Explicit);
    let reference = fold_state(&exp, exp.antenna.as_ref().unwrap(), h, k, 0).unwrap();
    assert!(
        start.q == reference.q && start.v == reference.v,
        "net state"
    );
    let (a, b) = (start.truss.as_ref(), reference.truss.as_ref());
    assert_eq!(
        a.unwrap().state.theta,
        b.unwrap().state.theta,
        "truss state"
    );
    // The deployment on the implicit net from the explicit fold.
    let hist = deploy_history_from(&imp, Some(&start), 10, None).unwrap();
    eprintln!(
        "explicit fold (k = {k}), implicit deployment 0.05 s: residual {:.3e} J of scale {:.3e} J; {}",
        hist.residual, hist.scale, hist.backend
    );
    assert!(hist.residual.abs() < 1e-3 * hist.scale, "{}", hist.residual);
}
