//! Compares two state files (`hoopsim run --checkpoint`, `hoopsim fold --out`) of the
//! same scenario, slot by slot: `cargo run --release --example state_diff -- A B [START]`.
//!
//! Prints max |q_A - q_B| over all net slots (positions [m] and gradients [-]) and, with
//! START (the state both runs began from), the largest motion max |q_B - q_START| over
//! the span, so the difference can be read relative to what moved. Used by
//! tools/gpu-bench.sh for the GPU against CPU f32 parity of the large antenna. With a
//! fourth argument BOUND_REL it exits 1 when the difference exceeds BOUND_REL times the
//! motion plus STEPS x ulp(|q| max) / 2 (STEPS: the B run's substeps since START; the
//! CPU's plain f32 position accumulation may lose up to half an ulp per substep, which
//! the GPU's two-float update does not).

use hoopsim::state::SimState;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        eprintln!("usage: state_diff A B [START [BOUND_REL]]");
        std::process::exit(2);
    }
    let read = |p: &str| {
        SimState::read(std::path::Path::new(p)).unwrap_or_else(|e| {
            eprintln!("{p}: {e}");
            std::process::exit(2)
        })
    };
    let (a, b) = (read(&args[0]), read(&args[1]));
    if a.q.len() != b.q.len() {
        eprintln!("different slot counts: {} and {}", a.q.len(), b.q.len());
        std::process::exit(2);
    }
    let diff = |x: &[[f64; 3]], y: &[[f64; 3]]| {
        x.iter()
            .zip(y)
            .flat_map(|(p, q)| (0..3).map(move |c| (p[c] - q[c]).abs()))
            .fold(0.0f64, f64::max)
    };
    let d = diff(&a.q, &b.q);
    print!("slots {}  max |q_A - q_B| {d:.3e}", a.q.len());
    if let Some(start) = args.get(2).map(|p| read(p)) {
        let motion = diff(&b.q, &start.q);
        let steps = b.net_steps.saturating_sub(start.net_steps);
        let qmax = b.q.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()));
        let ulp = qmax * f32::EPSILON as f64;
        print!(
            "  motion {motion:.3e}  substeps {steps}  rel {:.3e}",
            d / motion.max(1e-300)
        );
        if let Some(rel) = args.get(3).map(|r| r.parse::<f64>().expect("BOUND_REL")) {
            let bound = rel * motion + steps as f64 * ulp / 2.0;
            println!("  bound {bound:.3e}");
            if d > bound {
                eprintln!("state_diff: {d:.3e} exceeds the bound {bound:.3e}");
                std::process::exit(1);
            }
            return;
        }
    }
    println!();
}
