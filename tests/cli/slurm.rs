//! `hoopsim sweep --slurm` on a real single-node Slurm: tests/slurm/run.sh starts munged,
//! slurmctld and slurmd on localhost, submits a sweep as a job array, cancels it mid-way
//! (SIGTERM), resubmits, and compares the merged table with a local sweep's.
//!
//! Where Slurm cannot start (not root, slurm-wlm or munge not installed, a daemon that
//! does not come up) the script exits 77 and this test says so on the terminal (written
//! to stderr directly, past the test harness's capture) and passes, unless REQUIRE_SLURM=1
//! (as in .ci/run, which installs Slurm), where it fails.

use std::io::Write;

#[test]
fn sweep_on_a_real_slurm_merges_to_the_local_table_and_resumes_after_sigterm() {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = std::process::Command::new("bash")
        .arg(format!("{root}/tests/slurm/run.sh"))
        .arg(env!("CARGO_BIN_EXE_hoopsim"))
        .arg(format!("{root}/scenarios"))
        .output()
        .expect("bash runs tests/slurm/run.sh");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    if out.status.code() == Some(77) {
        let required = std::env::var("REQUIRE_SLURM").is_ok_and(|v| v == "1");
        assert!(!required, "REQUIRE_SLURM=1 but Slurm cannot start:\n{text}");
        let _ = writeln!(
            std::io::stderr(),
            "\ntests/cli/slurm.rs: SKIPPED, {}",
            text.lines().last().unwrap_or("")
        );
        return;
    }
    assert!(out.status.success(), "tests/slurm/run.sh failed:\n{text}");
    assert!(text.contains("PASS:"), "{text}");
}
