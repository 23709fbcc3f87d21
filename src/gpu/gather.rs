//! Nodal gather kernel (shaders/gather.wgsl): pipeline, dispatch and CPU twin.
//!
//! Slot forces are sums over a precomputed incidence list in a fixed order, so the result
//! does not depend on scheduling (WGSL has no float atomics, and determinism matters more
//! than the few percent an atomic scatter might save).

use super::buffers::StepUniform;
use super::context::{GpuContext, GpuError};
use super::element::kahan_add;
use super::kernel::{Kernel, Spec, bindings};
use super::layout::*;

bindings! {
    /// The buffers the kernel reads and writes (group 0, in binding order).
    pub struct GatherBuffers {
        /// Net parameters.
        params: Uniform<Params>,
        /// Slot data (incidence and load ranges).
        slots: Read<SlotInfo>,
        /// Incidence list.
        inc: Read<u32>,
        /// Element outputs.
        out: Read<ElemOut>,
        /// Gravity load per slot.
        grav: Read<f32>,
        /// Point loads.
        loads: Read<LoadInfo>,
        /// Slot rates (load power).
        v: Read<f32>,
        /// Slot forces (output).
        f: ReadWrite<f32>,
        /// Load work accumulators.
        work: ReadWrite<[f32; 2]>,
    }
}

/// The gather pipeline, a thread per slot.
pub type GatherKernel = Kernel<GatherBuffers<'static>>;

impl GatherKernel {
    /// Compiles the pipeline.
    pub fn new(ctx: &GpuContext, step: &StepUniform) -> Result<GatherKernel, GpuError> {
        Kernel::compile(
            ctx,
            Spec {
                name: "gather",
                groups: &[Some(&step.layout)],
                variants: None,
                per_workgroup: WG,
            },
        )
    }
}

/// CPU twin: the same sums in the same order.
#[allow(clippy::too_many_arguments)]
pub fn cpu_twin(
    params: &Params,
    slots: &[SlotInfo],
    inc: &[u32],
    out: &[ElemOut],
    grav: &[f32],
    loads: &[LoadInfo],
    v: &[f32],
    f: &mut [f32],
    work: &mut [[f32; 2]],
    step: &StepRec,
) {
    for (s, info) in slots.iter().enumerate().take(params.n_slots as usize) {
        let mut acc = [grav[3 * s], grav[3 * s + 1], grav[3 * s + 2]];
        for &e in &inc[info.inc_begin as usize..info.inc_end as usize] {
            let base = (e & 3) as usize * 3;
            let o = &out[(e >> 2) as usize];
            acc[0] += o.force[base];
            acc[1] += o.force[base + 1];
            acc[2] += o.force[base + 2];
        }
        let mut power = 0.0f32;
        for ld in &loads[info.load_begin as usize..info.load_end as usize] {
            if step.local >= ld.first && step.local < ld.end {
                acc[0] += ld.force[0];
                acc[1] += ld.force[1];
                acc[2] += ld.force[2];
                power += ld.force[0] * v[3 * s]
                    + ld.force[1] * v[3 * s + 1]
                    + ld.force[2] * v[3 * s + 2];
            }
        }
        f[3 * s..3 * s + 3].copy_from_slice(&acc);
        if step.mode == MODE_STEP && info.load_end > info.load_begin {
            work[s] = kahan_add(work[s], power * params.dt);
        }
    }
}
