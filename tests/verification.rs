//! Physics verification: element identities, closed forms through the real integrator,
//! a refinement study, energy conservation and determinism.
#![allow(clippy::needless_range_loop)]

#[path = "verification/closed_forms.rs"]
mod closed_forms;
#[path = "verification/common.rs"]
mod common;
#[path = "verification/constraints.rs"]
mod constraints;
#[path = "verification/determinism.rs"]
mod determinism;
#[path = "verification/element_identities.rs"]
mod element_identities;
#[path = "verification/energy.rs"]
mod energy;
#[path = "verification/implicit.rs"]
mod implicit;
#[path = "verification/initial_velocity.rs"]
mod initial_velocity;
#[path = "verification/numbering.rs"]
mod numbering;
#[path = "verification/partial_clamps.rs"]
mod partial_clamps;
#[path = "verification/refinement.rs"]
mod refinement;
#[path = "verification/static_solve.rs"]
mod static_solve;
#[allow(dead_code)] // each test binary uses a subset
#[path = "support.rs"]
mod support;
