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
//! at checkpoints 10^4, 10^5, 10^6, 10^7, every 10^7 after it, and N the program prints max |q - q_f64| over the nodes,
//! per component, and the drift per simulated second (the distance's growth from the
//! previous checkpoint divided by the simulated time between them).
//!
//! What max |q - q_f64| measures, and the bounds. The GPU's element kernel forms each
//! chord from the two-float positions (shaders/element_body.wgsl), so its force rounding
//! does not grow as the string travels; before it did (the chord from the f32 high parts
//! erred by ulp(x), 4e-6 m at 35 m, a tension noise of ~3 % that pumped the transverse
//! vibration: 2.76e-4 m at 10^7 substeps, 6.8e-2 m at 10^8). What is left is the f32
//! strain: eps = |r_x| - 1 ~ 1e-3 from |r_x| ~ 1 to ~ulp(1), a tension bias of up to 1e-4,
//! so the f32 string vibrates at a frequency off by ~1e-5 and the vibration's phase runs
//! off linearly in time: the transverse (z) distance grows as A dw t until it saturates
//! at twice the amplitude A = 1e-4 m, whatever the accuracy. So the program also prints,
//! at the middle node, the mode-1 envelope sqrt(z^2 + (z'/w)^2) (relative to the f64
//! run's) and the phase difference, which separate the two: the envelope says whether
//! the vibration keeps its energy. Bounds for the GPU (exit 1 when exceeded): x and y
//! within 1e-4 m of f64 (the axis and the plane, untouched by the phase: measured 1.0e-5
//! m at 10^7 substeps, growing like a random walk), the envelope within 1e-2.

use hoopsim::solver::NetBackend;
use hoopsim::solver::run::{Overrides, Prepared};
use std::time::Instant;

/// Bound on max |x - x_f64| and |y - y_f64| (the string's plane and axis): see the
/// module documentation.
const AXIAL_BOUND_M: f64 = 1e-4;
/// Bound on the mode-1 envelope's relative difference from the f64 run's.
const ENVELOPE_BOUND: f64 = 1e-2;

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

/// Mode-1 envelope and phase at the string's middle node, from its transverse (z) value
/// and rate: a = sqrt(z^2 + (z'/w)^2), phi = atan2(-z'/w, z). Unlike |q - q_f64|, the
/// envelope does not grow with a phase difference: it says whether the vibration keeps
/// its energy, the phase says how far its clock has run off.
fn envelope(b: &dyn NetBackend, node: usize, omega: f64) -> (f64, f64) {
    let (q, v) = b.slot(node);
    let (z, w) = (q[2], v[2] / omega);
    ((z * z + w * w).sqrt(), (-w).atan2(z))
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
    // The string's fundamental: w = (pi / L) sqrt(T / rhoA) (L = 2 m, T = 100 N,
    // rhoA = 0.01 kg/m: 157.08 rad/s; the 16-element string's own lies within 1e-3 of it,
    // which modulates both runs' envelopes alike).
    let omega = std::f64::consts::PI / 2.0 * (100.0f64 / 0.01).sqrt();
    let mid = p64
        .model
        .probes
        .iter()
        .find(|p| p.name == "mid")
        .expect("taut_string.toml's mid probe")
        .node as usize;
    println!(
        "{:>12} {:>10} {:>11} {:>11} {:>11} {:>11} {:>13} {:>11} {:>11} {:>9}",
        "substeps",
        "sim t [s]",
        "max |dq| m",
        "dx",
        "dy",
        "dz",
        "drift m/s",
        "env rel",
        "phase rad",
        "wall s"
    );
    // Powers of ten, then every 10^7 substeps past 10^7 (a 10^8 run takes hours on
    // lavapipe: one that is stopped early still leaves its figures every ~15 minutes).
    let mut checkpoints: Vec<u64> = (4..=7)
        .map(|e| 10u64.pow(e))
        .chain((2..).map(|k| k * 10_000_000).take_while(|&k| k < steps))
        .filter(|&k| k < steps)
        .collect();
    checkpoints.push(steps);
    let (mut done, mut last_d, mut last_t) = (0u64, 0.0f64, 0.0f64);
    let (mut worst, mut worst_env, start) = (0.0f64, 0.0f64, Instant::now());
    let mut worst_axial = 0.0f64;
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
        worst_axial = worst_axial.max(d[0]).max(d[1]);
        let (ar, pr) = envelope(&*r, mid, omega);
        let (ac, pc) = envelope(&*c, mid, omega);
        let env = ac / ar - 1.0;
        let tau = std::f64::consts::TAU;
        let phase = (pc - pr + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI;
        worst_env = worst_env.max(env.abs());
        println!(
            "{done:>12} {t:>10.3} {dmax:>11.3e} {:>11.3e} {:>11.3e} {:>11.3e} {drift:>13.3e} {env:>11.3e} {phase:>11.3e} {:>9.1}",
            d[0],
            d[1],
            d[2],
            start.elapsed().as_secs_f64()
        );
        (last_d, last_t) = (dmax, t);
    }
    let travel = r.positions()[0][0] - q0[0][0];
    println!(
        "end: travel {travel:.4} m; worst max |q - q_f64| {worst:.3e} m, worst in x and y {worst_axial:.3e} m (bound for the GPU {AXIAL_BOUND_M:.0e} m), worst mode-1 envelope difference {worst_env:.3e} (bound {ENVELOPE_BOUND:.0e}); z: within twice the amplitude once the phase has run off"
    );
    if kind == "gpu" && (worst_axial > AXIAL_BOUND_M || worst_env > ENVELOPE_BOUND) {
        eprintln!(
            "long horizon: GPU outside its bounds (x, y {worst_axial:.3e} m; envelope {worst_env:.3e})"
        );
        std::process::exit(1);
    }
}
