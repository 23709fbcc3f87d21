//! Running a prepared scenario: picks the simulation (plain net or antenna), opens the
//! recording, drives the generic run loop ([`super::run_loop`]) and writes the summary, with
//! the recording finalised on every path. The pieces live in their own modules
//! (preparation, the `Sim` trait, the net-only sim, net topics, checkpointing, the loop and
//! the summary) and are re-exported here under their former paths.

use super::backend::NetBackend;
use super::checkpoint::check_resume;
use super::run_loop::{LoopResult, run_loop};
use crate::error::HoopError;
use crate::outcome::Completion;
use crate::record::{EventLevel, Recorder, RunMetadata};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

pub use super::checkpoint::write_checkpoint;
pub use super::net_sim::NetSim;
pub use super::net_topics::{NetTopics, net_topology, record_net_topics, register_net_topics};
pub use super::prepare::{Overrides, Prepared};
pub use super::sim::Sim;
pub use super::summary::{Outcome, ProbeValue, RunSummary};

/// Where a run starts from and what it leaves behind besides the recording.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Start from this state (a fold result or a checkpoint) instead of t = 0.
    pub resume: Option<crate::state::SimState>,
    /// Write a checkpoint here at every flush and at the end.
    pub checkpoint: Option<PathBuf>,
    /// Cache file for the fold of antenna scenarios (reused when the scenario matches).
    pub fold_cache: Option<PathBuf>,
    /// Publish the recording's channels and messages on this live server too.
    pub live: Option<crate::record::live::LiveSink>,
}

/// Runs a prepared scenario on a backend, recording to `out` when given.
///
/// `interrupt` is polled between chunks of substeps (Ctrl-C). The recording is finished on
/// every path; a divergence or an interrupt is an [`Outcome`], not an error.
pub fn execute(
    prep: &Prepared,
    backend: &mut dyn NetBackend,
    out: Option<&Path>,
    interrupt: &AtomicBool,
    progress: bool,
) -> Result<RunSummary, HoopError> {
    execute_with(
        prep,
        backend,
        out,
        interrupt,
        progress,
        &RunOptions::default(),
    )
}

/// [`execute`] with a start state, checkpoints and a fold cache.
pub fn execute_with(
    prep: &Prepared,
    backend: &mut dyn NetBackend,
    out: Option<&Path>,
    interrupt: &AtomicBool,
    progress: bool,
    opts: &RunOptions,
) -> Result<RunSummary, HoopError> {
    let hash = crate::state::scenario_hash(&prep.text);
    if let Some(st) = &opts.resume {
        check_resume(prep, st, hash)?;
    }
    let describe = backend.describe();
    let rec = open_recording(prep, out, &describe, opts.live.clone())?;
    let ends = RunEnds {
        out,
        describe,
        interrupt,
        progress,
        checkpoint: opts.checkpoint.as_deref().map(|p| (p, hash)),
        resumed: opts.resume.as_ref().and_then(|s| s.totals.as_ref()),
        fold_wall: None,
    };
    match &prep.antenna {
        Some(a) => {
            let sim = crate::antenna::sim::AntennaSim::new_reporting(
                prep,
                a,
                backend,
                (opts.resume.as_ref(), opts.fold_cache.as_deref()),
                interrupt,
                progress,
            );
            let mut sim = match sim {
                Ok(s) => s,
                Err(e) => return Err(close_before_the_loop(rec, e)),
            };
            let ends = RunEnds {
                fold_wall: sim.fold_wall,
                ..ends
            };
            drive(prep, &mut sim, rec, ends)
        }
        None => {
            let mut sim = NetSim::new(prep, backend, opts.resume.as_ref())?;
            drive(prep, &mut sim, rec, ends)
        }
    }
}

/// Opens the recording of a run at `out` (when given) with the run metadata and the net
/// topology written.
fn open_recording(
    prep: &Prepared,
    out: Option<&Path>,
    describe: &str,
    live: Option<crate::record::live::LiveSink>,
) -> Result<Option<Recorder>, HoopError> {
    let model = &prep.model;
    let Some(p) = out else {
        return Ok(None);
    };
    let mut extra = vec![
        ("nodes".into(), model.n_nodes.to_string()),
        ("slots".into(), model.n_slots.to_string()),
        ("elements".into(), model.elements.len().to_string()),
        ("cables".into(), model.cables.len().to_string()),
        ("steps".into(), prep.steps.to_string()),
        ("dt_stable".into(), format!("{:e}", prep.stable.dt_max)),
    ];
    if !prep.sets.is_empty() {
        extra.push((
            "overrides".into(),
            crate::scenario::overrides_metadata(&prep.sets),
        ));
    }
    if let Some(a) = &prep.antenna {
        extra.push(("cells".into(), a.truss.geom.n.to_string()));
        extra.push(("substeps".into(), a.substeps.to_string()));
    }
    let meta = RunMetadata {
        scenario_path: prep.path.clone(),
        scenario_text: prep.text.clone(),
        version: crate::version::describe().to_string(),
        backend: describe.to_string(),
        dt: prep.dt,
        extra,
    };
    let mut r = Recorder::create_with_live(p, &meta, live)?;
    r.write_metadata(crate::record::NET_METADATA_NAME, net_topology(model))?;
    Ok(Some(r))
}

/// Finishes the recording of a run that failed before its loop (the fold diverged or was
/// interrupted, the start state could not be made) and returns the error. A divergence is
/// logged as an error event and summarised in the summary metadata (outcome "diverged",
/// the stage, time, step and element), as a divergence in the run is; an interrupt as a
/// warning event and outcome "interrupted" with the signal and how far the stage got.
fn close_before_the_loop(rec: Option<Recorder>, e: HoopError) -> HoopError {
    let Some(mut r) = rec else {
        return e;
    };
    if let HoopError::Diverged { stage, divergence } = &e {
        let d = divergence;
        let _ = r.log_event(d.time, EventLevel::Error, &e.to_string());
        let meta: std::collections::BTreeMap<String, String> = [
            ("outcome", "diverged".to_string()),
            ("completion", "diverged".to_string()),
            ("diverged_in", stage.to_string()),
            ("divergence_time_s", d.time.to_string()),
            ("divergence_step", d.step.to_string()),
            ("divergence_element", d.element.to_string()),
            ("divergence", d.reason.clone()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let _ = r.write_metadata(crate::record::SUMMARY_METADATA_NAME, meta);
    }
    if let HoopError::Interrupted {
        stage,
        signal,
        time,
        total,
    } = &e
    {
        // The recording is kept (finished and indexed, like an interrupted run's): it
        // says why it holds no deployment.
        let _ = r.log_event(0.0, EventLevel::Warning, &e.to_string());
        let meta: std::collections::BTreeMap<String, String> = [
            ("outcome", "interrupted".to_string()),
            ("completion", "interrupted".to_string()),
            ("interrupted_in", stage.to_string()),
            ("signal", signal.to_string()),
            ("stage_time_s", time.to_string()),
            ("stage_length_s", total.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        let _ = r.write_metadata(crate::record::SUMMARY_METADATA_NAME, meta);
    }
    // A recording that cannot be finished is secondary to what stopped the run.
    let _ = r.finish();
    e
}

/// The settings of one run that the loop and the summary need besides the sim.
struct RunEnds<'a> {
    out: Option<&'a Path>,
    describe: String,
    interrupt: &'a AtomicBool,
    progress: bool,
    checkpoint: Option<(&'a Path, u64)>,
    /// The run totals of the checkpoint a resumed run starts from.
    resumed: Option<&'a crate::state_totals::RunTotals>,
    /// Wall time of the fold made before the loop [s]: part of what the user waited for,
    /// so added to the summary's wall time (and reported apart).
    fold_wall: Option<f64>,
}

/// Runs the loop on `sim` and writes the summary (and the end of the recording).
fn drive<S: Sim>(
    prep: &Prepared,
    sim: &mut S,
    mut rec: Option<Recorder>,
    ends: RunEnds<'_>,
) -> Result<RunSummary, HoopError> {
    let model = &prep.model;
    let out = ends.out;
    let result = run_loop(
        prep,
        sim,
        rec.as_mut(),
        ends.interrupt,
        ends.progress,
        ends.checkpoint,
        ends.resumed,
    );
    let LoopResult {
        outcome,
        residual,
        scale,
        wall,
        peaks,
    } = match result {
        Ok(r) => r,
        Err(e) => {
            if let Some(r) = rec {
                let _ = r.finish();
            }
            return Err(e);
        }
    };
    let sim_time = sim.time();
    let steps = sim.substeps_done();
    let lock_times = sim.lock_times();
    let outcomes = crate::outcome::Outcomes::assemble(
        &crate::outcome::RunFacts {
            outcome: &outcome,
            sim_time,
            lock_times: &lock_times,
            peak_tensions: &peaks,
            energy_residual: residual,
            energy_scale: scale,
        },
        crate::outcome::EndState {
            group_stats: &sim.group_stats(),
            element_tensions: &sim.element_tensions(),
            element_groups: &model.elements.iter().map(|e| e.group).collect::<Vec<_>>(),
            groups: &prep.group_breaking_loads(),
            deployment: sim.deployment(),
            surface: sim.surface(),
            stowage: sim.stowage(),
        },
    );
    let probes: Vec<ProbeValue> = model
        .probes
        .iter()
        .map(|p| {
            let (position, velocity) = sim.slot(p.node as usize);
            ProbeValue {
                name: p.name.clone(),
                node: p.node,
                position,
                velocity,
            }
        })
        .collect();
    let mut outcomes = outcomes;
    outcomes.probes = probes.clone();
    let mut summary = RunSummary {
        sim_time,
        wall: wall + ends.fold_wall.unwrap_or(0.0),
        fold_wall: ends.fold_wall,
        steps,
        elements: model.elements.len(),
        backend: match sim.solver_report() {
            Some(r) => format!("{}; {r}", ends.describe),
            None => ends.describe,
        },
        output: out.map(Path::to_path_buf),
        output_bytes: 0,
        energy_residual: residual,
        energy_scale: scale,
        lock_times,
        peak_tensions: model
            .groups
            .iter()
            .map(|g| g.name.clone())
            .zip(peaks)
            .collect(),
        probes,
        outcome,
        outcomes,
    };
    if let Some(mut r) = rec {
        match &summary.outcome {
            Outcome::Completed => {
                r.log_event(sim_time, EventLevel::Info, "run completed")?;
                let c = summary.outcomes.completion;
                let level = match c {
                    Completion::Incomplete | Completion::Jammed => EventLevel::Warning,
                    _ => EventLevel::Info,
                };
                r.log_event(
                    sim_time,
                    level,
                    &format!("deployment {}", summary.outcomes.completion_line()),
                )?;
                if let Some(sw) = &summary.outcomes.stowage {
                    for w in &sw.warnings {
                        r.log_event(sim_time, EventLevel::Warning, &format!("stowage: {w}"))?;
                    }
                }
            }
            Outcome::Interrupted => {
                r.log_event(sim_time, EventLevel::Warning, "interrupted (Ctrl-C)")?
            }
            Outcome::Diverged(d) => r.log_event(
                d.time,
                EventLevel::Error,
                &format!(
                    "diverged at t = {:.6e} s (step {}): {}",
                    d.time, d.step, d.reason
                ),
            )?,
        }
        r.flush()?;
        summary.output_bytes = r.bytes_written();
        r.write_metadata(crate::record::SUMMARY_METADATA_NAME, summary.metadata())?;
        r.finish()?;
        if let Some(p) = out {
            summary.output_bytes = std::fs::metadata(p).map_or(summary.output_bytes, |m| m.len());
        }
    }
    Ok(summary)
}

/// Wall times of one recording configuration in [`recording_overhead`].
#[derive(Clone, Debug)]
pub struct OverheadCase {
    /// "off", "scalars+positions" or "full (with scene)".
    pub name: String,
    /// Wall time of the run loop of every repetition [s].
    pub walls: Vec<f64>,
    /// Wall time of the whole run of every repetition [s]: recorder creation, the loop,
    /// and the final flush, summary and `finish` (so recording work still queued when the
    /// loop ends is counted too).
    pub totals: Vec<f64>,
    /// Recording size [bytes] (0 when off).
    pub bytes: u64,
}

impl OverheadCase {
    /// Best (least disturbed) wall time [s].
    pub fn best(&self) -> f64 {
        self.walls.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// Median over the rounds of this case's loop wall time over `base`'s in the same
    /// round: the rounds interleave the cases, so a slow spell of the machine hits both
    /// sides of a ratio; steadier than the ratio of two bests on a noisy machine.
    pub fn median_round_ratio(&self, base: &OverheadCase) -> f64 {
        let mut r: Vec<f64> = self
            .walls
            .iter()
            .zip(&base.walls)
            .map(|(a, b)| a / b)
            .collect();
        r.sort_by(f64::total_cmp);
        match r.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => r[n / 2],
            n => 0.5 * (r[n / 2 - 1] + r[n / 2]),
        }
    }

    /// Best wall time of the whole run [s] (see `totals`).
    pub fn best_total(&self) -> f64 {
        self.totals.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// Measures what recording costs: runs `prep` `repeat` times each with recording off,
/// with the scalar and position topics only (scene off), and with everything at the
/// scenario's cadences, interleaved in one process, recording into `dir`. The fold of an
/// antenna scenario is done once up front (fold cache in `dir`) and is not timed; the
/// times are the run loop's wall time and the whole run's (`execute_with`).
pub fn recording_overhead(
    prep: &mut Prepared,
    dir: &Path,
    repeat: usize,
) -> Result<Vec<OverheadCase>, HoopError> {
    let scene = prep.scenario.output.scene_interval;
    let fold_cache = prep.antenna.is_some().then(|| dir.join("bench.fold.state"));
    let opts = RunOptions {
        fold_cache,
        ..Default::default()
    };
    let interrupt = AtomicBool::new(false);
    let mut cases: Vec<OverheadCase> = ["off", "scalars+positions", "full (with scene)"]
        .iter()
        .map(|n| OverheadCase {
            name: n.to_string(),
            walls: Vec::new(),
            totals: Vec::new(),
            bytes: 0,
        })
        .collect();
    let path = dir.join("bench.mcap");
    // A warm-up run (also writes the fold cache).
    let mut backend = prep.cpu_backend()?;
    execute_with(prep, backend.as_mut(), None, &interrupt, false, &opts)?;
    for _ in 0..repeat.max(1) {
        for (i, case) in cases.iter_mut().enumerate() {
            prep.scenario.output.scene_interval = if i == 2 { scene } else { 0.0 };
            let mut backend = prep.cpu_backend()?;
            let out = (i > 0).then_some(path.as_path());
            let begin = Instant::now();
            let s = execute_with(prep, backend.as_mut(), out, &interrupt, false, &opts)?;
            case.totals.push(begin.elapsed().as_secs_f64());
            case.walls.push(s.wall);
            case.bytes = s.output_bytes;
        }
    }
    prep.scenario.output.scene_interval = scene;
    let _ = std::fs::remove_file(&path);
    Ok(cases)
}

#[cfg(test)]
mod tests {
    use super::OverheadCase;

    fn case(walls: &[f64]) -> OverheadCase {
        OverheadCase {
            name: String::new(),
            walls: walls.to_vec(),
            totals: walls.to_vec(),
            bytes: 0,
        }
    }

    /// The median of the per-round ratios: the middle one for an odd count, the mean of
    /// the middle two for an even one, and one slow round of the base does not move it
    /// (the ratio of the bests would be 1.0 / 1.0 = 1 here, hiding the 5 % of the other
    /// rounds).
    #[test]
    fn median_round_ratio_takes_the_middle_round() {
        let base = case(&[1.0, 2.0, 1.0, 1.0, 1.0]);
        let with = case(&[1.05, 1.0, 1.04, 1.06, 1.05]);
        assert_eq!(with.median_round_ratio(&base), 1.05);
        let (b4, w4) = (case(&[1.0; 4]), case(&[1.0, 1.02, 1.04, 1.10]));
        assert!((w4.median_round_ratio(&b4) - 1.03).abs() < 1e-15);
        assert!(case(&[]).median_round_ratio(&case(&[])).is_nan());
    }
}
