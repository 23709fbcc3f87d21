//! What a run reports at the end: how it ended, the figures of the summary, the MCAP
//! "summary" metadata and the text printed by `hoopsim run`.

pub use super::ended::Outcome;
pub use crate::outcome::ProbeValue;
use std::path::PathBuf;

/// What a run reports at the end.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// How it ended.
    pub outcome: Outcome,
    /// Simulated time reached [s].
    pub sim_time: f64,
    /// Wall time [s], the fold included.
    pub wall: f64,
    /// Wall time of the antenna fold this run made [s] (None: no fold, or it started
    /// from the fold cache or a state file).
    pub fold_wall: Option<f64>,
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
    /// Every outcome metric (what `run --json` prints).
    pub outcomes: crate::outcome::Outcomes,
    /// Every probe at the end of the run.
    pub probes: Vec<ProbeValue>,
}

impl RunSummary {
    /// Element-steps per wall second of the stepping (the fold excluded: it is a
    /// different, damped run).
    pub fn element_steps_per_second(&self) -> f64 {
        let stepping = self.wall - self.fold_wall.unwrap_or(0.0);
        self.elements as f64 * self.steps as f64 / stepping.max(1e-12)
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
        if let Some(f) = self.fold_wall {
            m.insert("fold_wall_time_s".into(), num(f));
        }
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
        m.insert(
            "completion".into(),
            self.outcomes.completion.name().to_string(),
        );
        m.insert(
            "outcomes".into(),
            serde_json::to_string(&self.outcomes).unwrap_or_default(),
        );
        m.insert(
            "probes".into(),
            serde_json::to_string(&self.probes).unwrap_or_default(),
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
        line("completion", self.outcomes.completion_line());
        line("simulated time", format!("{:.6} s", self.sim_time));
        match self.fold_wall {
            Some(f) => line(
                "wall time",
                format!(
                    "{:.3} s (fold {f:.3} s, deployment {:.3} s)",
                    self.wall,
                    self.wall - f
                ),
            ),
            None => line("wall time", format!("{:.3} s", self.wall)),
        }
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
        if let Some(a) = &self.outcomes.surface {
            line(
                "front surface RMS",
                format!(
                    "{:.4e} m to the design paraboloid, {:.4e} m to the best fit (F = {:.4} m); half-path {:.4e} / {:.4e} m",
                    a.rms_design_m,
                    a.rms_best_fit_m,
                    a.best_fit_focal_length_m,
                    a.rms_design_half_path_m,
                    a.rms_best_fit_half_path_m
                ),
            );
        }
        if let Some(sw) = &self.outcomes.stowage {
            for (k, v) in sw.lines() {
                line(&k, v);
            }
        }
        for p in &self.probes {
            let v3 = |v: [f64; 3]| format!("[{:.9e}, {:.9e}, {:.9e}]", v[0], v[1], v[2]);
            line(
                &format!("probe {}", p.name),
                format!(
                    "x = {} m, v = {} m/s (node {})",
                    v3(p.position),
                    v3(p.velocity),
                    p.node
                ),
            );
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
