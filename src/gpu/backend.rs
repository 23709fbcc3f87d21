//! `GpuBackend`: the net integrator on the GPU, implementing [`NetBackend`].
//!
//! Pipelines, buffers and bind groups are built once in [`GpuBackend::new`]. Each
//! `advance` records its K substeps (element forces, gather, integration: three to six
//! dispatches each) and the per-macro-step reductions into one command buffer and one
//! submission, then reads back only the reduction results (segment sums, anchor force
//! sums). Full state comes back only when `state`, `positions` or `slot` is called.
//!
//! With the consistent mass each substep also runs the Jacobi-Chebyshev solve (one mass
//! matvec and one update per iteration, warm-started from the last accelerations), so
//! its results depend, at the solve tolerance (~1e-7 relative), on where energies were
//! evaluated and on resumes: both restart the warm start from a different solution.
//!
//! A divergence is detected per element inside the substeps (the CPU backend's test) and
//! reported at the end of the submission; the backend then restores the state saved at
//! the start of the submission and replays up to the failing substep, so it stops in the
//! same state, at the same step, naming the same element as the CPU backend.

use super::buffers::{Access, DynamicUniform, GpuArray, Staging, StepUniform, check_size, take};
use super::chebyshev::{
    ChebyshevBuffers, ChebyshevKernel, ChebyshevPlan, IterUniform, STAGE_INIT, STAGE_ITERATE,
    STAGE_SYNC,
};
use super::context::{GpuContext, GpuError};
use super::element::{ElementBuffers, ElementKernel};
use super::gather::{GatherBuffers, GatherKernel};
use super::integrate::{IntegrateBuffers, IntegrateKernel};
use super::integrate::{PHASE_LUMPED, PHASE_RHS, PHASE_UPDATE};
use super::kernel::Records;
use super::layout::*;
use super::mass_matvec::{MatvecBuffers, MatvecKernel};
use super::net_data::{NetData, split};
use super::persistent::{GpuPath, PersistentBuffers, PersistentKernel};
use super::reduce_elements::{ReduceElementBuffers, ReduceElementsKernel};
use super::reduce_slots::{ReduceSlotBuffers, ReduceSlotsKernel, blocks};
use crate::net::model::{NetModel, PinMode};
use crate::scenario::MassKind;
use crate::solver::backend::{Divergence, Energies, GroupStats, NetBackend};

/// One 3-vector per slot.
pub type SlotVectors = Vec<[f64; 3]>;

/// Substeps recorded into one submission at most (longer advances use several).
pub const MAX_SUBSTEPS_PER_SUBMISSION: u32 = 4096;

/// Every buffer of one net.
struct Buffers {
    params: GpuArray<Params>,
    elems: GpuArray<ElemParams>,
    q_hi: GpuArray<f32>,
    q_lo: GpuArray<f32>,
    v: GpuArray<f32>,
    f: GpuArray<f32>,
    accel: GpuArray<f32>,
    out: GpuArray<ElemOut>,
    ediss: GpuArray<[f32; 2]>,
    bad: GpuArray<u32>,
    slots: GpuArray<SlotInfo>,
    inc: GpuArray<u32>,
    grav: GpuArray<f32>,
    loads: GpuArray<LoadInfo>,
    work: GpuArray<[f32; 2]>,
    sdiss: GpuArray<[f32; 2]>,
    pins: GpuArray<PinInfo>,
    pin_table: GpuArray<PinTarget>,
    anchors: GpuArray<AnchorInfo>,
    anchor_tg: GpuArray<AnchorTarget>,
    anchor_acc: GpuArray<f32>,
    segs: GpuArray<ElemSeg>,
    glist: GpuArray<u32>,
    eseg_out: GpuArray<ElemSegOut>,
    sseg_out: GpuArray<SlotSegOut>,
    snap_hi: GpuArray<f32>,
    snap_lo: GpuArray<f32>,
    snap_v: GpuArray<f32>,
    /// Consistent mass: residual (and the synchronised velocity for energies).
    res: GpuArray<f32>,
    /// Consistent mass: Chebyshev direction.
    dir: GpuArray<f32>,
    /// Consistent mass: the last M x / M d / M vs.
    mx: GpuArray<f32>,
    /// Consistent mass: M v (mass-damping dissipation).
    mv: GpuArray<f32>,
    /// Snapshot of the accelerations (the consistent solve's warm start), so a replay
    /// after a divergence repeats the same iterations.
    snap_a: GpuArray<f32>,
}

struct Kernels {
    element: ElementKernel,
    gather: GatherKernel,
    integrate: IntegrateKernel,
    reduce_e: ReduceElementsKernel,
    reduce_s: ReduceSlotsKernel,
    /// The consistent-mass solve (None for lumped mass).
    solve: Option<(MatvecKernel, ChebyshevKernel)>,
    /// The persistent small-net kernel, its bind group and workgroup size, when the
    /// backend takes that path (see [`super::persistent`]).
    persistent: Option<(PersistentKernel, wgpu::BindGroup, u32)>,
}

/// Bind groups of the consistent-mass solve.
struct SolveGroups {
    /// M accel -> mx (Chebyshev init).
    m_accel: wgpu::BindGroup,
    /// M dir -> mx (each iteration).
    m_dir: wgpu::BindGroup,
    /// M v -> mv (dissipation).
    m_v: wgpu::BindGroup,
    /// M res -> mx (kinetic energy of the synchronised velocity).
    m_res: wgpu::BindGroup,
    /// The Chebyshev stages.
    cheb: wgpu::BindGroup,
}

struct Groups {
    element: wgpu::BindGroup,
    gather: wgpu::BindGroup,
    integrate: wgpu::BindGroup,
    reduce_e: wgpu::BindGroup,
    reduce_s: wgpu::BindGroup,
    solve: Option<SolveGroups>,
}

/// What one reduction read-back holds.
struct Reduced {
    eseg: Vec<ElemSegOut>,
    sseg: Vec<SlotSegOut>,
    anchor: Vec<f32>,
}

/// Where the wall time of `advance` went (host clock), summed over submissions.
#[derive(Clone, Copy, Debug, Default)]
pub struct GpuTiming {
    /// Submissions made.
    pub submissions: u64,
    /// Substeps recorded.
    pub substeps: u64,
    /// Recording the command buffer (host side: passes, dispatch records) [s].
    pub encode: f64,
    /// `CommandEncoder::finish`: wgpu's validation and translation of the recorded
    /// commands into the driver's (host side) [s].
    pub finish: f64,
    /// From submit to the reductions being readable: the driver's launches, the kernels
    /// and the read-back [s].
    pub execute: f64,
}

/// The GPU net integrator (f32, two-float positions, lumped or consistent mass).
pub struct GpuBackend {
    ctx: GpuContext,
    model: NetModel,
    net: NetData,
    kernels: Kernels,
    groups: Groups,
    step: StepUniform,
    iter: IterUniform,
    plan: Option<ChebyshevPlan>,
    b: Buffers,
    readback: Staging,
    download: Staging,
    cap: u32,
    params: Params,
    any_moving_pin: bool,
    dt: f64,
    t: f64,
    steps: u64,
    /// Time from the step count (a handed-over state's origin kept).
    clock: crate::solver::clock::StepClock,
    work_loads: f64,
    dissipated: f64,
    anchor_target: Vec<([f64; 3], [f64; 3])>,
    anchor_t0: f64,
    anchor_sum: Vec<[f64; 3]>,
    anchor_count: u64,
    stats: Vec<GroupStats>,
    group_counts: Vec<usize>,
    timing: GpuTiming,
    /// Duration of the last `finish` in `submit_and_read` [s].
    last_finish: std::cell::Cell<f64>,
    /// Ensembles: every submission's (segment, block) sums, kept until taken.
    chunk_log: Option<Vec<ChunkSums>>,
}

/// One submission's element-segment and slot-block sums (see [`GpuBackend::keep_chunk_sums`]).
pub(crate) type ChunkSums = (Vec<ElemSegOut>, Vec<SlotSegOut>);

fn flat(v: &[[f64; 3]]) -> Vec<f32> {
    v.iter().flat_map(|x| x.map(|y| y as f32)).collect()
}

fn split_flat(v: &[[f64; 3]]) -> (Vec<f32>, Vec<f32>) {
    let mut hi = Vec::with_capacity(3 * v.len());
    let mut lo = Vec::with_capacity(3 * v.len());
    for x in v {
        for &c in x {
            let (h, l) = split(c);
            hi.push(h);
            lo.push(l);
        }
    }
    (hi, lo)
}

fn pin_target(x: [f64; 3], xd: [f64; 3]) -> PinTarget {
    let s = x.map(split);
    PinTarget {
        x_hi: s.map(|p| p.0),
        x_lo: s.map(|p| p.1),
        xd: xd.map(|y| y as f32),
        xdd: [0.0; 3],
    }
}

impl GpuBackend {
    /// Opens the GPU (the adapter `auto` picks) and uploads the model's initial state.
    pub fn new(model: &NetModel, dt: f64) -> Result<GpuBackend, GpuError> {
        NetData::new(model)?;
        GpuBackend::with_context(GpuContext::new()?, model, dt)
    }

    /// Refuses, with the reason, a model the GPU backend does not implement.
    pub fn supports(model: &NetModel) -> Result<(), GpuError> {
        NetData::new(model).map(|_| ())
    }

    /// Uploads the model to an opened device (the path chosen by [`GpuPath::Auto`]).
    pub fn with_context(
        ctx: GpuContext,
        model: &NetModel,
        dt: f64,
    ) -> Result<GpuBackend, GpuError> {
        GpuBackend::with_path(ctx, model, dt, GpuPath::Auto)
    }

    /// Uploads the model to an opened device, integrating lumped-mass substeps on `path`
    /// (forcing [`GpuPath::Persistent`] where it cannot run is refused with the reason).
    pub fn with_path(
        ctx: GpuContext,
        model: &NetModel,
        dt: f64,
        path: GpuPath,
    ) -> Result<GpuBackend, GpuError> {
        let net = NetData::new(model)?;
        let n = model.n_slots;
        let ne = net.elems.len();
        // The largest per-element and per-slot arrays, checked before the kernels compile
        // (seconds on a software adapter); every buffer is checked again as it is made.
        check_size(
            &ctx.limits,
            "element outputs",
            (ne * std::mem::size_of::<ElemOut>()) as u64,
            Some(Access::ReadWrite),
        )?;
        check_size(&ctx.limits, "state download", (3 * 12 * n) as u64, None)?;
        let cap = MAX_SUBSTEPS_PER_SUBMISSION;
        let mut records: Vec<StepRec> = (0..cap)
            .map(|k| StepRec {
                local: k,
                mode: MODE_STEP,
                ..Default::default()
            })
            .collect();
        records.push(StepRec {
            local: 0,
            mode: MODE_EVAL,
            ..Default::default()
        });
        records.push(StepRec {
            local: 0,
            mode: MODE_CONSUME,
            ..Default::default()
        });
        let step = StepUniform::new(&ctx, &records);
        let consistent = model.mass_kind == MassKind::Consistent;
        let plan = consistent
            .then(|| super::chebyshev::plan(model, &net.diag, &net.fixed))
            .transpose()
            .map_err(|e| {
                GpuError::Unsupported(format!(
                    "the mass matrix is not positive definite at slot {} (pivot {:e})",
                    e.slot, e.pivot
                ))
            })?;
        let iter_records = plan
            .as_ref()
            .map_or(vec![IterRec::default()], |p| p.records.clone());
        let iter = DynamicUniform::with_slot(&ctx, "chebyshev coefficients", &iter_records, 2);
        let present = [0, 1, 2, 3].map(|k| net.kinds[k].1 > net.kinds[k].0);
        let solve = if consistent {
            Some((MatvecKernel::new(&ctx)?, ChebyshevKernel::new(&ctx, &iter)?))
        } else {
            None
        };
        let persistent_wg = match path {
            GpuPath::Dispatch => None,
            GpuPath::Auto => super::persistent::applies(&ctx, consistent, ne)
                .then(|| super::persistent::workgroup_size(&ctx, ne, n)),
            GpuPath::Persistent => match super::persistent::unsupported(&ctx, consistent) {
                Some(why) => {
                    return Err(GpuError::Unsupported(format!(
                        "the persistent small-net path: {why}"
                    )));
                }
                None => Some(super::persistent::workgroup_size(&ctx, ne, n)),
            },
        };
        let persistent_kernel = persistent_wg
            .map(|wg| PersistentKernel::new(&ctx, &step, wg).map(|k| (k, wg)))
            .transpose()?;
        let kernels = Kernels {
            element: ElementKernel::new(&ctx, &step, present)?,
            gather: GatherKernel::new(&ctx, &step)?,
            integrate: IntegrateKernel::new(&ctx, &step, consistent)?,
            reduce_e: ReduceElementsKernel::new(&ctx, &step)?,
            reduce_s: ReduceSlotsKernel::new(&ctx, &step)?,
            solve,
            persistent: None,
        };
        let params = Params {
            n_elements: ne as u32,
            n_slots: n as u32,
            n_pins: model.pins.len() as u32,
            n_anchors: model.anchors.len() as u32,
            dt: dt as f32,
            alpha: model.mass_damping as f32,
            half_dt: (0.5 * dt) as f32,
            anchor_dt0: 0.0,
            one: 1.0,
            consistent: consistent as u32,
            inv_theta: plan.as_ref().map_or(0.0, |p| (1.0 / p.theta) as f32),
            substeps: 0,
            kind_begin: Vec4U(net.kinds.map(|k| k.0)),
            kind_end: Vec4U(net.kinds.map(|k| k.1)),
        };
        let any_moving_pin = net.pins.iter().any(|p| p.moving != 0);
        let table_rows = if any_moving_pin { cap as usize } else { 1 };
        let mut table = vec![PinTarget::default(); model.pins.len() * table_rows];
        for (i, p) in model.pins.iter().enumerate() {
            let (x, xd, xdd) = p.target(0.0);
            table[i] = PinTarget {
                xdd: xdd.map(|y| y as f32),
                ..pin_target(x, xd)
            };
        }
        let (q_hi, q_lo) = split_flat(&model.q0);
        let z3 = vec![0.0f32; 3 * n];
        let anchors0: Vec<AnchorTarget> = model
            .anchors
            .iter()
            .map(|a| {
                let t = pin_target(model.q0[a.slot as usize], [0.0; 3]);
                AnchorTarget {
                    p_hi: t.x_hi,
                    p_lo: t.x_lo,
                    pv: [0.0; 3],
                }
            })
            .collect();
        let loads: Vec<LoadInfo> = net.loads.iter().map(|l| l.1).collect();
        let c = &ctx;
        let b = Buffers {
            params: GpuArray::new(c, "params", &[params], true)?,
            elems: GpuArray::new(c, "element params", &net.elems, false)?,
            q_hi: GpuArray::new(c, "q hi", &q_hi, false)?,
            q_lo: GpuArray::new(c, "q lo", &q_lo, false)?,
            v: GpuArray::new(c, "v", &flat(&model.v0), false)?,
            f: GpuArray::new(c, "slot forces", &z3, false)?,
            accel: GpuArray::new(c, "accelerations", &z3, false)?,
            out: GpuArray::new(c, "element outputs", &vec![ElemOut::default(); ne], false)?,
            ediss: GpuArray::new(c, "element dissipation", &vec![[0.0f32; 2]; ne], false)?,
            bad: GpuArray::new(c, "element failure", &vec![NONE; ne], false)?,
            slots: GpuArray::new(c, "slot info", &net.slots, false)?,
            inc: GpuArray::new(c, "incidence", &net.inc, false)?,
            grav: GpuArray::new(c, "gravity load", &net.gravity, false)?,
            loads: GpuArray::new(c, "point loads", &loads, false)?,
            work: GpuArray::new(c, "load work", &vec![[0.0f32; 2]; n], false)?,
            sdiss: GpuArray::new(c, "slot dissipation", &vec![[0.0f32; 2]; n], false)?,
            pins: GpuArray::new(c, "pins", &net.pins, false)?,
            pin_table: GpuArray::new(c, "pin targets", &table, false)?,
            anchors: GpuArray::new(c, "anchors", &net.anchors, false)?,
            anchor_tg: GpuArray::new(c, "anchor targets", &anchors0, false)?,
            anchor_acc: GpuArray::new(
                c,
                "anchor force sums",
                &vec![0.0f32; 6 * model.anchors.len()],
                false,
            )?,
            segs: GpuArray::new(c, "element segments", &net.segs, false)?,
            glist: GpuArray::new(c, "group element list", &net.glist, false)?,
            eseg_out: GpuArray::new(
                c,
                "element segment sums",
                &vec![ElemSegOut::default(); net.segs.len()],
                false,
            )?,
            sseg_out: GpuArray::new(
                c,
                "slot block sums",
                &vec![SlotSegOut::default(); blocks(n)],
                false,
            )?,
            snap_hi: GpuArray::new(c, "snapshot q hi", &z3, false)?,
            snap_lo: GpuArray::new(c, "snapshot q lo", &z3, false)?,
            snap_v: GpuArray::new(c, "snapshot v", &z3, false)?,
            res: GpuArray::new(c, "chebyshev residual", &z3, false)?,
            dir: GpuArray::new(c, "chebyshev direction", &z3, false)?,
            mx: GpuArray::new(c, "mass product", &z3, false)?,
            mv: GpuArray::new(c, "mass times v", &z3, false)?,
            snap_a: GpuArray::new(c, "snapshot accelerations", &z3, false)?,
        };
        let persistent = match persistent_kernel {
            None => None,
            Some((k, wg)) => {
                let g = ctx.checked("persistent bind group", || {
                    k.bind(
                        c,
                        &PersistentBuffers {
                            params: &b.params,
                            elems: &b.elems,
                            q_hi: &b.q_hi,
                            q_lo: &b.q_lo,
                            v: &b.v,
                            out: &b.out,
                            ediss: &b.ediss,
                            bad: &b.bad,
                            slots: &b.slots,
                            inc: &b.inc,
                            grav: &b.grav,
                            loads: &b.loads,
                            f: &b.f,
                            work: &b.work,
                            pins: &b.pins,
                            pin_table: &b.pin_table,
                            anchors: &b.anchors,
                            anchor_tg: &b.anchor_tg,
                            accel: &b.accel,
                            sdiss: &b.sdiss,
                            anchor_acc: &b.anchor_acc,
                            mv: &b.mv,
                        },
                    )
                })?;
                Some((k, g, wg))
            }
        };
        let kernels = Kernels {
            persistent,
            ..kernels
        };
        let groups = ctx.checked("bind groups", || Groups {
            element: kernels.element.bind(
                c,
                &ElementBuffers {
                    params: &b.params,
                    elems: &b.elems,
                    q: &b.q_hi,
                    v: &b.v,
                    out: &b.out,
                    diss: &b.ediss,
                    bad: &b.bad,
                    q_lo: &b.q_lo,
                },
            ),
            gather: kernels.gather.bind(
                c,
                &GatherBuffers {
                    params: &b.params,
                    slots: &b.slots,
                    inc: &b.inc,
                    out: &b.out,
                    grav: &b.grav,
                    loads: &b.loads,
                    v: &b.v,
                    f: &b.f,
                    work: &b.work,
                },
            ),
            integrate: kernels.integrate.bind(
                c,
                &IntegrateBuffers {
                    params: &b.params,
                    slots: &b.slots,
                    pins: &b.pins,
                    pin_table: &b.pin_table,
                    anchors: &b.anchors,
                    anchor_tg: &b.anchor_tg,
                    f: &b.f,
                    q_hi: &b.q_hi,
                    q_lo: &b.q_lo,
                    v: &b.v,
                    accel: &b.accel,
                    diss: &b.sdiss,
                    anchor_acc: &b.anchor_acc,
                    mv: &b.mv,
                },
            ),
            reduce_e: kernels.reduce_e.bind(
                c,
                &ReduceElementBuffers {
                    segs: &b.segs,
                    glist: &b.glist,
                    out: &b.out,
                    diss: &b.ediss,
                    bad: &b.bad,
                    seg_out: &b.eseg_out,
                },
            ),
            reduce_s: kernels.reduce_s.bind(
                c,
                &ReduceSlotBuffers {
                    params: &b.params,
                    slots: &b.slots,
                    pins: &b.pins,
                    pin_table: &b.pin_table,
                    anchors: &b.anchors,
                    anchor_tg: &b.anchor_tg,
                    q_hi: &b.q_hi,
                    q_lo: &b.q_lo,
                    v: &b.v,
                    accel: &b.accel,
                    grav: &b.grav,
                    diss: &b.sdiss,
                    work: &b.work,
                    seg_out: &b.sseg_out,
                    mvs: &b.mx,
                },
            ),
            solve: kernels.solve.as_ref().map(|(mk, ck)| {
                let mvb = |x: &GpuArray<f32>, y: &GpuArray<f32>| {
                    mk.bind(
                        c,
                        &MatvecBuffers {
                            params: &b.params,
                            slots: &b.slots,
                            inc: &b.inc,
                            elems: &b.elems,
                            x,
                            y,
                        },
                    )
                };
                SolveGroups {
                    m_accel: mvb(&b.accel, &b.mx),
                    m_dir: mvb(&b.dir, &b.mx),
                    m_v: mvb(&b.v, &b.mv),
                    m_res: mvb(&b.res, &b.mx),
                    cheb: ck.bind(
                        c,
                        &ChebyshevBuffers {
                            params: &b.params,
                            slots: &b.slots,
                            b: &b.f,
                            mx: &b.mx,
                            v: &b.v,
                            x: &b.accel,
                            r: &b.res,
                            d: &b.dir,
                        },
                    ),
                }
            }),
        })?;
        let rb = b.eseg_out.bytes() + b.sseg_out.bytes() + b.anchor_acc.bytes();
        let readback = Staging::new(c, "reduction read-back", rb)?;
        let download = Staging::new(c, "state download", (3 * 12 * n).max(64 * ne) as u64)?;
        let mut group_counts = vec![0usize; model.groups.len()];
        for e in &model.elements {
            group_counts[e.group as usize] += 1;
        }
        // Before any evaluation the element outputs are zero, as on the CPU backend.
        let stats = vec![GroupStats::default(); group_counts.len()];
        Ok(GpuBackend {
            anchor_target: model
                .anchors
                .iter()
                .map(|a| (model.q0[a.slot as usize], [0.0; 3]))
                .collect(),
            anchor_sum: vec![[0.0; 3]; model.anchors.len()],
            model: model.clone(),
            ctx,
            net,
            kernels,
            groups,
            step,
            iter,
            plan,
            b,
            readback,
            download,
            cap,
            params,
            any_moving_pin,
            dt,
            t: 0.0,
            steps: 0,
            clock: crate::solver::clock::StepClock::ZERO,
            work_loads: 0.0,
            dissipated: 0.0,
            anchor_t0: 0.0,
            anchor_count: 0,
            stats,
            group_counts,
            timing: GpuTiming::default(),
            last_finish: std::cell::Cell::new(0.0),
            chunk_log: None,
        })
    }

    /// Whether lumped substeps run on the persistent small-net kernel.
    pub fn persistent(&self) -> bool {
        self.kernels.persistent.is_some()
    }

    /// The integration path as the run summary states it, with its dispatches.
    pub fn path_description(&self) -> String {
        match &self.kernels.persistent {
            Some((_, _, wg)) => format!(
                "persistent single-workgroup path ({wg} invocations; 1 dispatch per {PERSISTENT_SUBSTEPS} substeps + 2 reductions per submission)"
            ),
            None => format!(
                "multi-dispatch path ({} dispatches per substep)",
                self.dispatches_per_substep()
            ),
        }
    }

    /// Dispatches recorded per substep on the multi-dispatch path.
    pub fn dispatches_per_substep(&self) -> usize {
        let kinds = self.net.kinds.iter().filter(|k| k.1 > k.0).count();
        match &self.plan {
            None => kinds + 2,
            Some(p) => {
                kinds + 5 + 2 * p.iterations as usize + usize::from(self.params.alpha != 0.0)
            }
        }
    }

    /// Time spent in `advance` so far, split into encoding and execution.
    pub fn timing(&self) -> GpuTiming {
        self.timing
    }

    /// Resets the timing counters.
    pub fn reset_timing(&mut self) {
        self.timing = GpuTiming::default();
    }

    /// The consistent-mass solve plan (None for lumped mass).
    pub fn solve_plan(&self) -> Option<&ChebyshevPlan> {
        self.plan.as_ref()
    }

    /// Diagnostics: (right-hand side, accelerations) at the current state, as the last
    /// evaluation left them. The right-hand side is the gathered force plus, for the
    /// consistent mass, the penalty and anchor forces; fixed slots carry the prescribed
    /// accelerations (consistent) or zero (lumped).
    pub fn forces_and_accelerations(&mut self) -> Result<(SlotVectors, SlotVectors), GpuError> {
        self.evaluate()?;
        let n = 3 * self.model.n_slots;
        let got = self.download_f32(&[(&self.b.f, 0..n), (&self.b.accel, 0..n)])?;
        let to3 = |v: &[f32]| -> Vec<[f64; 3]> {
            v.chunks(3)
                .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64])
                .collect()
        };
        Ok((to3(&got[0]), to3(&got[1])))
    }

    /// Ensembles ([`super::ensemble`]): from now on keep every submission's segment and
    /// block sums until [`GpuBackend::take_chunk_sums`], so that a batch can do each
    /// variant's energy bookkeeping over its own segments in the single run's order.
    pub(crate) fn keep_chunk_sums(&mut self) {
        self.chunk_log = Some(Vec::new());
    }

    /// The sums kept since the last call, in submission order.
    pub(crate) fn take_chunk_sums(&mut self) -> Vec<ChunkSums> {
        self.chunk_log
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Evaluates at the current state (as `energies` does) and returns the raw sums.
    pub(crate) fn evaluate_sums(&mut self) -> Result<ChunkSums, GpuError> {
        let r = self.evaluate()?;
        Ok((r.eseg, r.sseg))
    }

    /// Ensembles: makes the model elements `elements` exert no force (EA, EI and damping
    /// zero) and stops the slots `slots`, so that a diverged variant of a batch stays
    /// finite while the others go on; nothing else in the batch changes.
    pub(crate) fn make_inert(
        &mut self,
        elements: std::ops::Range<usize>,
        slots: std::ops::Range<usize>,
    ) {
        for (ie, e) in self.net.elems.iter_mut().enumerate() {
            if elements.contains(&(self.net.order[ie] as usize)) {
                e.ea = 0.0;
                e.ei = 0.0;
                e.beta_axial = 0.0;
                e.beta_bending = 0.0;
            }
        }
        self.b.elems.write(&self.ctx, 0, &self.net.elems);
        let zero = vec![0.0f32; 3 * slots.len()];
        self.b.v.write(&self.ctx, 3 * slots.start, &zero);
    }

    /// The anchor force sums since the last take and the substeps they cover, reset
    /// (ensembles: each variant divides its own slice exactly as
    /// `take_anchor_reactions` does).
    pub(crate) fn take_anchor_sums(&mut self) -> (Vec<[f64; 3]>, u64) {
        let zero = vec![[0.0; 3]; self.anchor_sum.len()];
        let sums = std::mem::replace(&mut self.anchor_sum, zero);
        let count = std::mem::take(&mut self.anchor_count);
        (sums, count)
    }

    /// The adapter in use.
    pub fn adapter(&self) -> String {
        self.ctx.adapter_name()
    }

    /// Time at local substep j of the next submission (the CPU backend's clock).
    fn t_at(&self, j: u64) -> f64 {
        if j == 0 {
            self.t
        } else {
            self.clock.at(self.steps + j, self.dt)
        }
    }

    /// Writes what depends on the clock for the next `k` substeps: the anchor time
    /// origin, the point-load windows and the moving pins' targets.
    fn upload_clock(&mut self, k: u32) {
        self.params.anchor_dt0 = (self.t - self.anchor_t0) as f32;
        self.params.substeps = k;
        self.b.params.write(&self.ctx, 0, &[self.params]);
        if !self.net.loads.is_empty() {
            let ks: Vec<u64> = (0..k as u64).collect();
            let mut loads = Vec::with_capacity(self.net.loads.len());
            for (i, l) in &self.net.loads {
                let m = &self.model.loads[*i];
                let first = ks.partition_point(|&j| self.t_at(j) < m.start) as u32;
                let end = ks.partition_point(|&j| self.t_at(j) < m.end) as u32;
                loads.push(LoadInfo {
                    first,
                    end: end.max(first),
                    ..*l
                });
            }
            self.b.loads.write(&self.ctx, 0, &loads);
        }
        if self.any_moving_pin {
            let np = self.model.pins.len();
            let mut rows = Vec::with_capacity(np * k as usize);
            for j in 0..k as u64 {
                for p in &self.model.pins {
                    let (_, _, xdd) = p.target(self.t_at(j));
                    let t = match p.mode {
                        PinMode::Fixed => self.t_at(j + 1),
                        PinMode::Penalty { .. } => self.t_at(j),
                    };
                    let (x, xd, _) = p.target(t);
                    rows.push(PinTarget {
                        xdd: xdd.map(|y| y as f32),
                        ..pin_target(x, xd)
                    });
                }
            }
            self.b.pin_table.write(&self.ctx, 0, &rows);
        }
    }

    fn substep(&self, pass: &mut wgpu::ComputePass<'_>, rec: u32) {
        let (k, g) = (&self.kernels, &self.groups);
        let step = Some((&self.step as &dyn Records, rec));
        let n = self.params.n_slots;
        k.element
            .dispatch_kinds(pass, &g.element, &self.step, rec, &self.net.kinds);
        k.gather.dispatch(pass, 0, &g.gather, step, n);
        let (Some((mk, ck)), Some(sg), Some(plan)) = (&k.solve, &g.solve, &self.plan) else {
            k.integrate
                .dispatch(pass, PHASE_LUMPED, &g.integrate, step, n);
            return;
        };
        let iter = |i: u32| Some((&self.iter as &dyn Records, i));
        if self.params.alpha != 0.0 && rec < self.cap {
            mk.dispatch(pass, 0, &sg.m_v, None, n);
        }
        k.integrate.dispatch(pass, PHASE_RHS, &g.integrate, step, n);
        mk.dispatch(pass, 0, &sg.m_accel, None, n);
        ck.dispatch(pass, STAGE_INIT, &sg.cheb, iter(0), n);
        for it in 0..plan.iterations {
            mk.dispatch(pass, 0, &sg.m_dir, None, n);
            ck.dispatch(pass, STAGE_ITERATE, &sg.cheb, iter(it), n);
        }
        k.integrate
            .dispatch(pass, PHASE_UPDATE, &g.integrate, step, n);
    }

    /// Consistent mass, energies: M times the synchronised velocity into `mx`.
    fn sync_velocity(&self, pass: &mut wgpu::ComputePass<'_>) {
        if let (Some((mk, ck)), Some(sg)) = (&self.kernels.solve, &self.groups.solve) {
            let n = self.params.n_slots;
            ck.dispatch(pass, STAGE_SYNC, &sg.cheb, Some((&self.iter, 0)), n);
            mk.dispatch(pass, 0, &sg.m_res, None, n);
        }
    }

    fn reductions(&self, pass: &mut wgpu::ComputePass<'_>, rec: u32) {
        let (k, g) = (&self.kernels, &self.groups);
        let step = Some((&self.step as &dyn Records, rec));
        k.reduce_e
            .dispatch(pass, 0, &g.reduce_e, step, self.net.segs.len() as u32);
        k.reduce_s
            .dispatch(pass, 0, &g.reduce_s, step, self.params.n_slots);
    }

    /// Records the read-back copies of the reductions and submits `enc`.
    fn submit_and_read(&self, mut enc: wgpu::CommandEncoder) -> Result<Reduced, GpuError> {
        let b = &self.b;
        let o1 = b.eseg_out.bytes();
        let o2 = o1 + b.sseg_out.bytes();
        b.eseg_out
            .copy_to(&mut enc, 0..b.eseg_out.len(), &self.readback, 0);
        b.sseg_out
            .copy_to(&mut enc, 0..b.sseg_out.len(), &self.readback, o1);
        b.anchor_acc
            .copy_to(&mut enc, 0..b.anchor_acc.len(), &self.readback, o2);
        if !b.anchor_acc.is_empty() {
            b.anchor_acc.clear(&mut enc);
        }
        self.ctx.queue.submit([enc.finish()]);
        let bytes = self.readback.read(&self.ctx, o2 + b.anchor_acc.bytes())?;
        Ok(Reduced {
            eseg: take(&bytes, 0, b.eseg_out.len()),
            sseg: take(&bytes, o1 as usize, b.sseg_out.len()),
            anchor: take(&bytes, o2 as usize, b.anchor_acc.len()),
        })
    }

    fn encoder(&self, label: &str) -> wgpu::CommandEncoder {
        self.ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) })
    }

    /// Group statistics from element segment sums (f64 across segments).
    fn take_stats(&mut self, eseg: &[ElemSegOut]) {
        let ng = self.model.groups.len();
        let mut acc = vec![(0.0f64, f64::NEG_INFINITY, f64::INFINITY); ng];
        for (s, r) in self.net.segs.iter().zip(eseg) {
            let a = &mut acc[s.group as usize];
            a.0 += r.t_sum as f64;
            a.1 = a.1.max(r.t_max as f64);
            a.2 = a.2.min(r.t_min as f64);
        }
        self.stats = (0..ng)
            .map(|g| {
                if self.group_counts[g] == 0 {
                    GroupStats::default()
                } else {
                    GroupStats {
                        mean: acc[g].0 / self.group_counts[g] as f64,
                        max: acc[g].1,
                        min: acc[g].2,
                    }
                }
            })
            .collect();
    }

    /// One submission of k <= cap substeps.
    fn advance_chunk(&mut self, k: u32) -> Result<(), Divergence> {
        let t0 = std::time::Instant::now();
        self.upload_clock(k);
        let mut enc = self.encoder("substeps");
        self.b.q_hi.copy_into(&mut enc, &self.b.snap_hi);
        self.b.q_lo.copy_into(&mut enc, &self.b.snap_lo);
        self.b.v.copy_into(&mut enc, &self.b.snap_v);
        self.b.accel.copy_into(&mut enc, &self.b.snap_a);
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("substeps"),
                timestamp_writes: None,
            });
            match &self.kernels.persistent {
                Some((pk, pg, wg)) => {
                    for first in (0..k).step_by(PERSISTENT_SUBSTEPS as usize) {
                        pk.dispatch(&mut pass, *wg, pg, Some((&self.step, first)), 1);
                    }
                }
                None => {
                    for j in 0..k {
                        self.substep(&mut pass, j);
                    }
                }
            }
            self.reductions(&mut pass, self.cap + 1);
        }
        let t1 = std::time::Instant::now();
        let r = self.submit_and_read(enc).map_err(|e| self.gpu_failure(e))?;
        self.timing.encode += (t1 - t0).as_secs_f64();
        let finish = self.last_finish.get();
        self.timing.finish += finish;
        self.timing.execute += t1.elapsed().as_secs_f64() - finish;
        self.timing.submissions += 1;
        self.timing.substeps += k as u64;
        let first_bad = r
            .eseg
            .iter()
            .filter(|s| s.bad_step != NONE)
            .map(|s| (s.bad_step, s.bad_elem))
            .min();
        if let Some((local, internal)) = first_bad {
            return Err(self.replay_to_failure(local, internal));
        }
        self.dissipated += r.eseg.iter().map(|s| s.dissipated as f64).sum::<f64>()
            + r.sseg.iter().map(|s| s.dissipated as f64).sum::<f64>();
        self.work_loads += r.sseg.iter().map(|s| s.work as f64).sum::<f64>();
        for (i, sum) in self.anchor_sum.iter_mut().enumerate() {
            for c in 0..3 {
                sum[c] += r.anchor[6 * i + c] as f64 - r.anchor[6 * i + 3 + c] as f64;
            }
        }
        self.anchor_count += k as u64;
        if let Some(log) = &mut self.chunk_log {
            log.push((r.eseg.clone(), r.sseg.clone()));
        }
        self.take_stats(&r.eseg);
        self.steps += k as u64;
        self.t = self.clock.at(self.steps, self.dt);
        Ok(())
    }

    fn gpu_failure(&self, e: GpuError) -> Divergence {
        Divergence {
            time: self.t,
            step: self.steps,
            element: 0,
            reason: format!("GPU failure: {e}"),
        }
    }

    /// Restores the submission's start state, replays `local` substeps and describes the
    /// failing element exactly as the CPU backend's scan does.
    fn replay_to_failure(&mut self, local: u32, internal: u32) -> Divergence {
        let mut enc = self.encoder("restore");
        self.b.snap_hi.copy_into(&mut enc, &self.b.q_hi);
        self.b.snap_lo.copy_into(&mut enc, &self.b.q_lo);
        self.b.snap_v.copy_into(&mut enc, &self.b.v);
        self.b.snap_a.copy_into(&mut enc, &self.b.accel);
        self.ctx.queue.submit([enc.finish()]);
        if local > 0
            && let Err(d) = self.advance_chunk(local)
        {
            return d;
        }
        let me = self.net.order[internal as usize] as usize;
        let o = match self
            .evaluate()
            .and_then(|_| self.download_out(internal as usize))
        {
            Ok(o) => o,
            Err(e) => return self.gpu_failure(e),
        };
        let f0 = o.force[0] as f64 + o.force[3] as f64 + o.force[11] as f64;
        let en = o.energy as f64;
        let why = if en.is_finite() && f0.is_finite() {
            format!("strain energy {en:.3e} J exceeds 50 EA L0 (strain of order 10)")
        } else {
            "non-finite force or energy".to_string()
        };
        let e = &self.model.elements[me];
        let cable = self
            .model
            .cables
            .iter()
            .find(|c| c.elements.contains(&me))
            .map_or("?", |c| c.name.as_str());
        let g = &self.model.groups[e.group as usize];
        Divergence {
            time: self.t,
            step: self.steps,
            element: me,
            reason: format!(
                "element {me} (cable \"{cable}\", group \"{}\"): {why}",
                g.name
            ),
        }
    }

    /// Evaluates forces, accelerations and energies at the current state (no update).
    fn evaluate(&mut self) -> Result<Reduced, GpuError> {
        self.upload_clock(1);
        let mut enc = self.encoder("evaluate");
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("evaluate"),
                timestamp_writes: None,
            });
            self.substep(&mut pass, self.cap);
            self.sync_velocity(&mut pass);
            self.reductions(&mut pass, self.cap);
        }
        let r = self.submit_and_read(enc)?;
        // The eval pass does not accumulate reactions; the copy cleared nothing new.
        self.take_stats(&r.eseg);
        Ok(r)
    }

    fn download_f32(
        &self,
        arrays: &[(&GpuArray<f32>, std::ops::Range<usize>)],
    ) -> Result<Vec<Vec<f32>>, GpuError> {
        let mut enc = self.encoder("download");
        let mut at = 0u64;
        let mut spans = Vec::new();
        for (a, r) in arrays {
            a.copy_to(&mut enc, r.clone(), &self.download, at);
            spans.push((at as usize, r.len()));
            at += 4 * r.len() as u64;
        }
        self.ctx.queue.submit([enc.finish()]);
        let bytes = self.download.read(&self.ctx, at)?;
        Ok(spans.iter().map(|&(o, n)| take(&bytes, o, n)).collect())
    }

    fn download_out(&self, i: usize) -> Result<ElemOut, GpuError> {
        let mut enc = self.encoder("download element");
        self.b.out.copy_to(&mut enc, i..i + 1, &self.download, 0);
        self.ctx.queue.submit([enc.finish()]);
        let bytes = self.download.read(&self.ctx, 64)?;
        Ok(take::<ElemOut>(&bytes, 0, 1)[0])
    }

    fn download_state(&self, slots: std::ops::Range<usize>) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let r = 3 * slots.start..3 * slots.end;
        let got = self
            .download_f32(&[
                (&self.b.q_hi, r.clone()),
                (&self.b.q_lo, r.clone()),
                (&self.b.v, r),
            ])
            .unwrap_or_else(|e| panic!("GPU state download failed: {e}"));
        let n = slots.len();
        let q = (0..n)
            .map(|s| [0, 1, 2].map(|c| got[0][3 * s + c] as f64 + got[1][3 * s + c] as f64))
            .collect();
        let v = (0..n)
            .map(|s| [0, 1, 2].map(|c| got[2][3 * s + c] as f64))
            .collect();
        (q, v)
    }
}

impl NetBackend for GpuBackend {
    fn advance(&mut self, steps: u64) -> Result<(), Divergence> {
        let mut left = steps;
        while left > 0 {
            let k = left.min(self.cap as u64) as u32;
            self.advance_chunk(k)?;
            left -= k as u64;
        }
        Ok(())
    }
    fn time(&self) -> f64 {
        self.t
    }
    fn steps_taken(&self) -> u64 {
        self.steps
    }
    fn dt(&self) -> f64 {
        self.dt
    }
    fn positions(&self) -> Vec<[f64; 3]> {
        self.download_state(0..self.model.n_nodes).0
    }
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]) {
        let (q, v) = self.download_state(slot..slot + 1);
        (q[0], v[0])
    }
    fn state(&self) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        self.download_state(0..self.model.n_slots)
    }
    /// Energies at t_n with the synchronised velocity (as the CPU backend reports them).
    fn energies(&mut self) -> Energies {
        match self.evaluate() {
            Ok(r) => Energies {
                kinetic: r.sseg.iter().map(|s| s.kinetic as f64).sum(),
                strain: r.eseg.iter().map(|s| s.energy as f64).sum(),
                gravity: r.sseg.iter().map(|s| s.gravity as f64).sum(),
                penalty: r.sseg.iter().map(|s| s.penalty as f64).sum(),
                work_loads: self.work_loads,
                dissipated: self.dissipated,
            },
            Err(e) => panic!("GPU evaluation failed: {e}"),
        }
    }
    fn group_stats(&self) -> Vec<GroupStats> {
        self.stats.clone()
    }
    fn element_tensions(&self) -> Vec<f64> {
        let ne = self.net.elems.len();
        let mut enc = self.encoder("download tensions");
        self.b.out.copy_to(&mut enc, 0..ne, &self.download, 0);
        self.ctx.queue.submit([enc.finish()]);
        let bytes = self
            .download
            .read(&self.ctx, (64 * ne) as u64)
            .unwrap_or_else(|e| panic!("GPU download failed: {e}"));
        let out: Vec<ElemOut> = take(&bytes, 0, ne);
        let mut t = vec![0.0; ne];
        for (i, o) in out.iter().enumerate() {
            t[self.net.order[i] as usize] = o.tension as f64;
        }
        t
    }
    fn describe(&self) -> String {
        let mass = match &self.plan {
            None => "lumped mass".to_string(),
            Some(p) => format!(
                "consistent mass (Jacobi-Chebyshev, {} iterations, kappa {:.1})",
                p.iterations,
                p.lambda_max / p.lambda_min
            ),
        };
        format!(
            "gpu f32 (two-float positions), {mass}, {}, {}",
            self.path_description(),
            self.adapter()
        )
    }
    fn set_anchor_motion(&mut self, positions: &[[f64; 3]], velocities: &[[f64; 3]]) {
        let mut tg = Vec::with_capacity(positions.len());
        for (i, t) in self.anchor_target.iter_mut().enumerate() {
            *t = (positions[i], velocities[i]);
            let p = pin_target(positions[i], velocities[i]);
            tg.push(AnchorTarget {
                p_hi: p.x_hi,
                p_lo: p.x_lo,
                pv: p.xd,
            });
        }
        self.b.anchor_tg.write(&self.ctx, 0, &tg);
        self.anchor_t0 = self.t;
    }
    fn take_anchor_reactions(&mut self) -> Vec<[f64; 3]> {
        let k = self.anchor_count.max(1) as f64;
        let out = self.anchor_sum.iter().map(|f| f.map(|x| x / k)).collect();
        self.anchor_sum.iter_mut().for_each(|f| *f = [0.0; 3]);
        self.anchor_count = 0;
        out
    }
    fn set_state(&mut self, q: &[[f64; 3]], v: &[[f64; 3]], time: f64, steps: u64) {
        let (hi, lo) = split_flat(q);
        self.b.q_hi.write(&self.ctx, 0, &hi);
        self.b.q_lo.write(&self.ctx, 0, &lo);
        self.b.v.write(&self.ctx, 0, &flat(v));
        self.t = time;
        self.steps = steps;
        self.clock = crate::solver::clock::StepClock::handed(time, steps, self.dt);
        self.anchor_t0 = time;
    }
    fn accumulators(&self) -> (f64, f64) {
        (self.work_loads, self.dissipated)
    }
    fn set_accumulators(&mut self, work_loads: f64, dissipated: f64) {
        self.work_loads = work_loads;
        self.dissipated = dissipated;
    }
}
