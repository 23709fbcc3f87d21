//! Consistent-mass matrix-vector product (shaders/mass_matvec.wgsl): pipeline, dispatch
//! and CPU twin.
//!
//! y = M x as a gather over the force incidence list: each slot sums, over its incident
//! (element, local row), that row of the element's mass matrix times the element's four
//! slot values. It is the only global operation of a Chebyshev iteration.

use super::buffers::{Access, GpuArray, bind_group, grid, layout, pipeline, shader_module};
use super::context::{GpuContext, GpuError};
use super::layout::*;

/// Bindings of group 0, in order.
pub const BINDINGS: [Access; 6] = [
    Access::Uniform,
    Access::Read,
    Access::Read,
    Access::Read,
    Access::Read,
    Access::ReadWrite,
];

/// The buffers one product reads and writes.
pub struct MatvecBuffers<'a> {
    /// Net parameters.
    pub params: &'a GpuArray<Params>,
    /// Slot data (incidence ranges).
    pub slots: &'a GpuArray<SlotInfo>,
    /// Incidence list.
    pub inc: &'a GpuArray<u32>,
    /// Element parameters (slots, L0, mass factor).
    pub elems: &'a GpuArray<ElemParams>,
    /// Input vector.
    pub x: &'a GpuArray<f32>,
    /// Output vector.
    pub y: &'a GpuArray<f32>,
}

/// The matvec pipeline.
pub struct MatvecKernel {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl MatvecKernel {
    /// Compiles the pipeline.
    pub fn new(ctx: &GpuContext) -> Result<MatvecKernel, GpuError> {
        let module = shader_module(ctx, "mass_matvec")?;
        let layout = layout(ctx, "mass_matvec bindings", &BINDINGS);
        let pipeline = pipeline(ctx, &module, "mass_matvec", &[&layout], &[])?;
        Ok(MatvecKernel { layout, pipeline })
    }

    /// The bind group of one (x, y) pair.
    pub fn bind(&self, ctx: &GpuContext, b: &MatvecBuffers<'_>) -> wgpu::BindGroup {
        bind_group(
            ctx,
            "mass_matvec group",
            &self.layout,
            &[
                b.params.binding(),
                b.slots.binding(),
                b.inc.binding(),
                b.elems.binding(),
                b.x.binding(),
                b.y.binding(),
            ],
        )
    }

    /// Records y = M x over `n_slots` slots.
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        n_slots: u32,
        max_per_dim: u32,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        let (x, y) = grid(n_slots.div_ceil(WG), max_per_dim);
        pass.dispatch_workgroups(x, y, 1);
    }
}

/// Row `row` of an element mass matrix with factor m = rhoA L0 / 420 and length l (the
/// shader's `mass_row`, same operations).
pub fn mass_row(row: u32, m: f32, l: f32) -> [f32; 4] {
    let lm = l * m;
    let llm = l * lm;
    match row {
        0 => [156.0 * m, 22.0 * lm, 54.0 * m, -13.0 * lm],
        1 => [22.0 * lm, 4.0 * llm, 13.0 * lm, -3.0 * llm],
        2 => [54.0 * m, 13.0 * lm, 156.0 * m, -22.0 * lm],
        _ => [-13.0 * lm, -3.0 * llm, -22.0 * lm, 4.0 * llm],
    }
}

/// CPU twin: the same sums in the same order.
pub fn cpu_twin(
    params: &Params,
    slots: &[SlotInfo],
    inc: &[u32],
    elems: &[ElemParams],
    x: &[f32],
    y: &mut [f32],
) {
    for (s, info) in slots.iter().enumerate().take(params.n_slots as usize) {
        let mut acc = [0.0f32; 3];
        for &e in &inc[info.inc_begin as usize..info.inc_end as usize] {
            let p = &elems[(e >> 2) as usize];
            let r = mass_row(e & 3, p.mass_m, p.l0);
            for b in 0..4 {
                let t = p.slots[b] as usize;
                for c in 0..3 {
                    acc[c] += r[b] * x[3 * t + c];
                }
            }
        }
        y[3 * s..3 * s + 3].copy_from_slice(&acc);
    }
}
