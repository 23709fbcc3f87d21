//! The consistent mass on the GPU: the Jacobi-preconditioned Chebyshev solve against the
//! assembled M in f64, and end to end against the CPU (exact skyline solve).
//!
//! Solve bound: the plan's iteration count guarantees an error reduction of 2 rho^N <=
//! 1e-6 from a zero start (rho = (sqrt(kappa) - 1) / (sqrt(kappa) + 1) over the bounds of
//! D^-1 M); f32 arithmetic adds a residual floor of about kappa * u * (|M| |a|) / |f| ~
//! 1e-6 for kappa < 30. Stated: free-row residual |M a - f| <= 1e-5 |f| (max norms).

use super::common::*;
use hoopsim::gpu::GpuBackend;
use hoopsim::net::mass::assemble;
use hoopsim::scenario::MassKind;
use hoopsim::solver::NetBackend;

fn crossed(precision: &str) -> hoopsim::solver::run::Prepared {
    prepare(&with_sim(
        &scenario_text("crossed_net.toml"),
        &format!("mass = \"consistent\"\nprecision = \"{precision}\""),
    ))
}

#[test]
fn chebyshev_solve_residual() {
    if gpu_or_skip("chebyshev_solve_residual").is_none() {
        return;
    }
    let prep = crossed("f32");
    let mut g = GpuBackend::new(&prep.model, prep.dt).expect("GPU backend");
    let plan = g.solve_plan().expect("consistent plan").clone();
    assert!(plan.reduction <= 1e-6);
    // Cold (zero) start, then warm-started after 200 substeps.
    for warm in [false, true] {
        if warm {
            g.advance(200).unwrap();
        }
        check_residual(&prep, &plan, &mut g, warm);
    }
}

fn check_residual(
    prep: &hoopsim::solver::run::Prepared,
    plan: &hoopsim::gpu::chebyshev::ChebyshevPlan,
    g: &mut GpuBackend,
    warm: bool,
) {
    let (f, a) = g.forces_and_accelerations().unwrap();
    let m = assemble(&prep.model, MassKind::Consistent);
    let n = prep.model.n_slots;
    let mut ma = vec![[0.0f64; 3]; n];
    for (&(i, j), &v) in &m {
        for c in 0..3 {
            ma[i as usize][c] += v * a[j as usize][c];
            if i != j {
                ma[j as usize][c] += v * a[i as usize][c];
            }
        }
    }
    let fixed = prep.model.fixed_mask();
    let scale = (0..n)
        .filter(|&s| !fixed[s])
        .flat_map(|s| f[s])
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let worst = (0..n)
        .filter(|&s| !fixed[s])
        .flat_map(|s| (0..3).map(move |c| (s, c)))
        .map(|(s, c)| (ma[s][c] - f[s][c]).abs())
        .fold(0.0f64, f64::max);
    eprintln!(
        "Chebyshev ({}): bounds [{:.4}, {:.4}] (kappa {:.2}), {} iterations, planned reduction {:.1e}; free-row residual {:.2e} of |f| = {scale:.3e}",
        if warm { "warm start" } else { "cold start" },
        plan.lambda_min,
        plan.lambda_max,
        plan.lambda_max / plan.lambda_min,
        plan.iterations,
        plan.reduction,
        worst / scale
    );
    assert!(worst <= 1e-5 * scale, "residual {worst} vs |f| {scale}");
}

/// The crossed net with the consistent mass, 2000 substeps: GPU (Chebyshev, f32) against
/// the CPU's exact skyline solve in f32 and f64. The GPU's solve error is <= 1e-5 relative
/// (above) on the Jacobi-scaled system; the CPU in f32 runs the Cholesky substitutions of
/// the unscaled M in f32 (kappa(M) ~ 1e3 here, gradient and position slots differ by L0^2),
/// so its accelerations carry ~kappa(M) u ~ 1e-4 relative error and its trajectory leaves
/// f64 faster (measured 1.0e-3 m against the GPU's 3.5e-6 m). Bounds: GPU within 5e-5 m of
/// f64 (the lumped run's bound), closer than the CPU in f32, and therefore within the
/// CPU-f32 error + 5e-5 m of the CPU in f32.
#[test]
fn consistent_trajectories_agree() {
    if gpu_or_skip("consistent_trajectories_agree").is_none() {
        return;
    }
    let steps = 2000;
    let p32 = crossed("f32");
    let mut g = GpuBackend::new(&p32.model, p32.dt).expect("GPU backend");
    let mut c = p32.cpu_backend().unwrap();
    let mut r = crossed("f64").cpu_backend().unwrap();
    g.advance(steps).unwrap();
    c.advance(steps).unwrap();
    r.advance(steps).unwrap();
    let (qg, qc, qr) = (g.state().0, c.state().0, r.state().0);
    let (d, dg, dc) = (max_diff(&qg, &qc), max_diff(&qg, &qr), max_diff(&qc, &qr));
    eprintln!(
        "consistent mass, {steps} substeps: |q_gpu - q_cpu32| {d:.2e} m; vs f64: GPU {dg:.2e} m, CPU f32 {dc:.2e} m"
    );
    assert!(d <= dc + 5e-5, "GPU vs CPU f32: {d}");
    assert!(dg < 5e-5, "GPU vs f64: {dg}");
    assert!(dg < dc, "GPU closer to f64 than plain f32");
    let (eg, er) = (g.energies(), r.energies());
    eprintln!(
        "kinetic energy: GPU {:.6e} J, CPU f64 {:.6e} J",
        eg.kinetic, er.kinetic
    );
    assert!((eg.kinetic - er.kinetic).abs() < 1e-2 * er.kinetic.abs());
}

/// Taut string, consistent mass, first mode within 0.5% (the verification bound), over
/// 0.13 s (three periods: the GPU's 20 Chebyshev iterations per substep make a full
/// 0.2 s run slow on a software adapter).
#[test]
fn taut_string_consistent_on_gpu() {
    if gpu_or_skip("taut_string_consistent_on_gpu").is_none() {
        return;
    }
    let text = with_sim(&scenario_text("taut_string.toml"), "mass = \"consistent\"")
        .replace("duration = 0.2", "duration = 0.13");
    let prep = prepare(&text);
    let node = prep
        .model
        .probes
        .iter()
        .find(|p| p.name == "mid")
        .unwrap()
        .node;
    let mut g = GpuBackend::new(&prep.model, prep.dt).expect("GPU backend");
    let (mut t, mut z) = (vec![0.0], vec![g.slot(node as usize).0[2]]);
    while g.steps_taken() < prep.steps {
        g.advance(4.min(prep.steps - g.steps_taken())).unwrap();
        t.push(g.time());
        z.push(g.slot(node as usize).0[2]);
    }
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    let mut cross = Vec::new();
    for k in 1..z.len() {
        let (a, b) = (z[k - 1] - mean, z[k] - mean);
        if a < 0.0 && b >= 0.0 {
            cross.push(t[k - 1] + (t[k] - t[k - 1]) * (-a) / (b - a));
        }
    }
    assert!(cross.len() >= 3, "{} crossings", cross.len());
    let f = (cross.len() - 1) as f64 / (cross[cross.len() - 1] - cross[0]);
    let exact = 1.0 / (2.0 * 2.0) * (100.0f64 / (0.01 / 1.001)).sqrt();
    let err = (f - exact).abs() / exact;
    eprintln!(
        "GPU taut string (consistent mass): {f:.5} Hz vs {exact:.5} Hz, rel. error {err:.2e}"
    );
    assert!(err < 5e-3);
}
