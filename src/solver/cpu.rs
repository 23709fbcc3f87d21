//! The CPU backend: the reference integrator of the cable net, in f64 or f32.
//!
//! Symplectic Euler (v += dt M^-1 f(q, v); q += dt v). Elements are evaluated in SIMD
//! batches of one kind (strain measure x bending) in fixed-size work items spread over a
//! rayon pool; nodal forces are gathered per slot over a precomputed incidence list in a
//! fixed order. No sum depends on the thread count, so 1 and 2 threads give identical
//! bits, and the same order is what the GPU gather follows.

use super::backend::{Divergence, Energies, GroupStats, NetBackend};
use crate::net::element::StrainMeasure;
use crate::net::element::{
    ElementOutput, ElementParams, consistent_mass, element_forces, lumped_mass,
};
use crate::net::mass::MassSolver;
use crate::net::model::{NetModel, PinMode};
use crate::net::real::{Real, Scalar};
use crate::scenario::MassKind;
use rayon::prelude::*;

/// Elements per parallel work item (a multiple of every lane count).
const WORK_ITEM: usize = 256;
/// Slots per parallel gather item.
const GATHER_ITEM: usize = 512;

/// Below this many elements `threads = 0` (auto) runs on one thread: a substep then takes
/// well under 0.1 ms and waking the pool's second worker twice per substep (element pass,
/// gather) costs more than it saves. Measured with `hoopsim bench`: at 1024 elements two
/// threads ran 0.8x the speed of one, at 16384 elements 1.3x.
pub const AUTO_PARALLEL_ELEMENTS: usize = 8192;

/// Thread count for `threads = 0`: all cores for large nets, one for small ones.
pub fn auto_threads(elements: usize) -> usize {
    if elements < AUTO_PARALLEL_ELEMENTS {
        1
    } else {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    }
}

/// One evaluated element, in internal (kind-sorted) order.
#[derive(Clone, Copy, Debug)]
struct ElemOut<T> {
    force: [[T; 3]; 4],
    tension: T,
    energy: T,
    dissipation: T,
}

/// A contiguous run of internal elements of one kind.
#[derive(Clone, Copy, Debug)]
struct WorkItem {
    start: usize,
    end: usize,
    /// Index of the item's first lane batch in `lane_params`.
    lane_base: usize,
    green: bool,
    bending: bool,
}

/// The CPU net integrator.
pub struct CpuBackend<T: Scalar> {
    model: NetModel,
    /// internal element index -> model element index.
    order: Vec<u32>,
    slots: Vec<[u32; 4]>,
    /// Element parameters packed in lanes, one entry per lane batch of each work item.
    lane_params: Vec<ElementParams<T::Lanes>>,
    work: Vec<WorkItem>,
    out: Vec<ElemOut<T>>,
    /// CSR incidence: slot -> (internal element * 4 + local).
    inc_start: Vec<u32>,
    inc: Vec<u32>,
    q: Vec<[T; 3]>,
    v: Vec<[T; 3]>,
    f: Vec<[T; 3]>,
    a: Vec<[T; 3]>,
    scratch: Vec<[T; 4]>,
    gravity: Vec<[T; 3]>,
    fixed: Vec<bool>,
    /// Maximal runs of consecutive free slots: the update loops over these as flat
    /// component slices, which the compiler vectorizes (a per-slot `fixed` test does not).
    free_runs: Vec<std::ops::Range<usize>>,
    mass: MassSolver<T>,
    dt: f64,
    t: f64,
    steps: u64,
    pool: std::sync::Arc<rayon::ThreadPool>,
    threads: usize,
    work_loads: f64,
    dissipated: f64,
    energy_limit: Vec<f64>,
    /// Anchor targets (position at `anchor_t0`, velocity).
    anchor_target: Vec<([f64; 3], [f64; 3])>,
    anchor_t0: f64,
    /// Sum of anchor forces on the net over the substeps since the last take.
    anchor_sum: Vec<[f64; 3]>,
    anchor_count: u64,
    /// Anchor forces of the last acceleration evaluation.
    anchor_last: Vec<[f64; 3]>,
    /// Set when `a` (and `anchor_last`) hold the acceleration of the current step's state,
    /// computed by `energies()`: the next substep reuses it instead of evaluating the same
    /// forces again (same bits). Cleared by anything that changes the state or the anchors.
    fresh: Option<(u64, f64, f64)>,
}

impl<T: Scalar> CpuBackend<T> {
    /// Sets the backend up from the model's initial state; `threads = 0` uses all cores.
    pub fn new(model: &NetModel, dt: f64, threads: usize) -> Result<Self, String> {
        let model = model.clone();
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
        let kind = |e: &crate::net::model::Element| {
            let g = &model.groups[e.group as usize];
            (g.strain == StrainMeasure::Engineering) as u8 * 2 + (!g.bending) as u8
        };
        let mut order: Vec<u32> = (0..model.elements.len() as u32).collect();
        order.sort_by_key(|&i| (kind(&model.elements[i as usize]), i));
        let mut work = Vec::new();
        let mut i = 0;
        while i < order.len() {
            let k = kind(&model.elements[order[i] as usize]);
            let mut j = i;
            while j < order.len() && kind(&model.elements[order[j] as usize]) == k {
                j += 1;
            }
            let mut s = i;
            while s < j {
                let e = (s + WORK_ITEM).min(j);
                work.push(WorkItem {
                    start: s,
                    end: e,
                    lane_base: 0,
                    green: k < 2,
                    bending: k % 2 == 0,
                });
                s = e;
            }
            i = j;
        }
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
        let (counts, inc) = crate::net::model::incidence(&slots, n);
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
                });
                base += n;
            }
        }
        let fixed = model.fixed_mask();
        let mass = MassSolver::new(&model, model.mass_kind, &fixed);
        let zero = [T::splat(0.0); 3];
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
        Ok(CpuBackend {
            q: model.q0.iter().map(cvt).collect(),
            v: model.v0.iter().map(cvt).collect(),
            f: vec![zero; n],
            a: vec![zero; n],
            scratch: Vec::with_capacity(n),
            gravity: model.gravity_load.iter().map(cvt).collect(),
            inc_start: counts,
            inc,
            order,
            slots,
            lane_params,
            work,
            out,
            free_runs: free_runs(&fixed),
            fixed,
            mass,
            dt,
            t: 0.0,
            steps: 0,
            pool,
            threads,
            work_loads: 0.0,
            dissipated: 0.0,
            energy_limit,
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
            model,
        })
    }

    /// The mass solver (for bounds and diagnostics).
    pub fn mass(&self) -> &MassSolver<T> {
        &self.mass
    }

    /// Evaluates every element at the current (q, v).
    fn evaluate_elements(&mut self) {
        let (q, v, slots, params) = (&self.q, &self.v, &self.slots, &self.lane_params);
        let mut rest: &mut [ElemOut<T>] = &mut self.out;
        let mut jobs = Vec::with_capacity(self.work.len());
        for w in &self.work {
            let (head, tail) = rest.split_at_mut(w.end - w.start);
            jobs.push((*w, head));
            rest = tail;
        }
        let run = |(w, out): (WorkItem, &mut [ElemOut<T>])| match (w.green, w.bending) {
            (true, true) => eval_item::<T, true, true>(w, q, v, slots, params, out),
            (true, false) => eval_item::<T, true, false>(w, q, v, slots, params, out),
            (false, true) => eval_item::<T, false, true>(w, q, v, slots, params, out),
            (false, false) => eval_item::<T, false, false>(w, q, v, slots, params, out),
        };
        // One thread: run in place (no pool hand-off). The work items and their order are
        // the same either way, so the results are too.
        if self.threads == 1 {
            jobs.into_iter().for_each(run);
        } else {
            self.pool.install(|| jobs.into_par_iter().for_each(run));
        }
    }

    /// Gathers element forces into slot forces (fixed order), adds gravity.
    fn gather(&mut self) {
        let (out, inc, start, grav) = (&self.out, &self.inc, &self.inc_start, &self.gravity);
        let run = |(c, chunk): (usize, &mut [[T; 3]])| {
            for (k, fs) in chunk.iter_mut().enumerate() {
                let s = c * GATHER_ITEM + k;
                let mut acc = grav[s];
                for &e in &inc[start[s] as usize..start[s + 1] as usize] {
                    let fe = out[(e >> 2) as usize].force[(e & 3) as usize];
                    acc[0] += fe[0];
                    acc[1] += fe[1];
                    acc[2] += fe[2];
                }
                *fs = acc;
            }
        };
        if self.threads == 1 {
            self.f.chunks_mut(GATHER_ITEM).enumerate().for_each(run);
        } else {
            let f = &mut self.f;
            self.pool
                .install(|| f.par_chunks_mut(GATHER_ITEM).enumerate().for_each(run));
        }
    }

    /// Sum of element dissipation and the first element whose energy is unphysical.
    fn scan_elements(&self) -> (f64, Option<(usize, String)>) {
        let mut diss = 0.0;
        for (i, o) in self.out.iter().enumerate() {
            let en = o.energy.to_f64();
            let f0 = o.force[0][0].to_f64() + o.force[1][0].to_f64() + o.force[3][2].to_f64();
            if !en.is_finite() || !f0.is_finite() || en > self.energy_limit[i] {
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
                return (
                    diss,
                    Some((
                        me,
                        format!(
                            "element {me} (cable \"{cable}\", group \"{}\"): {why}",
                            g.name
                        ),
                    )),
                );
            }
            diss += o.dissipation.to_f64();
        }
        (diss, None)
    }

    /// Accelerations at (q, v, t) into `self.a` (fixed slots get their prescribed
    /// acceleration); returns the damping power of elements and penalty pins [W] and the
    /// power of the point loads [W].
    fn compute_acceleration(&mut self, t: f64, accumulate: bool) -> Result<(f64, f64), Divergence> {
        self.evaluate_elements();
        self.gather();
        let (diss, bad) = self.scan_elements();
        if let Some((element, reason)) = bad {
            return Err(Divergence {
                time: t,
                step: self.steps,
                element,
                reason,
            });
        }
        let mut power_loads = 0.0;
        for l in &self.model.loads {
            if t >= l.start && t < l.end {
                let s = l.slot as usize;
                for c in 0..3 {
                    self.f[s][c] += T::splat(l.force[c]);
                    power_loads += l.force[c] * self.v[s][c].to_f64();
                }
            }
        }
        // Prescribed accelerations of fixed pins, penalty forces of the others.
        let mut power_pen_diss = 0.0;
        for p in &self.model.pins {
            let s = p.slot as usize;
            let (x, xd, xdd) = p.target(t);
            match p.mode {
                PinMode::Fixed => self.a[s] = xdd.map(T::splat),
                PinMode::Penalty { stiffness, damping } => {
                    for c in 0..3 {
                        let rel_v = xd[c] - self.v[s][c].to_f64();
                        let fc = stiffness * (x[c] - self.q[s][c].to_f64()) + damping * rel_v;
                        self.f[s][c] += T::splat(fc);
                        power_pen_diss += damping * rel_v * rel_v;
                    }
                }
            }
        }
        let dt_anchor = t - self.anchor_t0;
        for (i, an) in self.model.anchors.iter().enumerate() {
            let s = an.slot as usize;
            let (p, pv) = self.anchor_target[i];
            let mut force = [0.0; 3];
            for c in 0..3 {
                let rel_v = pv[c] - self.v[s][c].to_f64();
                force[c] = an.stiffness * (p[c] + pv[c] * dt_anchor - self.q[s][c].to_f64())
                    + an.damping * rel_v;
                self.f[s][c] += T::splat(force[c]);
                power_pen_diss += an.damping * rel_v * rel_v;
            }
            self.anchor_last[i] = force;
        }
        if accumulate {
            self.accumulate_anchor_forces();
        }
        self.mass.subtract_coupling(&self.a, &mut self.f);
        self.mass.solve(&self.f, &mut self.a, &mut self.scratch);
        Ok((diss + power_pen_diss, power_loads))
    }

    fn accumulate_anchor_forces(&mut self) {
        for (sum, f) in self.anchor_sum.iter_mut().zip(&self.anchor_last) {
            for c in 0..3 {
                sum[c] += f[c];
            }
        }
        self.anchor_count += 1;
    }

    /// One substep.
    fn step(&mut self) -> Result<(), Divergence> {
        let dt = self.dt;
        let (diss, power_loads) = match self.fresh.take() {
            Some((steps, diss, power)) if steps == self.steps => {
                self.accumulate_anchor_forces();
                (diss, power)
            }
            _ => self.compute_acceleration(self.t, true)?,
        };
        let alpha = self.model.mass_damping;
        if alpha > 0.0 {
            self.dissipated += alpha * 2.0 * self.kinetic_energy(&self.v) * dt;
        }
        self.dissipated += diss * dt;
        self.work_loads += power_loads * dt;
        let (dt_t, alpha_t) = (T::splat(dt), T::splat(alpha));
        for run in &self.free_runs {
            let a = self.a[run.clone()].as_flattened();
            let v = self.v[run.clone()].as_flattened_mut();
            let q = self.q[run.clone()].as_flattened_mut();
            for ((q, v), a) in q.iter_mut().zip(v.iter_mut()).zip(a) {
                *v += dt_t * (*a - alpha_t * *v);
                *q += dt_t * *v;
            }
        }
        self.t = (self.steps + 1) as f64 * dt;
        for p in &self.model.pins {
            if p.mode == PinMode::Fixed {
                let (x, xd, _) = p.target(self.t);
                self.q[p.slot as usize] = x.map(T::splat);
                self.v[p.slot as usize] = xd.map(T::splat);
            }
        }
        self.steps += 1;
        Ok(())
    }

    /// 1/2 v^T M v in f64 (element by element).
    fn kinetic_energy(&self, vel: &[[T; 3]]) -> f64 {
        let mut ke = 0.0;
        for e in &self.model.elements {
            let rho_a = self.model.groups[e.group as usize].rho_a;
            let v = e.slots.map(|s| vel[s as usize].map(|x| x.to_f64()));
            match self.model.mass_kind {
                MassKind::Consistent => {
                    let m = consistent_mass(rho_a, e.l0);
                    for a in 0..4 {
                        for b in 0..4 {
                            ke += 0.5
                                * m[a][b]
                                * (v[a][0] * v[b][0] + v[a][1] * v[b][1] + v[a][2] * v[b][2]);
                        }
                    }
                }
                MassKind::Lumped => {
                    let m = lumped_mass(rho_a, e.l0);
                    for a in 0..4 {
                        ke += 0.5
                            * m[a]
                            * (v[a][0] * v[a][0] + v[a][1] * v[a][1] + v[a][2] * v[a][2]);
                    }
                }
            }
        }
        ke
    }
}

/// The maximal runs of consecutive slots with `fixed[s] == false`, in order.
fn free_runs(fixed: &[bool]) -> Vec<std::ops::Range<usize>> {
    let mut runs = Vec::new();
    let mut s = 0;
    while s < fixed.len() {
        if fixed[s] {
            s += 1;
            continue;
        }
        let start = s;
        while s < fixed.len() && !fixed[s] {
            s += 1;
        }
        runs.push(start..s);
    }
    runs
}

/// Evaluates one work item in SIMD lanes (partial tail lanes repeat the first element).
fn eval_item<T: Scalar, const GREEN: bool, const BENDING: bool>(
    w: WorkItem,
    q: &[[T; 3]],
    v: &[[T; 3]],
    slots: &[[u32; 4]],
    lane_params: &[ElementParams<T::Lanes>],
    out: &mut [ElemOut<T>],
) {
    let lanes = T::LANES;
    let mut base = w.start;
    let mut batch = w.lane_base;
    let mut bq = [T::default(); 16];
    let mut bv = [T::default(); 16];
    let mut unpacked = [[T::default(); 16]; 15];
    while base < w.end {
        let n = (w.end - base).min(lanes);
        let mut e = [[<T::Lanes as Real>::splat(0.0); 3]; 4];
        let mut ed = e;
        for k in 0..4 {
            for c in 0..3 {
                for j in 0..lanes {
                    let s = slots[base + if j < n { j } else { 0 }][k] as usize;
                    bq[j] = q[s][c];
                    bv[j] = v[s][c];
                }
                e[k][c] = T::pack(&bq[..lanes]);
                ed[k][c] = T::pack(&bv[..lanes]);
            }
        }
        let r: ElementOutput<T::Lanes> =
            element_forces::<T::Lanes, GREEN, BENDING>(&e, &ed, &lane_params[batch]);
        for k in 0..4 {
            for c in 0..3 {
                T::unpack(r.force[k][c], &mut unpacked[k * 3 + c][..lanes]);
            }
        }
        T::unpack(r.tension, &mut unpacked[12][..lanes]);
        T::unpack(r.energy, &mut unpacked[13][..lanes]);
        T::unpack(r.dissipation, &mut unpacked[14][..lanes]);
        for (j, o) in out[base - w.start..base - w.start + n]
            .iter_mut()
            .enumerate()
        {
            for k in 0..4 {
                for c in 0..3 {
                    o.force[k][c] = unpacked[k * 3 + c][j];
                }
            }
            o.tension = unpacked[12][j];
            o.energy = unpacked[13][j];
            o.dissipation = unpacked[14][j];
        }
        base += n;
        batch += 1;
    }
}

impl<T: Scalar> NetBackend for CpuBackend<T> {
    fn advance(&mut self, steps: u64) -> Result<(), Divergence> {
        // The whole loop runs on a pool worker, so the serial parts (mass solve, update)
        // and the parallel ones share threads without a hand-off to the caller's thread
        // every substep.
        let single = self.threads == 1;
        let pool = self.pool.clone();
        let mut all = || {
            for _ in 0..steps {
                self.step()?;
            }
            Ok(())
        };
        if single { all() } else { pool.install(all) }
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
        self.q[..self.model.n_nodes]
            .iter()
            .map(|x| x.map(|y| y.to_f64()))
            .collect()
    }
    fn slot(&self, slot: usize) -> ([f64; 3], [f64; 3]) {
        (
            self.q[slot].map(|y| y.to_f64()),
            self.v[slot].map(|y| y.to_f64()),
        )
    }
    fn state(&self) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
        let c = |x: &[T; 3]| x.map(|y| y.to_f64());
        (
            self.q.iter().map(c).collect(),
            self.v.iter().map(c).collect(),
        )
    }
    /// Energies at time t_n. Symplectic Euler's v is the mid-step velocity v_{n-1/2};
    /// the kinetic energy uses the synchronised v_n = v_{n-1/2} + dt/2 a(q_n, v), which
    /// makes the reported total energy second-order accurate instead of first-order.
    fn energies(&mut self) -> Energies {
        let t = self.t;
        let synced = match self.compute_acceleration(t, false) {
            Ok((diss, power)) => {
                self.fresh = Some((self.steps, diss, power));
                let h = T::splat(0.5 * self.dt);
                let alpha = T::splat(self.model.mass_damping);
                (0..self.v.len())
                    .map(|s| {
                        let (v, a) = (self.v[s], self.a[s]);
                        if self.fixed[s] {
                            v
                        } else {
                            [0, 1, 2].map(|c| v[c] + h * (a[c] - alpha * v[c]))
                        }
                    })
                    .collect::<Vec<_>>()
            }
            Err(_) => self.v.clone(),
        };
        let strain: f64 = self.out.iter().map(|o| o.energy.to_f64()).sum();
        let q = &self.q;
        let mut gravity = 0.0;
        for (s, g) in self.model.gravity_load.iter().enumerate() {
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
            let (p, pv) = self.anchor_target[i];
            let s = an.slot as usize;
            let d: f64 = (0..3)
                .map(|c| (p[c] + pv[c] * (t - self.anchor_t0) - q[s][c].to_f64()).powi(2))
                .sum();
            penalty += 0.5 * an.stiffness * d;
        }
        Energies {
            kinetic: self.kinetic_energy(&synced),
            strain,
            gravity,
            penalty,
            work_loads: self.work_loads,
            dissipated: self.dissipated,
        }
    }
    fn group_stats(&self) -> Vec<GroupStats> {
        let mut acc =
            vec![(0.0f64, f64::NEG_INFINITY, f64::INFINITY, 0usize); self.model.groups.len()];
        for (i, o) in self.out.iter().enumerate() {
            let g = self.model.elements[self.order[i] as usize].group as usize;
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
        self.fresh = None;
        for (i, t) in self.anchor_target.iter_mut().enumerate() {
            *t = (positions[i], velocities[i]);
        }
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
        self.q = q.iter().map(|x| x.map(T::splat)).collect();
        self.v = v.iter().map(|x| x.map(T::splat)).collect();
        self.t = time;
        self.steps = steps;
        self.anchor_t0 = time;
        self.fresh = None;
    }
    fn accumulators(&self) -> (f64, f64) {
        (self.work_loads, self.dissipated)
    }
    fn set_accumulators(&mut self, work_loads: f64, dissipated: f64) {
        self.work_loads = work_loads;
        self.dissipated = dissipated;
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
