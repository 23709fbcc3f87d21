//! The hoop truss and its drive: kinematics, dynamics identities, attenuation, symmetry,
//! energy, and the paper's phenomena on the jiang2020 antenna.
#![allow(clippy::needless_range_loop)]

#[path = "truss/claims.rs"]
mod claims;
#[path = "truss/common.rs"]
mod common;
#[path = "truss/dynamics_identities.rs"]
mod dynamics_identities;
#[path = "truss/energy.rs"]
mod energy;
#[path = "truss/implicit_antenna.rs"]
mod implicit_antenna;
#[path = "truss/kinematics.rs"]
mod kinematics;
#[path = "truss/net.rs"]
mod net;
#[path = "truss/outcome.rs"]
mod outcome;
#[path = "truss/phenomena.rs"]
mod phenomena;
#[path = "truss/resume.rs"]
mod resume;
#[path = "truss/stowage.rs"]
mod stowage;
#[allow(dead_code)] // each test binary uses a subset
#[path = "support.rs"]
mod support;
#[path = "truss/symmetry.rs"]
mod symmetry;
