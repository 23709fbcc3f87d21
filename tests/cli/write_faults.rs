//! Runs that end wrongly (issue 13): a recording whose writes fail mid-run (a file-size
//! limit, a full file system) says the OS's reason and leaves a closed, readable MCAP cut
//! back to its last flush; a divergence during the antenna's fold exits 3 with the time,
//! step and element and a finalised recording, like a divergence in the run.

use crate::common::{TempFile, read_mcap, shipped_scenario};
use std::os::unix::process::CommandExt;
use std::path::Path;

/// Runs taut_string for 3 s simulated (about 6 MB of recording; the first flush, at 1 s
/// simulated or earlier, is at about 2 MB), recording to `out`, with `limit` bytes as the
/// process's file-size limit when given.
fn recording_run(out: &Path, limit: Option<u64>) -> std::process::Output {
    let mut c = crate::support::binary();
    c.args([
        "run".as_ref(),
        shipped_scenario("taut_string.toml").as_os_str(),
        "--until".as_ref(),
        "3".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    if let Some(limit) = limit {
        // SAFETY: only async-signal-safe calls between fork and exec: a file-size limit,
        // and SIGXFSZ ignored so that a write past it fails with EFBIG instead of killing
        // the process.
        unsafe {
            c.pre_exec(move || {
                libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
                let r = libc::rlimit {
                    rlim_cur: limit,
                    rlim_max: limit,
                };
                if libc::setrlimit(libc::RLIMIT_FSIZE, &r) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
    }
    c.output().expect("spawn hoopsim")
}

/// The failed run's report: exit 1, the OS's reason, the cut; the file a complete MCAP
/// (end magic, footer) that reads back through hoopsim with its first second.
fn check_cut_recording(out: &std::process::Output, path: &Path, os_reason: &str, limit: u64) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(stderr.contains(os_reason), "no OS reason: {stderr}");
    assert!(
        stderr.contains("cut back to its last flush"),
        "not salvaged: {stderr}"
    );
    let bytes = std::fs::read(path).unwrap();
    assert!(bytes.len() as u64 <= limit, "{} bytes", bytes.len());
    assert!(bytes.ends_with(mcap::MAGIC), "no end magic");
    // Every record reads, with the end magic required.
    let mut n = 0;
    for r in mcap::read::LinearReader::new(&bytes).unwrap() {
        r.expect("every record reads");
        n += 1;
    }
    assert!(n > 10, "{n} records");
    let rec = hoopsim::record::read::Recording::open(path).unwrap();
    let t = rec.series("/energy", "residual").expect("the energy topic");
    let last = t.last().unwrap().0;
    assert!(last >= 0.5, "only {last} s kept");
}

#[test]
fn a_file_size_limit_mid_run_leaves_a_closed_recording_and_the_os_reason() {
    let rec = TempFile::new("fsize", "mcap");
    let limit = 3_000_000;
    let out = recording_run(&rec.path, Some(limit));
    // EFBIG: "File too large (os error 27)".
    check_cut_recording(&out, &rec.path, "(os error 27)", limit);
}

/// A tmpfs of `size` mounted for the test's life (root with CAP_SYS_ADMIN only).
struct Tmpfs(std::path::PathBuf);

impl Tmpfs {
    fn mount(size: &str) -> Result<Tmpfs, String> {
        let dir = std::env::temp_dir().join(format!("hoopsim-tmpfs-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
        let out = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&dir)
            .output()
            .map_err(|e| e.to_string())?;
        if !out.status.success() {
            let _ = std::fs::remove_dir(&dir);
            return Err(String::from_utf8_lossy(&out.stderr).trim().to_string());
        }
        Ok(Tmpfs(dir))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

#[test]
fn a_full_file_system_mid_run_leaves_a_closed_recording_and_the_os_reason() {
    let fs = match Tmpfs::mount("3m") {
        Ok(fs) => fs,
        Err(e) => {
            crate::support::skip(
                "a_full_file_system_mid_run_leaves_a_closed_recording_and_the_os_reason",
                &format!(
                    "cannot mount a tmpfs here ({e}); the file-size-limit test covers the path"
                ),
            );
            return;
        }
    };
    let path = fs.0.join("full.mcap");
    let out = recording_run(&path, None);
    // ENOSPC: "No space left on device (os error 28)".
    check_cut_recording(&out, &path, "No space left on device", 3 << 20);
}

#[test]
fn a_divergence_in_the_fold_exits_3_with_a_finalised_recording() {
    let rec = TempFile::new("folddiv", "mcap");
    // dt 5e-3 s, 2.8 times this coarse net's stable bound (1.8e-3 s), forced: the net
    // blows up in the fold (at dt 2e-3 s it still folds).
    let r = crate::support::hoopsim([
        "run".as_ref(),
        shipped_scenario("jiang2020.toml").as_os_str(),
        "--set".as_ref(),
        "net.subdivision=2".as_ref(),
        "--dt".as_ref(),
        "5e-3".as_ref(),
        "--force-dt".as_ref(),
        "--no-fold-cache".as_ref(),
        "--out".as_ref(),
        rec.path.as_os_str(),
    ]);
    assert_eq!(r.code, Some(3), "{}", r.describe());
    let line = r
        .stderr
        .lines()
        .find(|l| l.starts_with("error: the fold diverged at t = "))
        .unwrap_or_else(|| panic!("{}", r.describe()));
    assert!(
        line.contains("(step ") && line.contains(", element "),
        "{line}"
    );
    // Finished (summary with statistics), the error on /events, the outcome in the summary.
    let messages = read_mcap(&rec.path);
    let events: Vec<_> = messages
        .iter()
        .filter(|(t, m)| t == "/events" && m["level"] == "error")
        .collect();
    assert_eq!(events.len(), 1, "{messages:?}");
    assert!(
        events[0].1["message"]
            .as_str()
            .unwrap()
            .contains("the fold diverged"),
        "{:?}",
        events[0]
    );
    let rec = hoopsim::record::read::Recording::open(&rec.path).unwrap();
    let summary = &rec.metadata["summary"];
    assert_eq!(summary["outcome"], "diverged");
    assert_eq!(summary["diverged_in"], "fold");
    assert!(summary.contains_key("divergence_element"), "{summary:?}");
}
