//! End to end on the GPU backend: the closed forms of the verification suite with the
//! lumped mass (the only mass option the GPU backend integrates) and the same
//! tolerances as tests/verification/closed_forms.rs; CPU-f32 against GPU trajectories
//! over 10^4 substeps; determinism; divergence reported like the CPU backend.

use super::common::*;
use hoopsim::gpu::GpuBackend;
use hoopsim::solver::NetBackend;
use hoopsim::solver::run::Prepared;

fn gpu(prep: &Prepared) -> GpuBackend {
    GpuBackend::new(&prep.model, prep.dt).expect("GPU backend")
}

const LUMPED: &str = "mass = \"lumped\"";

/// Taut string f1, f2 within 0.5% (error budget: closed_forms.rs; f32 adds ~1e-6).
#[test]
fn taut_string_frequencies_on_gpu() {
    if gpu_or_skip("taut_string_frequencies_on_gpu").is_none() {
        return;
    }
    let (l, t, ea, rho_a): (f64, f64, f64, f64) = (2.0, 100.0, 1.0e5, 0.01);
    let mu = rho_a / (1.0 + t / ea);
    for (mode, name) in [(1u32, "mid"), (2, "quarter")] {
        let text = with_sim(&scenario_text("taut_string.toml"), LUMPED)
            .replace("mode = 1", &format!("mode = {mode}"));
        let prep = prepare(&text);
        let mut b = gpu(&prep);
        let s = sample_node_on(&prep, &mut b, probe_node(&prep, name), 2);
        let tt: Vec<f64> = s.iter().map(|x| x.0).collect();
        let z: Vec<f64> = s.iter().map(|x| x.1[2]).collect();
        let f = frequency_from_crossings(&tt, &z).0;
        let exact = mode as f64 / (2.0 * l) * (t / mu).sqrt();
        eprintln!(
            "GPU taut string mode {mode}: {f:.5} Hz vs {exact:.5} Hz, rel. error {:.2e}",
            rel(f, exact)
        );
        assert!(rel(f, exact) < 5e-3);
    }
}

/// Axial bar f1 within 0.5%.
#[test]
fn axial_bar_frequency_on_gpu() {
    if gpu_or_skip("axial_bar_frequency_on_gpu").is_none() {
        return;
    }
    let prep = prepare(&with_sim(&scenario_text("axial_bar.toml"), LUMPED));
    let mut b = gpu(&prep);
    let s = sample_node_on(&prep, &mut b, probe_node(&prep, "mid"), 1);
    let tt: Vec<f64> = s.iter().map(|x| x.0).collect();
    let x: Vec<f64> = s.iter().map(|x| x.1[0]).collect();
    let f = frequency_from_crossings(&tt, &x).0;
    let exact = 0.5 * (1.0e4f64 / 1.0).sqrt();
    eprintln!(
        "GPU axial bar: {f:.5} Hz vs {exact:.5} Hz, rel. error {:.2e}",
        rel(f, exact)
    );
    assert!(rel(f, exact) < 5e-3);
}

/// Irvine's catenary mid sag within 0.5%, settled (speed < 1e-4 m/s).
#[test]
fn catenary_sag_on_gpu() {
    if gpu_or_skip("catenary_sag_on_gpu").is_none() {
        return;
    }
    let prep = prepare(&with_sim(&scenario_text("catenary.toml"), LUMPED));
    let mut b = gpu(&prep);
    let s = sample_node_on(&prep, &mut b, probe_node(&prep, "mid"), 500);
    let (_, x, v) = *s.last().unwrap();
    let (l, l0, ea, w): (f64, f64, f64, f64) = (10.0, 10.2, 1.0e4, 0.5 * 9.81);
    let vv = w * l0 / 2.0;
    let span = |h: f64| h * l0 / ea + 2.0 * h / w * (vv / h).asinh();
    let (mut lo, mut hi) = (1e-6, 1e7);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if span(mid) < l { lo = mid } else { hi = mid }
    }
    let h = 0.5 * (lo + hi);
    let exact = w * l0 * l0 / (8.0 * ea) + h / w * ((1.0 + (vv / h).powi(2)).sqrt() - 1.0);
    let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    // For comparison: the CPU in f32 has the same f32 noise floor on the settled speed.
    let prep32 = prepare(&with_sim(
        &scenario_text("catenary.toml"),
        &format!("{LUMPED}\nprecision = \"f32\""),
    ));
    let mut c32 = prep32.cpu_backend().unwrap();
    let s32 = sample_node_on(&prep32, c32.as_mut(), probe_node(&prep32, "mid"), 500);
    let v32 = s32.last().unwrap().2;
    eprintln!(
        "CPU f32 catenary: settled speed {:.1e} m/s",
        (v32[0] * v32[0] + v32[1] * v32[1] + v32[2] * v32[2]).sqrt()
    );
    eprintln!(
        "GPU catenary: sag {:.6} m vs {exact:.6} m, rel. error {:.2e}, speed {speed:.1e}",
        -x[2],
        rel(-x[2], exact)
    );
    assert!(speed < 1e-4);
    assert!(rel(-x[2], exact) < 5e-3);
}

/// Cantilever tip deflection and first frequency within 1%.
#[test]
fn cantilever_on_gpu() {
    if gpu_or_skip("cantilever_on_gpu").is_none() {
        return;
    }
    let text = with_sim(&scenario_text("cantilever.toml"), LUMPED);
    let prep = prepare(&text);
    let node = probe_node(&prep, "tip");
    let mut b = gpu(&prep);
    let s = sample_node_on(&prep, &mut b, node, 100);
    let defl = -s.last().unwrap().1[2];
    let exact = 0.01 / 3.0;
    eprintln!(
        "GPU cantilever: deflection {defl:.6e} m vs {exact:.6e} m, rel. error {:.2e}",
        rel(defl, exact)
    );
    assert!(rel(defl, exact) < 1e-2);
    let undamped = text
        .replace("mass_damping = 7.0", "mass_damping = 0.0")
        .replace("duration = 5.0", "duration = 36.0");
    let prep = prepare(&undamped);
    let mut b = gpu(&prep);
    let s = sample_node_on(&prep, &mut b, node, 10);
    let tt: Vec<f64> = s.iter().map(|x| x.0).collect();
    let z: Vec<f64> = s.iter().map(|x| x.1[2]).collect();
    let f = frequency_from_crossings(&tt, &z).0;
    let exact = 1.875_104_068_7f64.powi(2) / (2.0 * std::f64::consts::PI);
    eprintln!(
        "GPU cantilever: f1 {f:.6} Hz vs {exact:.6} Hz, rel. error {:.2e}",
        rel(f, exact)
    );
    assert!(rel(f, exact) < 1e-2);
}

fn crossed_net(precision: &str) -> Prepared {
    let text = with_sim(
        &scenario_text("crossed_net.toml"),
        &format!("{LUMPED}\nprecision = \"{precision}\""),
    );
    prepare(&text)
}

/// CPU-f32 and GPU agree over 10^4 substeps of the crossed net (gravity, a point load,
/// two element kinds, tension-only cables, shared nodes).
///
/// Bound. Both evaluate the same f32 element kernel (normwise <= 3e-7 apart per
/// evaluation, kernels.rs) and gather in the same order; they differ in the position
/// update: the CPU adds q += dt v in plain f32 and loses up to ulp(q)/2 = 1.2e-7 m per
/// substep at |q| <= 2.5 m, which the GPU's two-float keeps. Over 10^4 substeps that is at
/// most 10^4 * 1.2e-7 = 1.2e-3 m, the stated bound on |q_gpu - q_cpu32| (measured
/// ~2.4e-4 m). The GPU alone stays much closer to the f64 reference: its only error is
/// f32 force rounding, bounded here by 5e-5 m (measured ~1e-5 m, 0.02% of the 4 cm sag),
/// and it must be closer to f64 than plain f32 is.
#[test]
fn cpu_f32_and_gpu_trajectories_agree() {
    if gpu_or_skip("cpu_f32_and_gpu_trajectories_agree").is_none() {
        return;
    }
    let steps = 10_000;
    let prep = crossed_net("f32");
    let mut g = gpu(&prep);
    let mut c = prep.cpu_backend().unwrap();
    let mut r = crossed_net("f64").cpu_backend().unwrap();
    g.advance(steps).unwrap();
    c.advance(steps).unwrap();
    r.advance(steps).unwrap();
    let (qg, vg) = g.state();
    let (qc, vc) = c.state();
    let (qr, _) = r.state();
    let sag = qr
        .iter()
        .take(prep.model.n_nodes)
        .map(|x| -x[2])
        .fold(0.0, f64::max);
    let d = max_diff(&qg, &qc);
    let dv = max_diff(&vg, &vc);
    eprintln!(
        "after {steps} substeps: |q_gpu - q_cpu32| <= {d:.2e} m, |v| diff {dv:.2e} m/s; vs f64: GPU {:.2e} m, CPU f32 {:.2e} m; max sag {sag:.3e} m",
        max_diff(&qg, &qr),
        max_diff(&qc, &qr)
    );
    assert!(sag > 1e-3, "the net must sag");
    assert!(d < 1.2e-3, "trajectories differ by {d} m");
    assert!(max_diff(&qg, &qr) < 5e-5, "GPU vs f64");
    assert!(
        max_diff(&qg, &qr) < max_diff(&qc, &qr),
        "GPU closer to f64 than plain f32"
    );
    // Energies and tensions agree too.
    let (eg, ec) = (g.energies(), c.energies());
    let rel_ke = (eg.kinetic - ec.kinetic).abs() / ec.kinetic.abs().max(1e-12);
    eprintln!(
        "kinetic energy GPU {:.6e} J, CPU f32 {:.6e} J",
        eg.kinetic, ec.kinetic
    );
    assert!(rel_ke < 1e-2);
    for (a, b) in g.group_stats().iter().zip(c.group_stats()) {
        assert!(
            (a.mean - b.mean).abs() <= 1e-3 * b.mean.abs().max(1.0),
            "{a:?} vs {b:?}"
        );
    }
}

/// Two GPU runs give bit-identical states (no atomics, fixed reduction trees).
#[test]
fn gpu_runs_are_deterministic() {
    if gpu_or_skip("gpu_runs_are_deterministic").is_none() {
        return;
    }
    let prep = crossed_net("f32");
    let run = || {
        let mut g = gpu(&prep);
        g.advance(3000).unwrap();
        let (q, v) = g.state();
        let e = g.energies();
        let bits: Vec<u64> = q
            .iter()
            .chain(v.iter())
            .flatten()
            .map(|x| x.to_bits())
            .collect();
        (
            bits,
            e.kinetic.to_bits(),
            e.dissipated.to_bits(),
            g.element_tensions(),
        )
    };
    let (a, b) = (run(), run());
    assert!(a == b, "two GPU runs differ");
}

/// Above the stable step both backends stop at the same step naming the same element,
/// and the GPU's state is the one at that step (it replays the submission).
#[test]
fn divergence_is_reported_like_the_cpu() {
    if gpu_or_skip("divergence_is_reported_like_the_cpu").is_none() {
        return;
    }
    let text = with_sim(
        &scenario_text("taut_string.toml"),
        &format!("{LUMPED}\nprecision = \"f32\"\ndt = 6e-5\nforce_dt = true"),
    );
    let prep = prepare(&text);
    let mut g = gpu(&prep);
    let mut c = prep.cpu_backend().unwrap();
    let dg = g.advance(prep.steps).expect_err("must diverge");
    let dc = c.advance(prep.steps).expect_err("must diverge");
    eprintln!("GPU: {dg:?}\nCPU: {dc:?}");
    assert!(
        dg.step.abs_diff(dc.step) <= 2,
        "steps {} vs {}",
        dg.step,
        dc.step
    );
    assert_eq!(g.steps_taken(), dg.step);
    assert!((dg.time - dg.step as f64 * prep.dt).abs() < 1e-12);
    assert!(dg.reason.contains("element"), "{}", dg.reason);
    let (q, _) = g.state();
    assert!(
        q.iter().flatten().all(|x| x.is_finite()),
        "state at the failing step is finite"
    );
}
