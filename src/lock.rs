//! Advisory locks that keep two hoopsim processes from writing one file at once: the
//! recording (`--out`), a checkpoint, a fold result, and the shared fold cache.
//!
//! The lock is the OS's advisory lock (`flock` on Unix, `LockFileEx` on Windows, through
//! std's `File::try_lock`) on a small side file `.<name>.lock` next to the target, not on
//! the target itself: state files are replaced by rename (see [`crate::safe_write`]), which
//! would leave a lock on the old inode behind. The OS drops the lock when its holder
//! exits, however it exits, so a lock file left by a killed process never blocks anyone:
//! the next run finds it unlocked and takes it over.
//!
//! The holder removes the lock file when it is done, while still holding the lock. A
//! process that opened the file just before that removal would then hold a lock on an
//! unlinked file, so after locking it checks that the path still names the file it
//! locked and starts over if not. The side file holds the holder's process id, for the
//! message of whoever finds it busy.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// A held lock on a target path; released (and its side file removed) on drop.
#[derive(Debug)]
pub struct FileLock {
    path: PathBuf,
    file: File,
}

/// Why a lock was not taken.
#[derive(Debug)]
pub enum LockError {
    /// Another process holds it (its process id, when the side file says).
    Busy(Option<u32>),
    /// The side file could not be created, opened or locked.
    Io(std::io::Error),
}

impl std::fmt::Display for LockError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LockError::Busy(Some(pid)) => write!(f, "held by another hoopsim process (pid {pid})"),
            LockError::Busy(None) => write!(f, "held by another hoopsim process"),
            LockError::Io(e) => write!(f, "{e}"),
        }
    }
}

/// The side file that locks `target`: `.<file name>.lock` in the same directory.
pub fn lock_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map_or("out".into(), |s| s.to_string_lossy().to_string());
    let lock = format!(".{name}.lock");
    match target.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(dir) => dir.join(lock),
        None => PathBuf::from(lock),
    }
}

/// Whether `path` still names the open `file` (device and inode on Unix).
fn still_names(path: &Path, file: &File) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(path), file.metadata()) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        let _ = file;
        path.exists()
    }
}

/// The process id written in the side file of a busy lock, if readable.
fn holder(path: &Path) -> Option<u32> {
    let mut s = String::new();
    File::open(path).ok()?.read_to_string(&mut s).ok()?;
    s.trim().parse().ok()
}

impl FileLock {
    /// Takes the lock on `target` without waiting.
    pub fn try_acquire(target: &Path) -> Result<FileLock, LockError> {
        let path = lock_path(target);
        // Bounded: each retry means another process removed the file between our open
        // and our lock, which it does once per run.
        for _ in 0..1000 {
            let file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(LockError::Io)?;
            match file.try_lock() {
                Ok(()) => {}
                Err(TryLockError::WouldBlock) => return Err(LockError::Busy(holder(&path))),
                Err(TryLockError::Error(e)) => return Err(LockError::Io(e)),
            }
            if !still_names(&path, &file) {
                continue;
            }
            let mut lock = FileLock { path, file };
            // The pid is for messages only: failing to write it does not matter.
            let _ = lock.file.set_len(0);
            let _ = writeln!(lock.file, "{}", std::process::id());
            return Ok(lock);
        }
        Err(LockError::Io(std::io::Error::other(format!(
            "{} keeps being replaced",
            path.display()
        ))))
    }

    /// Takes the lock on `target`, waiting while another process holds it (calling
    /// `on_wait` once with the holder's id when it has to wait). Gives up and returns
    /// `Ok(None)` when `stop` is set (a signal) while waiting.
    pub fn acquire_waiting(
        target: &Path,
        stop: &AtomicBool,
        on_wait: impl FnOnce(Option<u32>),
    ) -> Result<Option<FileLock>, std::io::Error> {
        let mut on_wait = Some(on_wait);
        loop {
            match FileLock::try_acquire(target) {
                Ok(l) => return Ok(Some(l)),
                Err(LockError::Io(e)) => return Err(e),
                Err(LockError::Busy(pid)) => {
                    if let Some(f) = on_wait.take() {
                        f(pid);
                    }
                    if stop.load(Ordering::Relaxed) {
                        return Ok(None);
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        }
    }

    /// The side file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for FileLock {
    fn drop(&mut self) {
        // Removed while still held (see the module docs); the lock goes with the handle.
        if still_names(&self.path, &self.file) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Locks every output of a command before it runs (after its directory exists): an
/// output that another hoopsim process is writing is refused with exit 2 naming the
/// option; a lock that cannot be made is an I/O error naming the side file.
pub fn lock_outputs(outputs: &[(&str, &Path)]) -> Result<Vec<FileLock>, crate::error::HoopError> {
    outputs
        .iter()
        .map(|(key, path)| {
            FileLock::try_acquire(path).map_err(|e| match e {
                LockError::Busy(pid) => crate::scenario::ScenarioError::new(
                    *key,
                    format!(
                        "{} is being written by another hoopsim process{}; wait for it to end or choose another {key}",
                        path.display(),
                        pid.map_or(String::new(), |p| format!(" (pid {p})"))
                    ),
                )
                .into(),
                LockError::Io(source) => crate::error::HoopError::Io {
                    context: format!("cannot lock {}", lock_path(path).display()),
                    source,
                },
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hoopsim-lock-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_held_lock_is_busy_and_released_on_drop() {
        let d = dir("busy");
        let target = d.join("r.mcap");
        let a = FileLock::try_acquire(&target).unwrap();
        assert_eq!(a.path(), d.join(".r.mcap.lock"));
        // flock locks belong to the open file, so a second open in this process conflicts.
        match FileLock::try_acquire(&target) {
            Err(LockError::Busy(pid)) => assert_eq!(pid, Some(std::process::id())),
            other => panic!("second lock: {other:?}"),
        }
        drop(a);
        assert!(!lock_path(&target).exists(), "side file left behind");
        let b = FileLock::try_acquire(&target).unwrap();
        drop(b);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_stale_side_file_does_not_block() {
        let d = dir("stale");
        let target = d.join("r.mcap");
        // What a killed process leaves: the file with its pid, no lock.
        std::fs::write(lock_path(&target), "999999\n").unwrap();
        let l = FileLock::try_acquire(&target).unwrap();
        let pid = std::fs::read_to_string(l.path()).unwrap();
        assert_eq!(pid.trim(), std::process::id().to_string());
        drop(l);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_waiter_gets_the_lock_when_it_is_released_or_gives_up_on_stop() {
        let d = dir("wait");
        let target = d.join("f.state");
        let held = FileLock::try_acquire(&target).unwrap();
        let stop = AtomicBool::new(true);
        let mut waited = false;
        let got = FileLock::acquire_waiting(&target, &stop, |_| waited = true).unwrap();
        assert!(got.is_none() && waited);
        let t = target.clone();
        let waiter = std::thread::spawn(move || {
            let stop = AtomicBool::new(false);
            FileLock::acquire_waiting(&t, &stop, |_| {})
                .unwrap()
                .is_some()
        });
        std::thread::sleep(Duration::from_millis(200));
        drop(held);
        assert!(waiter.join().unwrap());
        let _ = std::fs::remove_dir_all(&d);
    }
}
