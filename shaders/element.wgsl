// Element forces: one invocation per ANCF cable element; the arithmetic is
// element_at in shaders/element_body.wgsl (appended to this file by src/gpu/shaders.rs).
// Prefixed by the generated prelude (src/gpu/layout.rs). Twin: src/gpu/element.rs.
//
// KIND selects the compile-time switches exactly as the CPU work items do:
// 0 green + bending, 1 green, 2 engineering + bending, 3 engineering. Elements are
// kind-sorted on the host, so each pipeline runs one contiguous range.

override KIND: u32 = 0u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> elems: array<ElemParams>;
@group(0) @binding(2) var<storage, read> q_hi: array<f32>;
@group(0) @binding(3) var<storage, read> v: array<f32>;
@group(0) @binding(4) var<storage, read_write> out: array<ElemOut>;
@group(0) @binding(5) var<storage, read_write> diss_acc: array<vec2<f32>>;
@group(0) @binding(6) var<storage, read_write> bad: array<u32>;
@group(0) @binding(7) var<storage, read> q_lo: array<f32>;
@group(1) @binding(0) var<uniform> step: StepRec;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = params.kind_begin[KIND] + gid.x + gid.y * nwg.x * WG;
    if i >= params.kind_end[KIND] {
        return;
    }
    element_at(i, KIND, step.local, step.mode);
}
