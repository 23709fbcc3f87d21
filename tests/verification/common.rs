//! Helpers shared by the verification tests: loading scenarios, sampling a slot while the
//! real backend runs, and measuring frequencies from zero crossings.

use hoopsim::solver::run::{Overrides, Prepared};

pub use crate::support::scenario_text;

/// Prepares scenario text, panicking with the error message on failure.
pub fn prepare(text: &str) -> Prepared {
    match Prepared::from_text(text, &Overrides::default()) {
        Ok(p) => p,
        Err(e) => panic!("scenario rejected: {e}"),
    }
}

/// Runs the prepared scenario to its end, sampling (t, position, velocity) of a node
/// every `every` substeps.
pub fn sample_node(prep: &Prepared, node: u32, every: u64) -> Vec<(f64, [f64; 3], [f64; 3])> {
    let mut backend = prep.cpu_backend().expect("backend");
    let mut out = Vec::new();
    let (x, v) = backend.slot(node as usize);
    out.push((0.0, x, v));
    while backend.steps_taken() < prep.steps {
        let n = every.min(prep.steps - backend.steps_taken());
        backend.advance(n).expect("stable run");
        let (x, v) = backend.slot(node as usize);
        out.push((backend.time(), x, v));
    }
    out
}

/// Node index of a probe by name.
pub fn probe_node(prep: &Prepared, name: &str) -> u32 {
    prep.model
        .probes
        .iter()
        .find(|p| p.name == name)
        .expect("probe")
        .node
}

/// Mean period of a signal from its upward zero crossings (after removing the mean),
/// located by linear interpolation; returns (frequency [Hz], crossings used).
pub fn frequency_from_crossings(t: &[f64], y: &[f64]) -> (f64, usize) {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let mut crossings = Vec::new();
    for k in 1..y.len() {
        let (a, b) = (y[k - 1] - mean, y[k] - mean);
        if a < 0.0 && b >= 0.0 {
            crossings.push(t[k - 1] + (t[k] - t[k - 1]) * (-a) / (b - a));
        }
    }
    assert!(
        crossings.len() >= 3,
        "signal does not oscillate ({} crossings)",
        crossings.len()
    );
    let n = crossings.len() - 1;
    (n as f64 / (crossings[n] - crossings[0]), crossings.len())
}

/// Relative difference.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
