//! Long horizon: 10^6 substeps against the CPU in f64, for the GPU (two-float positions)
//! and for plain f32 accumulation (the CPU backend in f32).
//!
//! Two cases, because two f32 effects compete. (1) A taut cable translating along its
//! axis at 2 cm/s while it vibrates: every node moves by dt v = 3.5e-7 m per substep,
//! 1.5 to 3 ulp of a coordinate in [0.5, 2] m. The GPU's element kernel forms each chord
//! r_a - r_b from the two-float positions ((hi_a - hi_b) + (lo_a - lo_b), the high parts
//! subtracting exactly), so its force rounding does not grow with the distance travelled;
//! plain f32 forms it from f32 coordinates (ulp(2 m) = 2.4e-7 m on 0.125 m elements: a
//! strain noise of ~2e-6, i.e. 0.2 N on the 100 N pretension, and 30 times that at 35 m).
//! What is left on the GPU is the f32 strain itself: eps = |r_x| - 1 = 1e-3 is formed
//! from |r_x| ~ 1 with an absolute error of ~ulp(1) = 1.2e-7, a tension bias of up to
//! 1.2e-4 relative, so the string's transverse frequency (omega = 157 rad/s, amplitude
//! A = 1e-4 m) may differ from the f64 run's by up to 6e-5 omega and the vibration's phase
//! drifts: |q_z - q_z,f64| <= A dw t = 1.65e-5 m at t = 17.5 s. Stated bound 2e-5 m.
//! Measured: GPU 4.3e-6 m (before the chord was compensated: 3.4e-5 m, over the bound),
//! plain f32 4.0e-5 m.
//! (2) Free flight of a force-free slack cable isolates the accumulation: plain f32 loses
//! 8e-2 m over 10^6 substeps, the two-float update 2.5e-8 m (the f32 rounding of dt and v).

use super::common::*;
use hoopsim::gpu::GpuBackend;
use hoopsim::solver::NetBackend;

fn moving_string(precision: &str) -> String {
    let text = with_sim(
        &scenario_text("taut_string.toml"),
        &format!("mass = \"lumped\"\nprecision = \"{precision}\""),
    );
    text.replace(
        "at = 0.0\n",
        "at = 0.0\nmotion = { type = \"linear\", velocity = [0.02, 0.0, 0.0] }\n",
    )
    .replace(
        "at = 1.0\n",
        "at = 1.0\nmotion = { type = \"linear\", velocity = [0.02, 0.0, 0.0] }\n",
    )
}

#[test]
fn million_substeps_drift_against_f64() {
    if gpu_or_skip("million_substeps_drift_against_f64").is_none() {
        return;
    }
    let steps = 1_000_000u64;
    let p64 = prepare(&moving_string("f64"));
    let p32 = prepare(&moving_string("f32"));
    assert!(p64.model.pins.len() == 2);
    let mut r = p64.cpu_backend().unwrap();
    let mut c = p32.cpu_backend().unwrap();
    let mut g = GpuBackend::new(&p32.model, p32.dt).expect("GPU backend");
    // Start every slot moving with the ends, so no longitudinal wave is launched.
    let mut v0 = vec![[0.0; 3]; p64.model.n_slots];
    for v in v0.iter_mut().take(p64.model.n_nodes) {
        v[0] = 0.02;
    }
    let q0 = p64.model.q0.clone();
    r.set_state(&q0, &v0, 0.0, 0);
    c.set_state(&q0, &v0, 0.0, 0);
    g.set_state(&q0, &v0, 0.0, 0);
    r.advance(steps).unwrap();
    c.advance(steps).unwrap();
    let start = std::time::Instant::now();
    g.advance(steps).unwrap();
    let wall = start.elapsed().as_secs_f64();
    let n = p64.model.n_nodes;
    let qr = r.positions();
    let (eg, ec) = (max_diff(&g.positions(), &qr), max_diff(&c.positions(), &qr));
    let travel = qr[0][0];
    let (qg, qc) = (g.positions(), c.positions());
    for comp in 0..3 {
        let e1 = qg
            .iter()
            .zip(&qr)
            .map(|(a, b)| (a[comp] - b[comp]).abs())
            .fold(0.0, f64::max);
        let e2 = qc
            .iter()
            .zip(&qr)
            .map(|(a, b)| (a[comp] - b[comp]).abs())
            .fold(0.0, f64::max);
        let amp = qr.iter().map(|a| a[comp].abs()).fold(0.0, f64::max);
        eprintln!("component {comp}: GPU {e1:.2e}, f32 {e2:.2e}, |q| max {amp:.2e}");
    }
    eprintln!(
        "after {steps} substeps ({:.2} s simulated, {n} nodes, travel {travel:.4} m): max |q - q_f64| GPU two-float {eg:.2e} m, CPU plain f32 {ec:.2e} m (GPU wall {wall:.1} s)",
        steps as f64 * p64.dt
    );
    assert!(
        (travel - 0.02 * steps as f64 * p64.dt).abs() < 1e-9,
        "pins follow their motion"
    );
    assert!(eg < 2e-5, "GPU drift {eg} m");
    assert!(ec > 0.0, "plain f32 differs from f64");
}

/// Pure accumulation: a slack tension-only cable (no force at all) in free flight at
/// constant velocity for 10^6 substeps. The f64 reference is exact to ~1e-10 m; plain f32
/// loses up to ulp(q)/2 per substep, systematically for a constant increment (up to
/// 10^6 * 6e-8 = 0.06 m); the two-float update is exact up to its own 2^-48 relative
/// resolution. Bounds: GPU within 1e-7 m of f64, plain f32 at least 100 times worse.
#[test]
fn free_flight_accumulation_two_float_vs_plain_f32() {
    if gpu_or_skip("free_flight_accumulation_two_float_vs_plain_f32").is_none() {
        return;
    }
    let steps: u64 = 1_000_000;
    let text = |precision: &str| {
        format!(
            r#"
[simulation]
duration = 100.0
dt = 1.5e-5
mass = "lumped"
precision = "{precision}"

[[material]]
name = "wire"
EA = 1.0e5
rhoA = 0.01

[[group]]
name = "slack"
material = "wire"
strain = "engineering"
tension_only = true

[[cable]]
name = "c"
group = "slack"
points = [[0.3, -1.2, 0.7], [2.3, -0.2, 1.1]]
elements = 8
stress_free_length = 2.5
"#
        )
    };
    let p64 = prepare(&text("f64"));
    let p32 = prepare(&text("f32"));
    let mut r = p64.cpu_backend().unwrap();
    let mut c = p32.cpu_backend().unwrap();
    let mut g = GpuBackend::new(&p32.model, p32.dt).expect("GPU backend");
    let vel = [0.0213, -0.0117, 0.0071];
    let v0: Vec<[f64; 3]> = (0..p64.model.n_slots)
        .map(|s| if s < p64.model.n_nodes { vel } else { [0.0; 3] })
        .collect();
    let q0 = p64.model.q0.clone();
    for b in [&mut r as &mut Box<dyn NetBackend>, &mut c] {
        b.set_state(&q0, &v0, 0.0, 0);
    }
    g.set_state(&q0, &v0, 0.0, 0);
    r.advance(steps).unwrap();
    c.advance(steps).unwrap();
    g.advance(steps).unwrap();
    let qr = r.positions();
    let exact_err = qr
        .iter()
        .zip(&q0)
        .flat_map(|(a, b)| {
            (0..3).map(move |k| (a[k] - (b[k] + vel[k] * steps as f64 * 1.5e-5)).abs())
        })
        .fold(0.0, f64::max);
    let (eg, ec) = (max_diff(&g.positions(), &qr), max_diff(&c.positions(), &qr));
    eprintln!(
        "free flight, {steps} substeps: f64 vs exact {exact_err:.1e} m; GPU two-float {eg:.2e} m; CPU plain f32 {ec:.2e} m"
    );
    assert!(
        exact_err < 1e-8,
        "the cable must fly free (f64 {exact_err})"
    );
    assert!(eg < 1e-7, "two-float accumulation error {eg} m");
    assert!(
        ec > 100.0 * eg.max(1e-9),
        "plain f32 should be far worse ({ec} m)"
    );
}
