//! Writes that destroy, inputs that are not what they claim, and outputs that cannot be
//! written (issue 13, classes 2 and 3): refused with exit 2 naming the option before
//! anything runs, or reported without a panic.

use crate::common::{TempFile, hoopsim, shipped_scenario};
use std::process::Stdio;

fn taut() -> std::path::PathBuf {
    shipped_scenario("taut_string.toml")
}

#[test]
fn outputs_that_are_inputs_special_files_or_each_other_are_refused() {
    let scenario = TempFile::with_text("keep", &std::fs::read_to_string(taut()).unwrap());
    let before = std::fs::read(&scenario.path).unwrap();
    let r = hoopsim([
        "run".as_ref(),
        scenario.path.as_os_str(),
        "--out".as_ref(),
        scenario.path.as_os_str(),
        "--until".as_ref(),
        "0.001".as_ref(),
    ]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("`--out`"), "{}", r.describe());
    assert_eq!(
        std::fs::read(&scenario.path).unwrap(),
        before,
        "scenario changed"
    );
    let rec = TempFile::new("same", "mcap");
    let r = hoopsim([
        "run".as_ref(),
        taut().as_os_str(),
        "--out".as_ref(),
        rec.path.as_os_str(),
        "--checkpoint".as_ref(),
        rec.path.as_os_str(),
        "--until".as_ref(),
        "0.001".as_ref(),
    ]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("`--checkpoint`"), "{}", r.describe());
    for special in ["/dev/null", "/tmp"] {
        let r = hoopsim([
            "run",
            taut().to_str().unwrap(),
            "--no-record",
            "--checkpoint",
            special,
            "--until",
            "0.001",
        ]);
        assert_eq!(r.code, Some(2), "{special}: {}", r.describe());
        assert!(r.stderr.contains("not a regular file"), "{}", r.describe());
    }
    assert!(std::path::Path::new("/dev/null").exists());
}

#[test]
fn export_and_plot_refuse_what_is_not_a_recording() {
    let random: Vec<u8> = (0..4096u32)
        .map(|i| (i.wrapping_mul(2654435761) >> 13) as u8)
        .collect();
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty", Vec::new()),
        ("random", random),
        ("toml", std::fs::read(taut()).unwrap()),
    ];
    let out = TempFile::new("csvdir", "d");
    for (tag, bytes) in cases {
        let f = TempFile::new(tag, "mcap");
        std::fs::write(&f.path, bytes).unwrap();
        for cmd in [["export", "--csv"], ["plot", "--out"]] {
            let r = hoopsim([
                cmd[0].as_ref(),
                f.path.as_os_str(),
                cmd[1].as_ref(),
                out.path.as_os_str(),
            ]);
            assert_eq!(r.code, Some(2), "{} {tag}: {}", cmd[0], r.describe());
            assert!(r.stderr.contains("`recording`"), "{}", r.describe());
            assert!(r.stderr.contains("not a hoopsim MCAP"), "{}", r.describe());
        }
    }
    let _ = std::fs::remove_dir_all(&out.path);
}

#[test]
fn a_closed_or_full_stdout_is_no_panic() {
    // EPIPE: the reader is gone before hoopsim writes.
    let mut child = crate::support::binary()
        .args(["check", taut().to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(out.status.code(), Some(141), "{stderr}");
    // A full device: a message with the OS error, exit 1.
    if let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") {
        let out = crate::support::binary()
            .args(["check", taut().to_str().unwrap()])
            .stdout(full)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert_eq!(out.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains("No space left on device"), "{stderr}");
    }
}

#[test]
fn state_files_are_validated_on_load() {
    use hoopsim::state::SimState;
    let st = SimState::plain_net(1, 1e-4, (0.1, 1000), vec![[0.0, 1.0, 2.0]; 3], 1.0);
    assert_eq!(SimState::from_bytes(&st.to_bytes()).unwrap(), st);
    let mut trailing = st.to_bytes();
    trailing.push(0);
    let e = SimState::from_bytes(&trailing).unwrap_err();
    assert!(e.contains("trailing"), "{e}");
    // Every non-finite or huge value in every slot of q, v, time, dt and the energies.
    for bad in [f64::NAN, f64::INFINITY, -f64::INFINITY, 1e300] {
        let mut variants = Vec::new();
        for i in 0..3 {
            for c in 0..3 {
                let mut s = st.clone();
                s.q[i][c] = bad;
                variants.push(s);
                let mut s = st.clone();
                s.v[i][c] = bad;
                variants.push(s);
            }
        }
        for f in [0, 1, 2, 3, 4] {
            let mut s = st.clone();
            match f {
                0 => s.time = bad,
                1 => s.dt = bad,
                2 => s.net_accumulators.0 = bad,
                3 => s.net_accumulators.1 = bad,
                _ => s.energy_reference = bad,
            }
            variants.push(s);
        }
        for s in variants {
            assert!(
                SimState::from_bytes(&s.to_bytes()).is_err(),
                "{bad} accepted"
            );
        }
    }
    // A fold result (no net step taken) carries NaN as its energy reference: accepted.
    let mut fold = st.clone();
    fold.net_steps = 0;
    fold.energy_reference = f64::NAN;
    assert!(SimState::from_bytes(&fold.to_bytes()).is_ok());
    // Through the CLI: exit 2 naming --resume.
    let mut s = st.clone();
    s.q[0][0] = f64::NAN;
    let f = TempFile::new("nan", "state");
    std::fs::write(&f.path, s.to_bytes()).unwrap();
    let r = hoopsim([
        "run".as_ref(),
        taut().as_os_str(),
        "--no-record".as_ref(),
        "--resume".as_ref(),
        f.path.as_os_str(),
    ]);
    assert_eq!(r.code, Some(2), "{}", r.describe());
    assert!(r.stderr.contains("`--resume`"), "{}", r.describe());
}
