//! The plain cable structure (no truss) as a [`Sim`]: the backend advanced in substeps,
//! with the net's energy balance and topics.

use super::backend::{Divergence, Energies, GroupStats, NetBackend};
use super::net_topics::{NetTopics, record_net_topics, register_net_topics};
use super::prepare::Prepared;
use super::sim::Sim;
use crate::error::HoopError;
use crate::record::{Recorder, TopicId};

/// A plain cable structure on a backend.
pub struct NetSim<'a> {
    prep: &'a Prepared,
    backend: &'a mut dyn NetBackend,
    e0: f64,
    energy: Option<TopicId>,
    topics: Option<NetTopics>,
}

impl<'a> NetSim<'a> {
    /// The net of `prep` on `backend`, from `resume` when given (else from the backend's
    /// current state, whose mechanical energy becomes the balance reference).
    pub fn new(
        prep: &'a Prepared,
        backend: &'a mut dyn NetBackend,
        resume: Option<&crate::state::SimState>,
    ) -> Result<NetSim<'a>, HoopError> {
        let e0 = match resume {
            Some(st) => {
                backend.set_state(&st.q, &st.v, st.time, st.net_steps);
                backend.set_accumulators(st.net_accumulators.0, st.net_accumulators.1);
                backend
                    .restore_scheme(st.scheme.as_ref())
                    .map_err(|m| crate::scenario::ScenarioError::new("--resume", m))?;
                st.energy_reference
            }
            None => backend.energies().mechanical(),
        };
        Ok(NetSim {
            prep,
            backend,
            e0,
            energy: None,
            topics: None,
        })
    }
}

impl NetSim<'_> {
    /// (energy balance residual E - E0 - W + D, energy scale) of energies `e` [J].
    fn balance(&self, e: &Energies) -> (f64, f64) {
        let residual = e.mechanical() - self.e0 - e.work_loads + e.dissipated;
        let scale = e.kinetic.abs()
            + e.strain.abs()
            + e.work_loads.abs()
            + e.dissipated.abs()
            + e.penalty.abs();
        (residual, scale)
    }
}

impl Sim for NetSim<'_> {
    fn time(&self) -> f64 {
        self.backend.time()
    }
    fn unit(&self) -> f64 {
        self.prep.dt
    }
    fn units_done(&self) -> u64 {
        self.backend.steps_taken()
    }
    fn substeps_done(&self) -> u64 {
        self.backend.steps_taken()
    }
    fn advance(&mut self, units: u64) -> Result<(), Divergence> {
        self.backend.advance(units)
    }
    fn register(&mut self, rec: &mut Recorder) -> Result<(), HoopError> {
        self.energy = Some(rec.add_scalar_topic(
            "/energy",
            &[
                ("kinetic", "kinetic energy 1/2 v^T M v [J]"),
                ("strain", "elastic strain energy [J]"),
                ("gravity", "gravity potential [J]"),
                ("penalty", "energy stored in penalty pins [J]"),
                ("work_loads", "work done by point loads since t = 0 [J]"),
                ("dissipated", "energy dissipated by damping since t = 0 [J]"),
                ("mechanical", "kinetic + strain + gravity + penalty [J]"),
                ("residual", "energy balance residual E - E0 - W + D [J]"),
            ],
        )?);
        self.topics = Some(register_net_topics(rec, &self.prep.model)?);
        Ok(())
    }
    fn record(&mut self, rec: &mut Recorder) -> Result<(f64, f64), HoopError> {
        // One energy evaluation (it costs a force evaluation) for the residual and the record.
        let e = self.backend.energies();
        let (residual, scale) = self.balance(&e);
        let t = self.backend.time();
        if let Some(id) = self.energy {
            rec.write_scalars(
                id,
                t,
                &[
                    e.kinetic,
                    e.strain,
                    e.gravity,
                    e.penalty,
                    e.work_loads,
                    e.dissipated,
                    e.mechanical(),
                    residual,
                ],
            )?;
        }
        if let Some(tp) = &self.topics {
            record_net_topics(rec, tp, &self.prep.model, &*self.backend)?;
        }
        Ok((residual, scale))
    }
    fn energy_check(&mut self) -> (f64, f64) {
        let e = self.backend.energies();
        self.balance(&e)
    }
    fn positions(&self) -> Vec<[f64; 3]> {
        self.backend.positions()
    }
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]) {
        self.backend.slot(slot)
    }
    fn take_events(&mut self) -> Vec<(f64, String)> {
        Vec::new()
    }
    fn solver_report(&self) -> Option<String> {
        self.backend.solver_report()
    }
    fn lock_times(&self) -> Vec<Option<f64>> {
        Vec::new()
    }
    fn element_tensions(&self) -> Vec<f64> {
        self.backend.element_tensions()
    }
    fn group_stats(&self) -> Vec<GroupStats> {
        self.backend.group_stats()
    }
    fn snapshot(&self, scenario_hash: u64) -> crate::state::SimState {
        crate::state::SimState::of_backend(&*self.backend, scenario_hash, self.e0, None)
    }
}
