//! The run loop: prepares a scenario, picks the step, advances the backend in chunks,
//! records at the output cadence, and stops cleanly on divergence or Ctrl-C with the
//! recording finalised on every path.

use super::backend::{Divergence, NetBackend};
use super::cpu::CpuBackend;
use crate::error::HoopError;
use crate::net::mass::MassSolver;
use crate::net::model::NetModel;
use crate::net::stable_dt::{StableStep, stable_step};
use crate::record::{EventLevel, Recorder, RunMetadata, TopicId};
use crate::scenario::{Precision, Scenario, ScenarioError, load_scenario, parse_scenario};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A validated scenario with its model and chosen step, ready to run or to report on.
pub struct Prepared {
    /// Where the scenario came from.
    pub path: String,
    /// Scenario text (stored in the recording).
    pub text: String,
    /// Parsed scenario.
    pub scenario: Scenario,
    /// Built model.
    pub model: NetModel,
    /// Stable-step bound.
    pub stable: StableStep,
    /// Step used [s].
    pub dt: f64,
    /// Simulated span [s].
    pub duration: f64,
    /// Substeps to run.
    pub steps: u64,
    /// Truss, drive and coupling of an antenna scenario.
    pub antenna: Option<crate::antenna::AntennaModel>,
}

/// CLI overrides of scenario values.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Replaces simulation.duration.
    pub until: Option<f64>,
    /// Replaces simulation.dt.
    pub dt: Option<f64>,
    /// Accept a dt above the bound.
    pub force_dt: bool,
    /// Replaces simulation.threads.
    pub threads: Option<usize>,
}

impl Prepared {
    /// Loads a scenario file and prepares it.
    pub fn from_file(path: &Path, ov: &Overrides) -> Result<Prepared, HoopError> {
        let (scenario, text) = load_scenario(path)?;
        Prepared::new(path.display().to_string(), text, scenario, ov)
    }

    /// Prepares scenario text (tests and benchmarks).
    pub fn from_text(text: &str, ov: &Overrides) -> Result<Prepared, HoopError> {
        let scenario = parse_scenario(text)?;
        Prepared::new("<text>".into(), text.to_string(), scenario, ov)
    }

    fn new(
        path: String,
        text: String,
        mut scenario: Scenario,
        ov: &Overrides,
    ) -> Result<Prepared, HoopError> {
        if let Some(u) = ov.until {
            if !(u.is_finite() && u > 0.0) {
                return Err(ScenarioError::new(
                    "--until",
                    format!("value {u}; must be a finite number > 0 s"),
                )
                .into());
            }
            scenario.simulation.duration = u;
        }
        if let Some(dt) = ov.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(ScenarioError::new(
                    "--dt",
                    format!("value {dt}; must be a finite number > 0 s"),
                )
                .into());
            }
            scenario.simulation.dt = Some(dt);
        }
        if let Some(t) = ov.threads {
            if t > 1024 {
                return Err(ScenarioError::new(
                    "--threads",
                    format!("value {t}; must be 0 (all cores) to 1024"),
                )
                .into());
            }
            scenario.simulation.threads = t;
        }
        let force = ov.force_dt || scenario.simulation.force_dt;
        let expanded = crate::antenna::expand_scenario(&mut scenario)?;
        let mut model = NetModel::build(&scenario)?;
        let antenna = match expanded {
            Some((a, anchors)) => {
                if let Some(net) = &scenario.net {
                    crate::antenna::build::attach_anchors(
                        &mut model,
                        &anchors,
                        net.anchor_stiffness,
                        net.anchor_damping,
                    )?;
                }
                Some(a)
            }
            None => None,
        };
        let mass = MassSolver::<f64>::new(&model, model.mass_kind, &model.fixed_mask());
        let mut stable = stable_step(
            &model,
            &model.q0,
            &mass,
            scenario.simulation.dt_strain_margin,
        );
        if let Some(a) = &antenna {
            // The truss macro step H = K dt must be stable too.
            let h = crate::antenna::build::truss_stable_step(&a.truss, a.theta0);
            let per_substep = h / a.substeps as f64;
            if per_substep < stable.dt_max {
                stable.dt_max = per_substep;
                stable.limited_by = format!(
                    "the truss macro step (lock stop resolution, hinge damping): H <= {h:.3e} s with {} substeps",
                    a.substeps
                );
            }
        }
        let sim = &scenario.simulation;
        let dt = match sim.dt {
            Some(dt) => {
                if dt > stable.dt_max && !force {
                    let key = if ov.dt.is_some() {
                        "--dt"
                    } else {
                        "simulation.dt"
                    };
                    return Err(ScenarioError::new(
                        key,
                        format!(
                            "value {dt:.6e} s exceeds the stable bound {:.6e} s (set by {}); lower it, or force it with simulation.force_dt = true / --force-dt",
                            stable.dt_max, stable.limited_by
                        ),
                    )
                    .into());
                }
                dt
            }
            None => {
                if !stable.dt_max.is_finite() {
                    return Err(ScenarioError::new(
                        "simulation.dt",
                        "the model has no stiffness to bound the step; give dt explicitly",
                    )
                    .into());
                }
                sim.dt_safety * stable.dt_max
            }
        };
        let duration = sim.duration;
        let steps = match &antenna {
            Some(a) => {
                let k = a.substeps as u64;
                ((duration / (dt * k as f64)) - 1e-9).ceil().max(1.0) as u64 * k
            }
            None => (duration / dt - 1e-9).ceil().max(1.0) as u64,
        };
        Ok(Prepared {
            path,
            text,
            scenario,
            model,
            stable,
            dt,
            duration,
            steps,
            antenna,
        })
    }

    /// Builds the CPU backend in the scenario's precision.
    pub fn cpu_backend(&self) -> Result<Box<dyn NetBackend>, HoopError> {
        self.cpu_backend_for(&self.model)
    }

    /// Builds a CPU backend for a variant of the model (e.g. the damped fold model).
    pub fn cpu_backend_for(&self, model: &NetModel) -> Result<Box<dyn NetBackend>, HoopError> {
        let threads = self.scenario.simulation.threads;
        Ok(match self.scenario.simulation.precision {
            Precision::F64 => Box::new(
                CpuBackend::<f64>::new(model, self.dt, threads).map_err(HoopError::Backend)?,
            ),
            Precision::F32 => Box::new(
                CpuBackend::<f32>::new(model, self.dt, threads).map_err(HoopError::Backend)?,
            ),
        })
    }

    /// Bytes of memory the CPU backend holds (state, forces, factor, element data).
    pub fn memory_estimate(&self) -> usize {
        let real = match self.scenario.simulation.precision {
            Precision::F64 => 8,
            Precision::F32 => 4,
        };
        let slots = self.model.n_slots * 3 * real * 5;
        let elems = self.model.elements.len() * (15 * real + 6 * real + 16 + 16);
        let mass =
            MassSolver::<f64>::new(&self.model, self.model.mass_kind, &self.model.fixed_mask());
        slots + elems + mass.factor_len() * real
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Reached the end time.
    Completed,
    /// Stopped by an unphysical step.
    Diverged(Divergence),
    /// Stopped by Ctrl-C.
    Interrupted,
}

/// What a run reports at the end.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// How it ended.
    pub outcome: Outcome,
    /// Simulated time reached [s].
    pub sim_time: f64,
    /// Wall time [s].
    pub wall: f64,
    /// Substeps taken.
    pub steps: u64,
    /// Elements.
    pub elements: usize,
    /// Backend description.
    pub backend: String,
    /// Recording path, if any.
    pub output: Option<PathBuf>,
    /// Recording size [bytes].
    pub output_bytes: u64,
    /// Energy balance residual at the end [J]: E(t) - E(0) - W + D.
    pub energy_residual: f64,
    /// Largest work/energy scale seen, to judge the residual [J].
    pub energy_scale: f64,
    /// Lock time of each cell (antenna runs; empty otherwise).
    pub lock_times: Vec<Option<f64>>,
    /// Largest element tension seen at the chunk ends of the run, per group (name, N).
    pub peak_tensions: Vec<(String, f64)>,
}

impl RunSummary {
    /// Element-steps per wall second.
    pub fn element_steps_per_second(&self) -> f64 {
        self.elements as f64 * self.steps as f64 / self.wall.max(1e-12)
    }

    /// Simulated seconds per wall second.
    pub fn real_time_factor(&self) -> f64 {
        self.sim_time / self.wall.max(1e-12)
    }

    /// Deployment time: when the last cell locked, if every cell did (antenna runs).
    pub fn deployment_time(&self) -> Option<f64> {
        if self.lock_times.is_empty() {
            return None;
        }
        self.lock_times
            .iter()
            .try_fold(f64::NEG_INFINITY, |m, t| t.map(|t| m.max(t)))
    }

    /// How the run ended, in one word: "completed", "interrupted" or "diverged".
    pub fn outcome_name(&self) -> &'static str {
        match self.outcome {
            Outcome::Completed => "completed",
            Outcome::Interrupted => "interrupted",
            Outcome::Diverged(_) => "diverged",
        }
    }

    /// The summary as the key/value pairs of the MCAP metadata record "summary": numbers
    /// in shortest round-trip form (units in the key names), lists as JSON.
    pub fn metadata(&self) -> std::collections::BTreeMap<String, String> {
        let num = |x: f64| x.to_string();
        let mut m = std::collections::BTreeMap::new();
        m.insert("outcome".into(), self.outcome_name().into());
        m.insert("sim_time_s".into(), num(self.sim_time));
        m.insert("wall_time_s".into(), num(self.wall));
        m.insert("real_time_factor".into(), num(self.real_time_factor()));
        m.insert(
            "element_steps_per_s".into(),
            num(self.element_steps_per_second()),
        );
        m.insert("steps".into(), self.steps.to_string());
        m.insert("elements".into(), self.elements.to_string());
        m.insert("backend".into(), self.backend.clone());
        m.insert("energy_residual_J".into(), num(self.energy_residual));
        m.insert("energy_scale_J".into(), num(self.energy_scale));
        let locks: Vec<Option<f64>> = self.lock_times.clone();
        m.insert(
            "lock_times_s".into(),
            serde_json::to_string(&locks).unwrap_or_default(),
        );
        if let Some(t) = self.deployment_time() {
            m.insert("deployment_time_s".into(), num(t));
        }
        let peaks: serde_json::Map<String, serde_json::Value> = self
            .peak_tensions
            .iter()
            .map(|(g, t)| (g.clone(), serde_json::json!(t)))
            .collect();
        m.insert(
            "peak_tension_N".into(),
            serde_json::Value::Object(peaks).to_string(),
        );
        if let Some(p) = &self.output {
            m.insert("output_path".into(), p.display().to_string());
            // Written before the summary section exists: the final size is a little larger.
            m.insert("output_bytes_so_far".into(), self.output_bytes.to_string());
        }
        m
    }

    /// The summary as printed at the end of `hoopsim run`.
    pub fn report(&self) -> String {
        let mut s = String::new();
        let mut line = |k: &str, v: String| s.push_str(&format!("{k:<20}{v}\n"));
        line("outcome", self.outcome_name().to_string());
        line("simulated time", format!("{:.6} s", self.sim_time));
        line("wall time", format!("{:.3} s", self.wall));
        line(
            "real-time factor",
            format!("{:.4}", self.real_time_factor()),
        );
        line(
            "element-steps/s",
            format!("{:.3e}", self.element_steps_per_second()),
        );
        line("backend", self.backend.clone());
        if !self.lock_times.is_empty() {
            let locked = self.lock_times.iter().flatten().count();
            line(
                "cells locked",
                format!("{locked} of {}", self.lock_times.len()),
            );
            if let Some(t) = self.deployment_time() {
                line("deployment time", format!("{t:.4} s (last cell locked)"));
            }
            let times: Vec<String> = self
                .lock_times
                .iter()
                .map(|t| t.map_or("-".to_string(), |t| format!("{t:.3}")))
                .collect();
            line("lock times", format!("{} s", times.join(" ")));
        }
        if !self.peak_tensions.is_empty() {
            let peaks: Vec<String> = self
                .peak_tensions
                .iter()
                .map(|(g, t)| format!("{g} {t:.4} N"))
                .collect();
            line("peak tensions", peaks.join(", "));
        }
        line(
            "energy residual",
            format!(
                "{:.3e} J (scale {:.3e} J)",
                self.energy_residual, self.energy_scale
            ),
        );
        if let Some(p) = &self.output {
            line(
                "recording",
                format!("{} ({} bytes)", p.display(), self.output_bytes),
            );
        }
        s
    }
}

/// Where a run starts from and what it leaves behind besides the recording.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Start from this state (a fold result or a checkpoint) instead of t = 0.
    pub resume: Option<crate::state::SimState>,
    /// Write a checkpoint here at every flush and at the end.
    pub checkpoint: Option<PathBuf>,
    /// Cache file for the fold of antenna scenarios (reused when the scenario matches).
    pub fold_cache: Option<PathBuf>,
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
        if st.scenario_hash != hash {
            return Err(ScenarioError::new(
                "--resume",
                "the state file belongs to a different scenario text (hash mismatch)",
            )
            .into());
        }
        if st.dt != prep.dt {
            return Err(ScenarioError::new(
                "--resume",
                format!(
                    "the state was computed with dt = {:e} s and this run would use {:e} s; pass --dt {:e} to continue it exactly",
                    st.dt, prep.dt, st.dt
                ),
            )
            .into());
        }
        if st.q.len() != prep.model.n_slots || st.truss.is_some() != prep.antenna.is_some() {
            return Err(ScenarioError::new(
                "--resume",
                "the state file does not match this model (slot count or truss)",
            )
            .into());
        }
    }
    let model = &prep.model;
    let describe = backend.describe();
    let mut rec = match out {
        Some(p) => {
            let mut extra = vec![
                ("nodes".into(), model.n_nodes.to_string()),
                ("slots".into(), model.n_slots.to_string()),
                ("elements".into(), model.elements.len().to_string()),
                ("cables".into(), model.cables.len().to_string()),
                ("steps".into(), prep.steps.to_string()),
                ("dt_stable".into(), format!("{:e}", prep.stable.dt_max)),
            ];
            if let Some(a) = &prep.antenna {
                extra.push(("cells".into(), a.truss.geom.n.to_string()));
                extra.push(("substeps".into(), a.substeps.to_string()));
            }
            let meta = RunMetadata {
                scenario_path: prep.path.clone(),
                scenario_text: prep.text.clone(),
                version: crate::version::describe().to_string(),
                backend: describe.clone(),
                dt: prep.dt,
                extra,
            };
            let mut r = Recorder::create(p, &meta)?;
            r.write_metadata(crate::record::NET_METADATA_NAME, net_topology(model))?;
            Some(r)
        }
        None => None,
    };
    let mut sim: Box<dyn Sim + '_> = match &prep.antenna {
        Some(a) => Box::new(crate::antenna::sim::AntennaSim::new(
            prep,
            a,
            backend,
            opts.resume.as_ref(),
            opts.fold_cache.as_deref(),
        )?),
        None => Box::new(NetSim::new(prep, backend, opts.resume.as_ref())),
    };
    let checkpoint = opts.checkpoint.as_deref().map(|p| (p, hash));
    let result = run_loop(
        prep,
        sim.as_mut(),
        rec.as_mut(),
        interrupt,
        progress,
        checkpoint,
    );
    let (outcome, residual, scale, wall, peaks) = match result {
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
    drop(sim);
    let mut summary = RunSummary {
        sim_time,
        wall,
        steps,
        elements: model.elements.len(),
        backend: describe,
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
        outcome,
    };
    if let Some(mut r) = rec {
        match &summary.outcome {
            Outcome::Completed => r.log_event(sim_time, EventLevel::Info, "run completed")?,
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

/// The "net" metadata record: node count, group names, and the end nodes and group of
/// every element, so a viewer can draw the net from `/net/positions`.
pub fn net_topology(model: &NetModel) -> std::collections::BTreeMap<String, String> {
    let mut edges = String::from("[");
    let mut groups = String::from("[");
    for (i, e) in model.elements.iter().enumerate() {
        if i > 0 {
            edges.push(',');
            groups.push(',');
        }
        edges.push_str(&format!("{},{}", e.slots[0], e.slots[2]));
        groups.push_str(&e.group.to_string());
    }
    edges.push(']');
    groups.push(']');
    let names: Vec<&str> = model.groups.iter().map(|g| g.name.as_str()).collect();
    [
        ("nodes".to_string(), model.n_nodes.to_string()),
        (
            "groups".to_string(),
            serde_json::to_string(&names).unwrap_or_default(),
        ),
        ("edges".to_string(), edges),
        ("edge_groups".to_string(), groups),
    ]
    .into_iter()
    .collect()
}

/// What the run loop drives: a plain net, or the antenna schedule.
pub trait Sim {
    /// Simulated time [s].
    fn time(&self) -> f64;
    /// Time per unit of advance [s] (dt for a net, H for an antenna).
    fn unit(&self) -> f64;
    /// Units done.
    fn units_done(&self) -> u64;
    /// Net substeps done.
    fn substeps_done(&self) -> u64;
    /// Advances `units`.
    fn advance(&mut self, units: u64) -> Result<(), Divergence>;
    /// Registers the scalar topics.
    fn register(&mut self, rec: &mut Recorder) -> Result<(), HoopError>;
    /// Writes one record of every scalar topic; returns (energy residual, energy scale).
    fn record(&mut self, rec: &mut Recorder) -> Result<(f64, f64), HoopError>;
    /// Energy residual and scale without recording.
    fn energy_check(&mut self) -> (f64, f64);
    /// Node positions.
    fn positions(&self) -> Vec<[f64; 3]>;
    /// Events since the last call (time, message).
    fn take_events(&mut self) -> Vec<(f64, String)>;
    /// Lock time of each cell (antenna runs).
    fn lock_times(&self) -> Vec<Option<f64>>;
    /// Tension of every element (model order) at the last force evaluation [N].
    fn element_tensions(&self) -> Vec<f64>;
    /// Tension statistics per group at the last force evaluation.
    fn group_stats(&self) -> Vec<super::backend::GroupStats>;
    /// Truss rods as line segments by kind, root translation included (antenna runs).
    fn rods(&self) -> Vec<crate::record::scene::RodSet> {
        Vec::new()
    }
    /// Everything needed to continue exactly from here.
    fn snapshot(&self, scenario_hash: u64) -> crate::state::SimState;
}

/// Writes a checkpoint, mapping I/O failures to an error naming the path.
fn write_checkpoint(sim: &dyn Sim, path: &Path, hash: u64) -> Result<(), HoopError> {
    sim.snapshot(hash)
        .write(path)
        .map_err(|source| HoopError::Io {
            context: format!("cannot write checkpoint {}", path.display()),
            source,
        })
}

/// Topics of the net shared by both simulations.
pub struct NetTopics {
    groups: Vec<TopicId>,
    probes: Vec<TopicId>,
}

/// Registers the tension and probe topics of the net.
pub fn register_net_topics(rec: &mut Recorder, model: &NetModel) -> Result<NetTopics, HoopError> {
    let mut groups = Vec::new();
    for g in &model.groups {
        groups.push(rec.add_scalar_topic(
            &format!("/tension/{}", g.name),
            &[
                ("mean", "mean element tension of the group [N]"),
                ("max", "largest element tension [N]"),
                (
                    "min",
                    "smallest element tension (negative: compression) [N]",
                ),
            ],
        )?);
    }
    let mut probes = Vec::new();
    for p in &model.probes {
        probes.push(rec.add_scalar_topic(
            &format!("/probe/{}", p.name),
            &[
                ("x", "position x [m]"),
                ("y", "position y [m]"),
                ("z", "position z [m]"),
                ("vx", "velocity x [m/s]"),
                ("vy", "velocity y [m/s]"),
                ("vz", "velocity z [m/s]"),
                ("speed", "speed [m/s]"),
            ],
        )?);
    }
    Ok(NetTopics { groups, probes })
}

/// Writes the tension and probe records of the net.
pub fn record_net_topics(
    rec: &mut Recorder,
    topics: &NetTopics,
    model: &NetModel,
    backend: &dyn NetBackend,
) -> Result<(), HoopError> {
    let t = backend.time();
    for (g, s) in topics.groups.iter().zip(backend.group_stats()) {
        rec.write_scalars(*g, t, &[s.mean, s.max, s.min])?;
    }
    for (id, p) in topics.probes.iter().zip(&model.probes) {
        let (x, v) = backend.slot(p.node as usize);
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        rec.write_scalars(*id, t, &[x[0], x[1], x[2], v[0], v[1], v[2], speed])?;
    }
    Ok(())
}

/// A plain cable structure on a backend.
struct NetSim<'a> {
    prep: &'a Prepared,
    backend: &'a mut dyn NetBackend,
    e0: f64,
    energy: Option<TopicId>,
    topics: Option<NetTopics>,
}

impl<'a> NetSim<'a> {
    fn new(
        prep: &'a Prepared,
        backend: &'a mut dyn NetBackend,
        resume: Option<&crate::state::SimState>,
    ) -> NetSim<'a> {
        let e0 = match resume {
            Some(st) => {
                backend.set_state(&st.q, &st.v, st.time, st.net_steps);
                backend.set_accumulators(st.net_accumulators.0, st.net_accumulators.1);
                st.energy_reference
            }
            None => backend.energies().mechanical(),
        };
        NetSim {
            prep,
            backend,
            e0,
            energy: None,
            topics: None,
        }
    }
}

impl NetSim<'_> {
    /// (energy balance residual E - E0 - W + D, energy scale) of energies `e` [J].
    fn balance(&self, e: &super::backend::Energies) -> (f64, f64) {
        let residual = e.mechanical() - self.e0 - e.work_loads + e.dissipated;
        let scale = e.kinetic.abs()
            + e.strain.abs()
            + e.work_loads.abs()
            + e.dissipated.abs()
            + e.penalty.abs();
        (residual, scale)
    }
}

impl Sim for NetSim<'_> {
    fn time(&self) -> f64 {
        self.backend.time()
    }
    fn unit(&self) -> f64 {
        self.prep.dt
    }
    fn units_done(&self) -> u64 {
        self.backend.steps_taken()
    }
    fn substeps_done(&self) -> u64 {
        self.backend.steps_taken()
    }
    fn advance(&mut self, units: u64) -> Result<(), Divergence> {
        self.backend.advance(units)
    }
    fn register(&mut self, rec: &mut Recorder) -> Result<(), HoopError> {
        self.energy = Some(rec.add_scalar_topic(
            "/energy",
            &[
                ("kinetic", "kinetic energy 1/2 v^T M v [J]"),
                ("strain", "elastic strain energy [J]"),
                ("gravity", "gravity potential [J]"),
                ("penalty", "energy stored in penalty pins [J]"),
                ("work_loads", "work done by point loads since t = 0 [J]"),
                ("dissipated", "energy dissipated by damping since t = 0 [J]"),
                ("mechanical", "kinetic + strain + gravity + penalty [J]"),
                ("residual", "energy balance residual E - E0 - W + D [J]"),
            ],
        )?);
        self.topics = Some(register_net_topics(rec, &self.prep.model)?);
        Ok(())
    }
    fn record(&mut self, rec: &mut Recorder) -> Result<(f64, f64), HoopError> {
        // One energy evaluation (it costs a force evaluation) for the residual and the record.
        let e = self.backend.energies();
        let (residual, scale) = self.balance(&e);
        let t = self.backend.time();
        if let Some(id) = self.energy {
            rec.write_scalars(
                id,
                t,
                &[
                    e.kinetic,
                    e.strain,
                    e.gravity,
                    e.penalty,
                    e.work_loads,
                    e.dissipated,
                    e.mechanical(),
                    residual,
                ],
            )?;
        }
        if let Some(tp) = &self.topics {
            record_net_topics(rec, tp, &self.prep.model, &*self.backend)?;
        }
        Ok((residual, scale))
    }
    fn energy_check(&mut self) -> (f64, f64) {
        let e = self.backend.energies();
        self.balance(&e)
    }
    fn positions(&self) -> Vec<[f64; 3]> {
        self.backend.positions()
    }
    fn take_events(&mut self) -> Vec<(f64, String)> {
        Vec::new()
    }
    fn lock_times(&self) -> Vec<Option<f64>> {
        Vec::new()
    }
    fn element_tensions(&self) -> Vec<f64> {
        self.backend.element_tensions()
    }
    fn group_stats(&self) -> Vec<super::backend::GroupStats> {
        self.backend.group_stats()
    }
    fn snapshot(&self, scenario_hash: u64) -> crate::state::SimState {
        crate::state::SimState::of_backend(&*self.backend, scenario_hash, self.e0, None)
    }
}

/// The end nodes of every element, for the node tension bins of `/net/positions`.
fn net_edges(model: &NetModel) -> Vec<(u32, u32)> {
    model
        .elements
        .iter()
        .map(|e| (e.slots[0], e.slots[2]))
        .collect()
}

/// Records the net as a point cloud: positions and each node's tension bin.
fn write_net(rec: &mut Recorder, sim: &dyn Sim, edges: &[(u32, u32)]) -> Result<(), HoopError> {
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

    /// Queues one scene update: this thread only gathers the positions, tensions and rods;
    /// the message (the bulk of the cost) is built on the recorder's writer thread.
    fn write(&mut self, rec: &mut Recorder, sim: &dyn Sim) -> Result<(), HoopError> {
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

fn run_loop(
    prep: &Prepared,
    sim: &mut dyn Sim,
    mut rec: Option<&mut Recorder>,
    interrupt: &AtomicBool,
    progress: bool,
    checkpoint: Option<(&Path, u64)>,
) -> Result<(Outcome, f64, f64, f64, Vec<f64>), HoopError> {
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
    let (mut residual, mut scale) = (0.0, 0.0);
    let mut outcome = Outcome::Completed;
    if let Some(r) = rec.as_deref_mut() {
        (residual, scale) = sim.record(r)?;
        if pos_every.is_some() {
            write_net(r, sim, &edges)?;
        }
        if let Some(sc) = scene.as_mut() {
            sc.write(r, sim)?;
        }
    }
    let chunk_cap = (2000.0 * prep.dt / unit).ceil().max(1.0) as u64;
    let mut peaks = vec![f64::NEG_INFINITY; prep.model.groups.len()];
    let mut track_peaks = |sim: &dyn Sim| {
        for (p, g) in peaks.iter_mut().zip(sim.group_stats()) {
            *p = p.max(g.max);
        }
    };
    track_peaks(sim);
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
        track_peaks(sim);
        let s = sim.units_done();
        if let Some(r) = rec.as_deref_mut() {
            if s.is_multiple_of(scalar_every) || s == total {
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
            if s.is_multiple_of(flush_every) || last_flush.elapsed() > Duration::from_secs(2) {
                r.flush()?;
                last_flush = Instant::now();
                if let Some((path, hash)) = checkpoint {
                    write_checkpoint(sim, path, hash)?;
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
        (residual, scale) = sim.energy_check();
    }
    if let Some((path, hash)) = checkpoint
        && !matches!(outcome, Outcome::Diverged(_))
    {
        write_checkpoint(sim, path, hash)?;
    }
    Ok((
        outcome,
        residual,
        scale,
        start.elapsed().as_secs_f64(),
        peaks,
    ))
}
