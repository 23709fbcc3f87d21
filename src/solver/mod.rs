//! The net integrator (backends), the stable step, and the run loop.

pub mod backend;
pub mod cpu;
pub mod implicit;
pub mod run;
pub mod select;

pub use backend::{Divergence, Energies, GroupStats, NetBackend};
