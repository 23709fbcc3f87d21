//! Writes that cannot destroy what they replace: a unique temporary file in the target's
//! own directory (same file system, so the rename is atomic), renamed only over a regular
//! file or nothing; and the check, before anything runs, that no output is an input, a
//! special file (device, FIFO, directory, symlink) or another output of the same command.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Refuses a target that exists and is not a regular file (a device, FIFO, directory or
/// symlink is never replaced by a regular file).
pub fn check_target(path: &Path) -> std::io::Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if !m.file_type().is_file() => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "{} exists and is not a regular file ({}); refusing to replace it",
                path.display(),
                kind_of(&m.file_type())
            ),
        )),
        _ => Ok(()),
    }
}

fn kind_of(t: &std::fs::FileType) -> &'static str {
    if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else {
        "a device, FIFO or socket"
    }
}

/// A temporary path next to `path`, unique per process and call.
pub fn temp_path(path: &Path) -> PathBuf {
    static N: AtomicU64 = AtomicU64::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    let name = path
        .file_name()
        .map_or("out".into(), |s| s.to_string_lossy().to_string());
    let tmp = format!(".{name}.{}.{n}.tmp", std::process::id());
    match path.parent().filter(|p| !p.as_os_str().is_empty()) {
        Some(dir) => dir.join(tmp),
        None => PathBuf::from(tmp),
    }
}

/// Writes `bytes` to `path` atomically: unique temporary file (created new, synced), then
/// a rename over `path`, which must be absent or a regular file. The temporary file is
/// removed on any error.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    check_target(path)?;
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        check_target(path)?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Same file on disk (device and inode on Unix; canonical paths elsewhere).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Checks the outputs of one command before it runs: none may be an input, a special
/// file, or another output. `inputs` and `outputs` are (option name, path); the error
/// names the option to change.
pub fn check_outputs(
    inputs: &[(&str, &Path)],
    outputs: &[(&str, &Path)],
) -> Result<(), crate::scenario::ScenarioError> {
    use crate::scenario::ScenarioError;
    for (k, (key, out)) in outputs.iter().enumerate() {
        check_target(out).map_err(|e| ScenarioError::new(*key, e.to_string()))?;
        for (ikey, input) in inputs {
            if same_file(out, input) {
                return Err(ScenarioError::new(
                    *key,
                    format!(
                        "{} is also the input {ikey}; writing it would destroy the input",
                        out.display()
                    ),
                ));
            }
        }
        for (okey, other) in &outputs[..k] {
            if same_file(out, other) || out == other {
                return Err(ScenarioError::new(
                    *key,
                    format!("{} is also the output {okey}", out.display()),
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hoopsim-safe-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn atomic_writes_replace_only_regular_files() {
        let d = dir("atomic");
        let f = d.join("a.state");
        write_atomic(&f, b"one").unwrap();
        write_atomic(&f, b"two").unwrap();
        assert_eq!(std::fs::read(&f).unwrap(), b"two");
        // A directory, a symlink and a device are refused and left as they are.
        let sub = d.join("sub");
        std::fs::create_dir(&sub).unwrap();
        assert!(write_atomic(&sub, b"x").is_err());
        assert!(sub.is_dir());
        #[cfg(unix)]
        {
            let link = d.join("link");
            std::os::unix::fs::symlink(&f, &link).unwrap();
            let e = write_atomic(&link, b"x").unwrap_err();
            assert!(e.to_string().contains("symbolic link"), "{e}");
            assert!(
                std::fs::symlink_metadata(&link)
                    .unwrap()
                    .file_type()
                    .is_symlink()
            );
            let e = write_atomic(Path::new("/dev/null"), b"x").unwrap_err();
            assert!(e.to_string().contains("device"), "{e}");
        }
        // No temporary file is left behind.
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(left.is_empty());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn outputs_that_are_inputs_or_each_other_are_refused() {
        let d = dir("outputs");
        let s = d.join("s.toml");
        std::fs::write(&s, "x").unwrap();
        let r = d.join("r.mcap");
        let e = check_outputs(&[("scenario", &s)], &[("--out", &s)]).unwrap_err();
        assert_eq!(e.key, "--out");
        // The same file by another spelling.
        let other = d.join(".").join("s.toml");
        assert!(check_outputs(&[("scenario", &s)], &[("--out", &other)]).is_err());
        let e = check_outputs(&[], &[("--out", &r), ("--checkpoint", &r)]).unwrap_err();
        assert_eq!(e.key, "--checkpoint");
        assert!(check_outputs(&[("scenario", &s)], &[("--out", &r)]).is_ok());
        #[cfg(unix)]
        assert!(check_outputs(&[], &[("--checkpoint", Path::new("/dev/null"))]).is_err());
        let _ = std::fs::remove_dir_all(&d);
    }
}
