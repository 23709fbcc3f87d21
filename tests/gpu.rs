//! GPU backend tests: kernel parity against the CPU twins, the closed forms end to end on
//! the GPU, CPU/GPU trajectory agreement, long-horizon drift against f64, determinism,
//! and the CLI's backend selection. Without an adapter every test reports itself skipped;
//! with REQUIRE_GPU=1 (CI, after installing lavapipe) a missing adapter fails instead.
#![allow(clippy::needless_range_loop)]

#[path = "gpu/antenna.rs"]
mod antenna;
#[path = "gpu/cli.rs"]
mod cli;
#[path = "gpu/common.rs"]
mod common;
#[path = "gpu/consistent.rs"]
mod consistent;
#[path = "gpu/end_to_end.rs"]
mod end_to_end;
#[path = "gpu/ensemble.rs"]
mod ensemble;
#[path = "gpu/kernels.rs"]
mod kernels;
#[path = "gpu/limits.rs"]
mod limits;
#[path = "gpu/long_horizon.rs"]
mod long_horizon;
#[path = "gpu/persistent.rs"]
mod persistent;
#[allow(dead_code)] // each test binary uses a subset
#[path = "support.rs"]
mod support;
