//! Two hoopsim processes at once (issue 13): a second run on an output another run is
//! writing is refused before anything runs; a lock left by a killed run does not block;
//! two runs of one antenna scenario share the fold cache (one folds, the other waits and
//! reuses it); a fold cache that cannot be used is a warning, not a failure. Every wait is
//! on an observable state (a lock file, a line on stderr), never on the clock.

use crate::common::{TempFile, shipped_scenario};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Polls `cond` until it holds; panics after a generous bound (a hung process, not a
/// slow machine: every condition is met within seconds even at a load of 20).
fn wait_for(what: &str, mut cond: impl FnMut() -> bool) {
    let start = Instant::now();
    while !cond() {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "gave up waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `hoopsim run` with `args`, output piped, in the crate root.
fn spawn_run(args: &[&std::ffi::OsStr]) -> Child {
    crate::support::binary()
        .arg("run")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn hoopsim")
}

/// The side file that locks `target` (see `hoopsim::lock`).
fn lock_file(target: &Path) -> PathBuf {
    hoopsim::lock::lock_path(target)
}

/// Whether the lock file of `target` names process `pid`.
fn locked_by(target: &Path, pid: u32) -> bool {
    std::fs::read_to_string(lock_file(target)).is_ok_and(|s| s.trim() == pid.to_string())
}

fn signal(child: &Child, sig: i32) {
    // SAFETY: kill(2) on our own child's pid.
    unsafe {
        libc::kill(child.id() as i32, sig);
    }
}

#[test]
fn a_second_run_on_the_same_out_is_refused_and_a_killed_run_does_not_block() {
    let taut = shipped_scenario("taut_string.toml");
    let rec = TempFile::new("locked", "mcap");
    let long = [
        taut.as_os_str(),
        "--out".as_ref(),
        rec.path.as_os_str(),
        "--until".as_ref(),
        "1000".as_ref(),
    ];
    let a = spawn_run(&long);
    wait_for("the first run's lock", || locked_by(&rec.path, a.id()));
    let b = crate::support::hoopsim([
        "run".as_ref(),
        taut.as_os_str(),
        "--out".as_ref(),
        rec.path.as_os_str(),
        "--until".as_ref(),
        "0.001".as_ref(),
    ]);
    assert_eq!(b.code, Some(2), "{}", b.describe());
    assert!(b.stderr.contains("`--out`"), "{}", b.describe());
    assert!(
        b.stderr
            .contains(&format!("another hoopsim process (pid {})", a.id())),
        "{}",
        b.describe()
    );
    assert!(
        !b.stderr.contains("elements, dt"),
        "it ran: {}",
        b.describe()
    );
    // The first run is untouched by the refusal: stopped by SIGINT it finalises its
    // recording and releases (removes) its lock.
    signal(&a, libc::SIGINT);
    let out = a.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    crate::common::read_mcap(&rec.path);
    assert!(!lock_file(&rec.path).exists(), "lock file left behind");
    // A run killed with SIGKILL leaves its lock file; the OS dropped its lock with it, so
    // the next run takes the output over.
    let c = spawn_run(&long);
    wait_for("the killed run's lock", || locked_by(&rec.path, c.id()));
    signal(&c, libc::SIGKILL);
    let _ = c.wait_with_output().unwrap();
    assert!(lock_file(&rec.path).exists(), "a SIGKILL leaves the file");
    let d = crate::support::hoopsim([
        "run".as_ref(),
        taut.as_os_str(),
        "--out".as_ref(),
        rec.path.as_os_str(),
        "--until".as_ref(),
        "0.001".as_ref(),
    ]);
    assert_eq!(d.code, Some(0), "stale lock blocked: {}", d.describe());
    assert!(!lock_file(&rec.path).exists());
}

/// A fresh working directory for runs that use the default fold cache (out/ under it).
fn workdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hoopsim-cli-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(d.join("out")).unwrap();
    d
}

/// A coarse jiang2020 run (193 elements) in `dir`, using the default fold cache there.
fn coarse(dir: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hoopsim"));
    c.current_dir(dir).args([
        "run".as_ref(),
        shipped_scenario("jiang2020.toml").as_os_str(),
        "--set".as_ref(),
        "net.subdivision=2".as_ref(),
        "--until".as_ref(),
        "0.03".as_ref(),
        "--no-record".as_ref(),
    ]);
    c
}

/// Starts `cmd` and a thread collecting its stderr; `seen` gets each line as it comes.
fn start_collecting(
    mut cmd: Command,
) -> (
    Child,
    std::sync::mpsc::Receiver<String>,
    std::thread::JoinHandle<String>,
) {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let all = std::thread::spawn(move || {
        let mut text = String::new();
        for line in BufReader::new(err).lines().map_while(Result::ok) {
            let _ = tx.send(line.clone());
            text.push_str(&line);
            text.push('\n');
        }
        text
    });
    (child, rx, all)
}

#[test]
fn two_runs_share_the_fold_cache_one_folds_the_other_waits_and_reuses_it() {
    let dir = workdir("foldshare");
    let cache = dir.join("out").join("jiang2020.fold.state");
    // Hold the cache's lock, so both runs find it busy and wait: a real concurrent wait
    // however fast the machine is.
    let held = hoopsim::lock::FileLock::try_acquire(&cache).unwrap();
    let runs: Vec<_> = (0..2).map(|_| start_collecting(coarse(&dir))).collect();
    for (_, lines, _) in &runs {
        wait_for("a run to wait for the cache", || {
            lines
                .recv_timeout(Duration::from_millis(50))
                .is_ok_and(|l| l.contains("being written by") && l.contains("waiting"))
        });
    }
    drop(held);
    let mut folds = 0;
    for (child, _, all) in runs {
        let status = child.wait_with_output().unwrap().status;
        let stderr = all.join().unwrap();
        assert_eq!(status.code(), Some(0), "{stderr}");
        assert!(!stderr.contains("warning"), "{stderr}");
        folds += stderr.matches("folding the antenna").count();
    }
    assert_eq!(folds, 1, "exactly one of the two runs folds");
    hoopsim::state::SimState::read(&cache).expect("the cache is a valid state file");
    assert!(!lock_file(&cache).exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_fold_cache_that_cannot_be_used_is_a_warning_and_the_run_goes_on() {
    let dir = workdir("foldbad");
    let cache = dir.join("out").join("jiang2020.fold.state");
    // A corrupt cache: the cause is named, the run folds again and rewrites it.
    std::fs::write(&cache, b"HOOPSIM-STATE garbage").unwrap();
    let out = coarse(&dir).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("warning: fold cache") && stderr.contains("not usable"),
        "{stderr}"
    );
    assert!(stderr.contains("folding the antenna"), "{stderr}");
    hoopsim::state::SimState::read(&cache).expect("rewritten");
    // A cache that can be neither read nor written (a directory in its place): both
    // causes are named and the run goes on. (A read-only directory does not stop root,
    // which these tests may run as, so the unwritable case is this one.)
    std::fs::remove_file(&cache).unwrap();
    std::fs::create_dir(&cache).unwrap();
    let out = coarse(&dir).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("Is a directory"), "{stderr}");
    assert!(
        stderr.contains("cannot write the fold cache") && stderr.contains("not a regular file"),
        "{stderr}"
    );
    assert!(cache.is_dir(), "the directory is left alone");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The fold cache's directory cannot be written: a warning naming the OS's cause, and
/// the run goes on (the cache is an optimisation). Two ways, so that the test means the
/// same for root (which ignores permission bits) and for any other user: the cache's
/// directory is a regular file (refused to everyone), and a read-only (0555) directory,
/// run as the current user when that is not root, else as `nobody` through `setpriv`
/// (visibly skipped where neither is possible).
#[test]
fn a_fold_cache_in_an_unwritable_directory_is_a_warning_for_any_user() {
    use std::os::unix::fs::PermissionsExt;
    let expect_warning = |out: &std::process::Output, cause: &str| {
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{stderr}");
        assert!(
            stderr.contains("warning: cannot write the fold cache") && stderr.contains(cause),
            "{stderr}"
        );
        assert!(stderr.contains("folding the antenna"), "{stderr}");
    };
    let dir = workdir("foldro");
    // 1. The directory `out` is a regular file: ENOTDIR for any user.
    std::fs::remove_dir(dir.join("out")).unwrap();
    std::fs::write(
        dir.join("out"),
        b"a file where the cache directory should be",
    )
    .unwrap();
    expect_warning(&coarse(&dir).output().unwrap(), "Not a directory");
    assert_eq!(
        std::fs::read(dir.join("out")).unwrap(),
        b"a file where the cache directory should be",
        "the file is left alone"
    );
    // 2. A read-only directory.
    std::fs::remove_file(dir.join("out")).unwrap();
    std::fs::create_dir(dir.join("out")).unwrap();
    std::fs::set_permissions(dir.join("out"), std::fs::Permissions::from_mode(0o555)).unwrap();
    // SAFETY: geteuid has no preconditions.
    let root = unsafe { libc::geteuid() } == 0;
    let cmd = if !root {
        Some(coarse(&dir))
    } else if Command::new("setpriv")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
    {
        // The same command as `nobody`: setpriv runs the program with the given ids. The
        // scenario is copied next to the run, which nobody can read whatever the
        // checkout's permissions (a binary nobody cannot execute is skipped below).
        let c = coarse(&dir);
        let shipped = shipped_scenario("jiang2020.toml");
        let copy = dir.join("jiang2020.toml");
        std::fs::copy(&shipped, &copy).unwrap();
        let mut s = Command::new("setpriv");
        s.current_dir(&dir)
            .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
            .arg(c.get_program())
            .args(c.get_args().map(|a| {
                if a == shipped.as_os_str() {
                    copy.as_os_str()
                } else {
                    a
                }
            }));
        Some(s)
    } else {
        None
    };
    match cmd.map(|mut c| c.output().unwrap()) {
        Some(out) if String::from_utf8_lossy(&out.stderr).starts_with("setpriv:") => {
            crate::support::skip(
                "a_fold_cache_in_an_unwritable_directory_is_a_warning_for_any_user (read-only part)",
                &format!(
                    "setpriv cannot run hoopsim as nobody here: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                ),
            )
        }
        Some(out) => {
            expect_warning(&out, "Permission denied");
            assert_eq!(std::fs::read_dir(dir.join("out")).unwrap().count(), 0);
        }
        None => crate::support::skip(
            "a_fold_cache_in_an_unwritable_directory_is_a_warning_for_any_user (read-only part)",
            "running as root without setpriv: a read-only directory does not stop root",
        ),
    }
    let _ = std::fs::set_permissions(dir.join("out"), std::fs::Permissions::from_mode(0o755));
    let _ = std::fs::remove_dir_all(&dir);
}
