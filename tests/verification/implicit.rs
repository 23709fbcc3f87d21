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
            let text = implicit(&scenario_text("taut_string.toml"), 1e-4, 0.8, mass)
                .replace("mode = 1", &format!("mode = {mode}"));
            let prep = prepare(&text);
            let (tt, z) = series(&prep, probe, 2);
            let (f, n) = frequency_from_crossings(&tt, &z);
            let exact = mode as f64 / (2.0 * l) * (t / mu).sqrt();
            eprintln!(
                "implicit taut string ({mass}) mode {mode}: {f:.5} Hz vs {exact:.5} Hz ({n} crossings)"
            );
            assert!(rel(f, exact) < 5e-3, "{mass} mode {mode}: {f} vs {exact}");
        }
        let prep = prepare(&implicit(&scenario_text("axial_bar.toml"), 1e-4, 0.8, mass));
        let (tt, x) = series(&prep, "mid", 0);
        let (f, _) = frequency_from_crossings(&tt, &x);
        let exact = 0.5 * (1.0e4f64 / 1.0).sqrt();
        eprintln!("implicit axial bar ({mass}): {f:.5} Hz vs {exact:.5} Hz");
        assert!(rel(f, exact) < 5e-3, "{mass}: {f} vs {exact}");
    }
}

/// Static closed forms reached by damped settling, where the implicit step is limited by
/// accuracy only: Irvine's catenary sag (0.5%) and the cantilever's tip deflection
/// P l^3 / 3EI (1%) at h = 1e-3 s, the explicit tests' bounds and budgets
/// (closed_forms.rs); the damped transients are resolved (alpha h < 0.01). The catenary
/// is tension-only with Kelvin-Voigt damping: it exercises the frozen active set of
/// newton.rs (measured: sag within 2e-8 of Irvine's).
#[test]
fn implicit_catenary_and_cantilever_statics() {
    let prep = prepare(&implicit(
        &scenario_text("catenary.toml"),
        1e-3,
        0.8,
        "consistent",
    ));
    let node = probe_node(&prep, "mid");
    let s = sample_node(&prep, node, 100);
    let (_, x, v) = *s.last().unwrap();
    let exact = irvine_mid_sag(10.0, 10.2, 1.0e4, 0.5 * 9.81);
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    eprintln!(
        "implicit catenary: sag {:.6} m vs {exact:.6} m, speed {speed:.1e}",
        -x[2]
    );
    assert!(speed < 1e-4 && rel(-x[2], exact) < 5e-3);

    let prep = prepare(&implicit(
        &scenario_text("cantilever.toml"),
        1e-3,
        0.8,
        "consistent",
    ));
    let node = probe_node(&prep, "tip");
    let s = sample_node(&prep, node, 100);
    let defl = -s.last().unwrap().1[2];
    let exact = 0.01 / 3.0;
    eprintln!("implicit cantilever: tip {defl:.6e} m vs {exact:.6e} m");
    assert!(rel(defl, exact) < 1e-2);
}

/// Cantilever f1 within the explicit test's 1% (undamped), at h = 1e-3 s: Omega = 0.022.
#[test]
fn implicit_cantilever_frequency() {
    let text = implicit(&scenario_text("cantilever.toml"), 1e-3, 0.8, "consistent")
        .replace("mass_damping = 7.0", "mass_damping = 0.0")
        .replace("duration = 5.0", "duration = 36.0");
    let prep = prepare(&text);
    let (tt, z) = series(&prep, "tip", 2);
    let (f, n) = frequency_from_crossings(&tt, &z);
    let exact = 1.875_104_068_7f64.powi(2) / (2.0 * std::f64::consts::PI);
    eprintln!("implicit cantilever f1 {f:.6} Hz vs {exact:.6} Hz ({n} crossings)");
    assert!(rel(f, exact) < 1e-2);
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
    for rho in [1.0, 0.8] {
        let text = implicit(
            &scenario_text("swinging_cable.toml"),
            1e-3,
            rho,
            "consistent",
        );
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
        let bound = if rho == 1.0 { 1e-2 } else { 5e-2 };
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
