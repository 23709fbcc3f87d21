//! The net integrator (backends), the stable step, and the run loop.

pub mod backend;
pub mod checkpoint;
pub mod clock;
pub mod cpu;
mod cpu_elements;
pub mod cpu_layout;
mod cpu_step;
pub mod ended;
pub mod estimate;
pub mod grid;
pub mod grid_records;
pub mod implicit;
pub mod limits;
pub mod net_sim;
pub mod net_topics;
pub mod prepare;
pub mod run;
pub mod run_loop;
pub mod select;
pub mod sim;
pub mod static_solve;
pub mod summary;
pub mod team;

pub use backend::{Divergence, Energies, GroupStats, NetBackend, SchemeSnapshot, TangentPoint};
