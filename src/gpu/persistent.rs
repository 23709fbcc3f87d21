//! The persistent small-net kernel (shaders/persistent.wgsl): one workgroup runs all K
//! substeps of a submission in ONE dispatch, instead of three dispatches per substep.
//!
//! Why: on a small net the cost of a substep is the fixed cost of its dependent
//! dispatches (launch, the barrier between them, the driver's bookkeeping), not the
//! work: 104 us per substep on lavapipe for a 16-element cable, and on a discrete GPU a
//! few us per dependent dispatch, which alone exceeds the 16.5 us per substep that 1e8
//! element-steps/s at 1650 elements allows. Inside one workgroup the invocations
//! synchronise with `storageBarrier`, which costs far less than a dispatch boundary, so
//! a workgroup can loop over the substeps itself. WGSL has no barrier across workgroups,
//! so the whole net must be one workgroup's work: the path is for nets up to
//! [`MAX_ELEMENTS`].
//!
//! The kernel calls the very functions of the multi-dispatch kernels (the shared
//! shaders/*_body.wgsl) with the same substep index and mode, so the results are
//! bit-identical (tests/gpu/persistent.rs checks it).
//!
//! A dispatch runs at most [`PERSISTENT_SUBSTEPS`] (512) substeps; a submission of K
//! records ceil(K / 512) of them. Measured on lavapipe: with all 4096 substeps of a
//! submission in one dispatch, the taut string left the multi-dispatch path's state from
//! ~3600 substeps on (reproducibly; up to 3500 it was bit-identical), as if the loop had
//! stopped ~460 substeps short; in dispatches of 512 it is bit-identical over full
//! 4096-substep submissions. The cause inside lavapipe was not found. Bounded
//! dispatches also stay far below any driver's watchdog.
//!
//! What it covers and what falls back to the multi-dispatch path: lumped mass with every
//! element kind, pins (fixed and penalty, moving targets through the per-substep pin
//! table), anchors and their moving targets, point loads with their windows, mass
//! damping, the divergence flags and their replay, and the reductions (which run after
//! the loop as their own two dispatches, as in the multi-dispatch path). Energy and
//! diagnostic evaluations (`MODE_EVAL`) use the multi-dispatch kernels (one substep, the
//! same functions). The consistent mass falls back: its Jacobi-Chebyshev solve is ~40
//! matvec/update stages per substep, i.e. 40 more barriers, and its own kernels are not
//! shared bodies yet. So do nets above [`MAX_ELEMENTS`], and adapters whose limits are
//! below what the kernel binds ([`STORAGE_BUFFERS`] storage buffers per stage).

use super::buffers::StepUniform;
use super::context::{GpuContext, GpuError};
use super::kernel::{Kernel, Spec, bindings};
use super::layout::*;

bindings! {
    /// Every buffer of the element, gather and integrate kernels, once (group 0, in
    /// binding order; the names are the shared bodies').
    pub struct PersistentBuffers {
        /// Net parameters (`substeps`: K of this submission).
        params: Uniform<Params>,
        /// Element parameters.
        elems: Read<ElemParams>,
        /// Values, high part.
        q_hi: ReadWrite<f32>,
        /// Values, low part.
        q_lo: ReadWrite<f32>,
        /// Rates.
        v: ReadWrite<f32>,
        /// Element outputs.
        out: ReadWrite<ElemOut>,
        /// Element dissipation accumulators.
        ediss: ReadWrite<[f32; 2]>,
        /// First failing local substep per element.
        bad: ReadWrite<u32>,
        /// Slot data.
        slots: Read<SlotInfo>,
        /// Incidence list.
        inc: Read<u32>,
        /// Gravity load per slot.
        grav: Read<f32>,
        /// Point loads.
        loads: Read<LoadInfo>,
        /// Slot forces.
        f: ReadWrite<f32>,
        /// Load work accumulators.
        work: ReadWrite<[f32; 2]>,
        /// Pins.
        pins: Read<PinInfo>,
        /// Pin targets (a row per substep for moving pins).
        pin_table: Read<PinTarget>,
        /// Anchors.
        anchors: Read<AnchorInfo>,
        /// Anchor targets.
        anchor_tg: Read<AnchorTarget>,
        /// Accelerations (only written in MODE_EVAL, which this kernel never runs).
        accel: ReadWrite<f32>,
        /// Slot dissipation accumulators.
        sdiss: ReadWrite<[f32; 2]>,
        /// Anchor force sums.
        anchor_acc: ReadWrite<f32>,
        /// M v (consistent mass only; bound because the shared body names it).
        mv: Read<f32>,
    }
}

/// Largest net (elements) the automatic choice runs on the persistent path.
///
/// The path trades parallelism for dispatches: one workgroup (one SM of a GPU, one CPU
/// thread on lavapipe) does all the work. On an H100 an SM does ~450 GFLOP/s f32 at its
/// FMA peak; at a realistic ~30% of it the element kernel (~700 flops) runs ~2e8
/// elements/s on one SM, so 2048 elements cost ~10 us per substep, against >= 3 x ~4 us
/// of dependent dispatches on the multi-dispatch path (which uses all SMs but pays the
/// fixed cost): the persistent path pays up to about this size and stops paying at a
/// few thousand. Estimated, not measured (no GPU was lent). Lavapipe's crossover is
/// lower, see [`MAX_ELEMENTS_SOFTWARE`].
pub const MAX_ELEMENTS: usize = 2048;

/// The same limit on a software adapter (lavapipe): there a workgroup is one CPU thread
/// while the multi-dispatch kernels use every core, and lavapipe runs a kernel with
/// barriers as coroutines, so the persistent path costs ~7 us per element-step against
/// ~2 us plus ~190 us per substep of fixed cost (measured side by side, `hoopsim bench
/// --backend gpu`, 16 / 256 / 1650 elements, load ~18): the crossover is near 35
/// elements.
pub const MAX_ELEMENTS_SOFTWARE: usize = 32;

/// Storage buffers per shader stage the kernel binds.
pub const STORAGE_BUFFERS: u32 = 21;

/// Which integration path the GPU backend takes for lumped-mass substeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpuPath {
    /// Persistent where it applies ([`applies`]), else multi-dispatch.
    Auto,
    /// Always the persistent kernel (refused where it cannot run).
    Persistent,
    /// Always the element / gather / integrate dispatches.
    Dispatch,
}

/// Why the persistent kernel cannot run this net on this adapter (None: it can).
pub fn unsupported(ctx: &GpuContext, consistent: bool) -> Option<String> {
    if consistent {
        return Some(
            "the consistent mass's Chebyshev solve runs on the multi-dispatch path".into(),
        );
    }
    let have = ctx.limits.max_storage_buffers_per_shader_stage;
    if have < STORAGE_BUFFERS {
        return Some(format!(
            "the adapter allows {have} storage buffers per stage; the persistent kernel binds {STORAGE_BUFFERS}"
        ));
    }
    None
}

/// Whether [`GpuPath::Auto`] takes the persistent kernel for `elements` elements.
pub fn applies(ctx: &GpuContext, consistent: bool, elements: usize) -> bool {
    let limit = if ctx.is_software() {
        MAX_ELEMENTS_SOFTWARE
    } else {
        MAX_ELEMENTS
    };
    elements <= limit && unsupported(ctx, consistent).is_none()
}

/// Invocations of the workgroup: enough for one item (element or slot) each up to the
/// adapter's limit (and 1024), a multiple of 32 (a warp / SIMD width multiple).
pub fn workgroup_size(ctx: &GpuContext, elements: usize, slots: usize) -> u32 {
    let cap = ctx
        .limits
        .max_compute_invocations_per_workgroup
        .min(ctx.limits.max_compute_workgroup_size_x)
        .min(1024);
    let want = elements.max(slots).max(1).next_power_of_two().max(32) as u32;
    want.min(cap)
}

/// The persistent pipeline (one, with its workgroup size as the `PWG` override).
pub type PersistentKernel = Kernel<PersistentBuffers<'static>>;

impl PersistentKernel {
    /// Compiles the kernel with `invocations` per workgroup; a dispatch runs the
    /// substeps from its step record's `local` on (at most [`PERSISTENT_SUBSTEPS`]).
    pub fn new(
        ctx: &GpuContext,
        step: &StepUniform,
        invocations: u32,
    ) -> Result<PersistentKernel, GpuError> {
        Kernel::compile(
            ctx,
            Spec {
                name: "persistent",
                groups: &[Some(&step.layout)],
                variants: Some(("PWG", &[invocations])),
                per_workgroup: 1,
            },
        )
    }
}
