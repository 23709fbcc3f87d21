//! [`VariantNet`]: one variant's view of a GPU batch as a [`NetBackend`], so that the
//! variant's own single-run code (`execute_with`: the fold, `AntennaSim`, the run loop,
//! the outcomes) runs unchanged on a thread of its own while its net lives in the batch.
//!
//! What the view keeps itself, exactly as `GpuBackend` keeps it: the clock, the group
//! statistics of the last evaluation, the anchor motion set for the next substeps, the
//! anchor force sums and their substep count, the energy accumulators. What needs the
//! GPU is a request to the batch's coordinator ([`super::antenna`]): an advance or an
//! energy evaluation is collective (the coordinator runs it once for every variant when
//! all have asked), the downloads (tensions, the state) are served from one download of
//! the whole batch. The anchor motion travels with the next collective request, so every
//! variant's motion reaches the GPU in one upload.

use super::batch::SlotState;
use crate::solver::backend::{Divergence, Energies, GroupStats, NetBackend};
use std::cell::RefCell;
use std::sync::mpsc::{Receiver, Sender};
use std::time::Instant;

/// Anchor positions and velocities of one variant (its anchors in its order).
pub(super) type AnchorMotion = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// What a variant asks of the batch.
pub(super) enum Request {
    /// Its start state (the fold or a resume) and clock; no reply.
    SetState {
        q: Vec<[f64; 3]>,
        v: Vec<[f64; 3]>,
        time: f64,
        steps: u64,
    },
    /// Its energy accumulators (load work, dissipated); no reply.
    SetAccumulators(f64, f64),
    /// Collective: `steps` substeps, after uploading the anchor motion when given.
    Advance {
        steps: u64,
        anchors: Option<AnchorMotion>,
    },
    /// Collective: an evaluation of the energies, after uploading the anchor motion.
    Energies { anchors: Option<AnchorMotion> },
    /// Its element tensions at the last evaluation.
    Tensions,
    /// Its slot values and rates.
    State,
    /// Its run ended (the view is dropped); no reply. `startup`: seconds from the view's
    /// creation to its first collective request (the fold); `busy`: wall seconds between
    /// a collective reply and its next request (the truss and the run loop on the host),
    /// `busy_cpu` the thread's CPU seconds over the same spans (not inflated when more
    /// variants than cores share the machine).
    Done {
        startup: f64,
        busy: f64,
        busy_cpu: f64,
    },
}

/// The batch's answer.
pub(super) enum Reply {
    /// After an advance.
    Advanced {
        result: Result<(), Divergence>,
        stats: Vec<GroupStats>,
        anchor_sums: Vec<[f64; 3]>,
        anchor_count: u64,
        time: f64,
        steps: u64,
        accumulators: (f64, f64),
    },
    /// After an evaluation.
    Energies {
        energies: Energies,
        stats: Vec<GroupStats>,
    },
    /// Element tensions (model order).
    Tensions(Vec<f64>),
    /// Slot values and rates.
    State(SlotState),
}

/// One variant of a batch, as a net backend.
pub struct VariantNet {
    id: usize,
    to_batch: Sender<(usize, Request)>,
    replies: Receiver<Reply>,
    describe: String,
    dt: f64,
    t: f64,
    steps: u64,
    n_nodes: usize,
    stats: Vec<GroupStats>,
    accumulators: (f64, f64),
    anchors: Option<AnchorMotion>,
    anchor_sum: Vec<[f64; 3]>,
    anchor_count: u64,
    state: RefCell<Option<SlotState>>,
    tensions: RefCell<Option<Vec<f64>>>,
    created: Instant,
    startup: Option<f64>,
    busy: f64,
    busy_cpu: f64,
    since_reply: Option<(Instant, f64)>,
}

/// CPU time of the calling thread [s] (0 where the platform has no such clock).
fn thread_cpu() -> f64 {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: clock_gettime writes one timespec through a valid pointer.
        if unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } == 0 {
            return ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64;
        }
    }
    0.0
}

impl VariantNet {
    /// The view of variant `id` (with `n_nodes` nodes, `n_groups` groups and `n_anchors`
    /// anchors), stepping at `dt`.
    pub(super) fn new(
        id: usize,
        (to_batch, replies): (Sender<(usize, Request)>, Receiver<Reply>),
        describe: String,
        dt: f64,
        (n_nodes, n_groups, n_anchors): (usize, usize, usize),
    ) -> VariantNet {
        VariantNet {
            id,
            to_batch,
            replies,
            describe,
            dt,
            t: 0.0,
            steps: 0,
            n_nodes,
            stats: vec![GroupStats::default(); n_groups],
            accumulators: (0.0, 0.0),
            anchors: None,
            anchor_sum: vec![[0.0; 3]; n_anchors],
            anchor_count: 0,
            state: RefCell::new(None),
            tensions: RefCell::new(None),
            created: Instant::now(),
            startup: None,
            busy: 0.0,
            busy_cpu: 0.0,
            since_reply: None,
        }
    }

    fn send(&self, r: Request) {
        // A coordinator that stopped has its own error; the reply below reports it.
        let _ = self.to_batch.send((self.id, r));
    }

    fn ask(&self, r: Request) -> Reply {
        self.send(r);
        self.replies.recv().unwrap_or_else(|_| {
            panic!(
                "ensemble variant {}: the GPU batch stopped before answering (its error is the batch's result)",
                self.id
            )
        })
    }

    /// A collective request, with the host time since the last collective reply counted.
    fn ask_collective(&mut self, r: Request) -> Reply {
        match self.since_reply {
            Some((at, cpu)) => {
                self.busy += at.elapsed().as_secs_f64();
                self.busy_cpu += thread_cpu() - cpu;
            }
            None => self.startup = Some(self.created.elapsed().as_secs_f64()),
        }
        let reply = self.ask(r);
        self.since_reply = Some((Instant::now(), thread_cpu()));
        reply
    }

    fn invalidate(&self) {
        self.state.replace(None);
        self.tensions.replace(None);
    }

    fn with_state<T>(&self, f: impl FnOnce(&SlotState) -> T) -> T {
        if self.state.borrow().is_none() {
            let s = match self.ask(Request::State) {
                Reply::State(s) => s,
                _ => unreachable!("the batch answers a state request with a state"),
            };
            self.state.replace(Some(s));
        }
        f(self.state.borrow().as_ref().expect("state just downloaded"))
    }
}

impl Drop for VariantNet {
    fn drop(&mut self) {
        self.send(Request::Done {
            startup: self.startup.unwrap_or(0.0),
            busy: self.busy,
            busy_cpu: self.busy_cpu,
        });
    }
}

impl NetBackend for VariantNet {
    fn advance(&mut self, steps: u64) -> Result<(), Divergence> {
        let anchors = self.anchors.take();
        self.invalidate();
        match self.ask_collective(Request::Advance { steps, anchors }) {
            Reply::Advanced {
                result,
                stats,
                anchor_sums,
                anchor_count,
                time,
                steps,
                accumulators,
            } => {
                self.stats = stats;
                // As GpuBackend::advance_chunk adds each submission's sums.
                for (s, a) in self.anchor_sum.iter_mut().zip(&anchor_sums) {
                    for c in 0..3 {
                        s[c] += a[c];
                    }
                }
                self.anchor_count += anchor_count;
                self.t = time;
                self.steps = steps;
                self.accumulators = accumulators;
                result
            }
            _ => unreachable!("the batch answers an advance with an advance"),
        }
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
        self.with_state(|s| s.0[..self.n_nodes].to_vec())
    }
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]) {
        self.with_state(|s| (s.0[slot], s.1[slot]))
    }
    fn state(&self) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        self.with_state(Clone::clone)
    }
    fn energies(&mut self) -> Energies {
        let anchors = self.anchors.take();
        self.tensions.replace(None);
        match self.ask_collective(Request::Energies { anchors }) {
            Reply::Energies { energies, stats } => {
                self.stats = stats;
                self.accumulators = (energies.work_loads, energies.dissipated);
                energies
            }
            _ => unreachable!("the batch answers an evaluation with energies"),
        }
    }
    fn group_stats(&self) -> Vec<GroupStats> {
        self.stats.clone()
    }
    fn element_tensions(&self) -> Vec<f64> {
        if let Some(t) = self.tensions.borrow().as_ref() {
            return t.clone();
        }
        let t = match self.ask(Request::Tensions) {
            Reply::Tensions(t) => t,
            _ => unreachable!("the batch answers a tension request with tensions"),
        };
        self.tensions.replace(Some(t.clone()));
        t
    }
    fn describe(&self) -> String {
        self.describe.clone()
    }
    fn set_anchor_motion(&mut self, positions: &[[f64; 3]], velocities: &[[f64; 3]]) {
        self.anchors = Some((positions.to_vec(), velocities.to_vec()));
    }
    fn take_anchor_reactions(&mut self) -> Vec<[f64; 3]> {
        // GpuBackend::take_anchor_reactions, on this variant's sums.
        let k = self.anchor_count.max(1) as f64;
        let out = self.anchor_sum.iter().map(|f| f.map(|x| x / k)).collect();
        self.anchor_sum.iter_mut().for_each(|f| *f = [0.0; 3]);
        self.anchor_count = 0;
        out
    }
    fn set_state(&mut self, q: &[[f64; 3]], v: &[[f64; 3]], time: f64, steps: u64) {
        self.send(Request::SetState {
            q: q.to_vec(),
            v: v.to_vec(),
            time,
            steps,
        });
        self.invalidate();
        self.t = time;
        self.steps = steps;
    }
    fn accumulators(&self) -> (f64, f64) {
        self.accumulators
    }
    fn set_accumulators(&mut self, work_loads: f64, dissipated: f64) {
        self.send(Request::SetAccumulators(work_loads, dissipated));
        self.accumulators = (work_loads, dissipated);
    }
}
