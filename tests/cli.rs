//! End-to-end tests of the `hoopsim` binary: exit codes and error messages for broken
//! scenarios, the `check` report, and the recordings of normal and diverging runs.
//! The modules live in tests/cli/.

#[path = "cli/bad_input.rs"]
mod bad_input;
#[path = "cli/check_report.rs"]
mod check_report;
#[path = "cli/common.rs"]
mod common;
#[path = "cli/concurrency.rs"]
mod concurrency;
#[path = "cli/cpu_only.rs"]
mod cpu_only;
#[path = "cli/defaults.rs"]
mod defaults;
#[path = "cli/extremes.rs"]
mod extremes;
#[path = "cli/fuzz.rs"]
mod fuzz;
#[path = "cli/recording.rs"]
mod recording;
#[path = "cli/robust_io.rs"]
mod robust_io;
#[path = "cli/scale.rs"]
mod scale;
#[path = "cli/slurm.rs"]
mod slurm;
#[path = "cli/stowage.rs"]
mod stowage;
#[allow(dead_code)] // each test binary uses a subset
#[path = "support.rs"]
mod support;
#[path = "cli/sweep.rs"]
mod sweep;
#[cfg(feature = "parquet")]
#[path = "cli/sweep_parquet.rs"]
mod sweep_parquet;
#[path = "cli/write_faults.rs"]
mod write_faults;
