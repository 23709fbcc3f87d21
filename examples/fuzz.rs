//! The long fuzz run (README, "Fuzzing"): mutated shipped scenarios through parse,
//! validation, build and the `check` report, with a watchdog that aborts on a hang.
//!
//! `cargo run --release --example fuzz -- --cases 1000000 [--seed N] [--first I]
//! [--max-elements N] [--time-limit S] [--hang-limit S] [--scenarios DIR]`; run it under `ulimit -v` to bound
//! memory as well. Prints progress every 10 000 cases and a summary; a failure is printed
//! (with its case index, which `--first I --cases 1` reruns alone) and written to
//! fuzz-failures/ when it happens; exits 1 if there was any. The time limit is on CPU
//! time (a case over it fails); the watchdog aborts the run when one case has taken
//! `--hang-limit` seconds of wall time (default 600).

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
    // `--scenarios DIR` pins the corpus (a long run in the background must not see the
    // scenarios/ of a later checkout); default: this checkout's scenarios/.
    let dir = args
        .iter()
        .position(|a| a == "--scenarios")
        .and_then(|i| args.get(i + 1))
        .map_or_else(
            || std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios"),
            std::path::PathBuf::from,
        );
    let (corpus, weights) = shipped_corpus(&dir).expect("scenarios/");
    let cfg = FuzzConfig {
        seed: arg(&args, "--seed", 1),
        cases: arg(&args, "--cases", 100_000),
        corpus,
        weights,
        max_elements: arg(&args, "--max-elements", 200_000) as usize,
        time_limit: Duration::from_secs(arg(&args, "--time-limit", 60)),
        first: arg(&args, "--first", 0),
    };
    // Watchdog: a case must finish within the hang limit of wall time, else the run
    // aborts (wall, not CPU: a hang may sleep).
    let done = Arc::new(AtomicU64::new(0));
    let (d, limit) = (
        done.clone(),
        Duration::from_secs(arg(&args, "--hang-limit", 600)),
    );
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
    let _ = std::fs::create_dir_all("fuzz-failures");
    let mut reported = 0;
    let stats = run(&cfg, |s| {
        done.store(s.cases, Ordering::Relaxed);
        for (k, (case, why)) in s.failures.iter().enumerate().skip(reported) {
            let head = case.lines().next().unwrap_or_default();
            eprintln!("FAIL {k} ({head}): {why}");
            let _ = std::fs::write(format!("fuzz-failures/{k}.txt"), format!("# {why}\n{case}"));
        }
        reported = s.failures.len();
        if s.cases % 10_000 != 0 {
            return;
        }
        eprintln!(
            "{:>9} cases  {:>8} accepted  {:>8} refused  {:>6} state  {:>6} skipped  {} failures  slowest {:.2} s CPU ({:.2} s wall)  {:.0} s",
            s.cases,
            s.accepted,
            s.refused,
            s.state_cases,
            s.skipped_large,
            s.failures.len(),
            s.slowest_cpu,
            s.slowest,
            start.elapsed().as_secs_f64()
        );
    });
    println!(
        "seed {}, cases {} to {}: {} cases in {:.1} s: {} accepted (exit 0), {} refused (exit 2), {} state files, {} skipped (over {} elements), {} failures; slowest case {:.3} s CPU, {:.3} s wall",
        cfg.seed,
        cfg.first,
        cfg.first + cfg.cases,
        stats.cases,
        start.elapsed().as_secs_f64(),
        stats.accepted,
        stats.refused,
        stats.state_cases,
        stats.skipped_large,
        cfg.max_elements,
        stats.failures.len(),
        stats.slowest_cpu,
        stats.slowest
    );
    if !stats.failures.is_empty() {
        // Each was printed and written to fuzz-failures/ when it happened.
        std::process::exit(1);
    }
}
