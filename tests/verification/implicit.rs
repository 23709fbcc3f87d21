//! The closed forms of closed_forms.rs and the energy behaviour, on the implicit
//! integrator (generalized-alpha + Newton): same tolerances as the explicit path, at a
//! step that resolves the mode measured; and the scheme's numerical damping of a resolved
//! mode measured against the closed form of its amplification matrix.

use super::common::*;
use hoopsim::solver::implicit::GeneralizedAlpha;

/// The scenario text on the implicit integrator with step `h` and spectral radius `rho`.
fn implicit(text: &str, h: f64, rho: f64, mass: &str) -> String {
    text.replace(
        "[simulation]",
        &format!(
            "[simulation]\nmass = \"{mass}\"\nintegrator = \"implicit\"\nimplicit = {{ dt = {h:e}, rho_inf = {rho} }}"
        ),
    )
}

/// The scenario text on the energy-momentum scheme with step `h`.
fn energy_momentum(text: &str, h: f64, mass: &str) -> String {
    text.replace(
        "[simulation]",
        &format!(
            "[simulation]\nmass = \"{mass}\"\nintegrator = \"implicit\"\nimplicit = {{ dt = {h:e}, scheme = \"energy_momentum\" }}"
        ),
    )
}

/// Both schemes' scenario text: generalized-alpha at rho_inf 0.8 and energy-momentum.
fn both(text: &str, h: f64, mass: &str) -> [(&'static str, String); 2] {
    [
        ("generalized-alpha", implicit(text, h, 0.8, mass)),
        ("energy-momentum", energy_momentum(text, h, mass)),
    ]
}

fn series(prep: &hoopsim::solver::run::Prepared, probe: &str, c: usize) -> (Vec<f64>, Vec<f64>) {
    let node = probe_node(prep, probe);
    let s = sample_node(prep, node, 1);
    (
        s.iter().map(|x| x.0).collect(),
        s.iter().map(|x| x.1[c]).collect(),
    )
}

/// Taut string f1 and f2 and the axial bar's f1 within the explicit path's 0.5%, at
/// h = 1e-4 s: Omega = omega h <= 0.032 for the fastest (f2 = 50 Hz, axial 50 Hz), where
/// the scheme's period error is ~ Omega^2 / 12 < 1e-4 and the sampling interpolation error
/// (sampled every step) the same; the spatial and amplitude errors are the explicit
/// case's (closed_forms.rs). Both mass options.
#[test]
fn implicit_string_and_bar_frequencies() {
    let (l, t, ea, rho_a): (f64, f64, f64, f64) = (2.0, 100.0, 1.0e5, 0.01);
    let mu = rho_a / (1.0 + t / ea);
    for mass in ["consistent", "lumped"] {
        for (mode, probe) in [(1u32, "mid"), (2, "quarter")] {
            for (scheme, text) in both(&scenario_text("taut_string.toml"), 1e-4, mass) {
                let text = text.replace("mode = 1", &format!("mode = {mode}"));
                let prep = prepare(&text);
                let (tt, z) = series(&prep, probe, 2);
                let (f, n) = frequency_from_crossings(&tt, &z);
                let exact = mode as f64 / (2.0 * l) * (t / mu).sqrt();
                eprintln!(
                    "{scheme} taut string ({mass}) mode {mode}: {f:.5} Hz vs {exact:.5} Hz ({n} crossings)"
                );
                assert!(
                    rel(f, exact) < 5e-3,
                    "{scheme} {mass} mode {mode}: {f} vs {exact}"
                );
            }
        }
        for (scheme, text) in both(&scenario_text("axial_bar.toml"), 1e-4, mass) {
            let prep = prepare(&text);
            let (tt, x) = series(&prep, "mid", 0);
            let (f, _) = frequency_from_crossings(&tt, &x);
            let exact = 0.5 * (1.0e4f64 / 1.0).sqrt();
            eprintln!("{scheme} axial bar ({mass}): {f:.5} Hz vs {exact:.5} Hz");
            assert!(rel(f, exact) < 5e-3, "{scheme} {mass}: {f} vs {exact}");
        }
    }
}

/// Static closed forms reached by damped settling, where the implicit step is limited by
/// accuracy only: Irvine's catenary sag (0.5%) and the cantilever's tip deflection
/// P l^3 / 3EI (1%) at h = 1e-3 s, the explicit tests' bounds and budgets
/// (closed_forms.rs); the damped transients are resolved (alpha h < 0.01). The catenary
/// is tension-only with Kelvin-Voigt damping: it exercises the frozen active set of
/// newton.rs (measured: sag within 2e-8 of Irvine's).
///
/// The energy-momentum scheme too: on the catenary it works without the frozen set (its
/// tension-only force has no jump at the kink), through backtracking and split steps.
#[test]
fn implicit_catenary_and_cantilever_statics() {
    for (scheme, text) in both(&scenario_text("catenary.toml"), 1e-3, "consistent") {
        let prep = prepare(&text);
        let node = probe_node(&prep, "mid");
        let s = sample_node(&prep, node, 100);
        let (_, x, v) = *s.last().unwrap();
        let exact = irvine_mid_sag(10.0, 10.2, 1.0e4, 0.5 * 9.81);
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        eprintln!(
            "{scheme} catenary: sag {:.6} m vs {exact:.6} m, speed {speed:.1e}",
            -x[2]
        );
        assert!(speed < 1e-4 && rel(-x[2], exact) < 5e-3, "{scheme}");
    }
    for (scheme, text) in both(&scenario_text("cantilever.toml"), 1e-3, "consistent") {
        let prep = prepare(&text);
        let node = probe_node(&prep, "tip");
        let s = sample_node(&prep, node, 100);
        let defl = -s.last().unwrap().1[2];
        let exact = 0.01 / 3.0;
        eprintln!("{scheme} cantilever: tip {defl:.6e} m vs {exact:.6e} m");
        assert!(rel(defl, exact) < 1e-2, "{scheme}");
    }
}

/// Cantilever f1 within the explicit test's 1% (undamped), at h = 1e-3 s: Omega = 0.022.
#[test]
fn implicit_cantilever_frequency() {
    let exact = 1.875_104_068_7f64.powi(2) / (2.0 * std::f64::consts::PI);
    for (scheme, text) in both(&scenario_text("cantilever.toml"), 1e-3, "consistent") {
        let text = text
            .replace("mass_damping = 7.0", "mass_damping = 0.0")
            .replace("duration = 5.0", "duration = 36.0");
        let prep = prepare(&text);
        let (tt, z) = series(&prep, "tip", 2);
        let (f, n) = frequency_from_crossings(&tt, &z);
        eprintln!("{scheme} cantilever f1 {f:.6} Hz vs {exact:.6} Hz ({n} crossings)");
        assert!(rel(f, exact) < 1e-2, "{scheme}");
    }
}

/// Numerical damping of a resolved mode: the taut string's mode 1 (25 Hz) at
/// Omega = omega h = 0.31 with rho_inf = 0 (the strongest damping) decays over 1 s by the
/// closed form exp(ln|lambda| t / h) of the amplification matrix's principal root
/// (scheme.rs), and its period stretches by arg(lambda) / Omega. The measured log
/// decrement must match within 10%: the string's own damping is zero, its amplitude
/// nonlinearity (A/l = 5e-5) shifts the frequency by ~1e-5, and the peak picking on a
/// 2 ms sampling of a 40 ms period under-reads each peak by ~ (pi/20)^2/2 ~ 1% at both
/// ends alike, so the ratio is good to a few %. With rho_inf = 1 (trapezoidal rule) the
/// same run keeps its amplitude within 1%.
#[test]
fn implicit_numerical_damping_matches_closed_form() {
    let h = 2e-3;
    let (l, t, ea, rho_a): (f64, f64, f64, f64) = (2.0, 100.0, 1.0e5, 0.01);
    let mu = rho_a / (1.0 + t / ea);
    let omega = 2.0 * std::f64::consts::PI / (2.0 * l) * (t / mu).sqrt();
    for rho in [0.0, 1.0] {
        let text = implicit(&scenario_text("taut_string.toml"), h, rho, "consistent")
            .replace("duration = 0.2", "duration = 1.0");
        let prep = prepare(&text);
        let (tt, z) = series(&prep, "mid", 2);
        let peak = |from: f64, to: f64| {
            tt.iter()
                .zip(&z)
                .filter(|(t, _)| **t >= from && **t < to)
                .fold((0.0f64, 0.0f64), |m, (t, z)| {
                    if z.abs() > m.1 { (*t, z.abs()) } else { m }
                })
        };
        let (t0, a0) = peak(0.0, 0.06);
        let (t1, a1) = peak(0.92, 1.0);
        let measured = (a1 / a0).ln();
        let (modulus, _) = GeneralizedAlpha::new(rho)
            .principal_root(omega * h)
            .expect("resolved mode");
        let predicted = modulus.ln() * (t1 - t0) / h;
        eprintln!(
            "rho_inf {rho}: Omega {:.3}, amplitude {a0:.4e} -> {a1:.4e} m over {:.3} s: ln ratio {measured:.4} measured, {predicted:.4} closed form",
            omega * h,
            t1 - t0
        );
        if rho < 1.0 {
            assert!(
                predicted < -0.1,
                "the case must damp measurably ({predicted})"
            );
            assert!(rel(measured, predicted) < 0.1, "{measured} vs {predicted}");
        } else {
            assert!(measured.abs() < 1e-2, "trapezoidal rule damped: {measured}");
        }
    }
}

/// Energy behaviour on the undamped swinging cable (energy.rs's case) over 2 s: with
/// rho_inf = 1 the total energy stays within 1% of the largest kinetic energy (the
/// explicit bound; the trapezoidal rule conserves a quadratic energy exactly and the
/// cable's is nearly so), with rho_inf = 0.8 it never rises above E0 by more than that
/// and decays (numerical damping of the unresolved axial modes), by less than 5% here
/// because the swing itself is resolved (Omega ~ 1e-3).
#[test]
fn implicit_energy_behaviour() {
    for rho in [1.0, 0.8, -1.0] {
        // rho = -1 marks the energy-momentum scheme: the bending of this cable is taken at
        // the midpoint (not exactly conservative), so it gets the trapezoidal rule's bound.
        let text = if rho < 0.0 {
            energy_momentum(&scenario_text("swinging_cable.toml"), 1e-3, "consistent")
        } else {
            implicit(
                &scenario_text("swinging_cable.toml"),
                1e-3,
                rho,
                "consistent",
            )
        };
        let prep = prepare(&text);
        let mut b = prep.cpu_backend().unwrap();
        let e0 = b.energies().mechanical();
        let (mut up, mut low, mut ke) = (f64::NEG_INFINITY, 0.0f64, 0.0f64);
        while b.time() < 2.0 - 1e-9 {
            b.advance(10).unwrap();
            let e = b.energies();
            ke = ke.max(e.kinetic);
            up = up.max(e.mechanical() - e0);
            low = low.min(e.mechanical() - e0);
        }
        eprintln!(
            "swinging cable rho_inf {rho}: max KE {ke:.4e} J, E - E0 in [{low:.3e}, {up:.3e}] J"
        );
        assert!(ke > 0.1);
        assert!(up < 1e-2 * ke, "energy grew by {up}");
        let bound = if rho == 0.8 { 5e-2 } else { 1e-2 };
        assert!(-low < bound * ke, "energy lost {low}");
    }
}

/// Irvine's elastic catenary mid sag (as closed_forms.rs).
fn irvine_mid_sag(l: f64, l0: f64, ea: f64, w: f64) -> f64 {
    let v = w * l0 / 2.0;
    let span = |h: f64| h * l0 / ea + 2.0 * h / w * (v / h).asinh();
    let (mut lo, mut hi) = (1e-6, 1e7);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if span(mid) < l { lo = mid } else { hi = mid }
    }
    let h = 0.5 * (lo + hi);
    w * l0 * l0 / (8.0 * ea) + h / w * ((1.0 + (v / h).powi(2)).sqrt() - 1.0)
}

/// The stiff tension-only cable (swinging_cable.toml with EA 100x larger, 1e5 N, no
/// bending, tension-only; released horizontally, unstretched: every Gauss point starts at
/// the kink) at h = 1e-3 s, 70x its explicit stable bound (`check`: 1.43e-5 s): the case
/// where generalized-alpha is not stable, because its unconditional stability is a
/// linear result and this problem is neither linear nor smooth. Measured: generalized-alpha
/// (rho_inf 0.8) gains energy from the first steps and diverges at t = 0.04 s, and so
/// does the implicit midpoint rule (rho_inf 1, the force at the midpoint instead of the
/// discrete gradient: diverged at t = 0.047 s, `hoopsim run` on this case); the
/// energy-momentum scheme swings for 1 s with E - E0 within 3.8e-10 J of a 0.49 J swing.
///
/// Bound for the energy-momentum scheme: its energy balance is exact up to the Newton
/// tolerance (corrections below 1e-10 m at forces of ~10 N: ~1e-9 J per step at worst,
/// far less in practice, the last correction being much smaller than the tolerance) over
/// 1000 steps, so 1e-6 of the largest kinetic energy (~0.5 J) holds with margin, while a
/// scheme that gains energy fails it by orders of magnitude.
#[test]
fn energy_momentum_keeps_the_stiff_tension_only_cable_where_generalized_alpha_diverges() {
    let stiff = scenario_text("swinging_cable.toml")
        .replace("EA = 1.0e3", "EA = 1.0e5")
        .replace("bending = true", "bending = false\ntension_only = true");
    let run = |text: &str, until: f64| {
        let prep = prepare(text);
        let mut b = prep.cpu_backend().unwrap();
        let e0 = b.energies().mechanical();
        let (mut drift, mut ke) = (0.0f64, 0.0f64);
        while b.time() < until - 1e-9 {
            if let Err(d) = b.advance(10) {
                return Err((b.time(), d.reason));
            }
            let e = b.energies();
            ke = ke.max(e.kinetic);
            drift = drift.max((e.mechanical() - e0).abs());
        }
        Ok((ke, drift, b.solver_report().unwrap_or_default()))
    };
    let ga = run(&implicit(&stiff, 1e-3, 0.8, "consistent"), 1.0);
    eprintln!("generalized-alpha: {ga:?}");
    assert!(ga.is_err(), "generalized-alpha did not diverge: {ga:?}");
    let (ke, drift, report) = run(&energy_momentum(&stiff, 1e-3, "consistent"), 1.0).unwrap();
    eprintln!("energy-momentum: max KE {ke:.4e} J, |E - E0| <= {drift:.3e} J; {report}");
    assert!(ke > 0.3, "the cable must swing ({ke} J)");
    assert!(drift < 1e-6 * ke, "energy drift {drift:e} J of {ke:e} J");
}

/// A state handed over from a run at another step keeps its time: every CPU backend
/// (explicit, both implicit schemes) given (q, v) at t = 5.99996 s after 245 536 steps
/// of 2.443e-5 s (the Kevlar antenna's explicit deployment) is at t + k dt after k steps
/// of its own dt. The backends counted t = n dt from the handed count, which put an
/// implicit net continuing that deployment at h = 1e-3 s at 245.5 s and its anchors'
/// linear targets p + v (t - t0) metres away (src/solver/clock.rs). The bound: the sum
/// of k = 5 steps of rounding, 1e-12 s.
#[test]
fn a_handed_over_state_keeps_its_time_on_every_backend() {
    let text = scenario_text("swinging_cable.toml");
    let (t_handed, n_handed) = (245_536.0 * 2.443e-5, 245_536u64);
    for (name, text) in [
        ("explicit", text.clone()),
        (
            "generalized-alpha",
            implicit(&text, 1e-3, 0.8, "consistent"),
        ),
        (
            "energy-momentum",
            energy_momentum(&text, 1e-3, "consistent"),
        ),
    ] {
        let prep = prepare(&text);
        let mut b = prep.cpu_backend().unwrap();
        let (q, v) = b.state();
        b.set_state(&q, &v, t_handed, n_handed);
        b.advance(5).unwrap();
        let expected = t_handed + 5.0 * prep.dt;
        assert!(
            (b.time() - expected).abs() < 1e-12,
            "{name}: time {} s after 5 steps of {:e} s from {t_handed} s (expected {expected})",
            b.time(),
            prep.dt
        );
        assert_eq!(b.steps_taken(), n_handed + 5, "{name}: step count");
    }
}
