//! The run loop's records on the grid ([`super::grid`]): the three cadences (scalar topics,
//! `/net/positions`, `/scene`), the sample each keeps from the step before its next grid
//! time, and the writes. The chunks end at the same steps whether the run records or not,
//! and the energy balance (scale, residual) is taken at the same steps (those a grid time
//! falls due at, and the first and last), so a run reports the same numbers either way;
//! without a recorder nothing else is sampled.

use super::grid::{
    Grid, Sample, Scalars, interpolate_scalars, lerp_nodes, lerp_rods, sample_scalars, weight,
};
use super::prepare::Prepared;
use super::sim::Sim;
use crate::error::HoopError;
use crate::net::model::NetModel;
use crate::record::scene::RodSet;
use crate::record::{Recorder, TopicId};

/// The /scene topic of a run: its handle and the probes, shared with the writer thread's
/// encoder closures.
pub struct Scene {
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

    /// Queues one scene update: this thread only hands over the positions and rods; the
    /// message (the bulk of the cost) is built on the recorder's writer thread.
    fn write(
        &self,
        rec: &mut Recorder,
        t: f64,
        nodes: Vec<[f64; 3]>,
        rods: Vec<RodSet>,
    ) -> Result<(), HoopError> {
        let probes = std::sync::Arc::clone(&self.probes);
        let holds = std::mem::size_of_val(nodes.as_slice())
            + rods
                .iter()
                .map(|r| std::mem::size_of_val(r.segments.as_slice()))
                .sum::<usize>();
        rec.write_with(self.topic, t, holds, move |buf| {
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

/// Node positions and their tension bins at one step.
type Cloud = (Vec<[f64; 3]>, Vec<u8>);
/// Node positions and truss rods at one step.
type Frame = (Vec<[f64; 3]>, Vec<RodSet>);

/// The grid times due at step `s` (time, whether step `s` ends on it), the grid moved past them.
fn due(grid: &mut Grid, s: u64) -> Vec<(f64, bool)> {
    let mut times = Vec::new();
    while grid.bracket().1 == s {
        let (a, b) = grid.bracket();
        times.push((grid.next_time(), a == b));
        grid.advance();
    }
    times
}

/// The earlier sample of a bracket: `prev` when it is the step before `s`.
fn earlier<T>(prev: &Option<Sample<T>>, s: u64) -> Option<&Sample<T>> {
    prev.as_ref().filter(|p| p.step + 1 == s)
}

/// Keeps `cur` when the grid's next bracket starts at its step.
fn keep<T>(grid: &Grid, cur: Sample<T>) -> Option<Sample<T>> {
    (grid.bracket().0 == cur.step && grid.bracket().1 > cur.step).then_some(cur)
}

/// The cadences, their kept samples and what the topics need to be written.
pub struct GridRecords {
    scalars: Grid,
    positions: Option<Grid>,
    scene_grid: Option<Grid>,
    prev_scalars: Option<Sample<Scalars>>,
    prev_cloud: Option<Sample<Cloud>>,
    prev_frame: Option<Sample<Frame>>,
    /// (topic, field) of the fields that hold the earlier sample ([`Sim::held_fields`]).
    held: Vec<(TopicId, usize)>,
    /// End nodes of every element, for the node tension bins.
    edges: Vec<(u32, u32)>,
    scene: Option<Scene>,
    /// The interpolated records of a grid time (reused from one to the next).
    interpolated: crate::record::HeldRecords,
    /// Energy balance residual at the last step a grid time fell due at [J].
    pub residual: f64,
    /// Largest energy scale at the steps grid times fell due at and the edges [J].
    pub scale: f64,
}

impl GridRecords {
    /// The cadences of `prep`'s output over steps of `sim`'s unit from its current step,
    /// registering `sim`'s topics and the scene in `rec`; `scale` is the energy scale so
    /// far (a resumed run's).
    pub fn new<S: Sim + ?Sized>(
        prep: &Prepared,
        sim: &mut S,
        rec: Option<&mut Recorder>,
        scale: f64,
    ) -> Result<GridRecords, HoopError> {
        let (unit, start) = (sim.unit(), sim.units_done());
        let o = &prep.scenario.output;
        let grid = |interval: f64| (interval > 0.0).then(|| Grid::new(interval, unit, start));
        let mut scene = None;
        if let Some(r) = rec {
            sim.register(r)?;
            if o.scene_interval > 0.0 {
                scene = Some(Scene::new(r, &prep.model)?);
            }
        }
        Ok(GridRecords {
            scalars: Grid::new(o.interval, unit, start),
            positions: grid(o.positions_interval),
            scene_grid: grid(o.scene_interval),
            prev_scalars: None,
            prev_cloud: None,
            prev_frame: None,
            held: sim.held_fields(),
            edges: prep
                .model
                .elements
                .iter()
                .map(|e| (e.slots[0], e.slots[2]))
                .collect(),
            scene,
            interpolated: Default::default(),
            residual: 0.0,
            scale,
        })
    }

    /// The next step after `s` whose state a cadence needs.
    pub fn next_needed(&self, s: u64) -> u64 {
        [
            Some(&self.scalars),
            self.positions.as_ref(),
            self.scene_grid.as_ref(),
        ]
        .into_iter()
        .flatten()
        .map(|g| g.needed_after(s))
        .min()
        .unwrap_or(s + 1)
    }

    /// At the end of a chunk: samples what the cadences need at this step, writes the
    /// records due (interpolated from the kept sample of the step before, or this step's
    /// own when it ends on a grid time) and keeps this step's samples for the next grid
    /// times. `edge` (the run's first and last step) also records the state at its own
    /// time. Returns whether a scalar record fell due here (a flush may follow).
    pub fn at_step<S: Sim + ?Sized>(
        &mut self,
        sim: &mut S,
        mut rec: Option<&mut Recorder>,
        edge: bool,
    ) -> Result<bool, HoopError> {
        let s = sim.units_done();
        let mut wrote = false;
        // The energy balance counts at the steps a grid time falls due at (and the edges):
        // a run without a recording checks it there only, one energy evaluation per grid
        // time as before records were on the grid; the samples of the steps before them
        // (recording only) feed the interpolation alone.
        let due_here = self.scalars.bracket().1 == s || edge;
        if (self.scalars.needs(s) && rec.is_some()) || due_here {
            let cur = sample_scalars(sim, rec.as_deref_mut())?;
            if due_here {
                self.residual = cur.data.residual;
                self.scale = self.scale.max(cur.data.scale);
            }
            let times = due(&mut self.scalars, s);
            wrote = !times.is_empty();
            if let Some(r) = rec.as_deref_mut() {
                let a = earlier(&self.prev_scalars, s);
                for &(t, on) in &times {
                    let a = if on { None } else { a };
                    interpolate_scalars(a, &cur, t, &self.held, &mut self.interpolated);
                    for (topic, values) in self.interpolated.iter() {
                        r.write_scalars(topic, t, values)?;
                    }
                }
                if edge && !times.iter().any(|d| d.1) {
                    for (topic, values) in cur.data.records.iter() {
                        r.write_scalars(topic, cur.t, values)?;
                    }
                }
            }
            self.prev_scalars = keep(&self.scalars, cur);
        }
        if let Some(g) = self.positions.as_mut() {
            let needed = g.needs(s) || edge;
            let times = due(g, s);
            if let (Some(r), true) = (rec.as_deref_mut(), needed) {
                let nodes = sim.positions();
                let bins = crate::record::scene::node_tension_bins(
                    nodes.len(),
                    &self.edges,
                    &sim.element_tensions(),
                );
                let cur = Sample {
                    step: s,
                    t: sim.time(),
                    data: (nodes, bins),
                };
                let a = earlier(&self.prev_cloud, s);
                for &(t, on) in &times {
                    let (nodes, bins) = match (a, on) {
                        (Some(a), false) => {
                            let w = weight(a.t, cur.t, t);
                            let near = if w < 0.5 { &a.data.1 } else { &cur.data.1 };
                            (lerp_nodes(&a.data.0, &cur.data.0, w), near.clone())
                        }
                        _ => cur.data.clone(),
                    };
                    r.write_positions(t, &nodes, &bins)?;
                }
                if edge && !times.iter().any(|d| d.1) {
                    r.write_positions(cur.t, &cur.data.0, &cur.data.1)?;
                }
                self.prev_cloud = keep(g, cur);
            }
        }
        if let Some(g) = self.scene_grid.as_mut() {
            let needed = g.needs(s) || edge;
            let times = due(g, s);
            if let (Some(r), Some(scene), true) = (rec, self.scene.as_ref(), needed) {
                let cur = Sample {
                    step: s,
                    t: sim.time(),
                    data: (sim.positions(), sim.rods()),
                };
                let a = earlier(&self.prev_frame, s);
                for &(t, on) in &times {
                    let (nodes, rods) = match (a, on) {
                        (Some(a), false) => {
                            let w = weight(a.t, cur.t, t);
                            (
                                lerp_nodes(&a.data.0, &cur.data.0, w),
                                lerp_rods(&a.data.1, &cur.data.1, w),
                            )
                        }
                        _ => cur.data.clone(),
                    };
                    scene.write(r, t, nodes, rods)?;
                }
                if edge && !times.iter().any(|d| d.1) {
                    scene.write(r, cur.t, cur.data.0.clone(), cur.data.1.clone())?;
                }
                self.prev_frame = keep(g, cur);
            }
        }
        Ok(wrote)
    }
}
