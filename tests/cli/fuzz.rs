//! The short fuzz run of CI: a few thousand mutated shipped scenarios (and state files)
//! through parse, validation, build and `check`, none of which may panic, end in an exit
//! code other than 0 or 2, or take more than a few seconds. The long run (>= 1e6 cases)
//! is `cargo run --release --example fuzz` (README, "Fuzzing").

use hoopsim::fuzz::{FuzzConfig, run, shipped_corpus};
use std::time::Duration;

#[test]
fn mutated_scenarios_get_exit_0_or_2() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    let (corpus, mut weights) = shipped_corpus(&dir).unwrap();
    // The 30 m antenna takes seconds per case: the long run covers it.
    for (w, (name, _)) in weights.iter_mut().zip(&corpus) {
        if name == "antenna30m" {
            *w = 0;
        }
    }
    let cfg = FuzzConfig {
        // A new seed per CI day would find new cases but make failures unreproducible;
        // the seed is fixed and the long run explores.
        seed: 20261215,
        cases: 1500,
        corpus,
        weights,
        max_elements: 20_000,
        time_limit: Duration::from_secs(20),
        first: 0,
    };
    let stats = run(&cfg, |_| {});
    eprintln!(
        "fuzz: {} cases, {} accepted, {} refused, {} state files, {} skipped, slowest {:.3} s",
        stats.cases,
        stats.accepted,
        stats.refused,
        stats.state_cases,
        stats.skipped_large,
        stats.slowest
    );
    if let Some((case, why)) = stats.failures.first() {
        panic!("{} failures; first: {why}\n{case}", stats.failures.len());
    }
    // The run must exercise the build and the report, not only the parser.
    assert!(stats.accepted > 50, "only {} accepted", stats.accepted);
    assert!(stats.refused > 500);
}
