//! hoopsim: deployment dynamics of hoop-truss mesh reflector antennas.
//!
//! The cable net is a network of 3D gradient-deficient ANCF cable elements integrated by
//! an explicit penalty-constraint scheme; the physics follows Jiang & Bai (2020) as
//! corrected in the project's model notes (see README, "Model assumptions").
#![warn(missing_docs)]
// Index loops over the small fixed arrays of the element math mirror the formulas
// (components c, element slots k); iterator rewrites would hide that.
#![allow(clippy::needless_range_loop)]

pub mod antenna;
pub mod bench;
pub mod error;
pub mod export;
pub mod fuzz;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod lock;
pub mod net;
pub mod outcome;
pub mod plot;
pub mod record;
pub mod report;
pub mod resample;
pub mod run_report;
pub mod safe_write;
pub mod scenario;
pub mod signals;
pub mod solver;
pub mod state;
pub mod state_totals;
pub mod sweep;
pub mod truss;
pub mod version;
