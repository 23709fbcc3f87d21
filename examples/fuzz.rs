//! The long fuzz run (README, "Fuzzing"): mutated shipped scenarios through parse,
//! validation, build and the `check` report, with a watchdog that aborts on a hang.
//!
//! `cargo run --release --example fuzz -- --cases 1000000 [--seed N] [--max-elements N]
//! [--time-limit S]`; run it under `ulimit -v` to bound memory as well. Prints progress
//! every 10 000 cases and a summary; exits 1 on any failure, writing each failing case to
//! fuzz-failures/.

use hoopsim::fuzz::{FuzzConfig, run, shipped_corpus};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

fn arg(args: &[String], name: &str, default: u64) -> u64 {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map_or(default, |v| v.parse().expect("a number"))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let (corpus, weights) = shipped_corpus(&dir).expect("scenarios/");
    let cfg = FuzzConfig {
        seed: arg(&args, "--seed", 1),
        cases: arg(&args, "--cases", 100_000),
        corpus,
        weights,
        max_elements: arg(&args, "--max-elements", 200_000) as usize,
        time_limit: Duration::from_secs(arg(&args, "--time-limit", 60)),
    };
    // Watchdog: a case must finish within twice the time limit, else the run aborts.
    let done = Arc::new(AtomicU64::new(0));
    let (d, limit) = (done.clone(), cfg.time_limit * 2);
    std::thread::spawn(move || {
        let mut last = (u64::MAX, Instant::now());
        loop {
            std::thread::sleep(Duration::from_secs(1));
            let n = d.load(Ordering::Relaxed);
            if n != last.0 {
                last = (n, Instant::now());
            } else if last.1.elapsed() > limit {
                eprintln!("HANG: case {n} has not finished after {limit:?}");
                std::process::exit(3);
            }
        }
    });
    let start = Instant::now();
    let stats = run(&cfg, |s| {
        done.store(s.cases, Ordering::Relaxed);
        if s.cases % 10_000 != 0 {
            return;
        }
        eprintln!(
            "{:>9} cases  {:>8} accepted  {:>8} refused  {:>6} state  {:>6} skipped  {} failures  slowest {:.2} s  {:.0} s",
            s.cases,
            s.accepted,
            s.refused,
            s.state_cases,
            s.skipped_large,
            s.failures.len(),
            s.slowest,
            start.elapsed().as_secs_f64()
        );
    });
    println!(
        "seed {}: {} cases in {:.1} s: {} accepted (exit 0), {} refused (exit 2), {} state files, {} skipped (over {} elements), {} failures; slowest case {:.3} s",
        cfg.seed,
        stats.cases,
        start.elapsed().as_secs_f64(),
        stats.accepted,
        stats.refused,
        stats.state_cases,
        stats.skipped_large,
        cfg.max_elements,
        stats.failures.len(),
        stats.slowest
    );
    if !stats.failures.is_empty() {
        let _ = std::fs::create_dir_all("fuzz-failures");
        for (k, (case, why)) in stats.failures.iter().enumerate() {
            let _ = std::fs::write(format!("fuzz-failures/{k}.txt"), format!("# {why}\n{case}"));
            eprintln!("FAIL {k}: {why}");
        }
        std::process::exit(1);
    }
}
