//! One signal mechanism for every long-running command: SIGINT, SIGTERM and SIGHUP all
//! set the same stop flag that the run loop polls between chunks (so the recording and
//! the checkpoint are finalised), and the signal's number is kept so the process can exit
//! with 128 + signal as a shell expects (130 for Ctrl-C, 143 for SIGTERM from `timeout`
//! or a batch scheduler, 129 for SIGHUP). Sweeps reuse [`install`] and [`stop_flag`].
//!
//! The handler only stores into atomics, which is async-signal-safe.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// Set once a termination signal arrived (the flag the run loop and sweep workers poll).
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// The flag the run loop polls; set by any of the handled signals.
pub fn stop_flag() -> &'static AtomicBool {
    &INTERRUPTED
}

/// The first signal received, if any (2 SIGINT, 15 SIGTERM, 1 SIGHUP).
pub fn received() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// Exit code for a run stopped by a signal: 128 + the signal (130 if none was recorded).
pub fn exit_code() -> i32 {
    128 + received().unwrap_or(2)
}

#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    let _ = SIGNAL.compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst);
    INTERRUPTED.store(true, Ordering::SeqCst);
}

/// Installs the handler for SIGINT, SIGTERM and SIGHUP (idempotent) and returns the flag.
/// A second signal does not kill the process either: the run stops at its next chunk
/// boundary.
pub fn install() -> &'static AtomicBool {
    #[cfg(unix)]
    for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
        // SAFETY: a zeroed sigaction with a handler that only touches atomics; sa_mask
        // empty, SA_RESTART so that interrupted writes of the recorder are retried.
        unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
            sa.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut());
        }
    }
    #[cfg(not(unix))]
    {
        let _ = ctrlc::set_handler(|| {
            let _ = SIGNAL.compare_exchange(0, 2, Ordering::SeqCst, Ordering::SeqCst);
            INTERRUPTED.store(true, Ordering::SeqCst);
        });
    }
    &INTERRUPTED
}
