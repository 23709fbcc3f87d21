//! Helpers shared by the verification tests: loading scenarios, sampling a slot while the
//! real backend runs, and measuring frequencies from zero crossings.

use hoopsim::solver::run::{Overrides, Prepared};

pub use crate::support::{
    frequency_from_crossings, max_diff, probe_node, rel, sample_node_on, scenario_text,
};

/// Prepares scenario text, panicking with the error message on failure.
pub fn prepare(text: &str) -> Prepared {
    match Prepared::from_text(text, &Overrides::default()) {
        Ok(p) => p,
        Err(e) => panic!("scenario rejected: {e}"),
    }
}

/// Runs the prepared scenario to its end on the CPU backend, sampling (t, position,
/// velocity) of a node every `every` substeps.
pub fn sample_node(prep: &Prepared, node: u32, every: u64) -> Vec<(f64, [f64; 3], [f64; 3])> {
    let mut backend = prep.cpu_backend().expect("backend");
    sample_node_on(prep, backend.as_mut(), node, every)
}
