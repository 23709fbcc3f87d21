//! Closed forms of model.md section 8, each through a scenario file under scenarios/ run
//! by the real integrator.

use super::common::*;
use hoopsim::solver::static_solve::{StaticOptions, solve_static};

/// The scenario text with `[simulation] mass = ...` set (both options must pass, model.md 3).
fn with_mass(text: &str, mass: &str) -> String {
    text.replace("[simulation]", &format!("[simulation]\nmass = \"{mass}\""))
}

const MASSES: [&str; 2] = ["consistent", "lumped"];

/// Taut string, 16 elements: f1 and f2 within 0.5% of n/(2l) sqrt(T/mu).
///
/// Sources of error: spatial (cubic Hermite, eigenvalue error ~ (k h)^6, far below 1e-4 at
/// 16 elements), time (symplectic Euler shifts omega by ~ (omega dt)^2 / 24 < 1e-6 here),
/// amplitude nonlinearity (A/l = 5e-5: ~ (EA/T)(pi A/l)^2 ~ 1e-5) and the crossing
/// measurement (interpolation error ~ (omega dt_sample)^2 < 1e-4). 0.5% is the issue's
/// bound, with a large margin.
#[test]
fn taut_string_first_two_frequencies() {
    let text = scenario_text("taut_string.toml");
    let (l, t, ea, rho_a): (f64, f64, f64, f64) = (2.0, 100.0, 1.0e5, 0.01);
    let stretch = 1.0 + t / ea;
    let mu = rho_a / stretch;
    for (mass, (mode, probe)) in MASSES
        .iter()
        .flat_map(|m| [(m, (1u32, "mid")), (m, (2, "quarter"))])
    {
        let patched = with_mass(&text, mass).replace("mode = 1", &format!("mode = {mode}"));
        let prep = prepare(&patched);
        let node = probe_node(&prep, probe);
        let s = sample_node(&prep, node, 2);
        let tt: Vec<f64> = s.iter().map(|x| x.0).collect();
        let z: Vec<f64> = s.iter().map(|x| x.1[2]).collect();
        let (f, n) = frequency_from_crossings(&tt, &z);
        let exact = mode as f64 / (2.0 * l) * (t / mu).sqrt();
        let err = rel(f, exact);
        eprintln!(
            "taut string ({mass} mass) mode {mode}: f = {f:.5} Hz, exact {exact:.5} Hz, rel. error {err:.2e} ({n} crossings)"
        );
        assert!(err < 5e-3, "{mass} mode {mode}: {f} Hz vs {exact} Hz");
    }
}

/// Fixed-fixed axial vibration, no prestrain: f1 = 1/(2l) sqrt(EA/mu) within 0.5%.
#[test]
fn axial_bar_first_frequency() {
    for mass in MASSES {
        let prep = prepare(&with_mass(&scenario_text("axial_bar.toml"), mass));
        let node = probe_node(&prep, "mid");
        let s = sample_node(&prep, node, 1);
        let tt: Vec<f64> = s.iter().map(|x| x.0).collect();
        let x: Vec<f64> = s.iter().map(|x| x.1[0]).collect();
        let (f, n) = frequency_from_crossings(&tt, &x);
        let (ea, mu, l) = (1.0e4f64, 1.0f64, 1.0f64);
        let exact = 1.0 / (2.0 * l) * (ea / mu).sqrt();
        let err = rel(f, exact);
        eprintln!(
            "axial bar ({mass} mass): f = {f:.5} Hz, exact {exact:.5} Hz, rel. error {err:.2e} ({n} crossings)"
        );
        assert!(err < 5e-3, "{mass}");
    }
}

/// Irvine's elastic catenary: solve l = H L0/EA + (2H/w) asinh(V/H) for H.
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

/// Elastic catenary mid sag within 0.5%, settled with damping.
///
/// Error budget: 32 cubic elements put the shape error far below 1e-4 of the sag; the
/// damped settling leaves exp(-alpha t / 2) ~ e^-24 of the initial offset; the residual
/// velocity is checked below so an unsettled run cannot pass by luck.
#[test]
fn elastic_catenary_mid_sag() {
    for mass in MASSES {
        let prep = prepare(&with_mass(&scenario_text("catenary.toml"), mass));
        let node = probe_node(&prep, "mid");
        let s = sample_node(&prep, node, 500);
        let (_, x, v) = *s.last().unwrap();
        let sag = -x[2];
        let exact = irvine_mid_sag(10.0, 10.2, 1.0e4, 0.5 * 9.81);
        let err = rel(sag, exact);
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        eprintln!(
            "catenary ({mass} mass): mid sag {sag:.6} m, Irvine {exact:.6} m, rel. error {err:.2e}, residual speed {speed:.1e} m/s"
        );
        assert!(speed < 1e-4, "{mass}: not settled: {speed} m/s");
        assert!(err < 5e-3, "{mass}");
        // The static solve of the same model (tension-only, from the start parabola)
        // lands on the settled sag: the settling leaves ~e^-24 of the start offset
        // (0.01 m) and the residual speed above, far below 1e-6 of the sag.
        let sol = solve_static(&prep.model, &StaticOptions::default()).expect("static solve");
        let static_sag = -sol.q[node as usize][2];
        eprintln!(
            "catenary ({mass} mass): static sag {static_sag:.9} m ({} iterations, residual {:.1e}), settled {sag:.9} m, rel. {:.1e}",
            sol.iterations,
            sol.residual,
            rel(static_sag, sag)
        );
        assert!(rel(static_sag, sag) < 1e-6, "{mass}");
        assert!(rel(static_sag, exact) < 5e-3, "{mass}");
    }
}

/// Cantilever tip deflection P l^3 / (3 EI) within 1% (settled), and the first bending
/// frequency within 1% (same file with the damping removed: the step load rings mostly in
/// mode 1; mode 2 enters the tip response with weight (omega1/omega2)^2 ~ 2.5%, which moves
/// crossing times by a fraction of a period that averages out over ~20 periods).
#[test]
fn cantilever_deflection_and_frequency() {
    for mass in MASSES {
        cantilever(mass);
    }
}

/// The cantilever with the material curvature |r_x x r_xx| / |r_x|^2: the same closed
/// form P l^3 / (3 EI) within 1% (at this load the axial strain is ~1e-6, so the two
/// measures differ by far less than the discretisation error), and within 1e-4 of the
/// Frenet result (the measured difference is of the order of the strain).
#[test]
fn cantilever_with_material_curvature() {
    let text = scenario_text("cantilever.toml");
    let tip = |text: &str| {
        let prep = prepare(text);
        let node = probe_node(&prep, "tip");
        -sample_node(&prep, node, 1000).last().unwrap().1[2]
    };
    let material = tip(&text.replace("bending = true", "bending = true\ncurvature = \"material\""));
    let frenet = tip(&text);
    let exact = 0.01 / 3.0;
    eprintln!(
        "cantilever tip: material {material:.8e} m, frenet {frenet:.8e} m, closed form {exact:.8e} m"
    );
    assert!(rel(material, exact) < 1e-2);
    assert!(rel(material, frenet) < 1e-4);
}

fn cantilever(mass: &str) {
    let text = with_mass(&scenario_text("cantilever.toml"), mass);
    let prep = prepare(&text);
    let node = probe_node(&prep, "tip");
    let s = sample_node(&prep, node, 100);
    let (_, x, _) = *s.last().unwrap();
    let exact = 0.01 * 1.0 / (3.0 * 1.0);
    let defl = -x[2];
    let err = rel(defl, exact);
    eprintln!(
        "cantilever ({mass} mass): tip deflection {defl:.6e} m, exact {exact:.6e} m, rel. error {err:.2e}"
    );
    assert!(err < 1e-2);
    // The static solve of the same model: the settled dynamic result within 1e-6 (the
    // damping is critical for mode 1, whose remainder after 5 s is ~ (1 + w t) e^-(w t)
    // ~ 4e-7 of the deflection with w = 3.52 rad/s; the higher modes are less excited and
    // decay too; measured 2.6e-7 consistent, 6.9e-7 lumped).
    let sol = solve_static(&prep.model, &StaticOptions::default()).expect("static solve");
    let static_defl = -sol.q[node as usize][2];
    eprintln!(
        "cantilever ({mass} mass): static {static_defl:.9e} m ({} iterations, residual {:.1e}), settled {defl:.9e} m, rel. {:.1e}",
        sol.iterations,
        sol.residual,
        rel(static_defl, defl)
    );
    assert!(rel(static_defl, defl) < 1e-6);
    assert!(rel(static_defl, exact) < 1e-2);

    let undamped = text
        .replace("mass_damping = 7.0", "mass_damping = 0.0")
        .replace("duration = 5.0", "duration = 36.0");
    let prep = prepare(&undamped);
    let s = sample_node(&prep, node, 10);
    let tt: Vec<f64> = s.iter().map(|x| x.0).collect();
    let z: Vec<f64> = s.iter().map(|x| x.1[2]).collect();
    let (f, n) = frequency_from_crossings(&tt, &z);
    let (ei, mu, l) = (1.0f64, 1.0f64, 1.0f64);
    let exact =
        1.875_104_068_7f64.powi(2) / (2.0 * std::f64::consts::PI * l * l) * (ei / mu).sqrt();
    let err = rel(f, exact);
    eprintln!(
        "cantilever ({mass} mass): f1 = {f:.6} Hz, exact {exact:.6} Hz, rel. error {err:.2e} ({n} crossings)"
    );
    assert!(err < 1e-2);
}
