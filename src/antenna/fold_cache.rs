//! The fold cache: the folded start state of an antenna scenario kept in a state file
//! (`out/<scenario>.fold.state`) so the next run of the same scenario skips the fold.
//! A fold stopped by a signal writes nothing.
//!
//! It is an optimisation only: a cache that cannot be read (a corrupt or foreign file, a
//! directory in its place) or written (a read-only directory, a full disk) is reported as
//! a warning with its cause and the run goes on with a fold of its own. Two runs of one
//! scenario share it safely: the cache is locked ([`crate::lock`]) while a run looks it up
//! and, on a miss, folds and writes it, so a second run waits for the first one's fold and
//! then reuses it instead of folding too; the write is atomic (a unique temporary file
//! renamed over it, [`crate::safe_write`]), so a reader never sees half a file. A run
//! stopped by a signal while it waits goes on without the lock.

use super::build::AntennaModel;
use crate::error::HoopError;
use crate::lock::FileLock;
use crate::solver::prepare::Prepared;
use crate::state::SimState;
use std::path::Path;

/// The cached fold of this very scenario at `path`, if there is one. A file that exists
/// but cannot be read or parsed is a warning; one of another scenario, step or hoopsim
/// version is silently not used (it is overwritten by this run's fold).
fn lookup(prep: &Prepared, path: &Path, hash: u64) -> Option<SimState> {
    if std::fs::symlink_metadata(path).is_err() {
        return None;
    }
    match SimState::read(path) {
        Ok(s) => Some(s).filter(|s| {
            s.scenario_hash == hash
                && s.dt == prep.dt
                && s.version == super::fold::cache_version()
                && s.q.len() == prep.model.n_slots
                && s.time == 0.0
        }),
        Err(e) => {
            eprintln!(
                "warning: fold cache {} is not usable ({e}); folding again",
                path.display()
            );
            None
        }
    }
}

/// The fold of this very scenario cached at `path`, if there is one (no lock taken:
/// `hoopsim check` reads it for the stowed strain and folds nothing).
pub fn cached(prep: &Prepared, path: &Path) -> Option<SimState> {
    lookup(prep, path, crate::state::scenario_hash(&prep.text))
}

/// The folded start state of `prep`: from the cache at `cache` when it holds this
/// scenario's fold, else folded now (and written to the cache). Returns the state and
/// the wall time of the fold when one was made [s].
pub fn cached_or_fold(
    prep: &Prepared,
    model: &AntennaModel,
    (h, substeps, hash): (f64, u64, u64),
    cache: Option<&Path>,
    stop: &std::sync::atomic::AtomicBool,
    progress: bool,
) -> Result<(SimState, Option<f64>), HoopError> {
    let _lock = cache.and_then(|p| lock(p, progress));
    if let Some(st) = cache.and_then(|p| lookup(prep, p, hash)) {
        return Ok((st, None));
    }
    if progress {
        eprintln!(
            "hoopsim: folding the antenna to theta0 = {:.4} rad (CPU; cached for later runs unless --no-fold-cache) ...",
            model.theta0
        );
    }
    let clock = std::time::Instant::now();
    // An interrupted fold returns here, before the write: a partial fold is never cached.
    let st = super::sim::fold_state_stoppable(prep, model, (h, substeps), hash, stop)?;
    let wall = clock.elapsed().as_secs_f64();
    if progress {
        eprintln!("hoopsim: folded in {wall:.2} s wall");
    }
    if let Some(p) = cache
        && let Err(e) = st.write(p)
    {
        eprintln!(
            "warning: cannot write the fold cache {}: {e}; going on (the next run folds again)",
            p.display()
        );
    }
    Ok((st, Some(wall)))
}

/// Takes the cache's lock, waiting for a run that holds it; a lock that cannot be made
/// (read-only directory) is a warning and the run goes on without it.
fn lock(path: &Path, progress: bool) -> Option<FileLock> {
    let waiting = |pid: Option<u32>| {
        if progress {
            let who = pid.map_or("another run".to_string(), |p| format!("run pid {p}"));
            eprintln!(
                "hoopsim: the fold cache {} is being written by {who}; waiting for it ...",
                path.display()
            );
        }
    };
    match FileLock::acquire_waiting(path, crate::signals::stop_flag(), waiting) {
        Ok(l) => l,
        Err(e) => {
            eprintln!(
                "warning: cannot lock the fold cache {} ({e}); going on without the lock",
                path.display()
            );
            None
        }
    }
}
