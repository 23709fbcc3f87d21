//! The run loop, generic over the [`Sim`] it drives: advances in chunks up to the next
//! step a record needs, records the scalar, position and scene topics on their grids
//! ([`super::grid_records`]), flushes and checkpoints, tracks the peak tensions, polls the
//! interrupt flag, and stops on divergence. It knows nothing of what is simulated (net or
//! antenna).

use super::checkpoint::write_checkpoint;
use super::grid_records::GridRecords;
use super::prepare::Prepared;
use super::sim::Sim;
use super::summary::Outcome;
use crate::error::HoopError;
use crate::record::{EventLevel, Recorder};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What the loop leaves for the summary.
#[derive(Clone, Debug)]
pub struct LoopResult {
    /// How the loop ended.
    pub outcome: Outcome,
    /// Energy balance residual at the end [J].
    pub residual: f64,
    /// Largest energy scale seen [J].
    pub scale: f64,
    /// Wall time of the loop [s].
    pub wall: f64,
    /// Largest element tension per group seen at the chunk ends [N].
    pub peaks: Vec<f64>,
}

/// Drives `sim` from its current state to `prep.duration`, recording into `rec` when given
/// and writing `checkpoint` (path, scenario hash) at every flush and at the end.
///
/// The energy scale is the largest at the steps a grid time of the scalar topics falls due
/// at (the step end after it, or on it) and the first and last (recorded or not, so a run
/// with and without a recording reports the same), the group peaks the largest at the chunk ends
/// (the same steps recorded or not). A resumed run starts from the `resumed` totals of its
/// checkpoint. Flushes (and the checkpoints written with them) happen only at a step where
/// a scalar record fell due: every sample kept for a later grid time is then of that very
/// step, which the resumed run samples again from the same state, so a run resumed from
/// any checkpoint reports the totals and records the uninterrupted run reports.
pub fn run_loop<S: Sim + ?Sized>(
    prep: &Prepared,
    sim: &mut S,
    mut rec: Option<&mut Recorder>,
    interrupt: &AtomicBool,
    progress: bool,
    checkpoint: Option<(&Path, u64)>,
    resumed: Option<&crate::state_totals::RunTotals>,
) -> Result<LoopResult, HoopError> {
    let unit = sim.unit();
    let every = |interval: f64| ((interval / unit).round() as u64).max(1);
    let total = ((prep.duration / unit) - 1e-9).ceil().max(1.0) as u64;
    let flush_every = every(1.0);
    let mut grid = GridRecords::new(
        prep,
        sim,
        rec.as_deref_mut(),
        resumed.map_or(0.0, |t| t.energy_scale),
    )?;
    let start = Instant::now();
    let mut last_flush = Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let mut outcome = Outcome::Completed;
    // The state the run starts from (a grid time unless resumed between two).
    grid.at_step(sim, rec.as_deref_mut(), true)?;
    let chunk_cap = (2000.0 * prep.dt / unit).ceil().max(1.0) as u64;
    let mut peaks = vec![f64::NEG_INFINITY; prep.model.groups.len()];
    if let Some(t) = resumed.filter(|t| t.peaks.len() == peaks.len()) {
        peaks.clone_from(&t.peaks);
    }
    let track_peaks = |peaks: &mut [f64], sim: &S| {
        for (p, g) in peaks.iter_mut().zip(sim.group_stats()) {
            *p = p.max(g.max);
        }
    };
    track_peaks(&mut peaks, sim);
    let mut flush_due = false;
    // The next whole simulated second: a flush is due once a chunk ends past it (chunk
    // ends need not fall on it: the output cadence need not divide a second).
    let mut next_flush = (sim.units_done() / flush_every + 1) * flush_every;
    while sim.units_done() < total {
        if interrupt.load(Ordering::Relaxed) {
            outcome = Outcome::Interrupted;
            break;
        }
        let s = sim.units_done();
        let target = grid.next_needed(s).min(s + chunk_cap).min(total);
        let step_result = sim.advance(target - s);
        if let Some(r) = rec.as_deref_mut() {
            for (t, msg) in sim.take_events() {
                r.log_event(t, EventLevel::Info, &msg)?;
            }
        }
        if let Err(d) = step_result {
            outcome = Outcome::Diverged(d);
            break;
        }
        track_peaks(&mut peaks, sim);
        let s = sim.units_done();
        let at_output = grid.at_step(sim, rec.as_deref_mut(), s == total)? || s == total;
        if let Some(r) = rec.as_deref_mut() {
            if s >= next_flush {
                flush_due = true;
                next_flush = (s / flush_every + 1) * flush_every;
            }
            flush_due |= last_flush.elapsed() > Duration::from_secs(2);
            if flush_due && at_output {
                // A checkpoint must not get ahead of the recording (a resumed run records
                // from it on): with one, wait for the bytes; without, let the writer go on.
                if checkpoint.is_some() {
                    r.flush()?;
                } else {
                    r.flush_behind()?;
                }
                last_flush = Instant::now();
                flush_due = false;
                if let Some((path, hash)) = checkpoint {
                    write_checkpoint(sim, path, hash, (&peaks, grid.scale))?;
                }
            }
        }
        if progress && bar.is_none() && start.elapsed() > Duration::from_secs(1) {
            let b = indicatif::ProgressBar::new((prep.duration * 1e3).round() as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {msg} [{elapsed_precise} elapsed, ETA {eta}]",
                )
                .expect("static template"),
            );
            bar = Some(b);
        }
        if let Some(b) = &bar {
            let t = sim.time();
            b.set_position((t * 1e3) as u64);
            b.set_message(format!(
                "t = {t:.4}/{:.4} s, {:.3} sim s/s",
                prep.duration,
                t / start.elapsed().as_secs_f64()
            ));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let (mut residual, mut scale) = (grid.residual, grid.scale);
    if rec.is_none() {
        let sc;
        (residual, sc) = sim.energy_check();
        scale = f64::max(scale, sc);
    }
    if let Some((path, hash)) = checkpoint
        && !matches!(outcome, Outcome::Diverged(_))
    {
        write_checkpoint(sim, path, hash, (&peaks, scale))?;
    }
    Ok(LoopResult {
        outcome,
        residual,
        scale,
        wall: start.elapsed().as_secs_f64(),
        peaks,
    })
}
