//! Nodal gather kernel (shaders/gather.wgsl): pipeline, dispatch and CPU twin.
//!
//! Slot forces are sums over a precomputed incidence list in a fixed order, so the result
//! does not depend on scheduling (WGSL has no float atomics, and determinism matters more
//! than the few percent an atomic scatter might save).

use super::buffers::{
    Access, GpuArray, StepUniform, bind_group, grid, layout, pipeline, shader_module,
};
use super::context::{GpuContext, GpuError};
use super::element::kahan_add;
use super::layout::*;

/// Bindings of group 0, in order.
pub const BINDINGS: [Access; 9] = [
    Access::Uniform,
    Access::Read,
    Access::Read,
    Access::Read,
    Access::Read,
    Access::Read,
    Access::Read,
    Access::ReadWrite,
    Access::ReadWrite,
];

/// The buffers the kernel reads and writes.
pub struct GatherBuffers<'a> {
    /// Net parameters.
    pub params: &'a GpuArray<Params>,
    /// Slot data (incidence and load ranges).
    pub slots: &'a GpuArray<SlotInfo>,
    /// Incidence list.
    pub inc: &'a GpuArray<u32>,
    /// Element outputs.
    pub out: &'a GpuArray<ElemOut>,
    /// Gravity load per slot.
    pub grav: &'a GpuArray<f32>,
    /// Point loads.
    pub loads: &'a GpuArray<LoadInfo>,
    /// Slot rates (load power).
    pub v: &'a GpuArray<f32>,
    /// Slot forces (output).
    pub f: &'a GpuArray<f32>,
    /// Load work accumulators.
    pub work: &'a GpuArray<[f32; 2]>,
}

/// The gather pipeline.
pub struct GatherKernel {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl GatherKernel {
    /// Compiles the pipeline.
    pub fn new(ctx: &GpuContext, step: &StepUniform) -> Result<GatherKernel, GpuError> {
        let module = shader_module(ctx, "gather")?;
        let layout = layout(ctx, "gather bindings", &BINDINGS);
        let pipeline = pipeline(ctx, &module, "gather", &[&layout, &step.layout], &[])?;
        Ok(GatherKernel { layout, pipeline })
    }

    /// The bind group of a set of buffers.
    pub fn bind(&self, ctx: &GpuContext, b: &GatherBuffers<'_>) -> wgpu::BindGroup {
        bind_group(
            ctx,
            "gather group",
            &self.layout,
            &[
                b.params.binding(),
                b.slots.binding(),
                b.inc.binding(),
                b.out.binding(),
                b.grav.binding(),
                b.loads.binding(),
                b.v.binding(),
                b.f.binding(),
                b.work.binding(),
            ],
        )
    }

    /// Records the dispatch over `n_slots` slots (step record `rec` of `step`).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        step: &StepUniform,
        rec: u32,
        n_slots: u32,
        max_per_dim: u32,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        step.set(pass, rec);
        let (x, y) = grid(n_slots.div_ceil(WG), max_per_dim);
        pass.dispatch_workgroups(x, y, 1);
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
