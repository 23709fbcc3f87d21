//! Kernel parity: every kernel on the GPU against its CPU twin, in f32, on random inputs.
//!
//! Why 1e-5 (normwise relative) holds. The WGSL ports follow the Rust kernels operation by
//! operation, in the same order and with the same f32 constants (the Gauss coefficients
//! are rounded from the same f64 values), so the two differ only where the driver may
//! evaluate an operation differently: contracting a*b + c into one fused multiply-add
//! (one rounding instead of two) and sqrt / division (Vulkan allows up to 2.5 ulp where
//! Rust is correctly rounded). Each such site perturbs an intermediate by at most
//! 3 u (u = 2^-24 = 6e-8). The element kernel has about 25 such sites per Gauss point on
//! the longest dependency chain, and the perturbations enter the outputs linearly, each
//! amplified by the conditioning of what follows: for the outputs below that is the strain
//! measure, whose relative error is u / eps (Green: eps = (r_x.r_x - 1) / 2), so strains
//! are drawn with |eps| >= 0.01 and the amplification stays <= 50 * (3 u) per site.
//! Errors from independent sites add like a random walk: sqrt(25) * 50 * 3 u ~ 4.5e-6
//! normwise, below 1e-5. The gather and the reductions only add (in the same order), so
//! they agree to the last bit or to the few products they contain; the integration update
//! is three multiply-adds per component plus exact two-sum steps.

use super::common::*;
use hoopsim::gpu::GpuContext;
use hoopsim::gpu::buffers::GpuArray;
use hoopsim::gpu::element::{self, ElementBuffers, ElementKernel};
use hoopsim::gpu::gather::{self, GatherBuffers, GatherKernel};
use hoopsim::gpu::integrate::{self, Constraints, IntegrateBuffers, IntegrateKernel, SlotState};
use hoopsim::gpu::layout::*;
use hoopsim::gpu::net_data::incidence;
use hoopsim::gpu::reduce_elements::{self, ReduceElementBuffers, ReduceElementsKernel};
use hoopsim::gpu::reduce_slots::{self, ReduceSlotBuffers, ReduceSlotsKernel, SlotView, blocks};

const BOUND: f64 = 1e-5;

/// Random elements of all four kinds: slots 4i..4i+3 per element, strains of either
/// sign with |eps| in [0.01, 0.05], curvature, rates, positions up to 10 m from the
/// origin; returns (params, elements, q high parts, q low parts, v): the two-float parts
/// of the f64 values.
fn random_elements(
    rng: &mut Rng,
    per_kind: usize,
) -> (Params, Vec<ElemParams>, Vec<f32>, Vec<f32>, Vec<f32>) {
    let n = 4 * per_kind;
    let mut elems = Vec::new();
    let mut q = vec![0.0f32; 12 * n];
    let mut q_lo = vec![0.0f32; 12 * n];
    let mut v = vec![0.0f32; 12 * n];
    for i in 0..n {
        let l0 = rng.range(0.1, 1.0);
        let mut d = rng.vec(1.0);
        let nd = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        d = d.map(|x| x / nd);
        let compress = i % 5 == 4;
        let eps = rng.range(0.01, 0.05) * if compress { -1.0 } else { 1.0 };
        let s = 1.0 + eps;
        let ra = rng.vec(10.0);
        let bend = rng.vec(0.02 * l0);
        let rb = [0, 1, 2].map(|c| ra[c] + s * l0 * d[c] + bend[c]);
        let ga = rng.vec(0.03);
        let gb = rng.vec(0.03);
        let e = [
            ra,
            [0, 1, 2].map(|c| s * d[c] + ga[c]),
            rb,
            [0, 1, 2].map(|c| s * d[c] + gb[c]),
        ];
        for k in 0..4 {
            let ed = rng.vec(if k % 2 == 0 { 1.0 } else { 0.5 });
            for c in 0..3 {
                q[(4 * i + k) * 3 + c] = e[k][c] as f32;
                q_lo[(4 * i + k) * 3 + c] = (e[k][c] - (e[k][c] as f32) as f64) as f32;
                v[(4 * i + k) * 3 + c] = ed[c] as f32;
            }
        }
        let ea = rng.range(1e3, 1e5);
        let bending = (i / per_kind).is_multiple_of(2);
        let ei = if bending { rng.range(1e-3, 1e-1) } else { 0.0 };
        elems.push(ElemParams {
            slots: [0, 1, 2, 3].map(|k| (4 * i + k) as u32),
            l0: l0 as f32,
            ea: ea as f32,
            ei: ei as f32,
            beta_axial: rng.range(0.0, 1e-3) as f32,
            beta_bending: rng.range(0.0, 1e-3) as f32,
            tension_only: if !compress && i % 3 == 0 { 1.0 } else { 0.0 },
            energy_limit: (50.0 * (ea * l0 + ei / l0)) as f32,
            mass_m: (rng.range(0.01, 1.0) * l0 / 420.0) as f32,
            // Every other element bends with the material curvature (|r_x|^2 in the
            // denominator), the rest with Frenet: the twin must match both.
            material_curvature: if i % 2 == 1 { 1.0 } else { 0.0 },
            ..Default::default()
        });
    }
    let p = per_kind as u32;
    let params = Params {
        n_elements: n as u32,
        n_slots: 4 * n as u32,
        dt: 1e-5,
        one: 1.0,
        kind_begin: Vec4U([0, p, 2 * p, 3 * p]),
        kind_end: Vec4U([p, 2 * p, 3 * p, 4 * p]),
        ..Default::default()
    };
    (params, elems, q, q_lo, v)
}

#[test]
fn element_kernel_matches_cpu_twin() {
    let Some(ctx) = gpu_or_skip("element_kernel_matches_cpu_twin") else {
        return;
    };
    let mut rng = Rng::new(7);
    let (params, elems, q, q_lo, v) = random_elements(&mut rng, 256);
    let n = elems.len();
    let (step, rec) = step_uniform(&ctx, 3, MODE_STEP);
    let kernel = ElementKernel::new(&ctx, &step, [true; 4]).unwrap();
    let diss0: Vec<[f32; 2]> = (0..n).map(|i| [i as f32 * 1e-3, 0.0]).collect();
    let b = (
        GpuArray::new(&ctx, "params", &[params], true).unwrap(),
        GpuArray::new(&ctx, "elems", &elems, false).unwrap(),
        GpuArray::new(&ctx, "q", &q, false).unwrap(),
        GpuArray::new(&ctx, "v", &v, false).unwrap(),
        GpuArray::new(&ctx, "out", &vec![ElemOut::default(); n], false).unwrap(),
        GpuArray::new(&ctx, "diss", &diss0, false).unwrap(),
        GpuArray::new(&ctx, "bad", &vec![NONE; n], false).unwrap(),
        GpuArray::new(&ctx, "q lo", &q_lo, false).unwrap(),
    );
    let group = kernel.bind(
        &ctx,
        &ElementBuffers {
            params: &b.0,
            elems: &b.1,
            q: &b.2,
            v: &b.3,
            out: &b.4,
            diss: &b.5,
            bad: &b.6,
            q_lo: &b.7,
        },
    );
    let kinds = [0, 1, 2, 3].map(|k| (params.kind_begin.0[k], params.kind_end.0[k]));
    let got = run_and_read(
        &ctx,
        |pass| kernel.dispatch_kinds(pass, &group, &step, 0, &kinds),
        &[&b.4, &b.5, &b.6],
    );
    let (g_out, g_diss, g_bad): (Vec<ElemOut>, Vec<[f32; 2]>, Vec<u32>) =
        (cast(&got[0]), cast(&got[1]), cast(&got[2]));
    let mut c_out = vec![ElemOut::default(); n];
    let mut c_diss = diss0.clone();
    let mut c_bad = vec![NONE; n];
    element::cpu_twin(
        &params,
        &elems,
        (&q, &q_lo),
        &v,
        &mut c_out,
        &mut c_diss,
        &mut c_bad,
        &rec,
    );
    let (mut worst_f, mut worst_s, mut exact) = (0.0f64, 0.0f64, 0usize);
    for i in 0..n {
        let (g, c) = (&g_out[i], &c_out[i]);
        worst_f = worst_f.max(normwise(&g.force, &c.force));
        for (a, b) in [
            (g.tension, c.tension),
            (g.energy, c.energy),
            (g.dissipation, c.dissipation),
        ] {
            worst_s = worst_s.max(normwise(&[a], &[b]));
        }
        exact += (g == c) as usize;
        assert_eq!(g_bad[i], c_bad[i], "element {i}: failure flag");
        assert!(
            normwise(&g_diss[i], &c_diss[i]) < BOUND,
            "element {i}: dissipation sum"
        );
    }
    eprintln!(
        "element kernel: {n} elements, {exact} bit-identical, worst normwise force error {worst_f:.2e}, worst tension/energy/dissipation error {worst_s:.2e}"
    );
    assert!(worst_f < BOUND && worst_s < BOUND);
}

#[test]
fn gather_kernel_matches_cpu_twin() {
    let Some(ctx) = gpu_or_skip("gather_kernel_matches_cpu_twin") else {
        return;
    };
    let mut rng = Rng::new(11);
    // A chain of 300 elements sharing slots, plus random loads on a few slots.
    let ne = 300;
    let n_slots = 2 * (ne + 1);
    let elems_slots: Vec<[u32; 4]> = (0..ne as u32)
        .map(|e| [e, (ne as u32 + 1) + e, e + 1, (ne as u32 + 1) + e + 1])
        .collect();
    let out: Vec<ElemOut> = (0..ne)
        .map(|_| ElemOut {
            force: [0; 12].map(|_| rng.range(-100.0, 100.0) as f32),
            ..Default::default()
        })
        .collect();
    let (inc_start, inc) = incidence(&elems_slots, n_slots);
    let mut loads = Vec::new();
    let mut slots = Vec::new();
    for s in 0..n_slots {
        let lb = loads.len() as u32;
        if s % 37 == 5 {
            for w in 0..2 {
                loads.push(LoadInfo {
                    force: [0; 3].map(|_| rng.range(-5.0, 5.0) as f32),
                    first: w,
                    end: 4 + w,
                });
            }
        }
        slots.push(SlotInfo {
            inc_begin: inc_start[s],
            inc_end: inc_start[s + 1],
            load_begin: lb,
            load_end: loads.len() as u32,
            ..Default::default()
        });
    }
    let grav: Vec<f32> = (0..3 * n_slots)
        .map(|_| rng.range(-1.0, 1.0) as f32)
        .collect();
    let v: Vec<f32> = (0..3 * n_slots)
        .map(|_| rng.range(-1.0, 1.0) as f32)
        .collect();
    let params = Params {
        n_slots: n_slots as u32,
        dt: 1e-5,
        one: 1.0,
        ..Default::default()
    };
    let (step, rec) = step_uniform(&ctx, 4, MODE_STEP);
    let kernel = GatherKernel::new(&ctx, &step).unwrap();
    let b = (
        GpuArray::new(&ctx, "params", &[params], true).unwrap(),
        GpuArray::new(&ctx, "slots", &slots, false).unwrap(),
        GpuArray::new(&ctx, "inc", &inc, false).unwrap(),
        GpuArray::new(&ctx, "out", &out, false).unwrap(),
        GpuArray::new(&ctx, "grav", &grav, false).unwrap(),
        GpuArray::new(&ctx, "loads", &loads, false).unwrap(),
        GpuArray::new(&ctx, "v", &v, false).unwrap(),
        GpuArray::new(&ctx, "f", &vec![0.0f32; 3 * n_slots], false).unwrap(),
        GpuArray::new(&ctx, "work", &vec![[0.0f32; 2]; n_slots], false).unwrap(),
    );
    let group = kernel.bind(
        &ctx,
        &GatherBuffers {
            params: &b.0,
            slots: &b.1,
            inc: &b.2,
            out: &b.3,
            grav: &b.4,
            loads: &b.5,
            v: &b.6,
            f: &b.7,
            work: &b.8,
        },
    );
    let got = run_and_read(
        &ctx,
        |pass| kernel.dispatch(pass, 0, &group, Some((&step, 0)), n_slots as u32),
        &[&b.7, &b.8],
    );
    let (g_f, g_w): (Vec<f32>, Vec<[f32; 2]>) = (cast(&got[0]), cast(&got[1]));
    let mut c_f = vec![0.0f32; 3 * n_slots];
    let mut c_w = vec![[0.0f32; 2]; n_slots];
    gather::cpu_twin(
        &params, &slots, &inc, &out, &grav, &loads, &v, &mut c_f, &mut c_w, &rec,
    );
    // Additions only, in the same order: bit-identical.
    assert_eq!(g_f, c_f, "slot forces");
    let flat = |w: &[[f32; 2]]| w.iter().map(|p| p[0] - p[1]).collect::<Vec<f32>>();
    let err = normwise(&flat(&g_w), &flat(&c_w));
    eprintln!("gather kernel: {n_slots} slots bit-identical; load work normwise error {err:.2e}");
    assert!(err < BOUND);
}

/// Slots with every constraint variant: free, fixed pin (moving), penalty pin, anchor.
#[derive(Clone)]
struct IntegrateCase {
    params: Params,
    slots: Vec<SlotInfo>,
    pins: Vec<PinInfo>,
    table: Vec<PinTarget>,
    anchors: Vec<AnchorInfo>,
    anchor_tg: Vec<AnchorTarget>,
    f: Vec<f32>,
    q_hi: Vec<f32>,
    q_lo: Vec<f32>,
    v: Vec<f32>,
}

fn integrate_case(rng: &mut Rng, n: usize) -> IntegrateCase {
    let mut slots = Vec::new();
    let (mut pins, mut anchors, mut anchor_tg) = (Vec::new(), Vec::new(), Vec::new());
    let split = |x: f64| {
        let h = x as f32;
        (h, (x - h as f64) as f32)
    };
    let (mut q_hi, mut q_lo) = (Vec::new(), Vec::new());
    for s in 0..n {
        let m = rng.range(0.01, 1.0);
        let mut info = SlotInfo {
            mass: m as f32,
            inv_mass: (1.0 / m) as f32,
            pin: NONE,
            anchor: NONE,
            ..Default::default()
        };
        let q = rng.vec(15.0);
        for c in q {
            let (h, l) = split(c);
            q_hi.push(h);
            q_lo.push(l);
        }
        match s % 4 {
            1 => {
                info.pin = pins.len() as u32;
                info.inv_mass = 0.0;
                pins.push(PinInfo {
                    mode: PIN_FIXED,
                    moving: 1,
                    ..Default::default()
                });
            }
            2 => {
                info.pin = pins.len() as u32;
                pins.push(PinInfo {
                    mode: PIN_PENALTY,
                    moving: 1,
                    stiffness: rng.range(1e3, 1e5) as f32,
                    damping: rng.range(0.0, 10.0) as f32,
                });
            }
            3 => {
                info.anchor = anchors.len() as u32;
                anchors.push(AnchorInfo {
                    stiffness: rng.range(1e3, 1e5) as f32,
                    damping: rng.range(0.0, 10.0) as f32,
                });
                let p = [0, 1, 2].map(|c| q[c] + rng.range(-1e-3, 1e-3));
                let (ph, pl): (Vec<f32>, Vec<f32>) = p.iter().map(|&x| split(x)).unzip();
                anchor_tg.push(AnchorTarget {
                    p_hi: [ph[0], ph[1], ph[2]],
                    p_lo: [pl[0], pl[1], pl[2]],
                    pv: rng.vec(0.1).map(|x| x as f32),
                });
            }
            _ => {}
        }
        slots.push(info);
    }
    // Two rows per pin (local substeps 0 and 1), near the slots' values.
    let np = pins.len();
    let mut table = vec![PinTarget::default(); 2 * np];
    for row in 0..2 {
        for s in 0..n {
            let p = slots[s].pin;
            if p == NONE {
                continue;
            }
            let x = [0, 1, 2].map(|c| q_hi[3 * s + c] as f64 + rng.range(-1e-3, 1e-3));
            let (xh, xl): (Vec<f32>, Vec<f32>) = x.iter().map(|&y| split(y)).unzip();
            table[row * np + p as usize] = PinTarget {
                x_hi: [xh[0], xh[1], xh[2]],
                x_lo: [xl[0], xl[1], xl[2]],
                xd: rng.vec(0.1).map(|y| y as f32),
                xdd: rng.vec(3.0).map(|y| y as f32),
            };
        }
    }
    let params = Params {
        n_slots: n as u32,
        n_pins: np as u32,
        n_anchors: anchors.len() as u32,
        dt: 1.7e-5,
        one: 1.0,
        alpha: 0.7,
        half_dt: 0.85e-5,
        anchor_dt0: 3e-4,
        ..Default::default()
    };
    IntegrateCase {
        f: (0..3 * n).map(|_| rng.range(-50.0, 50.0) as f32).collect(),
        v: (0..3 * n).map(|_| rng.range(-2.0, 2.0) as f32).collect(),
        params,
        slots,
        pins,
        table,
        anchors,
        anchor_tg,
        q_hi,
        q_lo,
    }
}

/// The GPU arrays of an integrate case that the integration and the slot reduction both
/// bind, with the accelerations `accel`.
struct CaseArrays {
    params: GpuArray<Params>,
    slots: GpuArray<SlotInfo>,
    pins: GpuArray<PinInfo>,
    table: GpuArray<PinTarget>,
    anchors: GpuArray<AnchorInfo>,
    anchor_tg: GpuArray<AnchorTarget>,
    q_hi: GpuArray<f32>,
    q_lo: GpuArray<f32>,
    v: GpuArray<f32>,
    accel: GpuArray<f32>,
}

impl IntegrateCase {
    fn upload(&self, ctx: &GpuContext, accel: &[f32]) -> CaseArrays {
        CaseArrays {
            params: GpuArray::new(ctx, "params", &[self.params], true).unwrap(),
            slots: GpuArray::new(ctx, "slots", &self.slots, false).unwrap(),
            pins: GpuArray::new(ctx, "pins", &self.pins, false).unwrap(),
            table: GpuArray::new(ctx, "table", &self.table, false).unwrap(),
            anchors: GpuArray::new(ctx, "anchors", &self.anchors, false).unwrap(),
            anchor_tg: GpuArray::new(ctx, "anchor targets", &self.anchor_tg, false).unwrap(),
            q_hi: GpuArray::new(ctx, "q hi", &self.q_hi, false).unwrap(),
            q_lo: GpuArray::new(ctx, "q lo", &self.q_lo, false).unwrap(),
            v: GpuArray::new(ctx, "v", &self.v, false).unwrap(),
            accel: GpuArray::new(ctx, "accel", accel, false).unwrap(),
        }
    }

    fn constraints(&self) -> Constraints<'_> {
        Constraints {
            pins: &self.pins,
            pin_table: &self.table,
            anchors: &self.anchors,
            anchor_tg: &self.anchor_tg,
        }
    }
}

#[test]
fn integrate_kernel_matches_cpu_twin() {
    let Some(ctx) = gpu_or_skip("integrate_kernel_matches_cpu_twin") else {
        return;
    };
    let mut rng = Rng::new(23);
    let n = 1000;
    let c = integrate_case(&mut rng, n);
    let mv: Vec<f32> = (0..3 * n).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    let accel0: Vec<f32> = (0..3 * n).map(|_| rng.range(-10.0, 10.0) as f32).collect();
    let cases = [
        (integrate::PHASE_LUMPED, MODE_STEP),
        (integrate::PHASE_LUMPED, MODE_EVAL),
        (integrate::PHASE_RHS, MODE_STEP),
        (integrate::PHASE_RHS, MODE_EVAL),
        (integrate::PHASE_UPDATE, MODE_STEP),
    ];
    for (phase, mode) in cases {
        let (step, rec) = step_uniform(&ctx, 1, mode);
        let kernel = IntegrateKernel::new(&ctx, &step, phase != integrate::PHASE_LUMPED).unwrap();
        let na = c.anchors.len();
        let acc0: Vec<f32> = (0..6 * na)
            .map(|i| if i % 6 < 3 { 1.0 } else { 0.0 })
            .collect();
        let a = c.upload(&ctx, &accel0);
        let b = (
            GpuArray::new(&ctx, "f", &c.f, false).unwrap(),
            GpuArray::new(&ctx, "diss", &vec![[0.0f32; 2]; n], false).unwrap(),
            GpuArray::new(&ctx, "anchor acc", &acc0, false).unwrap(),
            GpuArray::new(&ctx, "mv", &mv, false).unwrap(),
        );
        let group = kernel.bind(
            &ctx,
            &IntegrateBuffers {
                params: &a.params,
                slots: &a.slots,
                pins: &a.pins,
                pin_table: &a.table,
                anchors: &a.anchors,
                anchor_tg: &a.anchor_tg,
                f: &b.0,
                q_hi: &a.q_hi,
                q_lo: &a.q_lo,
                v: &a.v,
                accel: &a.accel,
                diss: &b.1,
                anchor_acc: &b.2,
                mv: &b.3,
            },
        );
        let got = run_and_read(
            &ctx,
            |pass| kernel.dispatch(pass, phase, &group, Some((&step, 0)), n as u32),
            &[&a.q_hi, &a.q_lo, &a.v, &a.accel, &b.1, &b.2, &b.0],
        );
        let (mut qh, mut ql, mut v, mut a) =
            (c.q_hi.clone(), c.q_lo.clone(), c.v.clone(), accel0.clone());
        let mut f = c.f.clone();
        let mut diss = vec![[0.0f32; 2]; n];
        let mut acc = acc0.clone();
        integrate::cpu_twin(
            &c.params,
            &c.slots,
            &c.constraints(),
            &mut f,
            &mv,
            &mut SlotState {
                q_hi: &mut qh,
                q_lo: &mut ql,
                v: &mut v,
                accel: &mut a,
                diss: &mut diss,
                anchor_acc: &mut acc,
            },
            &rec,
            phase,
        );
        let (g_qh, g_ql, g_v, g_a): (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>) =
            (cast(&got[0]), cast(&got[1]), cast(&got[2]), cast(&got[3]));
        // Positions compared as the two-float value.
        let q2 = |h: &[f32], l: &[f32]| -> Vec<f64> {
            h.iter()
                .zip(l)
                .map(|(a, b)| *a as f64 + *b as f64)
                .collect()
        };
        let (gq, cq) = (q2(&g_qh, &g_ql), q2(&qh, &ql));
        let q_err = gq
            .iter()
            .zip(&cq)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let v_err = normwise(&g_v, &v);
        let a_err = normwise(&g_a, &a);
        let g_d: Vec<[f32; 2]> = cast(&got[4]);
        let flat = |w: &[[f32; 2]]| w.iter().map(|p| p[0] - p[1]).collect::<Vec<f32>>();
        let d_err = normwise(&flat(&g_d), &flat(&diss));
        let g_acc: Vec<f32> = cast(&got[5]);
        let an_err = normwise(&g_acc, &acc);
        let f_err = normwise(&cast::<f32>(&got[6]), &f);
        eprintln!(
            "integrate kernel (phase {phase}, mode {mode}): max |q| error {q_err:.2e} m, v {v_err:.2e}, a {a_err:.2e}, f {f_err:.2e}, dissipation {d_err:.2e}, anchor sums {an_err:.2e}"
        );
        // q: |dt v| <= 4e-5 m, so a relative 1e-5 of the increment is far below 1e-9 m.
        assert!(q_err < 1e-9, "q");
        assert!(v_err < BOUND && a_err < BOUND && f_err < BOUND && d_err < BOUND && an_err < BOUND);
    }
}

/// The consistent-mass product and the Chebyshev stages against their twins.
#[test]
fn mass_matvec_and_chebyshev_match_cpu_twins() {
    use hoopsim::gpu::buffers::DynamicUniform;
    use hoopsim::gpu::chebyshev::{self, ChebyshevBuffers, ChebyshevKernel};
    use hoopsim::gpu::mass_matvec::{self, MatvecBuffers, MatvecKernel};
    let Some(ctx) = gpu_or_skip("mass_matvec_and_chebyshev_match_cpu_twins") else {
        return;
    };
    let mut rng = Rng::new(41);
    // A chain of 400 elements (slots: positions 0..=400, gradients after).
    let ne = 400u32;
    let elems: Vec<ElemParams> = (0..ne)
        .map(|e| ElemParams {
            slots: [e, ne + 1 + e, e + 1, ne + 2 + e],
            l0: rng.range(0.05, 0.5) as f32,
            mass_m: rng.range(1e-5, 1e-3) as f32,
            ..Default::default()
        })
        .collect();
    let n = 2 * (ne as usize + 1);
    let (start, inc) = incidence(&elems.iter().map(|e| e.slots).collect::<Vec<_>>(), n);
    let slots: Vec<SlotInfo> = (0..n)
        .map(|s| SlotInfo {
            inv_mass: if s == 0 {
                0.0
            } else {
                rng.range(10.0, 1000.0) as f32
            },
            inc_begin: start[s],
            inc_end: start[s + 1],
            pin: NONE,
            anchor: NONE,
            ..Default::default()
        })
        .collect();
    let params = Params {
        n_slots: n as u32,
        dt: 1e-5,
        half_dt: 0.5e-5,
        alpha: 0.3,
        inv_theta: 0.7,
        one: 1.0,
        consistent: 1,
        ..Default::default()
    };
    let rand = |rng: &mut Rng, r: f64| {
        (0..3 * n)
            .map(|_| rng.range(-r, r) as f32)
            .collect::<Vec<f32>>()
    };
    let (x0, b0, mx0, v0, r0, d0) = (
        rand(&mut rng, 1.0),
        rand(&mut rng, 1.0),
        rand(&mut rng, 1e-3),
        rand(&mut rng, 1.0),
        rand(&mut rng, 1.0),
        rand(&mut rng, 1.0),
    );
    // Matvec.
    let mk = MatvecKernel::new(&ctx).unwrap();
    let bm = (
        GpuArray::new(&ctx, "params", &[params], true).unwrap(),
        GpuArray::new(&ctx, "slots", &slots, false).unwrap(),
        GpuArray::new(&ctx, "inc", &inc, false).unwrap(),
        GpuArray::new(&ctx, "elems", &elems, false).unwrap(),
        GpuArray::new(&ctx, "x", &x0, false).unwrap(),
        GpuArray::new(&ctx, "y", &vec![0.0f32; 3 * n], false).unwrap(),
    );
    let gm = mk.bind(
        &ctx,
        &MatvecBuffers {
            params: &bm.0,
            slots: &bm.1,
            inc: &bm.2,
            elems: &bm.3,
            x: &bm.4,
            y: &bm.5,
        },
    );
    let got = run_and_read(
        &ctx,
        |pass| mk.dispatch(pass, 0, &gm, None, n as u32),
        &[&bm.5],
    );
    let mut y = vec![0.0f32; 3 * n];
    mass_matvec::cpu_twin(&params, &slots, &inc, &elems, &x0, &mut y);
    let m_err = normwise(&cast::<f32>(&got[0]), &y);
    eprintln!("mass_matvec: {n} slots, normwise error {m_err:.2e}");
    assert!(m_err < BOUND);
    // Chebyshev stages.
    let it = IterRec {
        c1: 0.37,
        c2: 1.9,
        ..Default::default()
    };
    let iter = DynamicUniform::with_slot(&ctx, "iter", &[it], 2);
    let ck = ChebyshevKernel::new(&ctx, &iter).unwrap();
    for stage in [
        chebyshev::STAGE_INIT,
        chebyshev::STAGE_ITERATE,
        chebyshev::STAGE_SYNC,
    ] {
        let bc = (
            GpuArray::new(&ctx, "params", &[params], true).unwrap(),
            GpuArray::new(&ctx, "slots", &slots, false).unwrap(),
            GpuArray::new(&ctx, "b", &b0, false).unwrap(),
            GpuArray::new(&ctx, "mx", &mx0, false).unwrap(),
            GpuArray::new(&ctx, "v", &v0, false).unwrap(),
            GpuArray::new(&ctx, "x", &x0, false).unwrap(),
            GpuArray::new(&ctx, "r", &r0, false).unwrap(),
            GpuArray::new(&ctx, "d", &d0, false).unwrap(),
        );
        let gc = ck.bind(
            &ctx,
            &ChebyshevBuffers {
                params: &bc.0,
                slots: &bc.1,
                b: &bc.2,
                mx: &bc.3,
                v: &bc.4,
                x: &bc.5,
                r: &bc.6,
                d: &bc.7,
            },
        );
        let got = run_and_read(
            &ctx,
            |pass| ck.dispatch(pass, stage, &gc, Some((&iter, 0)), n as u32),
            &[&bc.5, &bc.6, &bc.7],
        );
        let (mut x, mut r, mut d) = (x0.clone(), r0.clone(), d0.clone());
        chebyshev::cpu_twin(
            &params, &slots, &b0, &mx0, &v0, &mut x, &mut r, &mut d, &it, stage,
        );
        let e = [
            normwise(&cast::<f32>(&got[0]), &x),
            normwise(&cast::<f32>(&got[1]), &r),
            normwise(&cast::<f32>(&got[2]), &d),
        ];
        eprintln!(
            "chebyshev stage {stage}: normwise errors x {:.2e}, r {:.2e}, d {:.2e}",
            e[0], e[1], e[2]
        );
        assert!(e.iter().all(|&x| x < BOUND));
    }
}

#[test]
fn reduction_kernels_match_cpu_twins() {
    let Some(ctx) = gpu_or_skip("reduction_kernels_match_cpu_twins") else {
        return;
    };
    let mut rng = Rng::new(31);
    // Elements: three groups of uneven sizes, segments of up to RWG.
    let ne = 1500;
    let groups: Vec<u32> = (0..ne).map(|i| ((i * 7) % 3) as u32).collect();
    let out: Vec<ElemOut> = (0..ne)
        .map(|_| ElemOut {
            tension: rng.range(-10.0, 100.0) as f32,
            energy: rng.range(0.0, 1.0) as f32,
            ..Default::default()
        })
        .collect();
    let mut glist: Vec<u32> = (0..ne as u32).collect();
    glist.sort_by_key(|&i| (groups[i as usize], i));
    let mut segs = Vec::new();
    let mut k = 0;
    while k < ne {
        let g = groups[glist[k] as usize];
        let mut e = k;
        while e < ne && e - k < RWG as usize && groups[glist[e] as usize] == g {
            e += 1;
        }
        segs.push(ElemSeg {
            group: g,
            begin: k as u32,
            end: e as u32,
            _pad: 0,
        });
        k = e;
    }
    let diss: Vec<[f32; 2]> = (0..ne)
        .map(|_| [rng.range(0.0, 1e-3) as f32, 0.0])
        .collect();
    let bad: Vec<u32> = (0..ne)
        .map(|i| {
            if i == 777 || i == 1234 {
                5
            } else if i == 1400 {
                9
            } else {
                NONE
            }
        })
        .collect();
    let (step, rec) = step_uniform(&ctx, 0, MODE_CONSUME);
    let kernel = ReduceElementsKernel::new(&ctx, &step).unwrap();
    let b = (
        GpuArray::new(&ctx, "segs", &segs, false).unwrap(),
        GpuArray::new(&ctx, "glist", &glist, false).unwrap(),
        GpuArray::new(&ctx, "out", &out, false).unwrap(),
        GpuArray::new(&ctx, "diss", &diss, false).unwrap(),
        GpuArray::new(&ctx, "bad", &bad, false).unwrap(),
        GpuArray::new(
            &ctx,
            "seg out",
            &vec![ElemSegOut::default(); segs.len()],
            false,
        )
        .unwrap(),
    );
    let group = kernel.bind(
        &ctx,
        &ReduceElementBuffers {
            segs: &b.0,
            glist: &b.1,
            out: &b.2,
            diss: &b.3,
            bad: &b.4,
            seg_out: &b.5,
        },
    );
    let got = run_and_read(
        &ctx,
        |pass| kernel.dispatch(pass, 0, &group, Some((&step, 0)), segs.len() as u32),
        &[&b.3, &b.4, &b.5],
    );
    let (mut c_diss, mut c_bad) = (diss.clone(), bad.clone());
    let mut c_seg = vec![ElemSegOut::default(); segs.len()];
    reduce_elements::cpu_twin(
        &segs,
        &glist,
        &out,
        &mut c_diss,
        &mut c_bad,
        &mut c_seg,
        &rec,
    );
    let g_seg: Vec<ElemSegOut> = cast(&got[2]);
    assert_eq!(cast::<[f32; 2]>(&got[0]), c_diss, "accumulators consumed");
    assert_eq!(cast::<u32>(&got[1]), c_bad, "failure flags reset");
    assert_eq!(g_seg, c_seg, "segment sums (same tree, additions only)");
    let first = c_seg
        .iter()
        .map(|s| (s.bad_step, s.bad_elem))
        .min()
        .unwrap();
    assert_eq!(first, (5, 777), "earliest failure, lowest element");

    // Slots: the integrate case's constraints, evaluated (energies) and consumed.
    let n = 700;
    let c = integrate_case(&mut rng, n);
    let accel: Vec<f32> = (0..3 * n)
        .map(|_| rng.range(-100.0, 100.0) as f32)
        .collect();
    let grav: Vec<f32> = (0..3 * n).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    let sd: Vec<[f32; 2]> = (0..n)
        .map(|_| [rng.range(0.0, 1e-2) as f32, 1e-9])
        .collect();
    let wk: Vec<[f32; 2]> = (0..n)
        .map(|_| [rng.range(-1e-2, 1e-2) as f32, -1e-9])
        .collect();
    let mvs: Vec<f32> = (0..3 * n).map(|_| rng.range(-1.0, 1.0) as f32).collect();
    for (mode, consistent) in [(MODE_EVAL, 0), (MODE_EVAL, 1), (MODE_CONSUME, 0)] {
        let mut c = c.clone();
        c.params.consistent = consistent;
        let (step, rec) = step_uniform(&ctx, 0, mode);
        let kernel = ReduceSlotsKernel::new(&ctx, &step).unwrap();
        let a = c.upload(&ctx, &accel);
        let b = (
            GpuArray::new(&ctx, "grav", &grav, false).unwrap(),
            GpuArray::new(&ctx, "diss", &sd, false).unwrap(),
            GpuArray::new(&ctx, "work", &wk, false).unwrap(),
            GpuArray::new(
                &ctx,
                "seg out",
                &vec![SlotSegOut::default(); blocks(n)],
                false,
            )
            .unwrap(),
            GpuArray::new(&ctx, "mvs", &mvs, false).unwrap(),
        );
        let group = kernel.bind(
            &ctx,
            &ReduceSlotBuffers {
                params: &a.params,
                slots: &a.slots,
                pins: &a.pins,
                pin_table: &a.table,
                anchors: &a.anchors,
                anchor_tg: &a.anchor_tg,
                q_hi: &a.q_hi,
                q_lo: &a.q_lo,
                v: &a.v,
                accel: &a.accel,
                grav: &b.0,
                diss: &b.1,
                work: &b.2,
                seg_out: &b.3,
                mvs: &b.4,
            },
        );
        let got = run_and_read(
            &ctx,
            |pass| kernel.dispatch(pass, 0, &group, Some((&step, 0)), n as u32),
            &[&b.1, &b.2, &b.3],
        );
        let (mut d, mut w) = (sd.clone(), wk.clone());
        let mut seg = vec![SlotSegOut::default(); blocks(n)];
        reduce_slots::cpu_twin(
            &c.params,
            &c.slots,
            &c.constraints(),
            &SlotView {
                q_hi: &c.q_hi,
                q_lo: &c.q_lo,
                v: &c.v,
                accel: &accel,
                grav: &grav,
                mvs: &mvs,
            },
            &mut d,
            &mut w,
            &mut seg,
            &rec,
        );
        assert_eq!(
            cast::<[f32; 2]>(&got[0]),
            d,
            "mode {mode}: dissipation accumulators"
        );
        assert_eq!(
            cast::<[f32; 2]>(&got[1]),
            w,
            "mode {mode}: work accumulators"
        );
        let g_seg: Vec<SlotSegOut> = cast(&got[2]);
        let fields = |s: &[SlotSegOut]| -> Vec<Vec<f32>> {
            vec![
                s.iter().map(|x| x.dissipated).collect(),
                s.iter().map(|x| x.work).collect(),
                s.iter().map(|x| x.kinetic).collect(),
                s.iter().map(|x| x.gravity).collect(),
                s.iter().map(|x| x.penalty).collect(),
            ]
        };
        let worst = fields(&g_seg)
            .iter()
            .zip(fields(&seg).iter())
            .map(|(a, b)| normwise(a, b))
            .fold(0.0, f64::max);
        eprintln!(
            "reduce_slots (mode {mode}, consistent {consistent}): worst normwise block error {worst:.2e}"
        );
        assert!(worst < BOUND);
    }
}
