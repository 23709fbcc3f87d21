//! The library's error type and the CLI exit codes it maps to.

use crate::scenario::ScenarioError;

/// Exit code of a successful run.
pub const EXIT_OK: i32 = 0;
/// Exit code for an I/O or internal failure.
pub const EXIT_FAILURE: i32 = 1;
/// Exit code for invalid input (scenario, CLI value).
pub const EXIT_INVALID_INPUT: i32 = 2;
/// Exit code for a simulation that diverged.
pub const EXIT_DIVERGED: i32 = 3;
/// Exit code when `--backend gpu` finds no adapter, or the binary was built without the
/// `gpu` cargo feature (either way no GPU backend is usable; scripts that fall back to the
/// CPU on this code need not tell the two apart).
pub const EXIT_NO_GPU: i32 = 4;
/// Exit code after Ctrl-C (SIGINT), by shell convention 128 + 2.
pub const EXIT_INTERRUPTED: i32 = 130;

/// Everything that can stop hoopsim before or during a run.
#[derive(Debug, thiserror::Error)]
pub enum HoopError {
    /// The scenario (or a CLI override) is invalid.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// Writing the recording failed.
    #[error("recording failed: {0}")]
    Record(#[from] crate::record::RecordError),
    /// Another I/O failure.
    #[error("{context}: {source}")]
    Io {
        /// What was being done.
        context: String,
        /// The cause.
        source: std::io::Error,
    },
    /// The backend could not be set up.
    #[error("backend: {0}")]
    Backend(String),
    /// The GPU backend could not be set up (no adapter, unsupported model, GPU error).
    #[cfg(feature = "gpu")]
    #[error("{0}")]
    Gpu(#[from] crate::gpu::GpuError),
    /// A GPU path was asked for in a build without the `gpu` cargo feature.
    #[error(
        "{0}: this hoopsim was built without the GPU backend (cargo feature `gpu`, on by default; rebuild without --no-default-features)"
    )]
    GpuNotBuilt(&'static str),
}

impl HoopError {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            HoopError::Scenario(_) => EXIT_INVALID_INPUT,
            #[cfg(feature = "gpu")]
            HoopError::Gpu(crate::gpu::GpuError::NoAdapter(_)) => EXIT_NO_GPU,
            #[cfg(feature = "gpu")]
            HoopError::Gpu(crate::gpu::GpuError::Unsupported(_)) => EXIT_INVALID_INPUT,
            HoopError::GpuNotBuilt(_) => EXIT_NO_GPU,
            _ => EXIT_FAILURE,
        }
    }
}
