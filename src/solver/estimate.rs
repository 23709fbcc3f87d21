//! The wall-time estimate of `hoopsim check`: the actual model is stepped for a short
//! span on each backend that can be measured here, and the element-steps of the fold and
//! of the run are divided by the measured rate.
//!
//! Calibration: the backend is built for the prepared model (the deployed design state;
//! the cost of a substep does not depend on the state: every element is evaluated each
//! step, slack or not), stepped 1, 2, 4, ... substeps until at least
//! [`CALIBRATION_WALL`] of wall time has passed, and the rate of the last batch is used
//! (the first batch pays the page faults of fresh buffers). The truss macro step is left
//! out: 24 cells against 10^4-10^5 elements, below 1% of a substep's cost per macro step.
//! The GPU is calibrated only on a hardware adapter; a software adapter (lavapipe)
//! emulates it on these CPU cores and says nothing about a GPU.

use super::backend::NetBackend;
use super::prepare::Prepared;
use std::time::{Duration, Instant};

/// Least wall time of the calibration batches on one backend.
pub const CALIBRATION_WALL: Duration = Duration::from_millis(300);

/// One backend's measured rate and the estimate derived from it.
#[derive(Clone, Debug)]
pub struct Estimate {
    /// Backend as it describes itself.
    pub backend: String,
    /// Measured element-steps per second.
    pub rate: f64,
    /// Substeps measured (last batch).
    pub substeps: u64,
    /// Estimated wall time of the fold [s] (0 for plain scenarios).
    pub fold_s: f64,
    /// Estimated wall time of the run [s].
    pub run_s: f64,
}

/// Net substeps of the fold of an antenna scenario (0 without a net to fold).
pub fn fold_substeps(p: &Prepared) -> u64 {
    let Some(a) = &p.antenna else { return 0 };
    if a.anchor_joints.is_empty() {
        return 0;
    }
    let f = &p.scenario.fold;
    let h = p.dt * a.substeps as f64;
    let span = (a.truss.lock_angle - a.theta0).abs();
    ((span / f.rate / h).ceil() + (f.settle / h).ceil()) as u64 * a.substeps as u64
}

/// Steps `backend` in doubling batches until a batch of at least [`CALIBRATION_WALL`];
/// the element-steps per second of that batch and its substeps. `None` if the backend
/// diverges (the estimate is then meaningless).
pub fn measure(backend: &mut dyn NetBackend, elements: usize) -> Option<(f64, u64)> {
    let mut batch = 1u64;
    loop {
        let t = Instant::now();
        backend.advance(batch).ok()?;
        let wall = t.elapsed();
        if wall >= CALIBRATION_WALL || batch >= 1 << 24 {
            return Some((batch as f64 * elements as f64 / wall.as_secs_f64(), batch));
        }
        batch *= 2;
    }
}

/// The estimate on one built backend.
pub fn estimate_on(p: &Prepared, backend: &mut dyn NetBackend) -> Option<Estimate> {
    let n = p.model.elements.len();
    let (rate, substeps) = measure(backend, n)?;
    Some(Estimate {
        backend: backend.describe(),
        rate,
        substeps,
        fold_s: fold_substeps(p) as f64 * n as f64 / rate,
        run_s: p.steps as f64 * n as f64 / rate,
    })
}

/// The lines `check` prints: the CPU measured, and the GPU measured where a hardware
/// adapter exists, else a line saying why it is not.
pub fn estimate_lines(p: &Prepared) -> Vec<String> {
    let mut lines = Vec::new();
    match p.cpu_backend() {
        Ok(mut b) => lines.push(line(estimate_on(p, b.as_mut()))),
        Err(e) => lines.push(format!("cpu: not measured ({e})")),
    }
    lines.push(gpu_line(p));
    lines
}

/// Without the `gpu` feature there is no GPU backend to measure.
#[cfg(not(feature = "gpu"))]
fn gpu_line(_p: &Prepared) -> String {
    "gpu: not measured (built without the `gpu` feature)".into()
}

#[cfg(feature = "gpu")]
fn gpu_line(p: &Prepared) -> String {
    if let Err(e) = crate::gpu::GpuBackend::supports(&p.model) {
        return format!("gpu: not measured ({e})");
    }
    let ctx = match crate::gpu::GpuContext::new() {
        Ok(c) => c,
        Err(e) => return format!("gpu: not measured ({e})"),
    };
    if ctx.is_software() {
        return format!(
            "gpu: not measured (the only adapter, {}, is a software emulation on the CPU cores)",
            ctx.adapter_name()
        );
    }
    match crate::gpu::GpuBackend::with_context(ctx, &p.model, p.dt) {
        Ok(mut g) => line(estimate_on(p, &mut g)),
        Err(e) => format!("gpu: not measured ({e})"),
    }
}

fn line(e: Option<Estimate>) -> String {
    match e {
        Some(e) => format!(
            "{}: {:.3e} element-steps/s measured over {} substeps of this model: fold {}, run {}",
            e.backend,
            e.rate,
            e.substeps,
            human(e.fold_s),
            human(e.run_s)
        ),
        None => "not measured (the model diverged during the calibration steps)".into(),
    }
}

/// Seconds as s, min, h or days, three significant figures.
pub fn human(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.3} s")
    } else if s < 7200.0 {
        format!("{:.3} min", s / 60.0)
    } else if s < 172_800.0 {
        format!("{:.3} h", s / 3600.0)
    } else {
        format!("{:.3} days", s / 86400.0)
    }
}
