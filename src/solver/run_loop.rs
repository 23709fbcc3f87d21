//! The run loop, generic over the [`Sim`] it drives: advances in chunks up to the next
//! output boundary, records the scalar, position and scene topics at their cadences, flushes
//! and checkpoints, tracks the peak tensions, polls the interrupt flag, and stops on
//! divergence. It knows nothing of what is simulated (net or antenna).

use super::checkpoint::write_checkpoint;
use super::prepare::Prepared;
use super::sim::Sim;
use super::summary::Outcome;
use crate::error::HoopError;
use crate::net::model::NetModel;
use crate::record::{EventLevel, Recorder};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The end nodes of every element, for the node tension bins of `/net/positions`.
fn net_edges(model: &NetModel) -> Vec<(u32, u32)> {
    model
        .elements
        .iter()
        .map(|e| (e.slots[0], e.slots[2]))
        .collect()
}

/// Records the net as a point cloud: positions and each node's tension bin.
fn write_net<S: Sim + ?Sized>(
    rec: &mut Recorder,
    sim: &S,
    edges: &[(u32, u32)],
) -> Result<(), HoopError> {
    let nodes = sim.positions();
    let bins = crate::record::scene::node_tension_bins(nodes.len(), edges, &sim.element_tensions());
    rec.write_positions(sim.time(), &nodes, &bins)?;
    Ok(())
}

/// The /scene topic of a run: its handle and the probes, shared with the writer thread's
/// encoder closures.
struct Scene {
    topic: crate::record::RawTopicId,
    probes: std::sync::Arc<[(String, u32)]>,
}

impl Scene {
    fn new(rec: &mut Recorder, model: &NetModel) -> Result<Scene, HoopError> {
        let topic =
            rec.add_foxglove_topic::<foxglove::messages::SceneUpdate>(crate::record::SCENE_TOPIC)?;
        Ok(Scene {
            topic,
            probes: model
                .probes
                .iter()
                .map(|p| (p.name.clone(), p.node))
                .collect(),
        })
    }

    /// Queues one scene update: this thread only gathers the positions and rods; the
    /// message (the bulk of the cost) is built on the recorder's writer thread.
    fn write<S: Sim + ?Sized>(&mut self, rec: &mut Recorder, sim: &S) -> Result<(), HoopError> {
        let t = sim.time();
        let nodes = sim.positions();
        let rods = sim.rods();
        let probes = std::sync::Arc::clone(&self.probes);
        rec.write_with(self.topic, t, move |buf| {
            let frame = crate::record::scene::SceneFrame {
                t,
                nodes: &nodes,
                rods: &rods,
                probes: &probes,
            };
            let scene = crate::record::scene::scene_update(&frame);
            // A Vec grows as needed: encoding cannot run out of room.
            let _ = prost::Message::encode(&scene, buf);
        })?;
        Ok(())
    }
}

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
/// The energy scale is the largest at the output times (recorded or not, so a run with
/// and without a recording reports the same), the group peaks the largest at the chunk
/// ends. A resumed run starts from the `resumed` totals of its checkpoint. Flushes (and
/// the checkpoints written with them) happen at output times only, where the
/// uninterrupted run also ends a chunk and takes its samples, so a run resumed from any
/// checkpoint reports the totals the uninterrupted run reports.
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
    let scalar_every = every(prep.scenario.output.interval);
    let pos_every = (prep.scenario.output.positions_interval > 0.0)
        .then(|| every(prep.scenario.output.positions_interval));
    let scene_every = (prep.scenario.output.scene_interval > 0.0)
        .then(|| every(prep.scenario.output.scene_interval));
    let flush_every = every(1.0);
    let edges = net_edges(&prep.model);
    let mut scene = None;
    if let Some(r) = rec.as_deref_mut() {
        sim.register(r)?;
        if scene_every.is_some() {
            scene = Some(Scene::new(r, &prep.model)?);
        }
    }
    let start = Instant::now();
    let mut last_flush = Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let (mut residual, mut scale) = (0.0, resumed.map_or(0.0, |t| t.energy_scale));
    let mut outcome = Outcome::Completed;
    if let Some(r) = rec.as_deref_mut() {
        let sc;
        (residual, sc) = sim.record(r)?;
        scale = f64::max(scale, sc);
        if pos_every.is_some() {
            write_net(r, sim, &edges)?;
        }
        if let Some(sc) = scene.as_mut() {
            sc.write(r, sim)?;
        }
    }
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
        let next_boundary = |k: u64| (s / k + 1) * k;
        let mut target = next_boundary(scalar_every).min(s + chunk_cap).min(total);
        if let Some(p) = pos_every {
            target = target.min(next_boundary(p));
        }
        if let Some(p) = scene_every {
            target = target.min(next_boundary(p));
        }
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
        let at_output = s.is_multiple_of(scalar_every) || s == total;
        if rec.is_none() && at_output {
            scale = f64::max(scale, sim.energy_check().1);
        }
        if let Some(r) = rec.as_deref_mut() {
            if at_output {
                let (res, sc) = sim.record(r)?;
                residual = res;
                scale = f64::max(scale, sc);
            }
            if let Some(p) = pos_every
                && (s.is_multiple_of(p) || s == total)
            {
                write_net(r, sim, &edges)?;
            }
            if let (Some(p), Some(sc)) = (scene_every, scene.as_mut())
                && (s.is_multiple_of(p) || s == total)
            {
                sc.write(r, sim)?;
            }
            if s >= next_flush {
                flush_due = true;
                next_flush = (s / flush_every + 1) * flush_every;
            }
            flush_due |= last_flush.elapsed() > Duration::from_secs(2);
            if flush_due && at_output {
                r.flush()?;
                last_flush = Instant::now();
                flush_due = false;
                if let Some((path, hash)) = checkpoint {
                    write_checkpoint(sim, path, hash, (&peaks, scale))?;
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
