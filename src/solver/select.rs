//! Backend selection: `--backend cpu|gpu|auto`.
//!
//! `auto` (the default) takes the GPU when an adapter usable for compute exists and the
//! model is one the GPU backend implements (lumped mass); otherwise it falls back to the
//! CPU and says why on one line. `gpu` never falls back: no adapter is exit code 4.

use super::backend::NetBackend;
use super::run::Prepared;
use crate::error::HoopError;
use crate::gpu::{GpuBackend, GpuError};
use crate::net::model::NetModel;

/// Net backends the CLI can select.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendChoice {
    /// GPU when an adapter exists and the model is supported, else CPU.
    Auto,
    /// The CPU reference integrator (f64 or f32 per the scenario).
    Cpu,
    /// The wgpu compute-shader integrator (f32, two-float positions, lumped mass).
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
        match choice {
            BackendChoice::Cpu => Ok(Selected {
                backend: self.cpu_backend_for(model)?,
                note: None,
            }),
            BackendChoice::Gpu => Ok(Selected {
                backend: Box::new(GpuBackend::new(model, self.dt)?),
                note: None,
            }),
            BackendChoice::Auto => match GpuBackend::new(model, self.dt) {
                Ok(g) => {
                    let note = format!("backend auto: GPU {}", g.adapter());
                    Ok(Selected {
                        backend: Box::new(g),
                        note: Some(note),
                    })
                }
                Err(
                    e @ (GpuError::NoAdapter(_) | GpuError::Unsupported(_) | GpuError::Device(_)),
                ) => {
                    let why = e.to_string();
                    Ok(Selected {
                        backend: self.cpu_backend_for(model)?,
                        note: Some(format!("backend auto: using the CPU ({why})")),
                    })
                }
                Err(e) => Err(e.into()),
            },
        }
    }
}
