//! Scenario preparation: validation of the CLI overrides, the model build (with the antenna's
//! truss and anchors when the scenario has one), the stable-step bound and the chosen step.
//! Everything a run, a report or a sweep variant needs before the first step.

use super::backend::NetBackend;
use super::cpu::CpuBackend;
use crate::error::HoopError;
use crate::net::mass::MassSolver;
use crate::net::model::NetModel;
use crate::net::stable_dt::{StableStep, stable_step};
use crate::scenario::{
    Precision, Scenario, ScenarioError, SetOverride, apply_overrides, load_scenario, parse_scenario,
};
use std::path::Path;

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
    /// Which net integrator runs (`simulation.integrator`) and the estimates behind it.
    pub plan: super::implicit::choice::Plan,
    /// The `--set` overrides applied to the file (already in `text`).
    pub sets: Vec<SetOverride>,
    /// Counts and memory estimated before the model was built.
    pub budget: crate::scenario::budget::Budget,
    /// Mass added per group by `simulation.mass_scaling_dt`.
    pub mass_scaling: Vec<crate::net::mass_scaling::GroupScaling>,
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
    /// `--set table.key=value` overrides of the scenario file, in order.
    pub sets: Vec<SetOverride>,
}

/// The default scenario (`hoopsim run` without a file): scenarios/jiang2020.toml as it was
/// when the binary was built, compiled in so it is found wherever hoopsim is started.
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/jiang2020.toml");
/// How the built-in default scenario is named (recording metadata, default output stem
/// `jiang2020`).
pub const DEFAULT_SCENARIO_NAME: &str = "built-in scenarios/jiang2020.toml";

impl Prepared {
    /// Name and material breaking load of every group of the model, in model order (the
    /// breaking margin of a run's outcomes, single or batched).
    pub fn group_breaking_loads(&self) -> Vec<(String, Option<f64>)> {
        let s = &self.scenario;
        self.model
            .groups
            .iter()
            .map(|g| {
                let load = s
                    .groups
                    .iter()
                    .find(|sg| sg.name == g.name)
                    .and_then(|sg| s.materials.iter().find(|m| m.name == sg.material))
                    .and_then(|m| m.breaking_load);
                (g.name.clone(), load)
            })
            .collect()
    }

    /// Loads a scenario file and prepares it.
    pub fn from_file(path: &Path, ov: &Overrides) -> Result<Prepared, HoopError> {
        if ov.sets.is_empty() {
            let (scenario, text) = load_scenario(path)?;
            return Prepared::new(path.display().to_string(), text, scenario, ov);
        }
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::new("file", format!("cannot read {}: {e}", path.display()))
        })?;
        Prepared::from_text_at(&path.display().to_string(), &text, ov)
    }

    /// Prepares the built-in default scenario ([`DEFAULT_SCENARIO`], the paper's antenna),
    /// the same wherever hoopsim is started.
    pub fn default_scenario(ov: &Overrides) -> Result<Prepared, HoopError> {
        let text = apply_overrides(DEFAULT_SCENARIO, &ov.sets)?;
        let scenario = parse_scenario(&text)?;
        Prepared::new(DEFAULT_SCENARIO_NAME.into(), text, scenario, ov)
    }

    /// Prepares scenario text (tests and benchmarks).
    pub fn from_text(text: &str, ov: &Overrides) -> Result<Prepared, HoopError> {
        Prepared::from_text_at("<text>", text, ov)
    }

    /// Prepares scenario text from `path` (for messages), with the overrides applied.
    pub fn from_text_at(path: &str, text: &str, ov: &Overrides) -> Result<Prepared, HoopError> {
        let text = apply_overrides(text, &ov.sets)?;
        let scenario = parse_scenario(&text)?;
        Prepared::new(path.to_string(), text, scenario, ov)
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
        let budget = crate::scenario::budget::refuse_beyond_machine(&scenario)?;
        let expanded = crate::antenna::expand_scenario(&mut scenario)?;
        let mut model = NetModel::build(&scenario)?;
        // A big net's point cloud at a slower default cadence (README "Recording budget").
        if !crate::record::cadence::positions_interval_given(&text) {
            scenario.output.positions_interval =
                crate::record::cadence::default_positions_interval(model.n_nodes);
        }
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
        crate::net::admit::admit(&model, &scenario)?;
        let mass_scaling = match scenario.simulation.mass_scaling_dt {
            Some(t) => {
                let unscaled = MassSolver::<f64>::new(&model, model.mass_kind, &model.fixed_mask())
                    .map_err(|e| e.describe(&model, &scenario))?;
                let (penalty, penalty_damping, limited_by) =
                    crate::net::stable_dt::penalty_bounds(&model, &unscaled);
                let ft = crate::net::mass_scaling::FixedTerms {
                    penalty,
                    penalty_damping,
                    mass_damping: model.mass_damping,
                    limited_by,
                };
                let margin = scenario.simulation.dt_strain_margin;
                crate::net::mass_scaling::apply(&mut model, t, margin, &ft)?
            }
            None => Vec::new(),
        };
        let mass = MassSolver::<f64>::new(&model, model.mass_kind, &model.fixed_mask())
            .map_err(|e| e.describe(&model, &scenario))?;
        let mut stable = stable_step(
            &model,
            &model.q0,
            &mass,
            scenario.simulation.dt_strain_margin,
        );
        let mut truss_bound = f64::INFINITY;
        if let Some(a) = &antenna {
            // The truss macro step H = K dt must be stable too.
            let h = crate::antenna::build::truss_stable_step(&a.truss, a.theta0);
            let per_substep = h / a.substeps as f64;
            truss_bound = per_substep;
            if per_substep < stable.dt_max {
                stable.dt_max = per_substep;
                stable.limited_by = format!(
                    "the truss macro step (lock stop resolution): H <= {h:.3e} s with {} substeps",
                    a.substeps
                );
            }
        }
        super::limits::check_bound(&stable)?;
        let sim = &scenario.simulation;
        let dt_key = if ov.dt.is_some() {
            "--dt"
        } else {
            "simulation.dt"
        };
        let explicit_ok = sim.dt.is_none_or(|dt| dt <= stable.dt_max || force);
        let plan = super::implicit::choice::plan(
            &scenario,
            &model,
            explicit_ok.then(|| sim.dt.unwrap_or(sim.dt_safety * stable.dt_max)),
            sim.dt.map(|dt| (dt, dt_key)),
            truss_bound,
            force,
        )?;
        let implicit = plan.chosen == crate::scenario::Integrator::Implicit;
        let dt = match sim.dt {
            _ if implicit => plan.implicit_dt,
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
        let dt_key = if ov.dt.is_some() {
            "--dt"
        } else {
            "simulation.dt"
        };
        let span_key = if ov.until.is_some() {
            "--until"
        } else {
            "simulation.duration"
        };
        let k = antenna.as_ref().map_or(1, |a| a.substeps as u64);
        let steps = super::limits::substeps(duration, dt, stable.dt_max, k, dt_key, span_key)?;
        if let Some(a) = &antenna {
            let f = &scenario.fold;
            let span = a.truss.lock_angle - a.theta0;
            super::limits::fold_substeps(span, f.rate, f.settle, dt * k as f64, k)?;
        }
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
            plan,
            sets: ov.sets.clone(),
            budget,
            mass_scaling,
        })
    }

    /// Builds the CPU backend in the scenario's precision.
    pub fn cpu_backend(&self) -> Result<Box<dyn NetBackend>, HoopError> {
        self.cpu_backend_for(&self.model)
    }

    /// Builds a CPU backend for a variant of the model (e.g. the damped fold model).
    pub fn cpu_backend_for(&self, model: &NetModel) -> Result<Box<dyn NetBackend>, HoopError> {
        if self.plan.chosen == crate::scenario::Integrator::Implicit {
            return Ok(Box::new(super::implicit::choice::backend(
                model,
                self.dt,
                &self.scenario,
            )?));
        }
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
        // The factor was built once already (in `new`), so it does not fail here.
        let factor =
            MassSolver::<f64>::new(&self.model, self.model.mass_kind, &self.model.fixed_mask())
                .map_or(0, |m| m.factor_len());
        slots + elems + factor * real
    }
}
