//! [`GpuEnsemble`]: many variants of a net advanced together in one set of GPU buffers.
//!
//! The batch is one [`GpuBackend`] on the union model ([`super::union`]), so each substep
//! is the single backend's 3 to 6 dispatches (element per kind present, gather,
//! integrate) whatever the number of variants, and the reductions one pair per
//! submission. What the batch adds is per-variant bookkeeping on the host: energies,
//! dissipation and load work summed over each variant's own reduction segments and
//! blocks in its single run's order, group statistics and tensions sliced from the
//! union's, and divergence isolation.
//!
//! A variant that diverges is reported with exactly its single run's [`Divergence`]
//! (time, step, element, message): the backend replays the batch to the failing step as
//! a single run does, the variant's end state (energies, statistics, tensions, slots) is
//! taken there, and then its elements are made inert and its slots stopped, so it stays
//! finite while the others go on. The others' states are unaffected; only their
//! dissipation and load-work accumulators see the submission split at that step (each
//! submission's f32 Kahan sums are rounded once more), see README "GPU ensembles".

use super::union::{BatchLayout, union_model};
use crate::gpu::backend::{ChunkSums, GpuBackend};
use crate::gpu::context::{GpuContext, GpuError};
use crate::net::model::NetModel;
use crate::solver::backend::{Divergence, Energies, GroupStats, NetBackend};

/// Slot values and rates of one variant.
pub type SlotState = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// The end of one variant that diverged, taken at the failing step.
#[derive(Clone, Debug)]
pub struct DivergedEnd {
    /// Its single run's divergence report.
    pub divergence: Divergence,
    /// Energies at the failing state.
    pub energies: Energies,
    /// Group statistics at the failing state.
    pub group_stats: Vec<GroupStats>,
    /// Element tensions at the failing state (model order).
    pub tensions: Vec<f64>,
    /// Slot values and rates at the failing state.
    pub state: SlotState,
}

/// Many variants of a net on one GPU, stepped together.
pub struct GpuEnsemble {
    backend: GpuBackend,
    layout: BatchLayout,
    work_loads: Vec<f64>,
    dissipated: Vec<f64>,
    diverged: Vec<Option<Box<DivergedEnd>>>,
}

impl GpuEnsemble {
    /// Opens the GPU and uploads every variant (all stepped at `dt`).
    pub fn new(models: &[&NetModel], dt: f64) -> Result<GpuEnsemble, GpuError> {
        GpuEnsemble::with_context(GpuContext::new()?, models, dt)
    }

    /// Uploads every variant to an opened device.
    pub fn with_context(
        ctx: GpuContext,
        models: &[&NetModel],
        dt: f64,
    ) -> Result<GpuEnsemble, GpuError> {
        let (union, layout) = union_model(models)?;
        let mut backend = GpuBackend::with_context(ctx, &union, dt)?;
        backend.keep_chunk_sums();
        let n = models.len();
        Ok(GpuEnsemble {
            backend,
            layout,
            work_loads: vec![0.0; n],
            dissipated: vec![0.0; n],
            diverged: (0..n).map(|_| None).collect(),
        })
    }

    /// Variants in the batch.
    pub fn len(&self) -> usize {
        self.layout.variants.len()
    }

    /// True for an empty batch (never: [`GpuEnsemble::new`] refuses one).
    pub fn is_empty(&self) -> bool {
        self.layout.variants.is_empty()
    }

    /// Where each variant lives in the union.
    pub fn layout(&self) -> &BatchLayout {
        &self.layout
    }

    /// The batch's backend (timing, adapter, description).
    pub fn backend(&self) -> &GpuBackend {
        &self.backend
    }

    /// Substeps taken by the batch.
    pub fn steps_taken(&self) -> u64 {
        self.backend.steps_taken()
    }

    /// Simulated time of the batch [s].
    pub fn time(&self) -> f64 {
        self.backend.time()
    }

    /// The end of variant `j` if it diverged.
    pub fn diverged(&self, j: usize) -> Option<&DivergedEnd> {
        self.diverged[j].as_deref()
    }

    /// Adds each submission's sums to each variant's accumulators, as the single backend
    /// adds them to its own: the variant's segments then its blocks, in order, in f64.
    fn book(&mut self, sums: Vec<ChunkSums>) {
        for (eseg, sseg) in sums {
            for (j, r) in self.layout.variants.iter().enumerate() {
                let e = &eseg[r.segments.clone()];
                let s = &sseg[r.blocks.clone()];
                self.dissipated[j] += e.iter().map(|x| x.dissipated as f64).sum::<f64>()
                    + s.iter().map(|x| x.dissipated as f64).sum::<f64>();
                self.work_loads[j] += s.iter().map(|x| x.work as f64).sum::<f64>();
            }
        }
    }

    /// Advances every variant by `steps` substeps. A variant that diverges on the way is
    /// taken out (see the module doc); returns the variants that diverged in this call.
    pub fn advance(&mut self, steps: u64) -> Result<Vec<usize>, GpuError> {
        let target = self.backend.steps_taken() + steps;
        let mut newly = Vec::new();
        while self.backend.steps_taken() < target {
            let left = target - self.backend.steps_taken();
            let result = self.backend.advance(left);
            let sums = self.backend.take_chunk_sums();
            self.book(sums);
            if let Err(d) = result {
                let j = self.take_out(d)?;
                newly.push(j);
            }
        }
        Ok(newly)
    }

    /// Records the end of the variant that owns the failing element and makes it inert.
    fn take_out(&mut self, d: Divergence) -> Result<usize, GpuError> {
        if d.reason.starts_with("GPU failure") {
            return Err(GpuError::Device(d.reason));
        }
        let j = self
            .layout
            .variants
            .iter()
            .position(|r| r.elements.contains(&d.element))
            .expect("the failing element belongs to a variant");
        let r = self.layout.variants[j].clone();
        let local = d.element - r.elements.start;
        // The message names the union element; the single run names its own.
        let reason = match d.reason.strip_prefix(&format!("element {} ", d.element)) {
            Some(rest) => format!("element {local} {rest}"),
            None => d.reason.clone(),
        };
        let divergence = Divergence {
            element: local,
            reason,
            ..d
        };
        let energies = self.energies()?.swap_remove(j);
        let end = DivergedEnd {
            divergence,
            energies,
            group_stats: self.group_stats().swap_remove(j),
            tensions: self.element_tensions().swap_remove(j),
            state: self.state(j),
        };
        self.diverged[j] = Some(Box::new(end));
        self.backend.make_inert(r.elements, r.padded);
        Ok(j)
    }

    /// Energies of every variant at the current state (one evaluation of the batch),
    /// each with its own load work and dissipation.
    pub fn energies(&mut self) -> Result<Vec<Energies>, GpuError> {
        let (eseg, sseg) = self.backend.evaluate_sums()?;
        Ok(self
            .layout
            .variants
            .iter()
            .enumerate()
            .map(|(j, r)| {
                let e = &eseg[r.segments.clone()];
                let s = &sseg[r.blocks.clone()];
                Energies {
                    kinetic: s.iter().map(|x| x.kinetic as f64).sum(),
                    strain: e.iter().map(|x| x.energy as f64).sum(),
                    gravity: s.iter().map(|x| x.gravity as f64).sum(),
                    penalty: s.iter().map(|x| x.penalty as f64).sum(),
                    work_loads: self.work_loads[j],
                    dissipated: self.dissipated[j],
                }
            })
            .collect())
    }

    /// Group tension statistics of every variant, as of the last submission or evaluation.
    pub fn group_stats(&self) -> Vec<Vec<GroupStats>> {
        let all = self.backend.group_stats();
        self.layout
            .variants
            .iter()
            .map(|r| all[r.groups.clone()].to_vec())
            .collect()
    }

    /// Element tensions of every variant (each in its model order).
    pub fn element_tensions(&self) -> Vec<Vec<f64>> {
        let all = self.backend.element_tensions();
        self.layout
            .variants
            .iter()
            .map(|r| all[r.elements.clone()].to_vec())
            .collect()
    }

    /// Slot values and rates of variant `j`.
    pub fn state(&self, j: usize) -> SlotState {
        let (q, v) = self.backend.state();
        let r = &self.layout.variants[j].slots;
        (q[r.clone()].to_vec(), v[r.clone()].to_vec())
    }

    /// Replaces the whole batch's state and clock (one upload): `q` and `v` hold every
    /// variant's slots in its range of the union, padding included.
    pub fn set_union_state(&mut self, q: &[[f64; 3]], v: &[[f64; 3]], time: f64, steps: u64) {
        self.backend.set_state(q, v, time, steps);
    }

    /// Sets variant `j`'s energy accumulators (load work, dissipated) [J].
    pub fn set_accumulators(&mut self, j: usize, work_loads: f64, dissipated: f64) {
        self.work_loads[j] = work_loads;
        self.dissipated[j] = dissipated;
    }

    /// Variant `j`'s energy accumulators (load work, dissipated) [J].
    pub fn accumulators(&self, j: usize) -> (f64, f64) {
        (self.work_loads[j], self.dissipated[j])
    }

    /// Sets the anchor motion of every anchor of the union (one upload), in union order.
    pub fn set_anchor_motion(&mut self, positions: &[[f64; 3]], velocities: &[[f64; 3]]) {
        self.backend.set_anchor_motion(positions, velocities);
    }

    /// Each variant's anchor force sums since the last take, and the substeps they cover
    /// (the same for every variant), reset.
    pub fn take_anchor_sums(&mut self) -> (Vec<Vec<[f64; 3]>>, u64) {
        let (sums, count) = self.backend.take_anchor_sums();
        let per = self
            .layout
            .variants
            .iter()
            .map(|r| sums[r.anchors.clone()].to_vec())
            .collect();
        (per, count)
    }

    /// Takes variant `j` out of the batch for good (its run ended): its elements are made
    /// inert and its slots stopped, so it cannot diverge while the others go on.
    pub fn retire(&mut self, j: usize) {
        if self.diverged[j].is_none() {
            let r = self.layout.variants[j].clone();
            self.backend.make_inert(r.elements, r.padded);
        }
    }

    /// Slot values and rates of every variant (one download).
    pub fn states(&self) -> Vec<SlotState> {
        let (q, v) = self.backend.state();
        self.layout
            .variants
            .iter()
            .map(|r| (q[r.slots.clone()].to_vec(), v[r.slots.clone()].to_vec()))
            .collect()
    }
}
