//! Mesa's Vulkan drivers load libwayland, which prints "error: XDG_RUNTIME_DIR is invalid
//! or not set in the environment" (twice) on every adapter probe when the variable is
//! unset or not a directory, as in ssh sessions, containers, batch jobs and test runs.
//! [`quiet_wayland_probe`] points it at a private directory then (a wayland connection
//! there simply fails, quietly). The `hoopsim` binary calls it first thing in `main`;
//! [`super::context::instance`] calls it too (once per process, before any instance
//! exists), so test binaries and library users that open a GPU are quiet as well.

use std::sync::Once;

/// Sets XDG_RUNTIME_DIR to a private directory if it is unset or not a directory (once).
pub fn quiet_wayland_probe() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        #[cfg(unix)]
        {
            let valid = std::env::var_os("XDG_RUNTIME_DIR")
                .is_some_and(|d| std::path::Path::new(&d).is_dir());
            if valid {
                return;
            }
            // SAFETY: geteuid has no preconditions.
            let uid = unsafe { libc::geteuid() };
            let dir = std::env::temp_dir().join(format!("hoopsim-runtime-{uid}"));
            let made = std::fs::create_dir_all(&dir).and_then(|_| {
                use std::os::unix::fs::PermissionsExt;
                std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o700))
            });
            if made.is_ok() {
                // SAFETY: runs before the first wgpu instance, so no GPU driver thread
                // reads the environment yet; std's own readers take its environment lock.
                // In `main` it runs before any thread exists. A test harness may run other
                // tests on other threads, but none of hoopsim's code reads the environment
                // from C outside the GPU drivers this call precedes.
                unsafe { std::env::set_var("XDG_RUNTIME_DIR", &dir) };
            }
        }
    });
}
