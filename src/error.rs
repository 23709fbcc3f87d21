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
    /// A simulation stage that runs before the run loop (the antenna's fold) diverged:
    /// exit 3, like a divergence in the run, with the time, step and element.
    #[error(
        "the {stage} diverged at t = {:.6e} s (step {}, element {}): {}",
        divergence.time,
        divergence.step,
        divergence.element,
        divergence.reason
    )]
    Diverged {
        /// "fold".
        stage: &'static str,
        /// Where and why.
        divergence: crate::solver::Divergence,
    },
    /// A stage that runs before the run loop (the antenna's fold) was stopped by a signal:
    /// exit 128 + signal, like a run stopped in its loop; nothing of the stage is kept
    /// (a partial fold is no start state, so nothing is cached).
    #[error(
        "interrupted by signal {signal} during the {stage}, {time:.3e} s into its {total:.3e} s; nothing of the {stage} was kept"
    )]
    Interrupted {
        /// "fold".
        stage: &'static str,
        /// The signal's number (2 SIGINT, 15 SIGTERM, 1 SIGHUP).
        signal: i32,
        /// How far the stage had got [s of its own time].
        time: f64,
        /// The stage's whole length [s].
        total: f64,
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
            HoopError::Diverged { .. } => EXIT_DIVERGED,
            HoopError::Interrupted { signal, .. } => 128 + signal,
            _ => EXIT_FAILURE,
        }
    }
}

impl HoopError {
    /// The message with its whole cause chain: each source's text appended after ": "
    /// unless the message so far already says it (`Io` prints its source itself), so the
    /// OS's reason ("No space left on device (os error 28)") always reaches the user.
    pub fn chain(&self) -> String {
        error_chain(self)
    }
}

/// [`HoopError::chain`] for any error.
pub fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !s.contains(&text) {
            s.push_str(": ");
            s.push_str(&text);
        }
        cause = c.source();
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_carries_the_os_error_once() {
        let os = std::io::Error::from_raw_os_error(28);
        let io = HoopError::Io {
            context: "cannot write x".into(),
            source: std::io::Error::from_raw_os_error(28),
        };
        let text = io.chain();
        assert_eq!(text.matches(&os.to_string()).count(), 1, "{text}");
        let rec = HoopError::Record(crate::record::RecordError::Io {
            path: "r.mcap".into(),
            what: "writing",
            source: os,
        });
        let text = rec.chain();
        assert!(text.contains("recording r.mcap: writing failed"), "{text}");
        assert!(text.ends_with("(os error 28)"), "{text}");
    }
}
