//! Consistent-mass matrix-vector product (shaders/mass_matvec.wgsl): pipeline, dispatch
//! and CPU twin.
//!
//! y = M x as a gather over the force incidence list: each slot sums, over its incident
//! (element, local row), that row of the element's mass matrix times the element's four
//! slot values. It is the only global operation of a Chebyshev iteration.

use super::context::{GpuContext, GpuError};
use super::kernel::{Kernel, Spec, bindings};
use super::layout::*;

bindings! {
    /// The buffers one product reads and writes (group 0, in binding order).
    pub struct MatvecBuffers {
        /// Net parameters.
        params: Uniform<Params>,
        /// Slot data (incidence ranges).
        slots: Read<SlotInfo>,
        /// Incidence list.
        inc: Read<u32>,
        /// Element parameters (slots, L0, mass factor).
        elems: Read<ElemParams>,
        /// Input vector.
        x: Read<f32>,
        /// Output vector.
        y: ReadWrite<f32>,
    }
}

/// The matvec pipeline, a thread per slot (group 0 only: it needs neither the step nor
/// the iteration).
pub type MatvecKernel = Kernel<MatvecBuffers<'static>>;

impl MatvecKernel {
    /// Compiles the pipeline.
    pub fn new(ctx: &GpuContext) -> Result<MatvecKernel, GpuError> {
        Kernel::compile(
            ctx,
            Spec {
                name: "mass_matvec",
                groups: &[],
                variants: None,
                per_workgroup: WG,
            },
        )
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
