//! Antenna deployments as one GPU batch: every variant runs its own single-run code
//! (`execute_with`: the fold on the CPU, `AntennaSim`'s macro steps with the truss on the
//! host, the run loop, the outcomes) on a thread of its own against a [`VariantNet`],
//! and this coordinator serves all the views from one [`GpuEnsemble`].
//!
//! Each macro step of the batch is then: every variant steps its truss on the host (on
//! its own thread, so the variants' truss steps run on every core; each variant computes
//! alone, so the result does not depend on the scheduling), aims its anchors and asks
//! for the next K substeps; once every running variant has asked, the coordinator writes
//! all the anchor motions into the batch in **one upload**, runs the K substeps of the
//! whole batch as **one submission** (the single backend's dispatches per substep), and
//! hands each variant its slice of the **one readback** (anchor force sums, group
//! statistics, reductions). Energy evaluations at the output times are collective the
//! same way; tensions and states at the end come from one download of the batch.
//!
//! Why each variant equals its own `hoopsim run --backend gpu`: its host code is that
//! run's code, and every value the view returns is the one the single backend computes
//! (the union's kernels compute each variant's elements and slots as its single run does,
//! see [`super::union`]; the view sums its anchor forces per submission and divides by
//! the substep count as `GpuBackend` does). The batch only runs an operation when every
//! running variant asked for it, so no variant sees an operation its single run did not
//! make: a variant that ends early (its truss diverged, an interrupt) reads its end and
//! leaves before the others go on, and is then made inert. Mixed requests (one variant's
//! final energy check while the others want substeps) are served evaluation first, with
//! no anchor upload, so the substeps see their own anchor motion. The one departure is a
//! net divergence: its submission is replayed to the failing substep and the rest of the
//! macro step is a second submission, so the other variants' anchor force sums of that
//! macro step are rounded once more (see README "GPU ensembles").

use super::batch::{GpuEnsemble, SlotState};
use super::runner::BatchRun;
use super::variant_net::{AnchorMotion, Reply, Request, VariantNet};
use crate::error::HoopError;
use crate::gpu::context::{GpuContext, GpuError};
use crate::solver::backend::NetBackend;
use crate::solver::prepare::Prepared;
use crate::solver::run::{Outcome, RunOptions, execute_with};
use std::sync::atomic::AtomicBool;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Instant;

/// Where the wall time of an antenna batch went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HostShare {
    /// From the start until the first collective round (the variants' folds) [s].
    pub startup: f64,
    /// In batch operations (uploads, submissions, readbacks, downloads) [s].
    pub gpu: f64,
    /// Collective rounds run.
    pub rounds: u64,
    /// Host wall time of the variants between a collective reply and their next
    /// request, summed over the variants (the truss steps and the run loop) [s].
    pub variant_busy: f64,
    /// The variants' thread CPU time over the same spans, summed [s].
    pub variant_cpu: f64,
}

/// A collective request waiting for the round.
enum Collective {
    Advance(u64, Option<AnchorMotion>),
    Energies(Option<AnchorMotion>),
}

struct Coordinator<'a> {
    ens: GpuEnsemble,
    preps: &'a [&'a Prepared],
    replies: Vec<Sender<Reply>>,
    live: Vec<bool>,
    pending: Vec<Option<Collective>>,
    starts: Vec<Option<SlotState>>,
    clock: Option<(f64, u64)>,
    started: bool,
    anchors: (Vec<[f64; 3]>, Vec<[f64; 3]>),
    tensions: Option<Vec<Vec<f64>>>,
    states: Option<Vec<SlotState>>,
    share: HostShare,
}

fn out_of_step(what: String) -> HoopError {
    HoopError::Gpu(GpuError::Unsupported(format!(
        "antenna ensemble out of step: {what}"
    )))
}

impl Coordinator<'_> {
    fn reply(&self, j: usize, r: Reply) {
        // A variant thread that is gone has ended; nothing waits for this answer.
        let _ = self.replies[j].send(r);
    }

    /// Writes the variants' start states (one upload) before the first operation.
    fn start(&mut self) -> Result<(), HoopError> {
        if self.started {
            return Ok(());
        }
        self.started = true;
        let (time, steps) = self.clock.unwrap_or((0.0, 0));
        let layout = self.ens.layout().clone();
        let n = layout.variants.last().map_or(0, |r| r.padded.end);
        let (mut q, mut v) = (vec![[0.0; 3]; n], vec![[0.0; 3]; n]);
        for (j, r) in layout.variants.iter().enumerate() {
            let m = &self.preps[j].model;
            match &self.starts[j] {
                Some((sq, sv)) => {
                    q[r.slots.clone()].copy_from_slice(sq);
                    v[r.slots.clone()].copy_from_slice(sv);
                }
                // No fold (a net-only scenario): the model's own start, as a single
                // GpuBackend uploads it (initial velocities included).
                None => {
                    q[r.slots.clone()].copy_from_slice(&m.q0);
                    v[r.slots.clone()].copy_from_slice(&m.v0);
                }
            }
        }
        let t0 = Instant::now();
        self.ens.set_union_state(&q, &v, time, steps);
        // Variants that ended before the start (a fold that diverged) stay out.
        for j in 0..self.live.len() {
            if !self.live[j] {
                self.ens.retire(j);
            }
        }
        self.share.gpu += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// The running variants whose net is still in the batch.
    fn stepping(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.live.len()).filter(|&j| self.live[j] && self.ens.diverged(j).is_none())
    }

    fn handle(&mut self, j: usize, req: Request) -> Result<(), HoopError> {
        let diverged = self.ens.diverged(j).cloned();
        match req {
            Request::SetState { q, v, time, steps } => {
                if self.started {
                    return Err(out_of_step(format!(
                        "variant {j} set its state after the batch started"
                    )));
                }
                if self.clock.is_some_and(|c| c != (time, steps)) {
                    return Err(out_of_step(format!(
                        "variant {j} starts at t = {time} s, another variant at a different time"
                    )));
                }
                self.clock = Some((time, steps));
                self.starts[j] = Some((q, v));
            }
            Request::SetAccumulators(w, d) => self.ens.set_accumulators(j, w, d),
            Request::Advance { .. } | Request::Energies { .. } if diverged.is_some() => {
                // Its single run stopped at the failing substep: everything is read there.
                let d = diverged.expect("checked");
                let r = match req {
                    Request::Energies { .. } => Reply::Energies {
                        energies: d.energies,
                        stats: d.group_stats,
                    },
                    _ => Reply::Advanced {
                        result: Err(d.divergence.clone()),
                        stats: d.group_stats,
                        anchor_sums: Vec::new(),
                        anchor_count: 0,
                        time: d.divergence.time,
                        steps: d.divergence.step,
                        accumulators: (d.energies.work_loads, d.energies.dissipated),
                    },
                };
                self.reply(j, r);
            }
            Request::Advance { steps, anchors } => {
                self.pending[j] = Some(Collective::Advance(steps, anchors))
            }
            Request::Energies { anchors } => self.pending[j] = Some(Collective::Energies(anchors)),
            Request::Tensions => {
                let t = match diverged {
                    Some(d) => d.tensions,
                    None => {
                        self.start()?;
                        if self.tensions.is_none() {
                            let t0 = Instant::now();
                            self.tensions = Some(self.ens.element_tensions());
                            self.share.gpu += t0.elapsed().as_secs_f64();
                        }
                        self.tensions.as_ref().expect("downloaded")[j].clone()
                    }
                };
                self.reply(j, Reply::Tensions(t));
            }
            Request::State => {
                let s = match diverged {
                    Some(d) => d.state,
                    None => {
                        self.start()?;
                        if self.states.is_none() {
                            let t0 = Instant::now();
                            self.states = Some(self.ens.states());
                            self.share.gpu += t0.elapsed().as_secs_f64();
                        }
                        self.states.as_ref().expect("downloaded")[j].clone()
                    }
                };
                self.reply(j, Reply::State(s));
            }
            Request::Done {
                startup,
                busy,
                busy_cpu,
            } => {
                self.live[j] = false;
                self.pending[j] = None;
                self.share.startup = self.share.startup.max(startup);
                self.share.variant_busy += busy;
                self.share.variant_cpu += busy_cpu;
                if self.started {
                    self.ens.retire(j);
                    self.states = None;
                }
            }
        }
        Ok(())
    }

    /// Every variant still stepping has a collective request waiting.
    fn ready(&self) -> bool {
        let mut any = false;
        for j in self.stepping() {
            if self.pending[j].is_none() {
                return false;
            }
            any = true;
        }
        any
    }

    /// Uploads the anchor motions carried by `group`'s requests. Every other variant
    /// still stepping must bring its own motion with its next operation (the upload
    /// restarts every anchor's motion at the current time).
    fn upload_anchors(
        &mut self,
        group: &[usize],
        motions: Vec<AnchorMotion>,
    ) -> Result<(), HoopError> {
        if motions.is_empty() {
            return Ok(());
        }
        if motions.len() != group.len() {
            return Err(out_of_step(
                "some variants set new anchor motions, others not".into(),
            ));
        }
        let layout = self.ens.layout().clone();
        for r in &layout.variants {
            // A variant that ended keeps its anchors where they are.
            self.anchors.1[r.anchors.clone()].fill([0.0; 3]);
        }
        for (&j, (p, v)) in group.iter().zip(motions) {
            let r = layout.variants[j].anchors.clone();
            self.anchors.0[r.clone()].copy_from_slice(&p);
            self.anchors.1[r].copy_from_slice(&v);
        }
        for j in self.stepping() {
            let carries = matches!(
                &self.pending[j],
                Some(Collective::Advance(_, Some(_)) | Collective::Energies(Some(_)))
            );
            if !group.contains(&j) && !carries && !layout.variants[j].anchors.is_empty() {
                return Err(out_of_step(format!(
                    "variant {j} waits without a new anchor motion while others set theirs"
                )));
            }
        }
        self.ens.set_anchor_motion(&self.anchors.0, &self.anchors.1);
        Ok(())
    }

    /// One collective operation: the energy evaluations when any is waiting (served
    /// first), else the substeps.
    fn round(&mut self) -> Result<(), HoopError> {
        self.start()?;
        let t0 = Instant::now();
        self.share.rounds += 1;
        let energies: Vec<usize> = self
            .stepping()
            .filter(|&j| matches!(self.pending[j], Some(Collective::Energies(_))))
            .collect();
        let group: Vec<usize> = if energies.is_empty() {
            self.stepping().collect()
        } else {
            energies
        };
        let mut motions = Vec::new();
        let mut steps = None;
        for &j in &group {
            let (s, a) = match self.pending[j].take().expect("ready") {
                Collective::Advance(s, a) => (Some(s), a),
                Collective::Energies(a) => (None, a),
            };
            if steps.is_some() && s != steps {
                return Err(out_of_step(format!(
                    "variant {j} asks for {s:?} substeps, another for {steps:?}"
                )));
            }
            steps = s;
            motions.extend(a);
        }
        self.upload_anchors(&group, motions)?;
        self.tensions = None;
        match steps {
            None => {
                let e = self.ens.energies()?;
                let stats = self.ens.group_stats();
                for &j in &group {
                    let r = Reply::Energies {
                        energies: e[j],
                        stats: stats[j].clone(),
                    };
                    self.reply(j, r);
                }
            }
            Some(k) => {
                self.states = None;
                self.ens.advance(k)?;
                let (sums, count) = self.ens.take_anchor_sums();
                let stats = self.ens.group_stats();
                for (j, anchor_sums) in sums.into_iter().enumerate() {
                    if !group.contains(&j) {
                        continue;
                    }
                    let r = match self.ens.diverged(j) {
                        Some(d) => Reply::Advanced {
                            result: Err(d.divergence.clone()),
                            stats: d.group_stats.clone(),
                            anchor_sums,
                            anchor_count: count,
                            time: d.divergence.time,
                            steps: d.divergence.step,
                            accumulators: (d.energies.work_loads, d.energies.dissipated),
                        },
                        None => Reply::Advanced {
                            result: Ok(()),
                            stats: stats[j].clone(),
                            anchor_sums,
                            anchor_count: count,
                            time: self.ens.time(),
                            steps: self.ens.steps_taken(),
                            accumulators: self.ens.accumulators(j),
                        },
                    };
                    self.reply(j, r);
                }
            }
        }
        self.share.gpu += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Serves the variants until every one has ended.
    fn serve(&mut self, rx: &Receiver<(usize, Request)>) -> Result<(), HoopError> {
        while self.live.iter().any(|l| *l) {
            let Ok((j, req)) = rx.recv() else { break };
            self.handle(j, req)?;
            if self.ready() {
                self.round()?;
            }
        }
        Ok(())
    }
}

/// Runs prepared antenna scenarios (checked alike by the caller: one dt, one macro step,
/// one schedule) as one GPU batch, each to the outcome of its own `execute_with` on a
/// single GPU backend (no recording, no fold cache).
pub(super) fn run_antenna_batch(
    ctx: GpuContext,
    preps: &[&Prepared],
    interrupt: &AtomicBool,
) -> Result<BatchRun, HoopError> {
    let built = Instant::now();
    let models: Vec<_> = preps.iter().map(|p| &p.model).collect();
    let ens = GpuEnsemble::with_context(ctx, &models, preps[0].dt)?;
    let build_wall = built.elapsed().as_secs_f64();
    let describe = ens.backend().describe();
    let start = Instant::now();
    let n = preps.len();
    let (tx, rx) = channel();
    let mut replies = Vec::with_capacity(n);
    let mut views = Vec::with_capacity(n);
    for (j, p) in preps.iter().enumerate() {
        let (rtx, rrx) = channel();
        replies.push(rtx);
        let m = &p.model;
        let counts = (m.n_nodes, m.groups.len(), m.anchors.len());
        views.push(VariantNet::new(
            j,
            (tx.clone(), rrx),
            describe.clone(),
            p.dt,
            counts,
        ));
    }
    drop(tx);
    let anchors = ens.layout().variants.last().map_or(0, |r| r.anchors.end);
    let mut anchor_p = vec![[0.0; 3]; anchors];
    for (r, p) in ens.layout().variants.iter().zip(preps) {
        for (i, a) in p.model.anchors.iter().enumerate() {
            anchor_p[r.anchors.start + i] = p.model.q0[a.slot as usize];
        }
    }
    let mut co = Coordinator {
        ens,
        preps,
        replies,
        live: vec![true; n],
        pending: (0..n).map(|_| None).collect(),
        starts: vec![None; n],
        clock: None,
        started: false,
        anchors: (anchor_p, vec![[0.0; 3]; anchors]),
        tensions: None,
        states: None,
        share: HostShare::default(),
    };
    let (served, results) = std::thread::scope(|scope| {
        let handles: Vec<_> = views
            .into_iter()
            .zip(preps)
            .enumerate()
            .map(|(j, (mut net, &p))| {
                std::thread::Builder::new()
                    .name(format!("ensemble variant {j}"))
                    .stack_size(8 << 20)
                    .spawn_scoped(scope, move || {
                        execute_with(p, &mut net, None, interrupt, false, &RunOptions::default())
                    })
            })
            .collect();
        let served = co.serve(&rx);
        // On an error the views' requests go unanswered: closing the channels ends them.
        co.replies.clear();
        drop(rx);
        let results: Vec<_> = handles
            .into_iter()
            .map(|h| match h {
                Ok(h) => h
                    .join()
                    .map_err(|_| "the variant's thread panicked".to_string()),
                Err(e) => Err(format!("cannot start the variant's thread: {e}")),
            })
            .collect();
        (served, results)
    });
    served?;
    let mut outcomes = Vec::with_capacity(n);
    let mut failures = Vec::with_capacity(n);
    for r in results {
        match r {
            Ok(Ok(s)) if matches!(s.outcome, Outcome::Interrupted) => {
                outcomes.push(None);
                failures.push(None);
            }
            Ok(Ok(s)) => {
                outcomes.push(Some(s.outcomes));
                failures.push(None);
            }
            Ok(Err(e)) => {
                outcomes.push(None);
                failures.push(Some(e.to_string()));
            }
            Err(e) => {
                outcomes.push(None);
                failures.push(Some(e));
            }
        }
    }
    Ok(BatchRun {
        outcomes,
        failures,
        steps: co.ens.steps_taken(),
        wall: start.elapsed().as_secs_f64(),
        build_wall,
        describe,
        host: Some(co.share),
    })
}
