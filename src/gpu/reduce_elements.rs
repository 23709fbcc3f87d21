//! Element reduction kernel (shaders/reduce_elements.wgsl): pipeline, dispatch and CPU
//! twin.
//!
//! One workgroup per segment (up to RWG elements of one group) reduces tensions, strain
//! energy, dissipation and the earliest failure through a fixed binary tree; the host adds
//! segments in f64. Only these segment results come back per macro step.

use super::buffers::StepUniform;
use super::context::{GpuContext, GpuError};
use super::kernel::{Kernel, Spec, bindings};
use super::layout::*;

bindings! {
    /// The buffers the kernel reads and writes (group 0, in binding order).
    pub struct ReduceElementBuffers {
        /// Segments.
        segs: Read<ElemSeg>,
        /// Group-sorted element list.
        glist: Read<u32>,
        /// Element outputs.
        out: Read<ElemOut>,
        /// Dissipation accumulators (reset in MODE_CONSUME).
        diss: ReadWrite<[f32; 2]>,
        /// Failure flags (reset in MODE_CONSUME).
        bad: ReadWrite<u32>,
        /// Segment results.
        seg_out: ReadWrite<ElemSegOut>,
    }
}

/// The reduction pipeline, a workgroup per segment.
pub type ReduceElementsKernel = Kernel<ReduceElementBuffers<'static>>;

impl ReduceElementsKernel {
    /// Compiles the pipeline.
    pub fn new(ctx: &GpuContext, step: &StepUniform) -> Result<ReduceElementsKernel, GpuError> {
        Kernel::compile(
            ctx,
            Spec {
                name: "reduce_elements",
                groups: &[Some(&step.layout)],
                variants: None,
                per_workgroup: 1,
            },
        )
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
