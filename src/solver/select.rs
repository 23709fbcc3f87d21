//! Backend selection: `--backend cpu|gpu|auto`.
//!
//! `auto` (the default) takes the GPU when a hardware adapter usable for compute exists
//! and the model is one the GPU backend implements; otherwise it falls back
//! to the CPU and says why on one line. A software adapter (Mesa lavapipe / llvmpipe) is
//! not taken by `auto`: it runs the same kernels on the same CPU cores, slower than the
//! CPU backend (jiang2020, 0.5 s simulated on this 2-core machine: 0.65 s wall on lavapipe
//! against 0.10 s on the CPU backend). `gpu` never falls back: no adapter is exit code 4,
//! and it does use a software adapter (that is how CI tests the GPU code).

use super::backend::NetBackend;
use super::prepare::Prepared;
use crate::error::HoopError;
#[cfg(feature = "gpu")]
use crate::gpu::{GpuBackend, GpuContext, GpuError};
use crate::net::model::NetModel;

/// Net backends the CLI can select.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendChoice {
    /// GPU when a hardware adapter exists and the model is supported, else CPU.
    Auto,
    /// The CPU reference integrator (f64 or f32 per the scenario).
    Cpu,
    /// The wgpu compute-shader integrator (f32, two-float positions).
    Gpu,
}

/// A built backend and, for `auto`, the line that says what was picked and why.
pub struct Selected {
    /// The backend.
    pub backend: Box<dyn NetBackend>,
    /// One line for the user when `auto` fell back or picked the GPU.
    pub note: Option<String>,
}

impl Prepared {
    /// Builds the backend `choice` asks for, for the prepared model.
    pub fn backend(&self, choice: BackendChoice) -> Result<Selected, HoopError> {
        self.backend_for(&self.model, choice)
    }

    /// [`Prepared::backend`] for a variant of the model (e.g. the damped fold model).
    pub fn backend_for(
        &self,
        model: &NetModel,
        choice: BackendChoice,
    ) -> Result<Selected, HoopError> {
        if self.plan.chosen == crate::scenario::Integrator::Implicit {
            // The implicit integrator exists on the CPU only.
            if choice == BackendChoice::Gpu {
                return Err(crate::scenario::ScenarioError::new(
                    "--backend",
                    "value gpu; the implicit integrator (simulation.integrator) runs on the CPU only: use --backend cpu or auto, or integrator = \"explicit\"",
                )
                .into());
            }
            return Ok(Selected {
                backend: self.cpu_backend_for(model)?,
                note: None,
            });
        }
        match choice {
            BackendChoice::Cpu => Ok(Selected {
                backend: self.cpu_backend_for(model)?,
                note: None,
            }),
            #[cfg(feature = "gpu")]
            BackendChoice::Gpu => Ok(Selected {
                backend: Box::new(GpuBackend::new(model, self.dt)?),
                note: None,
            }),
            #[cfg(not(feature = "gpu"))]
            BackendChoice::Gpu => Err(HoopError::GpuNotBuilt("--backend gpu")),
            #[cfg(not(feature = "gpu"))]
            BackendChoice::Auto => Ok(Selected {
                backend: self.cpu_backend_for(model)?,
                note: Some(
                    "backend auto: using the CPU (built without the `gpu` cargo feature)".into(),
                ),
            }),
            #[cfg(feature = "gpu")]
            BackendChoice::Auto => {
                let cpu = |why: String| -> Result<Selected, HoopError> {
                    Ok(Selected {
                        backend: self.cpu_backend_for(model)?,
                        note: Some(format!("backend auto: using the CPU ({why})")),
                    })
                };
                if let Err(e) = GpuBackend::supports(model) {
                    return cpu(e.to_string());
                }
                let ctx = match GpuContext::new() {
                    Ok(c) => c,
                    Err(e) => return cpu(e.to_string()),
                };
                if ctx.is_software() {
                    return cpu(format!(
                        "the only GPU adapter, {}, is a software rasteriser, slower than the CPU backend; --backend gpu uses it",
                        ctx.adapter_name()
                    ));
                }
                match GpuBackend::with_context(ctx, model, self.dt) {
                    Ok(g) => {
                        let note = format!("backend auto: GPU {}", g.adapter());
                        Ok(Selected {
                            backend: Box::new(g),
                            note: Some(note),
                        })
                    }
                    Err(e @ (GpuError::Unsupported(_) | GpuError::Device(_))) => cpu(e.to_string()),
                    Err(e) => Err(e.into()),
                }
            }
        }
    }
}

impl Prepared {
    /// What `choice` would run for this scenario, checked as `run` checks it (the GPU
    /// model support and adapter; exit 4 when `gpu` has none or is not built) but without
    /// building the backend (no mass factorization, no GPU buffers): `check --backend`.
    pub fn backend_plan(&self, choice: BackendChoice) -> Result<String, HoopError> {
        let sim = &self.scenario.simulation;
        let cpu = format!(
            "cpu {}, {} mass",
            match sim.precision {
                crate::scenario::Precision::F64 => "f64",
                crate::scenario::Precision::F32 => "f32",
            },
            match self.model.mass_kind {
                crate::scenario::MassKind::Consistent => "consistent",
                crate::scenario::MassKind::Lumped => "lumped",
            }
        );
        match choice {
            BackendChoice::Cpu => Ok(cpu),
            #[cfg(not(feature = "gpu"))]
            BackendChoice::Gpu => Err(HoopError::GpuNotBuilt("--backend gpu")),
            #[cfg(not(feature = "gpu"))]
            BackendChoice::Auto => Ok(format!(
                "{cpu} (auto: built without the `gpu` cargo feature)"
            )),
            #[cfg(feature = "gpu")]
            BackendChoice::Gpu => {
                GpuBackend::supports(&self.model)?;
                let ctx = GpuContext::new()?;
                Ok(format!(
                    "gpu on {}{}",
                    ctx.adapter_name(),
                    if ctx.is_software() {
                        " (software adapter)"
                    } else {
                        ""
                    }
                ))
            }
            #[cfg(feature = "gpu")]
            BackendChoice::Auto => {
                if let Err(e) = GpuBackend::supports(&self.model) {
                    return Ok(format!("{cpu} (auto: {e})"));
                }
                match GpuContext::new() {
                    Err(e) => Ok(format!("{cpu} (auto: {e})")),
                    Ok(ctx) if ctx.is_software() => Ok(format!(
                        "{cpu} (auto: the only GPU adapter, {}, is a software rasteriser)",
                        ctx.adapter_name()
                    )),
                    Ok(ctx) => Ok(format!("gpu on {} (auto)", ctx.adapter_name())),
                }
            }
        }
    }
}
