//! Determinism: the same scenario gives bit-identical states run twice, and with 1 and 2
//! threads (fixed work items, fixed gather order, no racy sums), in f64 and f32.

use super::common::*;

use hoopsim::solver::run::{Overrides, Prepared};

fn final_state(text: &str, threads: usize) -> Vec<u64> {
    let ov = Overrides {
        until: Some(0.03),
        threads: Some(threads),
        ..Overrides::default()
    };
    let prep = Prepared::from_text(text, &ov).unwrap();
    let mut b = prep.cpu_backend().unwrap();
    b.advance(prep.steps).unwrap();
    let (q, v) = b.state();
    q.iter()
        .chain(v.iter())
        .flatten()
        .map(|x| x.to_bits())
        .collect()
}

#[test]
fn identical_across_runs_and_thread_counts() {
    let base = scenario_text("crossed_net.toml");
    // Two runs and three thread counts on the reference case; 1 vs 2 threads on the rest
    // (each run costs seconds on the shared 2-core machine).
    for (precision, mass, full) in [
        ("f64", "consistent", true),
        ("f32", "consistent", false),
        ("f64", "lumped", false),
    ] {
        let text = base.replace(
            "[simulation]",
            &format!("[simulation]\nprecision = \"{precision}\"\nmass = \"{mass}\""),
        );
        let a = final_state(&text, 2);
        let c = final_state(&text, 1);
        assert!(a == c, "{precision} {mass}: 1 and 2 threads differ");
        if full {
            assert!(
                a == final_state(&text, 2),
                "{precision} {mass}: two runs differ"
            );
            assert!(
                a == final_state(&text, 3),
                "{precision} {mass}: 2 and 3 threads differ"
            );
        }
    }
}

/// The same on a cable whose consistent factor is split into two mass domains and a
/// separator (the team's parallel solve), with mass damping (per-item kinetic sums).
#[test]
fn split_mass_solve_identical_across_thread_counts() {
    let text = hoopsim::bench::straight_cable_scenario(2048, true, "f64", "consistent", 1)
        .replace("duration = 1e-3", "duration = 1e-3\nmass_damping = 0.5");
    let prep = Prepared::from_text(&text, &Overrides::default()).unwrap();
    assert!(prep.model.n_slots >= hoopsim::net::mass::SPLIT_MIN_SLOTS);
    let run = |threads: usize| {
        let ov = Overrides {
            threads: Some(threads),
            ..Overrides::default()
        };
        let prep = Prepared::from_text(&text, &ov).unwrap();
        let mut b = prep.cpu_backend().unwrap();
        b.advance(300).unwrap();
        let e = b.energies();
        b.advance(200).unwrap();
        let (q, v) = b.state();
        let mut bits: Vec<u64> = q
            .iter()
            .chain(v.iter())
            .flatten()
            .map(|x| x.to_bits())
            .collect();
        bits.push(e.dissipated.to_bits());
        bits.push(b.energies().dissipated.to_bits());
        bits
    };
    let one = run(1);
    assert!(one == run(2), "1 and 2 threads differ");
    assert!(one == run(3), "1 and 3 threads differ");
}

/// The net actually moves in that window (otherwise equality would prove nothing).
#[test]
fn determinism_case_is_not_trivial() {
    let prep = Prepared::from_text(
        &scenario_text("crossed_net.toml"),
        &Overrides {
            until: Some(0.03),
            ..Overrides::default()
        },
    )
    .unwrap();
    let node = probe_node(&prep, "centre");
    let mut b = prep.cpu_backend().unwrap();
    b.advance(prep.steps).unwrap();
    let (x, _) = b.slot(node as usize);
    assert!(x[2] < -1e-4, "centre node did not move: {x:?}");
    assert!(
        prep.model.elements.len() > 256,
        "needs several parallel work items"
    );
}
