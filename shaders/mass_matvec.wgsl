// Consistent-mass matrix-vector product y = M x, one invocation per slot: a gather over
// the same incidence list as the forces (fixed order, no atomics). M_e = m T (x) I3 with
// m = rhoA L0 / 420 and T the Hermite integer pattern (paper Eq. 12), formed on the fly.
// Prefixed by the generated prelude (src/gpu/layout.rs). Twin: src/gpu/mass_matvec.rs.

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> slots: array<SlotInfo>;
@group(0) @binding(2) var<storage, read> inc: array<u32>;
@group(0) @binding(3) var<storage, read> elems: array<ElemParams>;
@group(0) @binding(4) var<storage, read> x: array<f32>;
@group(0) @binding(5) var<storage, read_write> y: array<f32>;

// Row `row` of the element mass matrix.
fn mass_row(row: u32, m: f32, l: f32) -> vec4<f32> {
    let lm = l * m;
    let llm = l * lm;
    switch row {
        case 0u: {
            return vec4<f32>(156.0 * m, 22.0 * lm, 54.0 * m, -13.0 * lm);
        }
        case 1u: {
            return vec4<f32>(22.0 * lm, 4.0 * llm, 13.0 * lm, -3.0 * llm);
        }
        case 2u: {
            return vec4<f32>(54.0 * m, 13.0 * lm, 156.0 * m, -22.0 * lm);
        }
        default: {
            return vec4<f32>(-13.0 * lm, -3.0 * llm, -22.0 * lm, 4.0 * llm);
        }
    }
}

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let s = gid.x + gid.y * nwg.x * WG;
    if s >= params.n_slots {
        return;
    }
    let info = slots[s];
    var acc = vec3<f32>(0.0);
    for (var k = info.inc_begin; k < info.inc_end; k++) {
        let e = inc[k];
        let p = elems[e >> 2u];
        let r = mass_row(e & 3u, p.mass_m, p.l0);
        for (var b = 0u; b < 4u; b++) {
            let t = p.slots[b];
            acc.x += r[b] * x[3u * t];
            acc.y += r[b] * x[3u * t + 1u];
            acc.z += r[b] * x[3u * t + 2u];
        }
    }
    y[3u * s] = acc.x;
    y[3u * s + 1u] = acc.y;
    y[3u * s + 2u] = acc.z;
}
