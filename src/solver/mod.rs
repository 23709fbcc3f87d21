//! The net integrator (backends), the stable step, and the run loop.

pub mod backend;
pub mod cpu;
mod cpu_elements;
mod cpu_step;
pub mod run;
pub mod select;
pub mod team;

pub use backend::{Divergence, Energies, GroupStats, NetBackend};
