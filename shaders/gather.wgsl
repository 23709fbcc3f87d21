// Nodal gather: one invocation per slot; the arithmetic is gather_at in
// shaders/gather_body.wgsl (appended to this file by src/gpu/shaders.rs).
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
    gather_at(s, step.local, step.mode);
}
