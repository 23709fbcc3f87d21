//! The net integrator (backends), the stable step, and the run loop.

pub mod backend;
pub mod checkpoint;
pub mod cpu;
pub mod ended;
pub mod net_sim;
pub mod net_topics;
pub mod prepare;
pub mod run;
pub mod run_loop;
pub mod select;
pub mod sim;
pub mod summary;

pub use backend::{Divergence, Energies, GroupStats, NetBackend};
