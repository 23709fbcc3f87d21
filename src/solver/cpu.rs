//! The CPU backend: the reference integrator of the cable net, in f64 or f32.
//!
//! Symplectic Euler (v += dt M^-1 f(q, v); q += dt v). Elements are evaluated in SIMD
//! batches of one kind (strain measure x bending) in fixed-size work items; nodal forces
//! are gathered per slot over a precomputed incidence list in a fixed order (the order the
//! GPU gather follows); the consistent mass factor is split into two independent domains
//! and a small separator (net::mass). With several threads a fixed team steps together
//! (solver::cpu_step): each thread owns whole blocks of the net (solver::cpu_layout: its
//! work items, its slots and, with two threads, exactly its mass domain), and the phases
//! meet at barriers, so only the interface (the separator and the elements at block
//! ends) is shared. Every decomposition is a function of the model, not
//! of the thread count, and every sum has a fixed order, so any thread count gives
//! identical bits.

use super::backend::{Divergence, Energies, GroupStats, NetBackend};
use super::cpu_elements::{ElemOut, ItemStats, WorkItem, element_kinetic};
use super::cpu_layout::Layout;
use crate::net::element::ElementParams;
use crate::net::element::StrainMeasure;
use crate::net::mass::MassSolver;
use crate::net::model::{NetModel, PinMode};
use crate::net::real::Scalar;
use crate::scenario::MassKind;

/// Elements per parallel work item (a multiple of every lane count).
const WORK_ITEM: usize = 256;

/// Below this many elements `threads = 0` (auto) runs on one thread. Straight cables gain
/// from 1024 elements up (`hoopsim bench`, idle 2-core machine: 1.81x at 1024), but an
/// antenna net of jiang2020's size only breaks even (1609 elements: 0.96x, README
/// "Antenna nets and the team"), and a recorded run's writer thread then takes its core
/// from the team: jiang2020 recorded, `bench-recording --threads 1|2`, best of 5: the loop
/// 1.115 s on one thread, 1.314 s on two. At 3553 elements two threads win recorded too
/// (deployment 0.37-0.42 against 0.45-0.47 s, fold 1.4-1.8 against 2.2 s).
pub const AUTO_PARALLEL_ELEMENTS: usize = 2048;

/// Shared cache lines (`Layout::shared_lines`) above which the backend stores the slots
/// in its layout's order rather than the model's.
pub const RENUMBER_ABOVE_SHARED: f64 = 0.05;

/// Thread count for `threads = 0`: one for small nets; for large ones all cores when the
/// machine has them to spare (1-minute load average + 1 <= cores, from /proc/loadavg;
/// all cores where it cannot be read), one otherwise. The team meets at barriers several
/// times a substep, so it needs its threads running at once: on the shared 2-core machine
/// at load 14, the coarse 12 m antenna (1465 elements) ran its fold in 95 s with two
/// threads against 9.5 s with one. Every thread count gives the same bits, so the choice
/// changes the wall time only.
pub fn auto_threads(elements: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok());
    auto_threads_for(elements, cores, load)
}

/// [`auto_threads`] for a given core count and load average (None: unknown).
pub fn auto_threads_for(elements: usize, cores: usize, load: Option<f64>) -> usize {
    let busy = load.is_some_and(|l| l.is_nan() || l + 1.0 > cores as f64);
    if elements < AUTO_PARALLEL_ELEMENTS || busy {
        1
    } else {
        cores
    }
}

/// State only the team's first thread touches (between barriers).
pub(super) struct Serial {
    pub dt: f64,
    pub t: f64,
    pub steps: u64,
    /// Time from the step count (a handed-over state's origin kept).
    pub clock: super::clock::StepClock,
    pub work_loads: f64,
    pub dissipated: f64,
    /// Anchor targets (position at `anchor_t0`, velocity).
    pub anchor_target: Vec<([f64; 3], [f64; 3])>,
    pub anchor_t0: f64,
    /// Sum of anchor forces on the net over the substeps since the last take.
    pub anchor_sum: Vec<[f64; 3]>,
    pub anchor_count: u64,
    /// Anchor forces of the last acceleration evaluation.
    pub anchor_last: Vec<[f64; 3]>,
    /// Set when `a` (and `anchor_last`) hold the acceleration of the current step's state,
    /// computed by `energies()`: the next substep reuses it instead of evaluating the same
    /// forces again (same bits). Cleared by anything that changes the state or the anchors.
    pub fresh: Option<(u64, f64, f64)>,
    /// Set (to the step count) when `out` and the item stats hold the element pass of the
    /// current step's state, made by an acceleration pass (`energies()`). New anchor
    /// targets clear `fresh` but not this: they enter after the element pass, so the next
    /// substep skips only its element pass and redoes the rest (same bits). An antenna
    /// run moves the anchors every macro step, after the records' samples: without this,
    /// each sample's element pass was done twice. Cleared by a new state.
    pub elements_at: Option<u64>,
    /// The divergence a team thread met.
    pub error: Option<Divergence>,
}

/// The CPU net integrator.
pub struct CpuBackend<T: Scalar> {
    pub(super) model: NetModel,
    /// internal element index -> model element index.
    pub(super) order: Vec<u32>,
    /// internal element index -> its group: the group statistics (every chunk end, every
    /// record sample) read it in `out`'s order instead of looking each element up.
    group_of: Vec<u32>,
    pub(super) slots: Vec<[u32; 4]>,
    /// Element parameters packed in lanes, one entry per lane batch of each work item.
    pub(super) lane_params: Vec<ElementParams<T::Lanes>>,
    pub(super) work: Vec<WorkItem>,
    pub(super) out: Vec<ElemOut<T>>,
    pub(super) stats: Vec<ItemStats>,
    /// CSR incidence: slot -> (internal element * 4 + local).
    pub(super) inc_start: Vec<u32>,
    pub(super) inc: Vec<u32>,
    pub(super) q: Vec<[T; 3]>,
    pub(super) v: Vec<[T; 3]>,
    pub(super) f: Vec<[T; 3]>,
    pub(super) a: Vec<[T; 3]>,
    /// Per domain of the split mass factor: its solve vector and its separator product.
    pub(super) ys: Vec<Vec<[T; 4]>>,
    pub(super) ws: Vec<Vec<[T; 4]>>,
    /// Separator solution.
    pub(super) xs: Vec<[T; 4]>,
    pub(super) gravity: Vec<[T; 3]>,
    pub(super) fixed: Vec<bool>,
    pub(super) mass: MassSolver<T>,
    /// Held single components (partial clamps) and their constraint solve.
    pub(super) held: crate::net::held_solve::HeldSolve<T>,
    pub(super) energy_limit: Vec<f64>,
    /// Per team thread: its work items and its range of `slot_list` (solver::cpu_layout).
    pub(super) item_ranges: Vec<std::ops::Range<usize>>,
    pub(super) slot_ranges: Vec<std::ops::Range<usize>>,
    /// Every slot once, block by block.
    pub(super) slot_list: Vec<u32>,
    pub(super) serial: Serial,
    pub(super) pool: std::sync::Arc<rayon::ThreadPool>,
    pub(super) threads: usize,
    /// Model slot stored at each index of q, v, f, a (`model` above is renumbered so).
    pub(super) slot_of_memory: Vec<u32>,
    /// Where each model slot is stored.
    pub(super) memory_of_slot: Vec<u32>,
    /// With lumped mass, each stored slot's mass (fixed slots too: the kinetic energy
    /// counts them, as the element sum did) [kg or kg m^2]; None with consistent mass.
    pub(super) lumped_slot_mass: Option<Vec<f64>>,
    /// The stored slots with a nonzero gravity load and that load [N], in storage order
    /// (the gravitational potential energy sums over these alone).
    gravity_slots: Vec<(u32, [f64; 3])>,
}

impl<T: Scalar> CpuBackend<T> {
    /// Sets the backend up from the model's initial state; `threads = 0` uses all cores.
    pub fn new(source: &NetModel, dt: f64, threads: usize) -> Result<Self, String> {
        Self::with_storage(source, dt, threads, None)
    }

    /// [`CpuBackend::new`] with the storage order chosen: `Some(true)` the layout's order,
    /// `Some(false)` the model's, `None` by [`RENUMBER_ABOVE_SHARED`]. Every choice gives
    /// the same trajectory with lumped mass (each slot's arithmetic is the same; a test
    /// compares the bits); with consistent mass the factor's fill order may differ.
    pub fn with_storage(
        source: &NetModel,
        dt: f64,
        threads: usize,
        layout_order: Option<bool>,
    ) -> Result<Self, String> {
        let model = source;
        let threads = if threads == 0 {
            auto_threads(model.elements.len())
        } else {
            threads
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .thread_name(|i| format!("hoopsim-cpu-{i}"))
            .build()
            .map(std::sync::Arc::new)
            .map_err(|e| format!("cannot start {threads} worker threads: {e}"))?;
        // Kernel variant: bit 1 engineering strain, bit 0 no bending, bit 2 bending with
        // its Kelvin-Voigt term (without it the kernel skips a division per Gauss point).
        let strain_bending = |e: &crate::net::model::Element| {
            let g = &model.groups[e.group as usize];
            (g.strain == StrainMeasure::Engineering) as u8 * 2 + (!g.bending) as u8
        };
        let kind = |e: &crate::net::model::Element| {
            let g = &model.groups[e.group as usize];
            strain_bending(e) + 4 * (g.bending && g.beta_bending != 0.0) as u8
        };
        // Where the model's numbering lets the blocks share cache lines, the slots are
        // stored in the layout's order instead (net::renumber says why): the backend then
        // works on the renumbered model and maps slots at its boundary. Where it does not
        // (a straight cable), the model order is kept: renumbering such a cable measured
        // slower with two threads (1024 elements: 1.83x one thread in model order, 1.31-
        // 1.36x renumbered; the cause is not known).
        let layout = Layout::new(source, &source.fixed_mask(), kind, WORK_ITEM);
        let renumber = layout_order.unwrap_or(layout.shared_lines() > RENUMBER_ABOVE_SHARED);
        let (layout, slot_of_memory) = if renumber {
            layout.in_memory_order()
        } else {
            (layout, (0..source.n_slots as u32).collect())
        };
        let mut memory_of_slot = vec![0u32; slot_of_memory.len()];
        for (k, &s) in slot_of_memory.iter().enumerate() {
            memory_of_slot[s as usize] = k as u32;
        }
        let model = source.with_slots_renumbered(&memory_of_slot);
        let fixed = model.fixed_mask();
        let (item_ranges, slot_ranges) = layout.thread_ranges(threads);
        let Layout {
            order,
            mut work,
            slots: slot_list,
            ..
        } = layout;
        let slots: Vec<[u32; 4]> = order
            .iter()
            .map(|&i| model.elements[i as usize].slots)
            .collect();
        let params: Vec<ElementParams<T>> = order
            .iter()
            .map(|&i| {
                let e = &model.elements[i as usize];
                let g = &model.groups[e.group as usize];
                ElementParams {
                    l0: T::splat(e.l0),
                    ea: T::splat(g.ea),
                    ei: T::splat(if g.bending { g.ei } else { 0.0 }),
                    beta_axial: T::splat(g.beta_axial),
                    beta_bending: T::splat(g.beta_bending),
                    tension_only: T::splat(if g.tension_only { 1.0 } else { 0.0 }),
                    material_curvature: T::splat(g.curvature.flag()),
                }
            })
            .collect();
        // Energy above 50 EA L0 means a strain of order 10: the step has blown up.
        let energy_limit = order
            .iter()
            .map(|&i| {
                let e = &model.elements[i as usize];
                let g = &model.groups[e.group as usize];
                50.0 * (g.ea * e.l0 + g.ei / e.l0)
            })
            .collect();
        let n = model.n_slots;
        let (counts, mut inc) = crate::net::model::incidence(&slots, n);
        // Each slot sums its elements' forces in (strain and bending, model index) order,
        // whatever the layout: the order the GPU gather follows.
        for s in 0..n {
            inc[counts[s] as usize..counts[s + 1] as usize].sort_by_key(|&x| {
                let me = order[(x >> 2) as usize];
                (strain_bending(&model.elements[me as usize]), me, x & 3)
            });
        }
        let mut lane_params = Vec::new();
        for w in &mut work {
            w.lane_base = lane_params.len();
            let mut base = w.start;
            while base < w.end {
                let n = (w.end - base).min(T::LANES);
                let pick = |f: fn(&ElementParams<T>) -> T| {
                    let v: Vec<T> = (0..T::LANES)
                        .map(|j| f(&params[base + if j < n { j } else { 0 }]))
                        .collect();
                    T::pack(&v)
                };
                lane_params.push(ElementParams {
                    l0: pick(|p| p.l0),
                    ea: pick(|p| p.ea),
                    ei: pick(|p| p.ei),
                    beta_axial: pick(|p| p.beta_axial),
                    beta_bending: pick(|p| p.beta_bending),
                    tension_only: pick(|p| p.tension_only),
                    material_curvature: pick(|p| p.material_curvature),
                });
                base += n;
            }
        }
        let mass = MassSolver::new(&model, model.mass_kind, &fixed).map_err(|e| {
            format!(
                "the mass matrix is not positive definite at slot {} (pivot {:e})",
                slot_of_memory[e.slot as usize], e.pivot
            )
        })?;
        let held = crate::net::held_solve::HeldSolve::new(&model, &mass);
        let lumped_slot_mass =
            (model.mass_kind == MassKind::Lumped).then(|| crate::net::mass::slot_diagonal(&model));
        let gravity_slots = (model.gravity_load.iter().enumerate())
            .filter(|(_, g)| g.iter().any(|&x| x != 0.0))
            .map(|(s, &g)| (s as u32, g))
            .collect();
        let zero = [T::splat(0.0); 3];
        let z4 = [T::splat(0.0); 4];
        let cvt = |v: &[f64; 3]| v.map(T::splat);
        let out = vec![
            ElemOut {
                force: [zero; 4],
                tension: T::splat(0.0),
                energy: T::splat(0.0),
                dissipation: T::splat(0.0)
            };
            order.len()
        ];
        let (ys, ws, xs) = match mass.split() {
            Some(sp) => (
                sp.domains.iter().map(|d| vec![z4; d.slots.len()]).collect(),
                sp.domains
                    .iter()
                    .map(|_| vec![z4; sp.sep_slots.len()])
                    .collect(),
                vec![z4; sp.sep_slots.len()],
            ),
            None => (Vec::new(), Vec::new(), Vec::new()),
        };
        Ok(CpuBackend {
            q: model.q0.iter().map(cvt).collect(),
            v: model.v0.iter().map(cvt).collect(),
            f: vec![zero; n],
            a: vec![zero; n],
            ys,
            ws,
            xs,
            gravity: model.gravity_load.iter().map(cvt).collect(),
            inc_start: counts,
            inc,
            group_of: order
                .iter()
                .map(|&e| model.elements[e as usize].group)
                .collect(),
            order,
            slots,
            lane_params,
            stats: vec![ItemStats::default(); work.len()],
            item_ranges,
            slot_ranges,
            slot_list,
            work,
            out,
            fixed,
            mass,
            held,
            energy_limit,
            serial: Serial {
                dt,
                t: 0.0,
                steps: 0,
                clock: super::clock::StepClock::ZERO,
                work_loads: 0.0,
                dissipated: 0.0,
                anchor_target: model
                    .anchors
                    .iter()
                    .map(|a| (model.q0[a.slot as usize], [0.0; 3]))
                    .collect(),
                anchor_t0: 0.0,
                anchor_sum: vec![[0.0; 3]; model.anchors.len()],
                anchor_count: 0,
                anchor_last: vec![[0.0; 3]; model.anchors.len()],
                fresh: None,
                elements_at: None,
                error: None,
            },
            pool,
            threads,
            model,
            slot_of_memory,
            memory_of_slot,
            lumped_slot_mass,
            gravity_slots,
        })
    }

    /// Whether q, v, f and a are stored in the layout's order (not the model's).
    pub fn stores_in_layout_order(&self) -> bool {
        self.slot_of_memory
            .iter()
            .enumerate()
            .any(|(k, &s)| k as u32 != s)
    }

    /// The mass solver (for bounds and diagnostics).
    pub fn mass(&self) -> &MassSolver<T> {
        &self.mass
    }

    /// Domains of the split consistent mass factor (0 for lumped mass).
    pub fn mass_domains(&self) -> usize {
        self.mass.split().map_or(0, |s| s.domains.len())
    }

    /// The divergence report of internal element `i`.
    pub(super) fn divergence(&self, i: usize, t: f64) -> Divergence {
        let o = &self.out[i];
        let en = o.energy.to_f64();
        let f0 = o.force[0][0].to_f64() + o.force[1][0].to_f64() + o.force[3][2].to_f64();
        let me = self.order[i] as usize;
        let e = &self.model.elements[me];
        let cable = self
            .model
            .cables
            .iter()
            .find(|c| c.elements.contains(&me))
            .map_or("?", |c| c.name.as_str());
        let g = &self.model.groups[e.group as usize];
        let why = if en.is_finite() && f0.is_finite() {
            format!("strain energy {en:.3e} J exceeds 50 EA L0 (strain of order 10)")
        } else {
            "non-finite force or energy".to_string()
        };
        Divergence {
            time: t,
            step: self.serial.steps,
            element: me,
            reason: format!(
                "element {me} (cable \"{cable}\", group \"{}\"): {why}",
                g.name
            ),
        }
    }

    /// Accelerations at the current (q, v, t) into `self.a`, serially (the energy report
    /// uses it; the same phases as a team substep, so the same bits).
    fn compute_acceleration(&mut self) -> Result<(f64, f64), Divergence> {
        self.run_team(0, true)?;
        Ok(self
            .serial
            .fresh
            .expect("acceleration pass records its sums"))
        .map(|(_, d, p)| (d, p))
    }

    /// 1/2 v^T M v in f64 (element by element; consistent mass).
    fn kinetic_energy(&self, vel: &[[T; 3]]) -> f64 {
        (0..self.model.elements.len())
            .map(|me| element_kinetic(&self.model, me, vel))
            .sum()
    }
}

impl<T: Scalar> NetBackend for CpuBackend<T> {
    fn advance(&mut self, steps: u64) -> Result<(), Divergence> {
        self.run_team(steps, false)
    }
    fn time(&self) -> f64 {
        self.serial.t
    }
    fn steps_taken(&self) -> u64 {
        self.serial.steps
    }
    fn dt(&self) -> f64 {
        self.serial.dt
    }
    fn positions(&self) -> Vec<[f64; 3]> {
        self.memory_of_slot[..self.model.n_nodes]
            .iter()
            .map(|&k| self.q[k as usize].map(|y| y.to_f64()))
            .collect()
    }
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]) {
        let k = self.memory_of_slot[slot] as usize;
        (self.q[k].map(|y| y.to_f64()), self.v[k].map(|y| y.to_f64()))
    }
    fn slot_values(&self, slots: &[u32]) -> Vec<[f64; 3]> {
        slots
            .iter()
            .map(|&s| self.q[self.memory_of_slot[s as usize] as usize].map(|y| y.to_f64()))
            .collect()
    }
    fn state(&self) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let model_order = |x: &[[T; 3]]| {
            self.memory_of_slot
                .iter()
                .map(|&k| x[k as usize].map(|y| y.to_f64()))
                .collect()
        };
        (model_order(&self.q), model_order(&self.v))
    }
    /// Energies at time t_n. Symplectic Euler's v is the mid-step velocity v_{n-1/2};
    /// the kinetic energy uses the synchronised v_n = v_{n-1/2} + dt/2 a(q_n, v), which
    /// makes the reported total energy second-order accurate instead of first-order.
    fn energies(&mut self) -> Energies {
        let t = self.serial.t;
        let accelerated = self.compute_acceleration().is_ok();
        let h = T::splat(0.5 * self.serial.dt);
        let alpha = T::splat(self.model.mass_damping);
        let synced = |s: usize| {
            let (v, a) = (self.v[s], self.a[s]);
            if self.fixed[s] || !accelerated {
                v
            } else {
                [0, 1, 2].map(|c| v[c] + h * (a[c] - alpha * v[c]))
            }
        };
        let kinetic = match &self.lumped_slot_mass {
            // Lumped: 1/2 sum m_s |v_s|^2 over the slots, the same quadratic form as the
            // element-by-element sum in fewer operations and without a copy of v (a
            // recorded run evaluates it at both ends of every record's bracket). One pass
            // over the slot arrays in storage order, summed in that order.
            Some(m) => {
                let mut sum = 0.0;
                for (((v, a), &fixed), &ms) in self.v.iter().zip(&self.a).zip(&self.fixed).zip(m) {
                    let v = if fixed || !accelerated {
                        *v
                    } else {
                        [0, 1, 2].map(|c| v[c] + h * (a[c] - alpha * v[c]))
                    };
                    let v = v.map(|x| x.to_f64());
                    sum += 0.5 * ms * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
                }
                sum
            }
            None => {
                let v: Vec<[T; 3]> = (0..self.v.len()).map(synced).collect();
                self.kinetic_energy(&v)
            }
        };
        let strain: f64 = self.out.iter().map(|o| o.energy.to_f64()).sum();
        let q = &self.q;
        // Only the slots with a load: a zero load adds nothing (zero-g runs skip the pass).
        let mut gravity = 0.0;
        for &(s, g) in &self.gravity_slots {
            let s = s as usize;
            gravity -= g[0] * q[s][0].to_f64() + g[1] * q[s][1].to_f64() + g[2] * q[s][2].to_f64();
        }
        let mut penalty = 0.0;
        for p in &self.model.pins {
            if let PinMode::Penalty { stiffness, .. } = p.mode {
                let (x, _, _) = p.target(t);
                let s = p.slot as usize;
                let d: f64 = (0..3).map(|c| (x[c] - q[s][c].to_f64()).powi(2)).sum();
                penalty += 0.5 * stiffness * d;
            }
        }
        for (i, an) in self.model.anchors.iter().enumerate() {
            let (p, pv) = self.serial.anchor_target[i];
            let s = an.slot as usize;
            let d: f64 = (0..3)
                .map(|c| (p[c] + pv[c] * (t - self.serial.anchor_t0) - q[s][c].to_f64()).powi(2))
                .sum();
            penalty += 0.5 * an.stiffness * d;
        }
        Energies {
            kinetic,
            strain,
            gravity,
            penalty,
            work_loads: self.serial.work_loads,
            dissipated: self.serial.dissipated,
        }
    }
    fn group_stats(&self) -> Vec<GroupStats> {
        let mut acc =
            vec![(0.0f64, f64::NEG_INFINITY, f64::INFINITY, 0usize); self.model.groups.len()];
        for (o, &g) in self.out.iter().zip(&self.group_of) {
            let g = g as usize;
            let t = o.tension.to_f64();
            let a = &mut acc[g];
            a.0 += t;
            a.1 = a.1.max(t);
            a.2 = a.2.min(t);
            a.3 += 1;
        }
        acc.iter()
            .map(|a| {
                if a.3 == 0 {
                    GroupStats::default()
                } else {
                    GroupStats {
                        mean: a.0 / a.3 as f64,
                        max: a.1,
                        min: a.2,
                    }
                }
            })
            .collect()
    }
    fn element_tensions(&self) -> Vec<f64> {
        let mut t = vec![0.0; self.out.len()];
        for (i, o) in self.out.iter().enumerate() {
            t[self.order[i] as usize] = o.tension.to_f64();
        }
        t
    }
    fn set_anchor_motion(&mut self, positions: &[[f64; 3]], velocities: &[[f64; 3]]) {
        self.serial.fresh = None;
        for (i, t) in self.serial.anchor_target.iter_mut().enumerate() {
            *t = (positions[i], velocities[i]);
        }
        self.serial.anchor_t0 = self.serial.t;
    }
    fn take_anchor_reactions(&mut self) -> Vec<[f64; 3]> {
        let k = self.serial.anchor_count.max(1) as f64;
        let out = self
            .serial
            .anchor_sum
            .iter()
            .map(|f| f.map(|x| x / k))
            .collect();
        self.serial
            .anchor_sum
            .iter_mut()
            .for_each(|f| *f = [0.0; 3]);
        self.serial.anchor_count = 0;
        out
    }
    fn set_state(&mut self, q: &[[f64; 3]], v: &[[f64; 3]], time: f64, steps: u64) {
        let memory_order = |x: &[[f64; 3]]| {
            self.slot_of_memory
                .iter()
                .map(|&s| x[s as usize].map(T::splat))
                .collect()
        };
        self.q = memory_order(q);
        self.v = memory_order(v);
        self.serial.t = time;
        self.serial.steps = steps;
        self.serial.clock = super::clock::StepClock::handed(time, steps, self.serial.dt);
        self.serial.anchor_t0 = time;
        self.serial.fresh = None;
        self.serial.elements_at = None;
    }
    fn accumulators(&self) -> (f64, f64) {
        (self.serial.work_loads, self.serial.dissipated)
    }
    fn set_accumulators(&mut self, work_loads: f64, dissipated: f64) {
        self.serial.work_loads = work_loads;
        self.serial.dissipated = dissipated;
    }
    fn describe(&self) -> String {
        format!(
            "cpu {}, {} thread{}, {} mass",
            T::NAME,
            self.threads,
            if self.threads == 1 { "" } else { "s" },
            match self.model.mass_kind {
                MassKind::Consistent => "consistent",
                MassKind::Lumped => "lumped",
            }
        )
    }
}
