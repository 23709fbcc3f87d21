// Jacobi-preconditioned Chebyshev iteration for the consistent mass, M_ff a = b - M_fp a_p,
// one invocation per slot; no dot products, so no global reductions inside the solve.
// STAGE 0 (init, after mx = M x0):  r = b - mx; z = D^-1 r; d = z / theta.
// STAGE 1 (iteration, after mx = M d): x += d; r -= mx; z = D^-1 r; d = c1 d + c2 z.
// STAGE 2 (energies): r = v + dt/2 (a - alpha v), the synchronised velocity (free slots).
// Fixed slots have D^-1 = 0 and d = 0, so x keeps the prescribed acceleration written by
// integrate (phase 1). The coefficients come from the host (spectrum bounds of D^-1 M).
// Prefixed by the generated prelude (src/gpu/layout.rs). Twin: src/gpu/chebyshev.rs.

override STAGE: u32 = 0u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> slots: array<SlotInfo>;
@group(0) @binding(2) var<storage, read> b: array<f32>;
@group(0) @binding(3) var<storage, read> mx: array<f32>;
@group(0) @binding(4) var<storage, read> v: array<f32>;
@group(0) @binding(5) var<storage, read_write> x: array<f32>;
@group(0) @binding(6) var<storage, read_write> r: array<f32>;
@group(0) @binding(7) var<storage, read_write> d: array<f32>;
@group(2) @binding(0) var<uniform> iter: IterRec;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let s = gid.x + gid.y * nwg.x * WG;
    if s >= params.n_slots {
        return;
    }
    let dinv = slots[s].inv_mass;
    for (var c = 0u; c < 3u; c++) {
        let i = 3u * s + c;
        if STAGE == 0u {
            let res = b[i] - mx[i];
            r[i] = res;
            d[i] = (res * dinv) * params.inv_theta;
        } else if STAGE == 1u {
            x[i] = x[i] + d[i];
            let res = r[i] - mx[i];
            r[i] = res;
            d[i] = iter.c1 * d[i] + iter.c2 * (res * dinv);
        } else {
            if dinv != 0.0 {
                r[i] = v[i] + params.half_dt * (x[i] - params.alpha * v[i]);
            } else {
                r[i] = v[i];
            }
        }
    }
}
