//! GPU ensembles: many variants of a net (different EA, damping, stress-free lengths,
//! masses, loads, pins or initial states; even different nets) stepped together in one
//! set of GPU buffers, each kernel dispatched once per substep for the whole batch.
//!
//! [`union`] lays the variants out as one disjoint net, so the existing kernels serve the
//! batch unchanged and each variant computes exactly what its single run computes;
//! [`batch`] is the library API ([`GpuEnsemble`]: advance, per-variant energies,
//! statistics, tensions, states, divergence isolation); [`runner`] runs prepared net-only
//! scenarios to their [`crate::outcome::Outcomes`] on the run loop's schedule, and
//! antenna scenarios through [`antenna`] (each variant's own single-run code, the truss
//! on the host, against a [`variant_net::VariantNet`] view of the batch); [`sweep`]
//! is `hoopsim ensemble SWEEP.toml`. See README "GPU ensembles".

pub mod antenna;
pub mod batch;
pub mod runner;
pub mod sweep;
pub mod union;
pub mod variant_net;

pub use antenna::HostShare;
pub use batch::{DivergedEnd, GpuEnsemble};
pub use runner::{BatchRun, run_batch};
pub use sweep::{EnsembleOptions, EnsembleReport, run_ensemble};
pub use union::{BatchLayout, VariantRanges, union_model};
