//! Checkpoints of a run: written at every flush and at the end, and the checks that a
//! state file given to `--resume` belongs to the prepared scenario.

use super::prepare::Prepared;
use super::sim::Sim;
use crate::error::HoopError;
use crate::scenario::ScenarioError;
use std::path::Path;

/// Writes a checkpoint with the run loop's running `peaks` and energy `scale` (and the
/// sim's deployment figures) as its run totals, mapping I/O failures to an error naming
/// the path.
pub fn write_checkpoint<S: Sim + ?Sized>(
    sim: &S,
    path: &Path,
    hash: u64,
    (peaks, scale): (&[f64], f64),
) -> Result<(), HoopError> {
    let mut st = sim.snapshot(hash);
    st.totals = Some(crate::state_totals::RunTotals {
        peaks: peaks.to_vec(),
        energy_scale: scale,
        deployment: sim.deployment_totals(),
    });
    st.write(path).map_err(|source| HoopError::Io {
        context: format!("cannot write checkpoint {}", path.display()),
        source,
    })
}

/// Refuses a `--resume` state that does not belong to `prep` (scenario text hash `hash`,
/// step, slot count, truss or not).
pub fn check_resume(
    prep: &Prepared,
    st: &crate::state::SimState,
    hash: u64,
) -> Result<(), HoopError> {
    if st.scenario_hash != hash {
        return Err(ScenarioError::new(
            "--resume",
            "the state file belongs to a different scenario text (hash mismatch)",
        )
        .into());
    }
    if st.dt != prep.dt {
        return Err(ScenarioError::new(
                "--resume",
                format!(
                    "the state was computed with dt = {:e} s and this run would use {:e} s; pass --dt {:e} to continue it exactly",
                    st.dt, prep.dt, st.dt
                ),
            )
            .into());
    }
    let implicit = prep.plan.chosen == crate::scenario::Integrator::Implicit;
    if implicit && st.scheme.is_none() && st.net_steps > 0 {
        return Err(ScenarioError::new(
            "--resume",
            "the state has no implicit scheme section (written by the explicit integrator or by a hoopsim whose state files were version 3), so an implicit run cannot continue it exactly; resume it with simulation.integrator = \"explicit\" or rerun from the start",
        )
        .into());
    }
    if !implicit && st.scheme.is_some() {
        return Err(ScenarioError::new(
            "--resume",
            "the state was written by the implicit integrator and this run is explicit; set simulation.integrator = \"implicit\" to continue it",
        )
        .into());
    }
    if st.q.len() != prep.model.n_slots || st.truss.is_some() != prep.antenna.is_some() {
        return Err(ScenarioError::new(
            "--resume",
            "the state file does not match this model (slot count or truss)",
        )
        .into());
    }
    Ok(())
}
