// Per-block reduction over RWG consecutive slots, fixed-order tree, no atomics.
// MODE_CONSUME: dissipated energy (mass and penalty damping) and load work accumulated
// since the last consume, then reset. MODE_EVAL: kinetic energy with the synchronised
// velocity v + dt/2 (a - alpha v) (a from integrate in MODE_EVAL; consistent mass:
// 1/2 vs . (M vs) with M vs from mass_matvec), gravity potential -f_g . q, and the
// penalty energy of pins and anchors at the current time.
// Prefixed by the generated prelude (src/gpu/layout.rs). Twin: src/gpu/reduce_slots.rs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> slots: array<SlotInfo>;
@group(0) @binding(2) var<storage, read> pins: array<PinInfo>;
@group(0) @binding(3) var<storage, read> pin_table: array<PinTarget>;
@group(0) @binding(4) var<storage, read> anchors: array<AnchorInfo>;
@group(0) @binding(5) var<storage, read> anchor_tg: array<AnchorTarget>;
@group(0) @binding(6) var<storage, read> q_hi: array<f32>;
@group(0) @binding(7) var<storage, read> q_lo: array<f32>;
@group(0) @binding(8) var<storage, read> v: array<f32>;
@group(0) @binding(9) var<storage, read> accel: array<f32>;
@group(0) @binding(10) var<storage, read> grav: array<f32>;
@group(0) @binding(11) var<storage, read_write> slot_diss: array<vec2<f32>>;
@group(0) @binding(12) var<storage, read_write> work_acc: array<vec2<f32>>;
@group(0) @binding(13) var<storage, read_write> seg_out: array<SlotSegOut>;
@group(0) @binding(14) var<storage, read> mvs: array<f32>;
@group(1) @binding(0) var<uniform> step: StepRec;

var<workgroup> w_diss: array<f32, RWG>;
var<workgroup> w_work: array<f32, RWG>;
var<workgroup> w_ke: array<f32, RWG>;
var<workgroup> w_grav: array<f32, RWG>;
var<workgroup> w_pen: array<f32, RWG>;

fn sq(x: vec3<f32>) -> f32 {
    return x.x * x.x + x.y * x.y + x.z * x.z;
}

@compute @workgroup_size(RWG)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_index) li: u32) {
    let w = wid.x + wid.y * nwg.x;
    let s = w * RWG + li;
    var di = 0.0;
    var wk = 0.0;
    var ke = 0.0;
    var gp = 0.0;
    var pe = 0.0;
    if s < params.n_slots {
        let info = slots[s];
        if step.mode == MODE_CONSUME {
            let d = slot_diss[s];
            let l = work_acc[s];
            di = d.x - d.y;
            wk = l.x - l.y;
            slot_diss[s] = vec2<f32>(0.0);
            work_acc[s] = vec2<f32>(0.0);
        } else {
            let qh = vec3<f32>(q_hi[3u * s], q_hi[3u * s + 1u], q_hi[3u * s + 2u]);
            let ql = vec3<f32>(q_lo[3u * s], q_lo[3u * s + 1u], q_lo[3u * s + 2u]);
            let vel = vec3<f32>(v[3u * s], v[3u * s + 1u], v[3u * s + 2u]);
            let a = vec3<f32>(accel[3u * s], accel[3u * s + 1u], accel[3u * s + 2u]);
            var vs = vel;
            var fixed = false;
            if info.pin != NONE {
                let pin = pins[info.pin];
                if pin.mode == PIN_FIXED {
                    fixed = true;
                } else {
                    // Penalty pins read row 0: the host writes the current time there.
                    let tg = pin_table[info.pin];
                    let d = vec3<f32>(tg.x_hi[0], tg.x_hi[1], tg.x_hi[2]) - qh
                        + (vec3<f32>(tg.x_lo[0], tg.x_lo[1], tg.x_lo[2]) - ql);
                    pe += 0.5 * pin.stiffness * sq(d);
                }
            }
            if !fixed {
                vs = vel + params.half_dt * (a - params.alpha * vel);
            }
            if params.consistent != 0u {
                // mvs = M vs, formed by mass_matvec from chebyshev's STAGE 2 output.
                let m = vec3<f32>(mvs[3u * s], mvs[3u * s + 1u], mvs[3u * s + 2u]);
                ke = 0.5 * (vs.x * m.x + vs.y * m.y + vs.z * m.z);
            } else {
                ke = 0.5 * info.mass * sq(vs);
            }
            let q = qh + ql;
            gp = -(grav[3u * s] * q.x + grav[3u * s + 1u] * q.y + grav[3u * s + 2u] * q.z);
            if info.anchor != NONE {
                let an = anchors[info.anchor];
                let tg = anchor_tg[info.anchor];
                let pv = vec3<f32>(tg.pv[0], tg.pv[1], tg.pv[2]);
                let d = vec3<f32>(tg.p_hi[0], tg.p_hi[1], tg.p_hi[2]) - qh
                    + (vec3<f32>(tg.p_lo[0], tg.p_lo[1], tg.p_lo[2]) - ql) + pv * params.anchor_dt0;
                pe += 0.5 * an.stiffness * sq(d);
            }
        }
    }
    w_diss[li] = di;
    w_work[li] = wk;
    w_ke[li] = ke;
    w_grav[li] = gp;
    w_pen[li] = pe;
    for (var stride = RWG / 2u; stride > 0u; stride = stride / 2u) {
        workgroupBarrier();
        if li < stride {
            let j = li + stride;
            w_diss[li] = w_diss[li] + w_diss[j];
            w_work[li] = w_work[li] + w_work[j];
            w_ke[li] = w_ke[li] + w_ke[j];
            w_grav[li] = w_grav[li] + w_grav[j];
            w_pen[li] = w_pen[li] + w_pen[j];
        }
    }
    if li == 0u && w < arrayLength(&seg_out) {
        var r: SlotSegOut;
        r.dissipated = w_diss[0];
        r.work = w_work[0];
        r.kinetic = w_ke[0];
        r.gravity = w_grav[0];
        r.penalty = w_pen[0];
        seg_out[w] = r;
    }
}
