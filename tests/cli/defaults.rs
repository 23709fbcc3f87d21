//! Defaults a newcomer relies on: the built-in scenario wherever hoopsim is started,
//! default output paths of `fold`, `export` and `plot`, and `check --backend`.

use crate::common::{TempFile, hoopsim, shipped_scenario};
use std::path::Path;

/// Runs the binary with `args` from `dir` (not the repository root).
fn hoopsim_in(dir: &Path, args: &[&str]) -> crate::support::Run {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hoopsim"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("spawn hoopsim");
    crate::support::Run {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// A fresh empty directory, removed on drop.
struct TempDir(TempFile);
impl TempDir {
    fn new(tag: &str) -> TempDir {
        let t = TempFile::new(tag, "d");
        std::fs::create_dir_all(&t.path).unwrap();
        TempDir(t)
    }
    fn path(&self) -> &Path {
        &self.0.path
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0.path);
    }
}

/// `check` and `fold` without a scenario, started outside the repository, use the
/// built-in jiang2020: the same report as the shipped file, and the fold lands in
/// out/jiang2020.fold.state (the cache `run` reuses).
#[test]
fn built_in_scenario_and_fold_default_outside_the_repository() {
    let dir = TempDir::new("elsewhere");
    let builtin = hoopsim_in(dir.path(), &["check"]).ok();
    // The shipped file checked from another empty directory: `check` reports the fold
    // cached under the working directory's out/, which the repository may hold (any `run`
    // there writes it) and the fresh directory does not.
    let other = TempDir::new("elsewhere-shipped");
    let shipped = hoopsim_in(
        other.path(),
        &[
            "check",
            shipped_scenario("jiang2020.toml").to_str().unwrap(),
        ],
    )
    .ok();
    // Identical but for the first line, which names the scenario source, and the
    // wall-time estimate lines, which quote a rate measured on the machine at that moment.
    let body = |r: &str| {
        r.lines()
            .skip(1)
            .filter(|l| !l.starts_with("wall-time estimate"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert!(
        builtin
            .stdout
            .starts_with("scenario            built-in scenarios/jiang2020.toml"),
        "{}",
        builtin.describe()
    );
    assert_eq!(
        body(&builtin.stdout),
        body(&shipped.stdout),
        "built-in and shipped jiang2020 differ"
    );
    let fold = hoopsim_in(dir.path(), &["fold"]).ok();
    assert!(
        fold.stderr.contains("folding the antenna"),
        "{}",
        fold.describe()
    );
    let state = dir.path().join("out").join("jiang2020.fold.state");
    assert!(
        state.is_file(),
        "no {}: {}",
        state.display(),
        fold.describe()
    );
}

/// `export` and `plot` without an output flag write next to the recording.
#[test]
fn export_and_plot_default_next_to_the_recording() {
    let dir = TempDir::new("outputs");
    let rec = dir.path().join("taut.mcap");
    let s = shipped_scenario("taut_string.toml");
    hoopsim([
        "run",
        s.to_str().unwrap(),
        "--until",
        "0.01",
        "--out",
        rec.to_str().unwrap(),
    ])
    .ok();
    let export = hoopsim(["export", rec.to_str().unwrap()]).ok();
    let csv = dir.path().join("taut-csv");
    assert!(
        csv.read_dir().is_ok_and(|mut d| d.next().is_some()),
        "nothing in {}: {}",
        csv.display(),
        export.describe()
    );
    let plot = hoopsim(["plot", rec.to_str().unwrap(), "--png-only"]).ok();
    let figs = dir.path().join("taut-figures");
    assert!(
        figs.read_dir().is_ok_and(|mut d| d.next().is_some()),
        "nothing in {}: {}",
        figs.display(),
        plot.describe()
    );
}

/// `check --backend cpu` says what would run; without the flag the report is unchanged.
#[test]
fn check_backend_says_what_would_run() {
    let s = shipped_scenario("taut_string.toml");
    let r = hoopsim(["check", s.to_str().unwrap(), "--backend", "cpu"]).ok();
    assert!(
        r.stdout
            .contains("backend             cpu f64, consistent mass"),
        "{}",
        r.describe()
    );
    let plain = hoopsim(["check", s.to_str().unwrap()]).ok();
    assert!(
        !plain.stdout.lines().any(|l| l.starts_with("backend ")),
        "{}",
        plain.describe()
    );
}
