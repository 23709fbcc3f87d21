//! jiang2020 on the GPU against the CPU (the scenario's f64, and f32 for scale): lock
//! times no further from f64 than 1.5 times what f32 arithmetic alone moves them (or 1%);
//! the same lock order wherever f64's lock times are further apart than twice that
//! allowance (so neither side's deviation can swap them); the peak of the 0.1 s moving
//! average of each group's mean tension up to the first lock no further from f64 than
//! 1.5 times the CPU-f32 distance (or 1%); the raw peak over the whole run (spikes and
//! lock transients) within 5% (or 1.5 times the CPU-f32 distance). GPU and CPU-f32 are
//! not compared with each other: both are f32-sized perturbations of the f64 trajectory
//! and drift apart like any two such (measured 0.7-1.2% on the front net's average peak
//! over two builds whose f64 nets differ by rounding).
//!
//! Measured here (one build; the figures move with rounding-level changes): lock times
//! 0.112 s (2.3%) from f64 at most, where the CPU in f32 is 0.092 s off; the front net's
//! 0.1 s averaged peak before the first lock 2.5% from f64 (CPU f32 1.8%), its raw
//! whole-run peak 3.4% (CPU f32 2.8%); ties and boundary (peaks in the folded state)
//! within 3e-6.
//!
//! Why the lock times are that sensitive: in the final phase the ring is closed (the
//! closure is implicit and stiff) and the latched cells ring in their stops; the last
//! cells are held a few mrad short of the lock angle by the closure (the vertical gap
//! equation ties their deficit to the others' stop penetration) and creep in over ~0.1 s,
//! so the last crossing times are ill-conditioned: a perturbation of the size of f32
//! rounding moves them by ~0.1 s, and which of the lagging cells (5, 7 or 12) crosses last
//! changes. The bound is therefore relative to the f32 CPU run, the measured size of that
//! sensitivity, not an absolute 1%. Both runs start from the same folded state (the fold
//! runs on the CPU backend in both) and follow the same schedule; the GPU's f32 forces
//! (normwise 3e-7) and the f32 coupling perturb the trajectory like the CPU's f32 does.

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

/// Largest group mean tension at or before `until` [s], of the raw record (`window` 1) or
/// of its centred moving average over `window` records.
fn peak_mean(path: &std::path::Path, topic: &str, until: f64, window: usize) -> f64 {
    let bytes = std::fs::read(path).unwrap();
    let means: Vec<f64> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(|m| m.ok())
        .filter(|m| m.channel.topic == topic && m.log_time as f64 <= until * 1e9)
        .map(|m| {
            hoopsim::record::read::TopicData::of_channel(&m.channel)
                .decode(&m.data)
                .unwrap()["mean"]
                .as_f64()
                .unwrap()
        })
        .collect();
    means
        .windows(window.min(means.len()).max(1))
        .map(|w| w.iter().sum::<f64>() / w.len() as f64)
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
    let allowance = 1.5 * spread;
    let (oc, og) = (order(&lc), order(&lg));
    for a in 0..lc.len() {
        for b in 0..lc.len() {
            if lc[b] - lc[a] > 2.0 * allowance {
                assert!(
                    lg[a] < lg[b],
                    "cells {} and {} lock in the other order",
                    a + 1,
                    b + 1
                );
            }
        }
    }
    eprintln!(
        "lock order CPU {oc:?}, GPU {og:?} (pairs within {:.4} s may swap)",
        2.0 * allowance
    );
    for (a, b) in lc.iter().zip(&lg) {
        assert!(
            (a - b).abs() <= (0.01 * a).max(allowance),
            "lock time {b} vs {a} (allowance {allowance:.4} s)"
        );
    }
    // Tensions: tight on the 0.1 s average up to the first lock (a well-conditioned
    // trajectory), loose on the raw peak over the whole run: single 10 ms samples catch
    // spikes of the oscillating mean (1.35 -> 1.40 -> 1.36 N within 20 ms on the front
    // net), and after the first lock the lock sequence itself is ill-conditioned.
    let first_lock = lc.iter().cloned().fold(f64::INFINITY, f64::min);
    for gname in prep.model.groups.iter().map(|g| g.name.clone()) {
        let t = format!("/tension/{gname}");
        for (phase, until, window, bound) in [
            ("0.1 s average, before the first lock", first_lock, 10, 0.01),
            ("raw, whole run", f64::INFINITY, 1, 0.05),
        ] {
            let (pc, pg, p32) = (
                peak_mean(&cf, &t, until, window),
                peak_mean(&gf, &t, until, window),
                peak_mean(&c32f, &t, until, window),
            );
            eprintln!(
                "peak mean {gname} tension, {phase}: CPU {pc:.5} N, GPU {pg:.5} N ({:.2e} relative), CPU f32 {p32:.5} N ({:.2e})",
                (pg - pc).abs() / pc.abs(),
                (p32 - pc).abs() / pc.abs()
            );
            assert!(
                (pg - pc).abs() <= (bound * pc.abs()).max(1.5 * (p32 - pc).abs()),
                "{gname}, {phase}: GPU vs CPU f64"
            );
        }
    }
    let _ = std::fs::remove_file(&cf);
    let _ = std::fs::remove_file(&gf);
    let _ = std::fs::remove_file(&c32f);
}
