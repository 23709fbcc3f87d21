//! Helpers every test binary shares (included by each top-level tests/*.rs with
//! `#[path = "support.rs"] mod support;`): shipped scenarios, and running the `hoopsim`
//! binary. Each binary uses a subset, hence `allow(dead_code)` at the include.

use std::ffi::OsStr;
use std::path::PathBuf;
use std::process::Command;

/// Path of a shipped scenario in `scenarios/`.
pub fn scenario_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

/// Text of a shipped scenario.
pub fn scenario_text(name: &str) -> String {
    std::fs::read_to_string(scenario_path(name)).expect("scenario file")
}

/// What one invocation of the binary gave.
pub struct Run {
    /// Exit code (None: killed by a signal).
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    /// Exit code, stdout and stderr, for assertion messages.
    pub fn describe(&self) -> String {
        format!(
            "exit code {:?}\n--- stdout ---\n{}\n--- stderr ---\n{}",
            self.code, self.stdout, self.stderr
        )
    }

    /// Panics with the output unless the exit code is 0 and nothing panicked.
    pub fn ok(self) -> Run {
        assert_eq!(self.code, Some(0), "{}", self.describe());
        assert!(!self.stderr.contains("panicked"), "{}", self.describe());
        self
    }
}

/// The `hoopsim` binary built with the tests, run from the crate root.
pub fn binary() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hoopsim"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

/// Runs `hoopsim` with `args` from the crate root.
pub fn hoopsim<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let out = binary().args(args).output().expect("spawn hoopsim");
    Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}
