//! Slot reduction kernel (shaders/reduce_slots.wgsl): pipeline, dispatch and CPU twin.
//!
//! Blocks of RWG consecutive slots through a fixed binary tree: in MODE_CONSUME the
//! damping dissipation and load work accumulated over the macro step (then reset), in
//! MODE_EVAL the kinetic (synchronised velocity), gravity and penalty energies.

use super::buffers::StepUniform;
use super::context::{GpuContext, GpuError};
use super::integrate::Constraints;
use super::kernel::{Kernel, Spec, bindings};
use super::layout::*;
use super::reduce_elements::tree;

bindings! {
    /// The buffers the kernel reads and writes (group 0, in binding order).
    pub struct ReduceSlotBuffers {
        /// Net parameters.
        params: Uniform<Params>,
        /// Slot data.
        slots: Read<SlotInfo>,
        /// Pins.
        pins: Read<PinInfo>,
        /// Pin targets (row 0 = current time in MODE_EVAL).
        pin_table: Read<PinTarget>,
        /// Anchors.
        anchors: Read<AnchorInfo>,
        /// Anchor targets.
        anchor_tg: Read<AnchorTarget>,
        /// Values, high part.
        q_hi: Read<f32>,
        /// Values, low part.
        q_lo: Read<f32>,
        /// Rates.
        v: Read<f32>,
        /// Accelerations from integrate in MODE_EVAL.
        accel: Read<f32>,
        /// Gravity load.
        grav: Read<f32>,
        /// Dissipation accumulators.
        diss: ReadWrite<[f32; 2]>,
        /// Load work accumulators.
        work: ReadWrite<[f32; 2]>,
        /// Block results.
        seg_out: ReadWrite<SlotSegOut>,
        /// M vs, the consistent mass times the synchronised velocity (MODE_EVAL).
        mvs: Read<f32>,
    }
}

/// The reduction pipeline, a workgroup per block of RWG slots.
pub type ReduceSlotsKernel = Kernel<ReduceSlotBuffers<'static>>;

impl ReduceSlotsKernel {
    /// Compiles the pipeline.
    pub fn new(ctx: &GpuContext, step: &StepUniform) -> Result<ReduceSlotsKernel, GpuError> {
        Kernel::compile(
            ctx,
            Spec {
                name: "reduce_slots",
                groups: &[Some(&step.layout)],
                variants: None,
                per_workgroup: RWG,
            },
        )
    }
}

/// Number of slot blocks.
pub fn blocks(n_slots: usize) -> usize {
    n_slots.div_ceil(RWG as usize)
}

fn sq(x: [f32; 3]) -> f32 {
    x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
}

/// Read-only slot state for the twin.
pub struct SlotView<'a> {
    /// Values, high part.
    pub q_hi: &'a [f32],
    /// Values, low part.
    pub q_lo: &'a [f32],
    /// Rates.
    pub v: &'a [f32],
    /// Accelerations.
    pub accel: &'a [f32],
    /// Gravity load.
    pub grav: &'a [f32],
    /// M vs (consistent mass).
    pub mvs: &'a [f32],
}

/// CPU twin of one dispatch.
#[allow(clippy::too_many_arguments)]
pub fn cpu_twin(
    params: &Params,
    slots: &[SlotInfo],
    c: &Constraints<'_>,
    sv: &SlotView<'_>,
    diss: &mut [[f32; 2]],
    work: &mut [[f32; 2]],
    seg_out: &mut [SlotSegOut],
    step: &StepRec,
) {
    let n = params.n_slots as usize;
    let r = RWG as usize;
    let v3 = |a: &[f32], s: usize| [a[3 * s], a[3 * s + 1], a[3 * s + 2]];
    for (w, out) in seg_out.iter_mut().enumerate().take(blocks(n)) {
        let mut lanes = vec![[0.0f32; 5]; r];
        for (li, lane) in lanes.iter_mut().enumerate() {
            let s = w * r + li;
            if s >= n {
                continue;
            }
            let info = slots[s];
            if step.mode == MODE_CONSUME {
                lane[0] = diss[s][0] - diss[s][1];
                lane[1] = work[s][0] - work[s][1];
                diss[s] = [0.0; 2];
                work[s] = [0.0; 2];
                continue;
            }
            let (qh, ql, vel, a) = (v3(sv.q_hi, s), v3(sv.q_lo, s), v3(sv.v, s), v3(sv.accel, s));
            let mut vs = vel;
            let mut fixed = false;
            let mut pe = 0.0f32;
            if info.pin != NONE {
                let pin = c.pins[info.pin as usize];
                if pin.mode == PIN_FIXED {
                    fixed = true;
                } else {
                    let tg = c.pin_table[info.pin as usize];
                    let d = [0, 1, 2].map(|k| (tg.x_hi[k] - qh[k]) + (tg.x_lo[k] - ql[k]));
                    pe += 0.5 * pin.stiffness * sq(d);
                }
            }
            if !fixed {
                vs = [0, 1, 2].map(|k| vel[k] + params.half_dt * (a[k] - params.alpha * vel[k]));
            }
            let q = [0, 1, 2].map(|k| qh[k] + ql[k]);
            let g = v3(sv.grav, s);
            lane[2] = if params.consistent != 0 {
                let m = v3(sv.mvs, s);
                0.5 * (vs[0] * m[0] + vs[1] * m[1] + vs[2] * m[2])
            } else {
                0.5 * info.mass * sq(vs)
            };
            lane[3] = -(g[0] * q[0] + g[1] * q[1] + g[2] * q[2]);
            if info.anchor != NONE {
                let an = c.anchors[info.anchor as usize];
                let tg = c.anchor_tg[info.anchor as usize];
                let d = [0, 1, 2].map(|k| {
                    (tg.p_hi[k] - qh[k]) + (tg.p_lo[k] - ql[k]) + tg.pv[k] * params.anchor_dt0
                });
                pe += 0.5 * an.stiffness * sq(d);
            }
            lane[4] = pe;
        }
        let t = tree(&mut lanes, |a, b| [0, 1, 2, 3, 4].map(|k| a[k] + b[k]));
        *out = SlotSegOut {
            dissipated: t[0],
            work: t[1],
            kinetic: t[2],
            gravity: t[3],
            penalty: t[4],
            ..Default::default()
        };
    }
}
