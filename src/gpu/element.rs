//! Element forces kernel (shaders/element.wgsl): pipelines, dispatch and CPU twin.
//!
//! One pipeline per element kind (the `KIND` override selects the strain measure and
//! bending at pipeline creation, the compile-time switches of the CPU kernel), each run
//! over its contiguous range of the kind-sorted elements. The CPU twin calls the very
//! kernel the CPU backend uses, `element_forces::<f32, GREEN, BENDING>`.

use super::buffers::{
    Access, GpuArray, StepUniform, bind_group, grid, layout, pipeline, shader_module,
};
use super::context::{GpuContext, GpuError};
use super::layout::*;
use crate::net::element::{ElementParams, element_forces};

/// Bindings of group 0, in order.
pub const BINDINGS: [Access; 7] = [
    Access::Uniform,
    Access::Read,
    Access::Read,
    Access::Read,
    Access::ReadWrite,
    Access::ReadWrite,
    Access::ReadWrite,
];

/// The buffers the kernel reads and writes.
pub struct ElementBuffers<'a> {
    /// Net parameters (kind ranges, dt).
    pub params: &'a GpuArray<Params>,
    /// Element parameters.
    pub elems: &'a GpuArray<ElemParams>,
    /// Slot values (high part of the two-float), xyz flattened.
    pub q: &'a GpuArray<f32>,
    /// Slot rates.
    pub v: &'a GpuArray<f32>,
    /// Element outputs.
    pub out: &'a GpuArray<ElemOut>,
    /// Dissipated energy accumulators (Kahan pairs).
    pub diss: &'a GpuArray<[f32; 2]>,
    /// First failing local substep per element.
    pub bad: &'a GpuArray<u32>,
}

/// Pipelines of the element kernel.
pub struct ElementKernel {
    layout: wgpu::BindGroupLayout,
    pipelines: [Option<wgpu::ComputePipeline>; 4],
}

impl ElementKernel {
    /// Compiles the pipelines of the kinds present (`present[k]`).
    pub fn new(
        ctx: &GpuContext,
        step: &StepUniform,
        present: [bool; 4],
    ) -> Result<ElementKernel, GpuError> {
        let module = shader_module(ctx, "element")?;
        let layout = layout(ctx, "element bindings", &BINDINGS);
        let mut pipelines = [None, None, None, None];
        for k in 0..4 {
            if present[k] {
                pipelines[k] = Some(pipeline(
                    ctx,
                    &module,
                    &format!("element kind {k}"),
                    &[&layout, &step.layout],
                    &[("KIND", k as f64)],
                )?);
            }
        }
        Ok(ElementKernel { layout, pipelines })
    }

    /// The bind group of a set of buffers (built once per backend).
    pub fn bind(&self, ctx: &GpuContext, b: &ElementBuffers<'_>) -> wgpu::BindGroup {
        bind_group(
            ctx,
            "element group",
            &self.layout,
            &[
                b.params.binding(),
                b.elems.binding(),
                b.q.binding(),
                b.v.binding(),
                b.out.binding(),
                b.diss.binding(),
                b.bad.binding(),
            ],
        )
    }

    /// Records the dispatches of every non-empty kind (step record `rec` of `step`).
    pub fn dispatch(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        group: &wgpu::BindGroup,
        step: &StepUniform,
        rec: u32,
        kinds: &[(u32, u32); 4],
        max_per_dim: u32,
    ) {
        for (k, &(b, e)) in kinds.iter().enumerate() {
            if e > b {
                let p = self.pipelines[k]
                    .as_ref()
                    .expect("pipeline compiled for every kind present");
                pass.set_pipeline(p);
                pass.set_bind_group(0, group, &[]);
                step.set(pass, rec);
                let (x, y) = grid((e - b).div_ceil(WG), max_per_dim);
                pass.dispatch_workgroups(x, y, 1);
            }
        }
    }
}

fn eval<const G: bool, const B: bool>(
    p: &ElemParams,
    q: &[f32],
    v: &[f32],
) -> crate::net::element::ElementOutput<f32> {
    let get = |a: &[f32], s: u32| {
        let s = s as usize * 3;
        [a[s], a[s + 1], a[s + 2]]
    };
    let e = p.slots.map(|s| get(q, s));
    let ed = p.slots.map(|s| get(v, s));
    let ep = ElementParams {
        l0: p.l0,
        ea: p.ea,
        ei: p.ei,
        beta_axial: p.beta_axial,
        beta_bending: p.beta_bending,
        tension_only: p.tension_only,
    };
    element_forces::<f32, G, B>(&e, &ed, &ep)
}

/// CPU twin of one dispatch set: the same outputs, accumulators and failure flags.
#[allow(clippy::too_many_arguments)]
pub fn cpu_twin(
    params: &Params,
    elems: &[ElemParams],
    q: &[f32],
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
