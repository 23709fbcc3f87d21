// Integration update: one invocation per slot; the arithmetic (lumped symplectic Euler
// with two-float positions, pins, anchors; the consistent mass's two phases) is
// integrate_at in shaders/integrate_body.wgsl (appended by src/gpu/shaders.rs).
// Prefixed by the generated prelude (src/gpu/layout.rs). Twin: src/gpu/integrate.rs.

override PHASE: u32 = 0u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> slots: array<SlotInfo>;
@group(0) @binding(2) var<storage, read> pins: array<PinInfo>;
@group(0) @binding(3) var<storage, read> pin_table: array<PinTarget>;
@group(0) @binding(4) var<storage, read> anchors: array<AnchorInfo>;
@group(0) @binding(5) var<storage, read> anchor_tg: array<AnchorTarget>;
@group(0) @binding(6) var<storage, read_write> f: array<f32>;
@group(0) @binding(7) var<storage, read_write> q_hi: array<f32>;
@group(0) @binding(8) var<storage, read_write> q_lo: array<f32>;
@group(0) @binding(9) var<storage, read_write> v: array<f32>;
@group(0) @binding(10) var<storage, read_write> accel: array<f32>;
@group(0) @binding(11) var<storage, read_write> slot_diss: array<vec2<f32>>;
@group(0) @binding(12) var<storage, read_write> anchor_acc: array<f32>;
@group(0) @binding(13) var<storage, read> mv: array<f32>;
@group(1) @binding(0) var<uniform> step: StepRec;

@compute @workgroup_size(WG)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let s = gid.x + gid.y * nwg.x * WG;
    if s >= params.n_slots {
        return;
    }
    integrate_at(s, PHASE, step.local, step.mode);
}
