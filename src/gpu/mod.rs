//! The GPU backend: the cable net in WGSL compute shaders on headless wgpu.
//!
//! One WGSL file per kernel in shaders/, each with a Rust twin module here that declares
//! its bindings, its pipeline variants and its dispatch size, and holds a CPU twin of the
//! same computation (for parity tests); [`kernel`] builds every pipeline, bind group
//! layout and bind group from those declarations and records the dispatches:
//! [`element`] (ANCF element forces), [`gather`] (nodal assembly over a fixed incidence
//! order, no atomics), [`integrate`] (lumped-mass symplectic Euler with two-float
//! positions, pins, anchors), [`mass_matvec`] and [`chebyshev`] (the consistent-mass
//! solve), [`reduce_elements`] and [`reduce_slots`] (per macro step reductions). [`layout`] is the single source of the structs and constants both
//! languages share; [`backend`] puts it together as a [`crate::solver::NetBackend`].

pub mod backend;
pub mod buffers;
pub mod chebyshev;
pub mod context;
pub mod element;
pub mod ensemble;
pub mod gather;
pub mod integrate;
pub mod kernel;
pub mod layout;
pub mod mass_matvec;
pub mod net_data;
pub mod persistent;
pub mod quiet;
pub mod reduce_elements;
pub mod reduce_slots;
pub mod shaders;

pub use backend::GpuBackend;
pub use context::{GpuContext, GpuError};
pub use persistent::GpuPath;
