//! Element reduction kernel (shaders/reduce_elements.wgsl): pipeline, dispatch and CPU
//! twin.
//!
//! One workgroup per segment (up to RWG elements of one group) reduces tensions, strain
//! energy, dissipation and the earliest failure through a fixed binary tree; the host adds
//! segments in f64. Only these segment results come back per macro step.

use super::buffers::{
    Access, GpuArray, StepUniform, bind_group, grid, layout, pipeline, shader_module,
};
use super::context::{GpuContext, GpuError};
use super::layout::*;

/// Bindings of group 0, in order.
pub const BINDINGS: [Access; 6] = [
    Access::Read,
    Access::Read,
    Access::Read,
    Access::ReadWrite,
    Access::ReadWrite,
    Access::ReadWrite,
];

/// The buffers the kernel reads and writes.
pub struct ReduceElementBuffers<'a> {
    /// Segments.
    pub segs: &'a GpuArray<ElemSeg>,
    /// Group-sorted element list.
    pub glist: &'a GpuArray<u32>,
    /// Element outputs.
    pub out: &'a GpuArray<ElemOut>,
    /// Dissipation accumulators (reset in MODE_CONSUME).
    pub diss: &'a GpuArray<[f32; 2]>,
    /// Failure flags (reset in MODE_CONSUME).
    pub bad: &'a GpuArray<u32>,
    /// Segment results.
    pub seg_out: &'a GpuArray<ElemSegOut>,
}

/// The reduction pipeline.
pub struct ReduceElementsKernel {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
}

impl ReduceElementsKernel {
    /// Compiles the pipeline.
    pub fn new(ctx: &GpuContext, step: &StepUniform) -> Result<ReduceElementsKernel, GpuError> {
        let module = shader_module(ctx, "reduce_elements")?;
        let layout = layout(ctx, "reduce_elements bindings", &BINDINGS);
        let pipeline = pipeline(
            ctx,
            &module,
            "reduce_elements",
            &[&layout, &step.layout],
            &[],
        )?;
        Ok(ReduceElementsKernel { layout, pipeline })
    }

    /// The bind group of a set of buffers.
    pub fn bind(&self, ctx: &GpuContext, b: &ReduceElementBuffers<'_>) -> wgpu::BindGroup {
        bind_group(
            ctx,
            "reduce_elements group",
            &self.layout,
            &[
                b.segs.binding(),
                b.glist.binding(),
                b.out.binding(),
                b.diss.binding(),
                b.bad.binding(),
                b.seg_out.binding(),
            ],
        )
    }

    /// Records one workgroup per segment (step record `rec` of `step`).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        step: &StepUniform,
        rec: u32,
        n_segs: u32,
        max_per_dim: u32,
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        step.set(pass, rec);
        let (x, y) = grid(n_segs, max_per_dim);
        pass.dispatch_workgroups(x, y, 1);
    }
}

/// The shader's fixed reduction tree over RWG lanes: at each stride, lane i combines
/// lane i + stride into itself.
pub fn tree<T: Copy>(lanes: &mut [T], combine: impl Fn(T, T) -> T) -> T {
    let mut stride = lanes.len() / 2;
    while stride > 0 {
        for i in 0..stride {
            lanes[i] = combine(lanes[i], lanes[i + stride]);
        }
        stride /= 2;
    }
    lanes[0]
}

/// CPU twin of one dispatch.
pub fn cpu_twin(
    segs: &[ElemSeg],
    glist: &[u32],
    out: &[ElemOut],
    diss: &mut [[f32; 2]],
    bad: &mut [u32],
    seg_out: &mut [ElemSegOut],
    step: &StepRec,
) {
    let n = RWG as usize;
    for (w, seg) in segs.iter().enumerate() {
        let mut lanes = vec![(0.0f32, f32::MIN, f32::MAX, 0.0f32, 0.0f32, NONE, NONE); n];
        for (li, lane) in lanes.iter_mut().enumerate() {
            let k = seg.begin as usize + li;
            if k < seg.end as usize {
                let e = glist[k] as usize;
                let o = &out[e];
                *lane = (
                    o.tension,
                    o.tension,
                    o.tension,
                    o.energy,
                    diss[e][0] - diss[e][1],
                    bad[e],
                    e as u32,
                );
                if step.mode == MODE_CONSUME {
                    diss[e] = [0.0; 2];
                    bad[e] = NONE;
                }
            }
        }
        let r = tree(&mut lanes, |a, b| {
            let (bs, bi) = if b.5 < a.5 || (b.5 == a.5 && b.6 < a.6) {
                (b.5, b.6)
            } else {
                (a.5, a.6)
            };
            (
                a.0 + b.0,
                a.1.max(b.1),
                a.2.min(b.2),
                a.3 + b.3,
                a.4 + b.4,
                bs,
                bi,
            )
        });
        seg_out[w] = ElemSegOut {
            t_sum: r.0,
            t_max: r.1,
            t_min: r.2,
            energy: r.3,
            dissipated: r.4,
            bad_step: r.5,
            bad_elem: r.6,
            _pad: 0,
        };
    }
}
