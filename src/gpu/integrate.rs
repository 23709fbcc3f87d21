//! Integration kernel (shaders/integrate.wgsl) for the lumped mass: pipeline, dispatch and
//! CPU twin.
//!
//! Positions are two-floats (hi + lo): with dt ~ 1e-5 s and |q| ~ 15 m, the increment
//! dt v is near the f32 resolution of q, so plain f32 accumulation loses most of each
//! increment's low bits every substep; the compensated sum keeps them (about 2^-48
//! relative), and forces use the rounded hi part only.

use super::buffers::StepUniform;
use super::context::{GpuContext, GpuError};
use super::element::kahan_add;
use super::kernel::{Kernel, Spec, bindings};
use super::layout::*;

bindings! {
    /// The buffers the kernel reads and writes (group 0, in binding order).
    pub struct IntegrateBuffers {
        /// Net parameters.
        params: Uniform<Params>,
        /// Slot data (mass, pin, anchor).
        slots: Read<SlotInfo>,
        /// Pins.
        pins: Read<PinInfo>,
        /// Pin targets (a row per substep for moving pins).
        pin_table: Read<PinTarget>,
        /// Anchors.
        anchors: Read<AnchorInfo>,
        /// Anchor targets.
        anchor_tg: Read<AnchorTarget>,
        /// Slot forces from the gather (phase 1 adds the penalty and anchor forces).
        f: ReadWrite<f32>,
        /// Values, high part.
        q_hi: ReadWrite<f32>,
        /// Values, low part.
        q_lo: ReadWrite<f32>,
        /// Rates.
        v: ReadWrite<f32>,
        /// Accelerations (MODE_EVAL output).
        accel: ReadWrite<f32>,
        /// Mass and penalty damping dissipation accumulators.
        diss: ReadWrite<[f32; 2]>,
        /// Anchor force sums (3 sums + 3 carries per anchor).
        anchor_acc: ReadWrite<f32>,
        /// M v (consistent mass, for the mass-damping dissipation).
        mv: Read<f32>,
    }
}

/// Lumped mass: everything in one pass.
pub const PHASE_LUMPED: u32 = 0;
/// Consistent mass, before the solve: right-hand side and prescribed accelerations.
pub const PHASE_RHS: u32 = 1;
/// Consistent mass, after the solve: the update.
pub const PHASE_UPDATE: u32 = 2;

/// The integration pipelines (one per phase in use, the `PHASE` override), a thread per
/// slot.
pub type IntegrateKernel = Kernel<IntegrateBuffers<'static>>;

impl IntegrateKernel {
    /// Compiles the lumped pipeline, or the two consistent-mass phases.
    pub fn new(
        ctx: &GpuContext,
        step: &StepUniform,
        consistent: bool,
    ) -> Result<IntegrateKernel, GpuError> {
        let phases: &[u32] = if consistent {
            &[PHASE_RHS, PHASE_UPDATE]
        } else {
            &[PHASE_LUMPED]
        };
        Kernel::compile(
            ctx,
            Spec {
                name: "integrate",
                groups: &[Some(&step.layout)],
                variants: Some(("PHASE", phases)),
                per_workgroup: WG,
            },
        )
    }
}

/// (hi, lo) + d as a renormalised two-float (the shader's `two_float_add`; Rust never
/// rewrites float expressions, so the shader's `one` is not needed here).
pub fn two_float_add(hi: f32, lo: f32, d: f32) -> (f32, f32) {
    let (big, small) = if hi.abs() >= d.abs() {
        (hi, d)
    } else {
        (d, hi)
    };
    let s = big + small;
    let err = small - (s - big);
    let lo2 = lo + err;
    let h = s + lo2;
    (h, lo2 - (h - s))
}

/// The slot state the twin updates.
pub struct SlotState<'a> {
    /// Values, high part.
    pub q_hi: &'a mut [f32],
    /// Values, low part.
    pub q_lo: &'a mut [f32],
    /// Rates.
    pub v: &'a mut [f32],
    /// Accelerations (MODE_EVAL).
    pub accel: &'a mut [f32],
    /// Dissipation accumulators.
    pub diss: &'a mut [[f32; 2]],
    /// Anchor force sums.
    pub anchor_acc: &'a mut [f32],
}

/// The constraint data the twin reads.
pub struct Constraints<'a> {
    /// Pins.
    pub pins: &'a [PinInfo],
    /// Pin targets.
    pub pin_table: &'a [PinTarget],
    /// Anchors.
    pub anchors: &'a [AnchorInfo],
    /// Anchor targets.
    pub anchor_tg: &'a [AnchorTarget],
}

fn update(
    st: &mut SlotState<'_>,
    params: &Params,
    i: usize,
    qh: [f32; 3],
    ql: [f32; 3],
    vel: [f32; 3],
    a: [f32; 3],
) {
    for k in 0..3 {
        let vn = vel[k] + params.dt * (a[k] - params.alpha * vel[k]);
        let (h, l) = two_float_add(qh[k], ql[k], params.dt * vn);
        st.v[i + k] = vn;
        st.q_hi[i + k] = h;
        st.q_lo[i + k] = l;
    }
}

fn hold(st: &mut SlotState<'_>, i: usize, tg: &PinTarget) {
    for k in 0..3 {
        st.q_hi[i + k] = tg.x_hi[k];
        st.q_lo[i + k] = tg.x_lo[k];
        st.v[i + k] = tg.xd[k];
    }
}

/// CPU twin of one dispatch of `phase`.
#[allow(clippy::too_many_arguments)]
pub fn cpu_twin(
    params: &Params,
    slots: &[SlotInfo],
    c: &Constraints<'_>,
    f: &mut [f32],
    mv: &[f32],
    st: &mut SlotState<'_>,
    step: &StepRec,
    phase: u32,
) {
    for (s, info) in slots.iter().enumerate().take(params.n_slots as usize) {
        let i = 3 * s;
        let qh = [st.q_hi[i], st.q_hi[i + 1], st.q_hi[i + 2]];
        let ql = [st.q_lo[i], st.q_lo[i + 1], st.q_lo[i + 2]];
        let vel = [st.v[i], st.v[i + 1], st.v[i + 2]];
        let row = |p: u32| {
            if c.pins[p as usize].moving != 0 {
                step.local * params.n_pins + p
            } else {
                p
            }
        };
        let fixed: Option<PinTarget> = (info.pin != NONE
            && c.pins[info.pin as usize].mode == PIN_FIXED)
            .then(|| c.pin_table[row(info.pin) as usize]);
        if phase == PHASE_UPDATE {
            if step.mode != MODE_STEP {
                continue;
            }
            match &fixed {
                Some(tg) => hold(st, i, tg),
                None => {
                    let a = [st.accel[i], st.accel[i + 1], st.accel[i + 2]];
                    update(st, params, i, qh, ql, vel, a);
                }
            }
            continue;
        }
        let mut force = [f[i], f[i + 1], f[i + 2]];
        let mut pen_power = 0.0f32;
        if info.pin != NONE && fixed.is_none() {
            let pin = c.pins[info.pin as usize];
            let tg = c.pin_table[row(info.pin) as usize];
            for k in 0..3 {
                let rel_v = tg.xd[k] - vel[k];
                let fc = pin.stiffness * ((tg.x_hi[k] - qh[k]) + (tg.x_lo[k] - ql[k]))
                    + pin.damping * rel_v;
                force[k] += fc;
                pen_power += pin.damping * rel_v * rel_v;
            }
        }
        if info.anchor != NONE {
            let an = c.anchors[info.anchor as usize];
            let tg = c.anchor_tg[info.anchor as usize];
            let adt = params.anchor_dt0 + step.local as f32 * params.dt;
            let mut fa = [0.0f32; 3];
            for k in 0..3 {
                let rel_v = tg.pv[k] - vel[k];
                let d = (tg.p_hi[k] - qh[k]) + (tg.p_lo[k] - ql[k]) + tg.pv[k] * adt;
                fa[k] = an.stiffness * d + an.damping * rel_v;
                pen_power += an.damping * rel_v * rel_v;
            }
            for k in 0..3 {
                force[k] += fa[k];
            }
            if step.mode == MODE_STEP {
                let b = 6 * info.anchor as usize;
                for k in 0..3 {
                    let r = kahan_add([st.anchor_acc[b + k], st.anchor_acc[b + 3 + k]], fa[k]);
                    st.anchor_acc[b + k] = r[0];
                    st.anchor_acc[b + 3 + k] = r[1];
                }
            }
        }
        if phase == PHASE_RHS {
            f[i..i + 3].copy_from_slice(&force);
            if let Some(tg) = &fixed {
                st.accel[i..i + 3].copy_from_slice(&tg.xdd);
            }
            if step.mode == MODE_STEP {
                let mut damp_power = pen_power;
                if params.alpha != 0.0 {
                    damp_power +=
                        params.alpha * (vel[0] * mv[i] + vel[1] * mv[i + 1] + vel[2] * mv[i + 2]);
                }
                if damp_power != 0.0 {
                    st.diss[s] = kahan_add(st.diss[s], damp_power * params.dt);
                }
            }
            continue;
        }
        let a = force.map(|x| x * info.inv_mass);
        if step.mode != MODE_STEP {
            let w = if fixed.is_some() { [0.0; 3] } else { a };
            st.accel[i..i + 3].copy_from_slice(&w);
            continue;
        }
        let v2 = vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2];
        let damp_power = params.alpha * info.mass * v2 + pen_power;
        if damp_power != 0.0 {
            st.diss[s] = kahan_add(st.diss[s], damp_power * params.dt);
        }
        match &fixed {
            Some(tg) => hold(st, i, tg),
            None => update(st, params, i, qh, ql, vel, a),
        }
    }
}
