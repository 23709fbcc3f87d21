// Persistent small-net kernel: ONE workgroup runs up to PCHUNK whole lumped-mass substeps
// of a net in one dispatch (local substeps step.local .. min(step.local + PCHUNK,
// params.substeps); a submission of K substeps records ceil(K / PCHUNK) of them). Each
// substep is the three kernels of the multi-dispatch path, one after the other, as loops
// of the workgroup's invocations over the elements and the slots, separated by storage
// barriers (the invocations of one workgroup see each other's storage writes after
// `storageBarrier`, which the dispatch boundaries give the multi-dispatch path):
//   element_at (every kind's range) | gather_at (every slot) | integrate_at (phase 0)
// The arithmetic is the shared bodies' (shaders/element_body.wgsl, gather_body.wgsl,
// integrate_body.wgsl, appended by src/gpu/shaders.rs), called with the same substep
// index and mode as the step records of the multi-dispatch path give them, so the two
// paths produce the same bits. The reductions still follow as their own dispatches.
// Prefixed by the generated prelude (src/gpu/layout.rs). Rust side: src/gpu/persistent.rs.

// Invocations of the one workgroup (set at pipeline creation from the net's size).
override PWG: u32 = 256u;

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> elems: array<ElemParams>;
@group(0) @binding(2) var<storage, read_write> q_hi: array<f32>;
@group(0) @binding(3) var<storage, read_write> q_lo: array<f32>;
@group(0) @binding(4) var<storage, read_write> v: array<f32>;
@group(0) @binding(5) var<storage, read_write> out: array<ElemOut>;
@group(0) @binding(6) var<storage, read_write> diss_acc: array<vec2<f32>>;
@group(0) @binding(7) var<storage, read_write> bad: array<u32>;
@group(0) @binding(8) var<storage, read> slots: array<SlotInfo>;
@group(0) @binding(9) var<storage, read> inc: array<u32>;
@group(0) @binding(10) var<storage, read> grav: array<f32>;
@group(0) @binding(11) var<storage, read> loads: array<LoadInfo>;
@group(0) @binding(12) var<storage, read_write> f: array<f32>;
@group(0) @binding(13) var<storage, read_write> work_acc: array<vec2<f32>>;
@group(0) @binding(14) var<storage, read> pins: array<PinInfo>;
@group(0) @binding(15) var<storage, read> pin_table: array<PinTarget>;
@group(0) @binding(16) var<storage, read> anchors: array<AnchorInfo>;
@group(0) @binding(17) var<storage, read> anchor_tg: array<AnchorTarget>;
@group(0) @binding(18) var<storage, read_write> accel: array<f32>;
@group(0) @binding(19) var<storage, read_write> slot_diss: array<vec2<f32>>;
@group(0) @binding(20) var<storage, read_write> anchor_acc: array<f32>;
@group(0) @binding(21) var<storage, read> mv: array<f32>;
@group(1) @binding(0) var<uniform> step: StepRec;

@compute @workgroup_size(PWG)
fn main(@builtin(local_invocation_index) lid: u32) {
    let end = min(params.substeps, step.local + PCHUNK);
    for (var j = step.local; j < end; j++) {
        // The kind passed to element_at is a literal, as KIND is a constant in the
        // element kernel's pipelines.
        for (var i = params.kind_begin[0] + lid; i < params.kind_end[0]; i += PWG) {
            element_at(i, 0u, j, MODE_STEP);
        }
        for (var i = params.kind_begin[1] + lid; i < params.kind_end[1]; i += PWG) {
            element_at(i, 1u, j, MODE_STEP);
        }
        for (var i = params.kind_begin[2] + lid; i < params.kind_end[2]; i += PWG) {
            element_at(i, 2u, j, MODE_STEP);
        }
        for (var i = params.kind_begin[3] + lid; i < params.kind_end[3]; i += PWG) {
            element_at(i, 3u, j, MODE_STEP);
        }
        storageBarrier();
        for (var s = lid; s < params.n_slots; s += PWG) {
            gather_at(s, j, MODE_STEP);
        }
        storageBarrier();
        for (var s = lid; s < params.n_slots; s += PWG) {
            integrate_at(s, 0u, j, MODE_STEP);
        }
        storageBarrier();
    }
}
