//! The antenna: building the truss, drive and generated net from a scenario, the
//! co-simulation schedule (truss on the host, net on a backend), and the fold procedure
//! that produces the initial state.

pub mod build;
pub mod fold;
pub mod fold_cache;
pub mod history;
pub mod schedule;
pub mod sim;
pub mod stowage;
pub mod surface;
pub mod truss_admit;

pub use build::{AntennaModel, expand_scenario};
