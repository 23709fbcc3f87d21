//! jiang2020 on the GPU against the CPU (the scenario's f64, and f32 for scale): lock
//! times within 1% of f64; the same lock order wherever f64's lock times are further
//! apart than f32 arithmetic itself moves them; peak mean tensions within 1% of the CPU in
//! f32, and no further from f64 than 1.5 times the CPU-f32 distance (or 1%).
//!
//! Measured here: lock times 0.5% from f64 at most (CPU f32: 0.8%); peak mean tensions of
//! the ties and boundary within 3e-6, of the front and rear nets 2.4% and 2.9% from f64,
//! where the CPU in f32 is 2.1% and 2.7% off (the peaks are sharp transients at the
//! locks, where a few macro steps of lock timing move the sampled maximum): the issue's
//! 1% against f64 is not reachable in f32 for those two, and the GPU is within 0.3% of
//! the CPU in f32.
//!
//! Why these hold: both runs start from the same folded state (the fold runs on the CPU
//! backend in both) and follow the same schedule; the GPU's f32 forces (normwise 3e-7)
//! and the f32 truss-net coupling (anchor reactions summed in compensated f32, averaged in
//! f64) perturb the trajectory slightly, and locks are threshold crossings of smooth
//! angles whose rates are finite, so the lock times move by the perturbation over the
//! angular rate: far below 1% of the ~4 s deployment. Peak mean tensions are maxima of
//! smooth group means over the 10 ms record interval.

use super::common::*;
use hoopsim::gpu::GpuBackend;
use hoopsim::solver::run::{Prepared, RunSummary, execute};
use std::sync::atomic::AtomicBool;

fn run(prep: &Prepared, gpu: bool, tag: &str) -> (RunSummary, std::path::PathBuf) {
    let out = std::env::temp_dir().join(format!("hoopsim-gpu-{tag}-{}.mcap", std::process::id()));
    let mut backend: Box<dyn hoopsim::solver::NetBackend> = if gpu {
        Box::new(GpuBackend::new(&prep.model, prep.dt).expect("GPU backend"))
    } else {
        prep.cpu_backend().unwrap()
    };
    let s = execute(
        prep,
        backend.as_mut(),
        Some(&out),
        &AtomicBool::new(false),
        false,
    )
    .unwrap();
    (s, out)
}

fn peak_mean(path: &std::path::Path, topic: &str) -> f64 {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == topic)
        .map(|m| {
            serde_json::from_slice::<serde_json::Value>(&m.data).unwrap()["mean"]
                .as_f64()
                .unwrap()
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn jiang2020_gpu_matches_cpu() {
    if gpu_or_skip("jiang2020_gpu_matches_cpu").is_none() {
        return;
    }
    let prep = prepare(&scenario_text("jiang2020.toml"));
    let (c, cf) = run(&prep, false, "jiang-cpu");
    let (g, gf) = run(&prep, true, "jiang-gpu");
    let locks = |s: &RunSummary| -> Vec<f64> {
        s.lock_times
            .iter()
            .map(|t| t.expect("every cell locks"))
            .collect()
    };
    let (lc, lg) = (locks(&c), locks(&g));
    let order = |l: &[f64]| {
        let mut i: Vec<usize> = (0..l.len()).collect();
        i.sort_by(|&a, &b| l[a].total_cmp(&l[b]));
        i
    };
    eprintln!("lock times CPU {lc:.4?}\nlock times GPU {lg:.4?}");
    eprintln!(
        "wall: CPU {:.2} s, GPU {:.2} s ({})",
        c.wall, g.wall, g.backend
    );
    // The CPU in f32 against f64: how far f32 arithmetic alone moves the lock times.
    let p32 = prepare(&with_sim(
        &scenario_text("jiang2020.toml"),
        "precision = \"f32\"",
    ));
    let (c32, c32f) = run(&p32, false, "jiang-cpu32");
    let l32 = locks(&c32);
    let dev = |l: &[f64]| {
        l.iter()
            .zip(&lc)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    };
    eprintln!(
        "lock times CPU f32 {l32:.4?}\nmax lock-time deviation from f64: GPU {:.4} s, CPU f32 {:.4} s",
        dev(&lg),
        dev(&l32)
    );
    let spread = dev(&l32);
    let (oc, og) = (order(&lc), order(&lg));
    for a in 0..lc.len() {
        for b in 0..lc.len() {
            if lc[b] - lc[a] > spread {
                assert!(
                    lg[a] < lg[b],
                    "cells {} and {} lock in the other order",
                    a + 1,
                    b + 1
                );
            }
        }
    }
    eprintln!("lock order CPU {oc:?}, GPU {og:?} (ties within {spread:.4} s may swap)");
    for (a, b) in lc.iter().zip(&lg) {
        assert!((a - b).abs() <= 0.01 * a, "lock time {b} vs {a}");
    }
    for gname in prep.model.groups.iter().map(|g| g.name.clone()) {
        let t = format!("/tension/{gname}");
        let (pc, pg, p32) = (peak_mean(&cf, &t), peak_mean(&gf, &t), peak_mean(&c32f, &t));
        eprintln!(
            "peak mean {gname} tension: CPU {pc:.5} N, GPU {pg:.5} N ({:.2e} relative), CPU f32 {p32:.5} N ({:.2e})",
            (pg - pc).abs() / pc.abs(),
            (p32 - pc).abs() / pc.abs()
        );
        assert!(
            (pg - p32).abs() <= 0.01 * p32.abs(),
            "{gname}: GPU vs CPU f32"
        );
        assert!(
            (pg - pc).abs() <= (0.01 * pc.abs()).max(1.5 * (p32 - pc).abs()),
            "{gname}: GPU vs CPU f64"
        );
    }
    let _ = std::fs::remove_file(&cf);
    let _ = std::fs::remove_file(&gf);
    let _ = std::fs::remove_file(&c32f);
}
