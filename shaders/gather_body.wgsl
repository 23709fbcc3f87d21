// Nodal gather of one slot: sums the element forces of its incidence list (slot ->
// element * 4 + local, in a fixed order; no atomics), then gravity-first order as the
// CPU backend: acc = gravity; acc += element forces; acc += active point loads. The body
// shared by the gather kernel (shaders/gather.wgsl) and the persistent small-net kernel
// (shaders/persistent.wgsl). Uses the bindings params, slots, inc, out, grav, loads, v,
// f, work_acc. Twin: src/gpu/gather.rs.

fn gather_at(s: u32, local: u32, mode: u32) {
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
        if local >= ld.first && local < ld.end {
            acc.x += ld.force[0];
            acc.y += ld.force[1];
            acc.z += ld.force[2];
            power += ld.force[0] * vel.x + ld.force[1] * vel.y + ld.force[2] * vel.z;
        }
    }
    f[3u * s] = acc.x;
    f[3u * s + 1u] = acc.y;
    f[3u * s + 2u] = acc.z;
    if mode == MODE_STEP && info.load_end > info.load_begin {
        work_acc[s] = kahan_add(work_acc[s], power * params.dt, params.one);
    }
}
