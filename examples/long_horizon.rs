//! Long-horizon accuracy benchmark (issue 10 item 5; not a CI test): f32 positions with
//! compensated (two-float) sums against the CPU backend in f64, over up to 10^8 substeps.
//!
//! `cargo run --release --example long_horizon -- [--steps N] [--backend gpu|cpu32]
//! [--gpu-path auto|persistent|dispatch]` (the GPU's integration path, src/gpu/persistent.rs;
//! auto takes the persistent single-workgroup kernel on this 16-element string)
//!
//! The case is the GPU test suite's translating taut string (tests/gpu/long_horizon.rs):
//! a pretensioned string whose pinned ends move along its axis at 2 cm/s while it
//! vibrates, started moving with the ends (no longitudinal wave is launched). Every node
//! moves by dt v = 3.5e-7 m per substep, 1.5 to 3 ulp of an f32 coordinate, so plain f32
//! accumulation loses a large share of each increment, while the two-float update keeps
//! it. The candidate (`gpu`: the GPU backend, two-float positions; `cpu32`: the CPU backend
//! in f32, plain accumulation, for contrast) and the f64 reference advance side by side;
//! at checkpoints 10^4, 10^5, ... and N the program prints max |q - q_f64| over the nodes,
//! per component, and the drift per simulated second (the distance's growth from the
//! previous checkpoint divided by the simulated time between them).
//!
//! Stated bound (argued in tests/gpu/long_horizon.rs, where 10^6 substeps are a CI test):
//! the distance is set by f32 force rounding (element differences of f32 coordinates,
//! strain noise ~2e-6), not by accumulation, and the driven ends keep it bounded: 1e-4 m.
//! The program exits 1 when the GPU's distance exceeds it at any checkpoint. Measured
//! (README "GPU backend"): it holds to 10^6 substeps (3.35e-5 m) but not beyond: 2.76e-4 m
//! at 10^7, growing linearly at ~1.5e-6 m per simulated second, so "at any horizon" was
//! wrong; the drift's cause is not found.

use hoopsim::solver::NetBackend;
use hoopsim::solver::run::{Overrides, Prepared};
use std::time::Instant;

const BOUND_M: f64 = 1e-4;

fn scenario(precision: &str) -> String {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenarios/taut_string.toml"
    ))
    .expect("scenarios/taut_string.toml");
    text.replace(
        "[simulation]",
        &format!("[simulation]\nmass = \"lumped\"\nprecision = \"{precision}\""),
    )
    .replace(
        "at = 0.0\n",
        "at = 0.0\nmotion = { type = \"linear\", velocity = [0.02, 0.0, 0.0] }\n",
    )
    .replace(
        "at = 1.0\n",
        "at = 1.0\nmotion = { type = \"linear\", velocity = [0.02, 0.0, 0.0] }\n",
    )
}

fn candidate(kind: &str, path: &str, prep: &Prepared) -> Box<dyn NetBackend> {
    #[cfg(not(feature = "gpu"))]
    let _ = path;
    match kind {
        "cpu32" => prep.cpu_backend().expect("CPU backend"),
        #[cfg(feature = "gpu")]
        "gpu" => {
            use hoopsim::gpu::{GpuBackend, GpuContext, GpuPath};
            let path = match path {
                "auto" => GpuPath::Auto,
                "persistent" => GpuPath::Persistent,
                "dispatch" => GpuPath::Dispatch,
                other => {
                    eprintln!("--gpu-path {other}: expected auto, persistent or dispatch");
                    std::process::exit(2);
                }
            };
            let ctx = GpuContext::new().expect("GPU adapter");
            Box::new(GpuBackend::with_path(ctx, &prep.model, prep.dt, path).expect("GPU backend"))
        }
        other => {
            eprintln!("--backend {other}: expected gpu (feature gpu) or cpu32");
            std::process::exit(2);
        }
    }
}

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> [f64; 3] {
    let mut m = [0.0f64; 3];
    for (x, y) in a.iter().zip(b) {
        for c in 0..3 {
            m[c] = m[c].max((x[c] - y[c]).abs());
        }
    }
    m
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let arg = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let steps: u64 = arg("--steps")
        .map(|s| s.parse::<f64>().expect("--steps: a number") as u64)
        .unwrap_or(1_000_000);
    let kind = arg("--backend").unwrap_or_else(|| "gpu".to_string());
    let path = arg("--gpu-path").unwrap_or_else(|| "auto".to_string());
    let ov = Overrides {
        threads: Some(1),
        ..Overrides::default()
    };
    let p64 = Prepared::from_text(&scenario("f64"), &ov).expect("f64 scenario");
    let p32 = Prepared::from_text(&scenario("f32"), &ov).expect("f32 scenario");
    let mut r = p64.cpu_backend().expect("CPU backend");
    let mut c = candidate(&kind, &path, &p32);
    let mut v0 = vec![[0.0; 3]; p64.model.n_slots];
    for v in v0.iter_mut().take(p64.model.n_nodes) {
        v[0] = 0.02;
    }
    let q0 = p64.model.q0.clone();
    r.set_state(&q0, &v0, 0.0, 0);
    c.set_state(&q0, &v0, 0.0, 0);
    let dt = p64.dt;
    println!(
        "long horizon: {kind} vs CPU f64, taut string ({} elements, dt {dt:.3e} s), {steps} substeps",
        p64.model.elements.len()
    );
    println!("candidate: {}", c.describe());
    println!(
        "{:>12} {:>10} {:>11} {:>11} {:>11} {:>11} {:>13} {:>9}",
        "substeps", "sim t [s]", "max |dq| m", "dx", "dy", "dz", "drift m/s", "wall s"
    );
    let mut checkpoints: Vec<u64> = (4..=12)
        .map(|e| 10u64.pow(e))
        .filter(|&k| k < steps)
        .collect();
    checkpoints.push(steps);
    let (mut done, mut last_d, mut last_t) = (0u64, 0.0f64, 0.0f64);
    let (mut worst, start) = (0.0f64, Instant::now());
    // Chunks bound the GPU's command buffers and let the lines appear as it goes.
    let chunk = 1_000_000u64;
    for &k in &checkpoints {
        while done < k {
            let n = (k - done).min(chunk);
            r.advance(n).expect("f64 reference");
            c.advance(n).expect("candidate");
            done += n;
        }
        let d = max_diff(&c.positions(), &r.positions());
        let dmax = d.iter().cloned().fold(0.0, f64::max);
        let t = done as f64 * dt;
        let drift = (dmax - last_d) / (t - last_t);
        worst = worst.max(dmax);
        println!(
            "{done:>12} {t:>10.3} {dmax:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {drift:>13.3e} {:>9.1}",
            d[0],
            d[1],
            d[2],
            start.elapsed().as_secs_f64()
        );
        (last_d, last_t) = (dmax, t);
    }
    let travel = r.positions()[0][0] - q0[0][0];
    println!(
        "end: travel {travel:.4} m; worst max |q - q_f64| {worst:.3e} m (bound for the GPU {BOUND_M:.0e} m)"
    );
    if kind == "gpu" && worst > BOUND_M {
        eprintln!("long horizon: GPU distance {worst:.3e} m exceeds {BOUND_M:.0e} m");
        std::process::exit(1);
    }
}
