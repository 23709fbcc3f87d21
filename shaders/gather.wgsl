// Nodal gather: one invocation per slot sums the element forces of its incidence list
// (slot -> element * 4 + local, in a fixed order; no atomics), then gravity-first order
// as the CPU backend: acc = gravity; acc += element forces; acc += active point loads.
// Prefixed by the generated prelude (src/gpu/layout.rs). Twin: src/gpu/gather.rs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> slots: array<SlotInfo>;
@group(0) @binding(2) var<storage, read> inc: array<u32>;
@group(0) @binding(3) var<storage, read> out: array<ElemOut>;
@group(0) @binding(4) var<storage, read> grav: array<f32>;
@group(0) @binding(5) var<storage, read> loads: array<LoadInfo>;
@group(0) @binding(6) var<storage, read> v: array<f32>;
@group(0) @binding(7) var<storage, read_write> f: array<f32>;
@group(0) @binding(8) var<storage, read_write> work_acc: array<vec2<f32>>;
@group(1) @binding(0) var<uniform> step: StepRec;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let s = gid.x + gid.y * nwg.x * WG;
    if s >= params.n_slots {
        return;
    }
    let info = slots[s];
    var acc = vec3<f32>(grav[3u * s], grav[3u * s + 1u], grav[3u * s + 2u]);
    for (var k = info.inc_begin; k < info.inc_end; k++) {
        let e = inc[k];
        let base = (e & 3u) * 3u;
        let el = e >> 2u;
        acc.x += out[el].force[base];
        acc.y += out[el].force[base + 1u];
        acc.z += out[el].force[base + 2u];
    }
    let vel = vec3<f32>(v[3u * s], v[3u * s + 1u], v[3u * s + 2u]);
    var power = 0.0;
    for (var l = info.load_begin; l < info.load_end; l++) {
        let ld = loads[l];
        if step.local >= ld.first && step.local < ld.end {
            acc.x += ld.force[0];
            acc.y += ld.force[1];
            acc.z += ld.force[2];
            power += ld.force[0] * vel.x + ld.force[1] * vel.y + ld.force[2] * vel.z;
        }
    }
    f[3u * s] = acc.x;
    f[3u * s + 1u] = acc.y;
    f[3u * s + 2u] = acc.z;
    if step.mode == MODE_STEP && info.load_end > info.load_begin {
        work_acc[s] = kahan_add(work_acc[s], power * params.dt, params.one);
    }
}
