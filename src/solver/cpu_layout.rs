//! Where the CPU team's work lies: the net cut into spatially coherent blocks, each
//! block's elements, work items and slots kept together, so that a thread evaluates,
//! gathers, solves and updates the same part of the net every phase.
//!
//! Before this, the element items were split by model index, the gather by slot index
//! (positions first, then gradients) and the mass domains by the reverse Cuthill-McKee
//! (RCM) order, three different cuts: on a cable the thread that updated a slot was rarely
//! the one that read it in the next element pass, so most of q, v, f and the element
//! forces moved between the cores' caches every substep (2 threads 1.43x at 2048 elements
//! on an idle machine). Here one cut serves every phase: the free slots in RCM order (the
//! same order the consistent mass factor is split in, so with two threads each thread's
//! blocks are exactly its mass domain) cut into `blocks` runs of about equal weight;
//! elements follow their slots. The cut depends on the model only (never on the thread
//! count): a thread takes whole blocks, so every thread count evaluates the same work
//! items and sums in the same order.

pub use super::cpu_elements::WorkItem;
use crate::net::mass::rcm_order;
use crate::net::model::{Element, NetModel};
use std::ops::Range;

/// Weight of an element in the block cut against 1 for a slot (see `Layout::new`).
const ELEMENT_WEIGHT: usize = 20;

/// The blocks and what lies in them.
#[derive(Clone, Debug)]
pub struct Layout {
    /// internal element index -> model element index (block, then kind, then model index).
    pub order: Vec<u32>,
    /// Work items of one kind within one block, in internal order.
    pub work: Vec<WorkItem>,
    /// Every slot once, block by block (RCM order within a block; fixed slots beside a
    /// free neighbour).
    pub slots: Vec<u32>,
    /// Per block b: its items `item_start[b]..item_start[b + 1]` (blocks + 1 entries).
    item_start: Vec<usize>,
    /// Per block b: its slots `slots[slot_start[b]..slot_start[b + 1]]`.
    slot_start: Vec<usize>,
}

/// Blocks for a net of `elements` elements: one per 512 elements, a power of two up to
/// 16 (so 2, 4, 8 and 16 threads take whole blocks evenly, and a block's partial SIMD
/// batch costs at most a few percent).
pub fn block_count(elements: usize) -> usize {
    let mut b = 1;
    while b < 16 && 2 * b * 512 <= elements {
        b *= 2;
    }
    b
}

/// The slot adjacency of the elements (slots sharing an element), each list sorted and
/// without repeats: the sparsity pattern of the consistent mass matrix.
pub fn slot_adjacency(model: &NetModel) -> Vec<Vec<u32>> {
    let mut adj = vec![Vec::new(); model.n_slots];
    for e in &model.elements {
        for a in 0..4 {
            for b in 0..4 {
                if a != b {
                    adj[e.slots[a] as usize].push(e.slots[b]);
                }
            }
        }
    }
    for l in &mut adj {
        l.sort_unstable();
        l.dedup();
    }
    adj
}

impl Layout {
    /// Cuts the model into [`block_count`] blocks; `kind` is the element's kernel variant
    /// (items hold one kind) and `work_item` the largest item.
    pub fn new(
        model: &NetModel,
        fixed: &[bool],
        kind: impl Fn(&Element) -> u8,
        work_item: usize,
    ) -> Layout {
        let n = model.n_slots;
        let blocks = block_count(model.elements.len());
        let adj = slot_adjacency(model);
        let free: Vec<bool> = fixed.iter().map(|f| !f).collect();
        let rcm = rcm_order(n, &free, &adj);
        // Cut the RCM order into blocks of about equal element counts: each element is
        // evaluated by the block of its owner (its first free slot, see `element_block`).
        // The phases meet at barriers, so each phase's slowest thread counts; the element
        // pass is the longest (jiang2020 on one thread: 43 ns per element-step against
        // 9 ns per slot-step for gather, solve and update), so its balance is kept and
        // the slots weigh in only as a tie-break (1 against ELEMENT_WEIGHT). Measured on
        // jiang2020 (idle 2-core machine, deployment, 2 threads against 1, best of 5):
        // cut by slot degree (before) 0.94x, by total work (5 slots per element) 0.88x,
        // by elements 1.00x.
        let mut owned = vec![0usize; n];
        for e in &model.elements {
            if let Some(s) = [0, 2, 1, 3]
                .iter()
                .map(|&k| e.slots[k] as usize)
                .find(|&s| free[s])
            {
                owned[s] += 1;
            }
        }
        let weight = |s: u32| ELEMENT_WEIGHT * owned[s as usize] + 1;
        let total: usize = rcm.iter().map(|&s| weight(s)).sum();
        let mut block_of = vec![u16::MAX; n];
        let mut acc = 0usize;
        for &s in &rcm {
            block_of[s as usize] = ((acc * blocks) / total.max(1)).min(blocks - 1) as u16;
            acc += weight(s);
        }
        // Fixed slots join a free neighbour's block (or the first block).
        for s in 0..n {
            if block_of[s] == u16::MAX {
                block_of[s] = adj[s]
                    .iter()
                    .map(|&w| block_of[w as usize])
                    .filter(|&b| b != u16::MAX)
                    .min()
                    .unwrap_or(0);
            }
        }
        let element_block = |e: &Element| {
            [0, 2, 1, 3]
                .iter()
                .map(|&k| e.slots[k] as usize)
                .find(|&s| free[s])
                .map_or(0, |s| block_of[s])
        };
        let mut order: Vec<u32> = (0..model.elements.len() as u32).collect();
        order.sort_by_key(|&i| {
            let e = &model.elements[i as usize];
            (element_block(e), kind(e), i)
        });
        let mut work = Vec::new();
        let mut item_start = vec![0usize; blocks + 1];
        let mut i = 0;
        while i < order.len() {
            let e = &model.elements[order[i] as usize];
            let (b, k) = (element_block(e), kind(e));
            let mut j = i;
            while j < order.len() && {
                let f = &model.elements[order[j] as usize];
                element_block(f) == b && kind(f) == k
            } {
                j += 1;
            }
            let mut s = i;
            while s < j {
                let end = (s + work_item).min(j);
                work.push(WorkItem {
                    start: s,
                    end,
                    lane_base: 0,
                    green: k & 2 == 0,
                    bending: k & 1 == 0,
                    bend_damping: k & 4 != 0,
                });
                s = end;
            }
            for x in &mut item_start[b as usize + 1..] {
                *x = work.len();
            }
            i = j;
        }
        let position: Vec<usize> = {
            let mut p = vec![usize::MAX; n];
            for (k, &s) in rcm.iter().enumerate() {
                p[s as usize] = k;
            }
            p
        };
        let mut slots: Vec<u32> = (0..n as u32).collect();
        slots.sort_by_key(|&s| (block_of[s as usize], position[s as usize], s));
        let mut slot_start = vec![0usize; blocks + 1];
        for &s in &slots {
            slot_start[block_of[s as usize] as usize + 1] += 1;
        }
        for b in 0..blocks {
            slot_start[b + 1] += slot_start[b];
        }
        Layout {
            order,
            work,
            slots,
            item_start,
            slot_start,
        }
    }

    /// The layout for a model whose slots are renumbered in this layout's slot order
    /// (net::renumber), and that order: `slot_of_memory[k]` is the model slot stored at
    /// `k`. In the renumbered model the slot list is 0, 1, 2 ...: each block's slots are
    /// one run of memory. Elements are unaffected (their indices do not change).
    pub fn in_memory_order(self) -> (Layout, Vec<u32>) {
        let n = self.slots.len() as u32;
        let slot_of_memory = self.slots;
        (
            Layout {
                slots: (0..n).collect(),
                ..self
            },
            slot_of_memory,
        )
    }

    /// The fraction of the 64-byte cache lines of a slot array (three f64 a slot, in the
    /// numbering this layout was made for) that hold slots of more than one block: the
    /// lines two threads write in the same phase. A straight cable's model numbering has
    /// one such line per block boundary (0.3 % at 1024 elements); jiang2020's net, whose
    /// positions are numbered node by node and gradients cable by cable, has most of them.
    pub fn shared_lines(&self) -> f64 {
        const LINE: usize = 64;
        const SLOT: usize = 24;
        let n = self.slots.len();
        let lines = (n * SLOT).div_ceil(LINE);
        if lines == 0 {
            return 0.0;
        }
        let mut block_of = vec![0usize; n];
        for b in 0..self.blocks() {
            for &s in &self.slots[self.slot_start[b]..self.slot_start[b + 1]] {
                block_of[s as usize] = b;
            }
        }
        let shared = (0..lines)
            .filter(|&l| {
                let first = l * LINE / SLOT;
                let last = ((l + 1) * LINE).div_ceil(SLOT).min(n);
                block_of[first..last].iter().any(|&b| b != block_of[first])
            })
            .count();
        shared as f64 / lines as f64
    }

    /// Blocks.
    pub fn blocks(&self) -> usize {
        self.item_start.len() - 1
    }

    /// Per thread of a team of `threads`: its work items and its range of [`Layout::slots`]
    /// (thread t takes blocks t B / T .. (t + 1) B / T).
    pub fn thread_ranges(&self, threads: usize) -> (Vec<Range<usize>>, Vec<Range<usize>>) {
        let b = self.blocks();
        let cut = |t: usize| t * b / threads;
        (0..threads)
            .map(|t| {
                (
                    self.item_start[cut(t)]..self.item_start[cut(t + 1)],
                    self.slot_start[cut(t)]..self.slot_start[cut(t + 1)],
                )
            })
            .unzip()
    }
}
