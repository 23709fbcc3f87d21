// Per-segment reduction of the element outputs: one workgroup per segment of up to RWG
// elements of one group (tension sum / max / min, strain energy, accumulated dissipation,
// earliest failure). Fixed-order tree in workgroup memory: deterministic, no atomics.
// The host adds the segments of a group in f64. In MODE_CONSUME the dissipation
// accumulators and failure flags are reset after they are read.
// Prefixed by the generated prelude (src/gpu/layout.rs). Twin: src/gpu/reduce_elements.rs.

@group(0) @binding(0) var<storage, read> segs: array<ElemSeg>;
@group(0) @binding(1) var<storage, read> glist: array<u32>;
@group(0) @binding(2) var<storage, read> out: array<ElemOut>;
@group(0) @binding(3) var<storage, read_write> diss_acc: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> bad: array<u32>;
@group(0) @binding(5) var<storage, read_write> seg_out: array<ElemSegOut>;
@group(1) @binding(0) var<uniform> step: StepRec;

var<workgroup> w_sum: array<f32, RWG>;
var<workgroup> w_max: array<f32, RWG>;
var<workgroup> w_min: array<f32, RWG>;
var<workgroup> w_energy: array<f32, RWG>;
var<workgroup> w_diss: array<f32, RWG>;
var<workgroup> w_bad: array<u32, RWG>;
var<workgroup> w_idx: array<u32, RWG>;

@compute @workgroup_size(RWG)
fn main(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>,
        @builtin(local_invocation_index) li: u32) {
    let w = wid.x + wid.y * nwg.x;
    let n_segs = arrayLength(&segs);
    let seg = segs[min(w, n_segs - 1u)];
    let k = seg.begin + li;
    var t_sum = 0.0;
    var t_max = -3.4028235e38;
    var t_min = 3.4028235e38;
    var en = 0.0;
    var di = 0.0;
    var b = NONE;
    var idx = NONE;
    if w < n_segs && k < seg.end {
        let e = glist[k];
        let o = out[e];
        t_sum = o.tension;
        t_max = o.tension;
        t_min = o.tension;
        en = o.energy;
        let acc = diss_acc[e];
        di = acc.x - acc.y;
        b = bad[e];
        idx = e;
        if step.mode == MODE_CONSUME {
            diss_acc[e] = vec2<f32>(0.0);
            bad[e] = NONE;
        }
    }
    w_sum[li] = t_sum;
    w_max[li] = t_max;
    w_min[li] = t_min;
    w_energy[li] = en;
    w_diss[li] = di;
    w_bad[li] = b;
    w_idx[li] = idx;
    for (var stride = RWG / 2u; stride > 0u; stride = stride / 2u) {
        workgroupBarrier();
        if li < stride {
            let j = li + stride;
            w_sum[li] = w_sum[li] + w_sum[j];
            w_max[li] = max(w_max[li], w_max[j]);
            w_min[li] = min(w_min[li], w_min[j]);
            w_energy[li] = w_energy[li] + w_energy[j];
            w_diss[li] = w_diss[li] + w_diss[j];
            if w_bad[j] < w_bad[li] || (w_bad[j] == w_bad[li] && w_idx[j] < w_idx[li]) {
                w_bad[li] = w_bad[j];
                w_idx[li] = w_idx[j];
            }
        }
    }
    if li == 0u && w < n_segs {
        var r: ElemSegOut;
        r.t_sum = w_sum[0];
        r.t_max = w_max[0];
        r.t_min = w_min[0];
        r.energy = w_energy[0];
        r.dissipated = w_diss[0];
        r.bad_step = w_bad[0];
        r.bad_elem = w_idx[0];
        r._pad = 0u;
        seg_out[w] = r;
    }
}
