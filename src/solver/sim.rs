//! The simulation abstraction the run loop drives. A plain net ([`super::net_sim::NetSim`])
//! and the antenna deployment (`crate::antenna::sim::AntennaSim`) implement it; the loop,
//! checkpointing and the scene topic only see this trait, so nothing in the loop depends on
//! what is being simulated.

use super::backend::{Divergence, GroupStats};
use crate::error::HoopError;
use crate::record::Recorder;

/// What the run loop drives: a plain net, or the antenna schedule.
pub trait Sim {
    /// Simulated time [s].
    fn time(&self) -> f64;
    /// Time per unit of advance [s] (dt for a net, H for an antenna).
    fn unit(&self) -> f64;
    /// Units done.
    fn units_done(&self) -> u64;
    /// Net substeps done.
    fn substeps_done(&self) -> u64;
    /// Advances `units`.
    fn advance(&mut self, units: u64) -> Result<(), Divergence>;
    /// Registers the scalar topics.
    fn register(&mut self, rec: &mut Recorder) -> Result<(), HoopError>;
    /// Writes one record of every scalar topic; returns (energy residual, energy scale).
    fn record(&mut self, rec: &mut Recorder) -> Result<(f64, f64), HoopError>;
    /// The (topic, field index) of the scalar fields that count rather than vary (locked
    /// cells): a record between two steps holds the earlier step's value instead of
    /// interpolating (see `super::grid`).
    fn held_fields(&self) -> Vec<(crate::record::TopicId, usize)> {
        Vec::new()
    }
    /// Energy residual and scale without recording.
    fn energy_check(&mut self) -> (f64, f64);
    /// Node positions.
    fn positions(&self) -> Vec<[f64; 3]>;
    /// Value and rate of one net slot (probes) in f64.
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]);
    /// Events since the last call (time, message).
    fn take_events(&mut self) -> Vec<(f64, String)>;
    /// Lock time of each cell (antenna runs).
    fn lock_times(&self) -> Vec<Option<f64>>;
    /// The net backend's solver counters (implicit integrator), for the summary.
    fn solver_report(&self) -> Option<String> {
        None
    }
    /// Tension of every element (model order) at the last force evaluation [N].
    fn element_tensions(&self) -> Vec<f64>;
    /// Tension statistics per group at the last force evaluation.
    fn group_stats(&self) -> Vec<GroupStats>;
    /// Truss rods as line segments by kind, root translation included (antenna runs).
    fn rods(&self) -> Vec<crate::record::scene::RodSet> {
        Vec::new()
    }
    /// Deployment figures for the outcome metrics (antenna runs).
    fn deployment(&self) -> Option<crate::outcome::deployment::DeploymentFigures> {
        None
    }
    /// Front-net surface accuracy now (antenna runs with a net).
    fn surface(&self) -> Option<crate::outcome::surface::SurfaceAccuracy> {
        None
    }
    /// Stowability of the state the run started from (antenna runs with a net).
    fn stowage(&self) -> Option<crate::outcome::stowage::Stowage> {
        None
    }
    /// Everything needed to continue exactly from here.
    fn snapshot(&self, scenario_hash: u64) -> crate::state::SimState;
    /// The running deployment figures and last drive output a checkpoint carries for a
    /// resumed run's summary and first record (antenna only).
    fn deployment_totals(&self) -> Option<crate::state_totals::DeploymentTotals> {
        None
    }
}
