//! One interrupt flag for the whole process: SIGINT (Ctrl-C), SIGTERM (what Slurm sends
//! before killing a task) and SIGHUP all set it (ctrlc's `termination` feature), and the run
//! loop and the sweep workers poll it between chunks, so every exit path finalises its
//! recordings and results.

use std::sync::atomic::{AtomicBool, Ordering};

/// Set once a termination signal arrived.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Installs the handler (once; later calls are no-ops) and returns the flag.
pub fn install() -> &'static AtomicBool {
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    &INTERRUPTED
}
