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
    for precision in ["f64", "f32"] {
        let text = base.replace(
            "[simulation]",
            &format!("[simulation]\nprecision = \"{precision}\""),
        );
        let a = final_state(&text, 2);
        let b = final_state(&text, 2);
        let c = final_state(&text, 1);
        assert!(a == b, "{precision}: two runs differ");
        assert!(a == c, "{precision}: 1 and 2 threads differ");
    }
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
