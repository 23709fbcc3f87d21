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

/// Relative difference |a - b| / |b|.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Largest component difference of two position (or velocity) lists.
pub fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..3).map(move |c| (x[c] - y[c]).abs()))
        .fold(0.0, f64::max)
}

/// Node index of a probe by name.
pub fn probe_node(prep: &hoopsim::solver::run::Prepared, name: &str) -> u32 {
    prep.model
        .probes
        .iter()
        .find(|p| p.name == name)
        .expect("probe")
        .node
}

/// Runs `backend` to the end of the prepared run, sampling (t, position, velocity) of
/// `node` every `every` substeps (and at t = 0).
pub fn sample_node_on(
    prep: &hoopsim::solver::run::Prepared,
    backend: &mut dyn hoopsim::solver::NetBackend,
    node: u32,
    every: u64,
) -> Vec<(f64, [f64; 3], [f64; 3])> {
    let mut out = Vec::new();
    let (x, v) = backend.slot(node as usize);
    out.push((0.0, x, v));
    while backend.steps_taken() < prep.steps {
        let n = every.min(prep.steps - backend.steps_taken());
        backend.advance(n).expect("stable run");
        let (x, v) = backend.slot(node as usize);
        out.push((backend.time(), x, v));
    }
    out
}

/// Mean period of a signal from its upward zero crossings (after removing the mean),
/// located by linear interpolation; returns (frequency [Hz], crossings used).
pub fn frequency_from_crossings(t: &[f64], y: &[f64]) -> (f64, usize) {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let mut crossings = Vec::new();
    for k in 1..y.len() {
        let (a, b) = (y[k - 1] - mean, y[k] - mean);
        if a < 0.0 && b >= 0.0 {
            crossings.push(t[k - 1] + (t[k] - t[k - 1]) * (-a) / (b - a));
        }
    }
    assert!(
        crossings.len() >= 3,
        "signal does not oscillate ({} crossings)",
        crossings.len()
    );
    let n = crossings.len() - 1;
    (n as f64 / (crossings[n] - crossings[0]), crossings.len())
}

/// Tests skipped in this test binary so far (see [`skip`]).
static SKIPPED: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

/// Writes straight to the terminal (fd 2): the test harness captures `eprintln!`, and a
/// skip must be seen, not hidden behind "ok".
fn to_terminal(text: &str) {
    use std::io::Write;
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

/// At exit: how many tests of this binary skipped themselves, and which.
extern "C" fn report_skips() {
    let names = SKIPPED.lock().map(|v| v.clone()).unwrap_or_default();
    if !names.is_empty() {
        to_terminal(&format!(
            "\nSKIPPED {} test(s) in this binary (they report `ok`, but did not run): {}\n",
            names.len(),
            names.join(", ")
        ));
    }
}

/// Marks the running test as skipped for `why`: a line on the terminal now (past the
/// harness's output capture), and a count with the names when the binary exits (after
/// the harness's own summary). Returns so the caller can `return` right after.
pub fn skip(test: &str, why: &str) {
    to_terminal(&format!("\nSKIPPED {test}: {why}\n"));
    let mut names = SKIPPED.lock().unwrap_or_else(|p| p.into_inner());
    if names.is_empty() {
        // SAFETY: registers a plain extern "C" function that only locks a static and
        // writes to stderr.
        #[cfg(unix)]
        unsafe {
            libc::atexit(report_skips);
        }
    }
    names.push(test.to_string());
}
