//! The antenna run as the run loop sees it: fold first, then macro steps, with the
//! per-cell truss and drive records of docs/model.md section 7.

use super::build::AntennaModel;
use super::fold::fold;
use super::schedule::AntennaRun;
use super::surface::{FrontSurface, front_surface};
use crate::error::HoopError;
use crate::outcome::deployment::{DeploymentFigures, DeploymentTracker};
use crate::outcome::surface::{SurfaceAccuracy, surface_accuracy};
use crate::record::scene::RodSet;
use crate::record::{Recorder, TopicId};
use crate::solver::net_topics::{NetTopics, record_net_topics, register_net_topics};
use crate::solver::prepare::Prepared;
use crate::solver::sim::Sim;
use crate::solver::{Divergence, NetBackend};
use crate::state::{SimState, TrussSnapshot, scenario_hash};
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The stop flag of callers that cannot be interrupted (library use, tests).
static NEVER: AtomicBool = AtomicBool::new(false);

/// An antenna deployment on a net backend.
pub struct AntennaSim<'a> {
    prep: &'a Prepared,
    model: &'a AntennaModel,
    backend: &'a mut dyn NetBackend,
    run: AntennaRun,
    substeps: u64,
    e0: f64,
    topics: Option<Topics>,
    /// Per-macro-step extremes for the outcome metrics.
    tracker: DeploymentTracker,
    /// The front net's design surface, when there is a net.
    front: Option<FrontSurface>,
    /// Wall time of the fold this run made [s]; None when it started from a state (a
    /// resume or the fold cache).
    pub fold_wall: Option<f64>,
    /// Stowability of the start state, when it is a fold result.
    stowage: Option<crate::outcome::stowage::Stowage>,
}

struct Topics {
    theta: TopicId,
    theta_dot: TopicId,
    diagonal: TopicId,
    spring: TopicId,
    equivalent: TopicId,
    cable: TopicId,
    attenuation: TopicId,
    ring: TopicId,
    energy: TopicId,
    surface: Option<TopicId>,
    net: NetTopics,
}

fn cells(prefix: &str, n: usize, unit: &str, what: &str) -> Vec<(String, String)> {
    (1..=n)
        .map(|k| {
            (
                format!("{prefix}{k}"),
                format!("{what} of cell {k} [{unit}]"),
            )
        })
        .collect()
}

impl<'a> AntennaSim<'a> {
    /// Prepares the deployment on `backend`: from `resume` (a fold result or a
    /// checkpoint) when given, else from the fold of the deployed design state, reusing
    /// `fold_cache` when it holds the fold of this very scenario (and writing it if not).
    pub fn new(
        prep: &'a Prepared,
        model: &'a AntennaModel,
        backend: &'a mut dyn NetBackend,
        resume: Option<&SimState>,
        fold_cache: Option<&Path>,
    ) -> Result<AntennaSim<'a>, HoopError> {
        Self::new_reporting(prep, model, backend, (resume, fold_cache), &NEVER, false)
    }

    /// [`AntennaSim::new`], saying on stderr (`progress`) when it folds and how long it
    /// took, and stopping the fold (with [`HoopError::Interrupted`]) once `stop` is set.
    pub fn new_reporting(
        prep: &'a Prepared,
        model: &'a AntennaModel,
        backend: &'a mut dyn NetBackend,
        (resume, fold_cache): (Option<&SimState>, Option<&Path>),
        stop: &AtomicBool,
        progress: bool,
    ) -> Result<AntennaSim<'a>, HoopError> {
        let substeps = model.substeps as u64;
        let h = prep.dt * substeps as f64;
        let hash = scenario_hash(&prep.text);
        let (start, fold_wall) = match resume {
            Some(st) => (st.clone(), None),
            None => super::fold_cache::cached_or_fold(
                prep,
                model,
                (h, substeps, hash),
                fold_cache,
                stop,
                progress,
            )?,
        };
        // A checkpoint carries the report of the fold its run started from.
        let stowage = super::stowage::of_start_state(prep, model, &start).or_else(|| {
            start
                .totals
                .as_ref()
                .and_then(|t| t.deployment.as_ref())
                .and_then(|d| d.stowage.clone())
        });
        let snap = start
            .truss
            .clone()
            .ok_or_else(|| HoopError::Backend("state file has no truss section".into()))?;
        backend.set_state(&start.q, &start.v, start.time, start.net_steps);
        backend.set_accumulators(start.net_accumulators.0, start.net_accumulators.1);
        backend
            .restore_scheme(start.scheme.as_ref())
            .map_err(|m| crate::scenario::ScenarioError::new("--resume", m))?;
        let mut run = AntennaRun::new(snap.state, h);
        run.motor_started = snap.motor_started;
        run.energy = snap.energy;
        run.macro_steps = snap.macro_steps;
        run.last_net_force = snap.last_net_force;
        if let Some(p) = snap.progress {
            run.progress = p;
        }
        // A checkpoint's deployment figures and the drive output of the step that ended
        // at it: the summary then covers the whole run and the first record is the one
        // the uninterrupted run made at this time.
        let resumed = start.totals.as_ref().and_then(|t| t.deployment.as_ref());
        if let Some(d) = resumed {
            run.last_drive = d.drive_output();
        }
        // Anchor targets at the current joints, so the energy below is the real one.
        run.aim_anchors(model, backend);
        let mut sim = AntennaSim {
            prep,
            model,
            backend,
            run,
            substeps,
            e0: 0.0,
            topics: None,
            tracker: resumed.map_or_else(DeploymentTracker::default, |d| d.tracker()),
            front: front_surface(&prep.scenario, model, &prep.model),
            fold_wall,
            stowage,
        };
        sim.e0 = if start.energy_reference.is_nan() {
            sim.totals().0
        } else {
            start.energy_reference
        };
        Ok(sim)
    }

    /// The host side of the run (truss state, motor start, truss energy flows).
    pub fn truss_run(&self) -> &AntennaRun {
        &self.run
    }

    /// The net backend the deployment runs on.
    pub fn net(&self) -> &dyn NetBackend {
        &*self.backend
    }

    /// (stored energy, input work, dissipated, scale) of the whole antenna [J].
    fn totals(&mut self) -> (f64, f64, f64, f64, [f64; 12]) {
        let e = self.backend.energies();
        let (ke, closure, lock) = self.run.stored_energy(self.model);
        let te = self.run.energy;
        let stored = ke + closure + lock + e.mechanical();
        let work = te.work_springs + te.work_cable + e.work_loads;
        let diss = te.dissipated + e.dissipated;
        let scale = stored.abs().max(work.abs()).max(diss.abs());
        let fields = [
            ke,
            e.kinetic,
            e.strain,
            e.gravity,
            e.penalty,
            closure,
            lock,
            te.work_springs,
            te.work_cable,
            diss,
            stored,
            0.0,
        ];
        (stored, work, diss, scale, fields)
    }
}

impl Sim for AntennaSim<'_> {
    fn time(&self) -> f64 {
        self.run.time()
    }
    fn unit(&self) -> f64 {
        self.run.h
    }
    fn units_done(&self) -> u64 {
        self.run.macro_steps
    }
    fn substeps_done(&self) -> u64 {
        self.run.macro_steps * self.substeps
    }
    fn advance(&mut self, units: u64) -> Result<(), Divergence> {
        for _ in 0..units {
            self.run
                .macro_step(self.model, self.backend, self.substeps)?;
            self.tracker.observe(
                &self.model.truss,
                &self.run.state,
                self.run.time(),
                self.run.last_drive.motor_force,
            );
        }
        Ok(())
    }
    fn register(&mut self, rec: &mut Recorder) -> Result<(), HoopError> {
        let n = self.model.truss.geom.n;
        let reg = |rec: &mut Recorder, topic: &str, f: Vec<(String, String)>| {
            let refs: Vec<(&str, &str)> = f.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
            rec.add_scalar_topic(topic, &refs)
        };
        let pulleys: Vec<(String, String)> = (1..n)
            .map(|k| {
                (
                    format!("pulley_{k}"),
                    format!(
                        "attenuation F_{}/F_{k} at the pulley between diagonals {k} and {} [-]",
                        k + 1,
                        k + 1
                    ),
                )
            })
            .collect();
        let ring = vec![
            (
                "diameter".to_string(),
                "ring diameter (twice the mean joint radius) [m]".to_string(),
            ),
            (
                "closure_gap".to_string(),
                "|U_(n+1) - U_1|, the ring closure gap [m]".to_string(),
            ),
            (
                "theta_spread".to_string(),
                "max - min cell angle [rad]".to_string(),
            ),
            (
                "motor_force".to_string(),
                "cable force at the motor [N]".to_string(),
            ),
            (
                "cells_locked".to_string(),
                "number of locked cells [-]".to_string(),
            ),
        ];
        let energy: Vec<(String, String)> = [
            ("kinetic_truss", "kinetic energy of the truss [J]"),
            ("kinetic_net", "kinetic energy of the net [J]"),
            ("strain", "strain energy of the net [J]"),
            ("gravity", "gravity potential of the net [J]"),
            ("penalty", "energy in net pins and anchors [J]"),
            ("closure", "ring-closure penalty energy [J]"),
            ("lock", "lock-stop penalty energy [J]"),
            (
                "work_springs",
                "work of the torsional springs since t = 0 [J]",
            ),
            (
                "work_motor",
                "work of the drive cable on the truss since t = 0 [J]",
            ),
            (
                "dissipated",
                "energy dissipated (net and truss) since t = 0 [J]",
            ),
            ("stored", "total stored energy [J]"),
            ("residual", "energy balance residual E - E0 - W + D [J]"),
        ]
        .iter()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
        self.topics = Some(Topics {
            theta: reg(rec, "/truss/theta", cells("cell_", n, "rad", "angle theta"))?,
            theta_dot: reg(
                rec,
                "/truss/theta_dot",
                cells("cell_", n, "rad/s", "angular rate"),
            )?,
            diagonal: reg(
                rec,
                "/truss/diagonal",
                cells("cell_", n, "m", "diagonal length"),
            )?,
            spring: reg(
                rec,
                "/drive/spring_torque",
                cells("cell_", n, "N m", "torque of one spring"),
            )?,
            equivalent: reg(
                rec,
                "/drive/equivalent_force",
                cells(
                    "cell_",
                    n,
                    "N",
                    "equivalent diagonal force of the springs (Eq. 21)",
                ),
            )?,
            cable: reg(
                rec,
                "/drive/cable_tension",
                cells("cell_", n, "N", "drive-cable tension in the diagonal"),
            )?,
            attenuation: reg(rec, "/drive/attenuation", pulleys)?,
            ring: reg(rec, "/truss/ring", ring)?,
            energy: reg(rec, "/energy", energy)?,
            surface: match self.front {
                Some(_) => Some(rec.add_scalar_topic(
                    "/surface/front",
                    &[
                        ("rms_design", "RMS normal distance of the front-net nodes to the design paraboloid [m]"),
                        ("rms_best_fit", "RMS normal distance to the best-fit paraboloid [m]"),
                        ("rms_design_half_path", "RMS half-path-length error against the design paraboloid (JPL convention) [m]"),
                        ("rms_best_fit_half_path", "RMS half-path-length error against the best-fit paraboloid [m]"),
                        ("best_fit_focal_length", "focal length of the best-fit paraboloid [m]"),
                    ],
                )?),
                None => None,
            },
            net: register_net_topics(rec, &self.prep.model)?,
        });
        Ok(())
    }
    fn record(&mut self, rec: &mut Recorder) -> Result<(f64, f64), HoopError> {
        let (stored, work, diss, scale, mut fields) = self.totals();
        let residual = stored - self.e0 - work + diss;
        fields[11] = residual;
        let t = self.run.time();
        let g = &self.model.truss.geom;
        let s = &self.run.state;
        let c = g.configure(&s.theta);
        let gap = g.closure_gap(&c);
        let d = &self.run.last_drive;
        let Some(tp) = &self.topics else {
            return Ok((residual, scale));
        };
        rec.write_scalars(tp.theta, t, &s.theta)?;
        rec.write_scalars(tp.theta_dot, t, &s.theta_dot)?;
        let diag: Vec<f64> = s.theta.iter().map(|&th| g.diagonal_length(th)).collect();
        rec.write_scalars(tp.diagonal, t, &diag)?;
        let n = g.n;
        // Before the first drive evaluation the drive fields are empty: zeros (no
        // attenuation: ones) of the right length, without copying them otherwise.
        fn or_fill(v: &[f64], len: usize, fill: f64) -> std::borrow::Cow<'_, [f64]> {
            if v.len() == len {
                std::borrow::Cow::Borrowed(v)
            } else {
                std::borrow::Cow::Owned(vec![fill; len])
            }
        }
        rec.write_scalars(tp.spring, t, &or_fill(&d.spring_torque, n, 0.0))?;
        rec.write_scalars(tp.equivalent, t, &or_fill(&d.equivalent_force, n, 0.0))?;
        rec.write_scalars(tp.cable, t, &or_fill(&d.cable_tension, n, 0.0))?;
        rec.write_scalars(tp.attenuation, t, &or_fill(&d.attenuation, n - 1, 1.0))?;
        let spread = s.theta.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - s.theta.iter().cloned().fold(f64::INFINITY, f64::min);
        rec.write_scalars(
            tp.ring,
            t,
            &[
                g.ring_diameter(&c),
                (gap[0] * gap[0] + gap[1] * gap[1] + gap[2] * gap[2]).sqrt(),
                spread,
                d.motor_force,
                s.latched.iter().filter(|l| **l).count() as f64,
            ],
        )?;
        rec.write_scalars(tp.energy, t, &fields)?;
        if let (Some(id), Some(a)) = (tp.surface, self.surface()) {
            rec.write_scalars(
                id,
                t,
                &[
                    a.rms_design_m,
                    a.rms_best_fit_m,
                    a.rms_design_half_path_m,
                    a.rms_best_fit_half_path_m,
                    a.best_fit_focal_length_m,
                ],
            )?;
        }
        record_net_topics(rec, &tp.net, &self.prep.model, &*self.backend)?;
        Ok((residual, scale))
    }
    fn energy_check(&mut self) -> (f64, f64) {
        let (stored, work, diss, scale, _) = self.totals();
        (stored - self.e0 - work + diss, scale)
    }
    fn positions(&self) -> Vec<[f64; 3]> {
        self.backend.positions()
    }
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]) {
        self.backend.slot(slot)
    }
    fn take_events(&mut self) -> Vec<(f64, String)> {
        self.run
            .pending_events
            .drain(..)
            .map(|e| (e.time, e.message))
            .collect()
    }
    fn solver_report(&self) -> Option<String> {
        self.backend.solver_report()
    }
    fn lock_times(&self) -> Vec<Option<f64>> {
        self.run.state.lock_time.clone()
    }
    fn held_fields(&self) -> Vec<(TopicId, usize)> {
        // `cells_locked`, the fifth value of the /truss/ring record: a count.
        self.topics.iter().map(|tp| (tp.ring, 4)).collect()
    }
    fn element_tensions(&self) -> Vec<f64> {
        self.backend.element_tensions()
    }
    fn group_stats(&self) -> Vec<crate::solver::backend::GroupStats> {
        self.backend.group_stats()
    }
    fn rods(&self) -> Vec<RodSet> {
        let g = &self.model.truss.geom;
        let s = &self.run.state;
        let c = g.configure(&s.theta);
        let at = |p: [f64; 3]| [p[0] + s.base[0], p[1] + s.base[1], p[2] + s.base[2]];
        let verticals = (0..=g.n)
            .map(|j| [at(c.upper[j]), at(c.lower[j])])
            .collect();
        let horizontals = (0..g.n)
            .flat_map(|k| {
                [
                    [at(c.upper[k]), at(c.upper[k + 1])],
                    [at(c.lower[k]), at(c.lower[k + 1])],
                ]
            })
            .collect();
        let diagonals = (0..g.n)
            .map(|k| {
                let (a, b) = g.diagonal_ends(&c, k);
                [at(a), at(b)]
            })
            .collect();
        vec![
            RodSet {
                name: "verticals",
                segments: verticals,
            },
            RodSet {
                name: "horizontals",
                segments: horizontals,
            },
            RodSet {
                name: "diagonals",
                segments: diagonals,
            },
        ]
    }
    fn deployment(&self) -> Option<DeploymentFigures> {
        let s = &self.run.state;
        Some(DeploymentFigures {
            theta: s.theta.clone(),
            latched: s.latched.clone(),
            recent_progress: self.tracker.recent_progress(&s.latched),
            motor_peak_force: self.tracker.motor_peak_force,
            motor_work: self.run.energy.work_cable,
            spread_at_first_lock: self.tracker.spread_at_first_lock,
            peak_lock_torque: self.tracker.peak_lock_torque,
        })
    }
    fn surface(&self) -> Option<SurfaceAccuracy> {
        let f = self.front.as_ref()?;
        let points = self.backend.slot_values(&f.nodes);
        Some(surface_accuracy(
            &f.design.shifted(self.run.state.base),
            &points,
        ))
    }
    fn stowage(&self) -> Option<crate::outcome::stowage::Stowage> {
        self.stowage.clone()
    }
    fn snapshot(&self, scenario_hash: u64) -> SimState {
        let truss = TrussSnapshot {
            state: self.run.state.clone(),
            motor_started: self.run.motor_started,
            energy: self.run.energy,
            macro_steps: self.run.macro_steps,
            last_net_force: self.run.last_net_force.clone(),
            progress: Some(self.run.progress),
        };
        SimState::of_backend(&*self.backend, scenario_hash, self.e0, Some(truss))
    }
    fn deployment_totals(&self) -> Option<crate::state_totals::DeploymentTotals> {
        Some(crate::state_totals::DeploymentTotals::of(
            &self.tracker,
            &self.run.last_drive,
            self.stowage.clone(),
        ))
    }
}

/// The folded initial state (t = 0, at rest) of an antenna scenario: the fold runs on a
/// copy of the net with the fold damping. The energy reference is left NaN so the run
/// takes its own E0 at the start. Runs to its end whatever signal arrives: use
/// [`fold_state_stoppable`] where a signal must stop it.
pub fn fold_state(
    prep: &Prepared,
    model: &AntennaModel,
    h: f64,
    substeps: u64,
    hash: u64,
) -> Result<SimState, HoopError> {
    fold_state_stoppable(prep, model, (h, substeps), hash, &NEVER)
}

/// [`fold_state`] that ends with [`HoopError::Interrupted`] once `stop` is set (polled
/// every fold macro step).
pub fn fold_state_stoppable(
    prep: &Prepared,
    model: &AntennaModel,
    (h, substeps): (f64, u64),
    hash: u64,
    stop: &AtomicBool,
) -> Result<SimState, HoopError> {
    let truss = if model.anchor_joints.is_empty() {
        crate::truss::dynamics::TrussState::synchronous(model.truss.geom.n, model.theta0)
    } else {
        let mut damped = prep.model.clone();
        damped.mass_damping = prep.scenario.fold.net_damping;
        let f = &prep.scenario.fold;
        let (mut fb, step) = fold_net(prep, &damped, (h, substeps))?;
        let folded = fold(model, fb.as_mut(), step, (f.rate, f.settle), stop)?;
        let (q, v) = fb.state();
        return Ok(start_state(prep, hash, q, v, folded));
    };
    let (q, v) = (prep.model.q0.clone(), vec![[0.0; 3]; prep.model.n_slots]);
    Ok(start_state(prep, hash, q, v, truss))
}

/// A fold's net backend with its (macro step, substeps).
type FoldNet = (Box<dyn NetBackend>, (f64, u64));

/// The net backend the fold runs on and its (macro step, substeps): the run's own, or,
/// with `fold.net_integrator = "explicit"` on an implicit run, the explicit CPU net (f64)
/// at k substeps of the same macro step H, k = ceil(H / (dt_safety x the explicit stable
/// bound)), so the truss folds exactly as on the run's own net.
fn fold_net(
    prep: &Prepared,
    damped: &crate::net::model::NetModel,
    (h, substeps): (f64, u64),
) -> Result<FoldNet, HoopError> {
    let implicit = prep.plan.chosen == crate::scenario::Integrator::Implicit;
    let explicit_fold =
        prep.scenario.fold.net_integrator == crate::scenario::antenna::FoldNetIntegrator::Explicit;
    if !(implicit && explicit_fold) {
        return Ok((prep.cpu_backend_for(damped)?, (h, substeps)));
    }
    let dt = prep.scenario.simulation.dt_safety * prep.stable.dt_max;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(crate::scenario::ScenarioError::new(
            "fold.net_integrator",
            format!(
                "value \"explicit\"; this net has no finite explicit stable step ({dt:e} s), so it cannot fold on the explicit integrator: use \"run\""
            ),
        )
        .into());
    }
    let k = (h / dt).ceil().max(1.0);
    if k > 1e9 {
        return Err(crate::scenario::ScenarioError::new(
            "fold.net_integrator",
            format!(
                "value \"explicit\"; the explicit step {dt:.3e} s would need {k:.3e} substeps per macro step {h:.3e} s (at most 1e9): use \"run\""
            ),
        )
        .into());
    }
    let k = k as u64;
    let backend = crate::solver::cpu::CpuBackend::<f64>::new(
        damped,
        h / k as f64,
        prep.scenario.simulation.threads,
    )
    .map_err(HoopError::Backend)?;
    Ok((Box::new(backend), (h, k)))
}

/// The state a deployment starts from (time 0, nothing accumulated): the net's (q, v) and
/// the truss at rest in `truss`.
fn start_state(
    prep: &Prepared,
    hash: u64,
    q: Vec<[f64; 3]>,
    v: Vec<[f64; 3]>,
    truss: crate::truss::dynamics::TrussState,
) -> SimState {
    SimState {
        scenario_hash: hash,
        dt: prep.dt,
        version: super::fold::cache_version(),
        time: 0.0,
        net_steps: 0,
        q,
        v,
        net_accumulators: (0.0, 0.0),
        energy_reference: f64::NAN,
        truss: Some(TrussSnapshot {
            state: truss,
            motor_started: None,
            energy: Default::default(),
            macro_steps: 0,
            last_net_force: Vec::new(),
            progress: None,
        }),
        scheme: None,
        totals: None,
    }
}
