//! Element forces kernel (shaders/element.wgsl): pipelines, dispatch and CPU twin.
//!
//! One pipeline per element kind (the `KIND` override selects the strain measure and
//! bending at pipeline creation, the compile-time switches of the CPU kernel), each run
//! over its contiguous range of the kind-sorted elements. The CPU twin calls the very
//! kernel the CPU backend uses, `element_forces::<f32, GREEN, BENDING>`.

use super::buffers::StepUniform;
use super::context::{GpuContext, GpuError};
use super::kernel::{Kernel, Spec, bindings};
use super::layout::*;
use crate::net::element::{ElementParams, element_forces};

bindings! {
    /// The buffers the kernel reads and writes (group 0, in binding order).
    pub struct ElementBuffers {
        /// Net parameters (kind ranges, dt).
        params: Uniform<Params>,
        /// Element parameters.
        elems: Read<ElemParams>,
        /// Slot values (high part of the two-float), xyz flattened.
        q: Read<f32>,
        /// Slot rates.
        v: Read<f32>,
        /// Element outputs.
        out: ReadWrite<ElemOut>,
        /// Dissipated energy accumulators (Kahan pairs).
        diss: ReadWrite<[f32; 2]>,
        /// First failing local substep per element.
        bad: ReadWrite<u32>,
        /// Slot values' low parts (the two-float's), for the chord.
        q_lo: Read<f32>,
    }
}

/// Pipelines of the element kernel, one per kind present (the `KIND` override), a
/// thread per element.
pub type ElementKernel = Kernel<ElementBuffers<'static>>;

impl ElementKernel {
    /// Compiles the pipelines of the kinds present (`present[k]`).
    pub fn new(
        ctx: &GpuContext,
        step: &StepUniform,
        present: [bool; 4],
    ) -> Result<ElementKernel, GpuError> {
        let kinds: Vec<u32> = (0..4).filter(|&k| present[k as usize]).collect();
        Kernel::compile(
            ctx,
            Spec {
                name: "element",
                groups: &[Some(&step.layout)],
                variants: Some(("KIND", &kinds)),
                per_workgroup: WG,
            },
        )
    }

    /// Records the dispatches of every non-empty kind over its range of the kind-sorted
    /// elements (step record `rec` of `step`).
    pub fn dispatch_kinds(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        step: &StepUniform,
        rec: u32,
        kinds: &[(u32, u32); 4],
    ) {
        for (k, &(b, e)) in kinds.iter().enumerate() {
            if e > b {
                self.dispatch(pass, k as u32, group, Some((step, rec)), e - b);
            }
        }
    }
}

fn eval<const G: bool, const B: bool>(
    p: &ElemParams,
    (q, q_lo): (&[f32], &[f32]),
    v: &[f32],
) -> crate::net::element::ElementOutput<f32> {
    let get = |a: &[f32], s: u32| {
        let s = s as usize * 3;
        [a[s], a[s + 1], a[s + 2]]
    };
    let mut e = p.slots.map(|s| get(q, s));
    // The shader's chord, (hi0 - hi2) + (lo0 - lo2), as node 0 with node 2 at the origin:
    // the kernel reads positions only through e0 - e2, and x - 0 = x.
    let (lo0, lo2) = (get(q_lo, p.slots[0]), get(q_lo, p.slots[2]));
    e[0] = [0, 1, 2].map(|c| (e[0][c] - e[2][c]) + (lo0[c] - lo2[c]));
    e[2] = [0.0; 3];
    let ed = p.slots.map(|s| get(v, s));
    let ep = ElementParams {
        l0: p.l0,
        ea: p.ea,
        ei: p.ei,
        beta_axial: p.beta_axial,
        beta_bending: p.beta_bending,
        tension_only: p.tension_only,
        material_curvature: p.material_curvature,
    };
    element_forces::<f32, G, B>(&e, &ed, &ep)
}

/// CPU twin of one dispatch set: the same outputs, accumulators and failure flags (`q`:
/// the two-float slot values, high and low parts).
#[allow(clippy::too_many_arguments)]
pub fn cpu_twin(
    params: &Params,
    elems: &[ElemParams],
    q: (&[f32], &[f32]),
    v: &[f32],
    out: &mut [ElemOut],
    diss: &mut [[f32; 2]],
    bad: &mut [u32],
    step: &StepRec,
) {
    for k in 0..4 {
        for i in params.kind_begin.0[k] as usize..params.kind_end.0[k] as usize {
            let p = &elems[i];
            let r = match k {
                0 => eval::<true, true>(p, q, v),
                1 => eval::<true, false>(p, q, v),
                2 => eval::<false, true>(p, q, v),
                _ => eval::<false, false>(p, q, v),
            };
            let mut force = [0.0f32; 12];
            for a in 0..4 {
                for c in 0..3 {
                    force[a * 3 + c] = r.force[a][c];
                }
            }
            out[i] = ElemOut {
                force,
                tension: r.tension,
                energy: r.energy,
                dissipation: r.dissipation,
                _pad: 0.0,
            };
            if step.mode == MODE_STEP {
                diss[i] = kahan_add(diss[i], r.dissipation * params.dt);
                let broken = !r.energy.is_finite()
                    || !force[0].is_finite()
                    || !force[3].is_finite()
                    || !force[11].is_finite()
                    || r.energy > p.energy_limit;
                if broken && bad[i] == NONE {
                    bad[i] = step.local;
                }
            }
        }
    }
}

/// The prelude's `kahan_add` on the host: (sum, carry), value = sum - carry.
pub fn kahan_add(acc: [f32; 2], x: f32) -> [f32; 2] {
    let y = x - acc[1];
    let t = acc[0] + y;
    [t, (t - acc[0]) - y]
}
