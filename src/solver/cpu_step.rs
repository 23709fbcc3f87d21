//! One substep of the CPU backend as phases a team of threads runs between barriers.
//!
//! 1. elements: each thread evaluates its own work items (and their per-item sums);
//! 2. gather: each thread sums the element forces of its own slot range;
//! 3. serial (first thread): divergence check, loads, pins, anchors, mass coupling,
//!    energy bookkeeping, time and pin targets of the next step;
//! 4. solve and update: lumped, each thread its slots; consistent, each thread the
//!    forward solve of its mass domain, the last thread the separator (its slots lie in
//!    the last domain), each thread the backward solve of its domain and the update of
//!    its slots.
//!
//! What a thread writes in a phase, no other thread reads or writes in that phase; the
//! barriers order the phases. With one thread the same phases run in the same order on
//! the caller's thread, so every thread count computes the same bits.

use super::Divergence;
use super::cpu::{CpuBackend, Serial};
use super::cpu_elements::{ElemOut, ItemStats, eval_with_stats};
use super::team::{Shared, SpinBarrier};
use crate::net::model::PinMode;
use crate::net::real::Scalar;
use std::ops::Range;
use std::sync::atomic::Ordering;

/// The backend's arrays as the team sees them: read-only parts by reference, the arrays
/// written during a substep as shared views.
struct View<'a, T: Scalar> {
    b: Fixed<'a, T>,
    q: Shared<[T; 3]>,
    v: Shared<[T; 3]>,
    f: Shared<[T; 3]>,
    a: Shared<[T; 3]>,
    out: Shared<ElemOut<T>>,
    stats: Shared<ItemStats>,
    ys: Vec<Shared<[T; 4]>>,
    ws: Vec<Shared<[T; 4]>>,
    xs: Shared<[T; 4]>,
    serial: Shared<Serial>,
    team: usize,
}

/// The read-only parts of the backend.
struct Fixed<'a, T: Scalar> {
    model: &'a crate::net::model::NetModel,
    order: &'a [u32],
    slots: &'a [[u32; 4]],
    lane_params: &'a [crate::net::element::ElementParams<T::Lanes>],
    work: &'a [super::cpu_elements::WorkItem],
    inc_start: &'a [u32],
    inc: &'a [u32],
    gravity: &'a [[T; 3]],
    fixed: &'a [bool],
    mass: &'a crate::net::mass::MassSolver<T>,
    held: &'a crate::net::held_solve::HeldSolve<T>,
    energy_limit: &'a [f64],
    item_ranges: Vec<Range<usize>>,
    /// Ranges of `slot_list`.
    slot_ranges: Vec<Range<usize>>,
    slot_list: &'a [u32],
}

impl<T: Scalar> CpuBackend<T> {
    /// Runs `steps` substeps (`accel_only`: evaluates the acceleration of the current
    /// state into `a` and records its sums in `fresh`, without stepping).
    pub(super) fn run_team(&mut self, steps: u64, accel_only: bool) -> Result<(), Divergence> {
        let mut steps = steps;
        let fresh = self.serial.fresh.take();
        let mut elements_done = self.serial.elements_at.take() == Some(self.serial.steps);
        if let Some((at, diss, power)) = fresh
            && !accel_only
            && steps > 0
            && at == self.serial.steps
        {
            // The acceleration of this state is already in `a` (energies()).
            let kinetic: f64 = self.stats.iter().map(|s| s.kinetic).sum();
            book_step(
                &self.model,
                &mut self.serial,
                &mut self.q,
                &mut self.v,
                diss,
                power,
                kinetic,
            );
            let (dt, alpha) = (T::splat(self.serial.dt), T::splat(self.model.mass_damping));
            for (s, a) in self.a.iter().enumerate() {
                if !self.fixed[s] {
                    update_slot(&mut self.q[s], &mut self.v[s], *a, dt, alpha);
                }
            }
            steps -= 1;
            elements_done = false;
        }
        if steps == 0 && !accel_only {
            return Ok(());
        }
        let team = if accel_only { 1 } else { self.threads };
        let pool = self.pool.clone();
        let view = View {
            b: Fixed {
                model: &self.model,
                order: &self.order,
                slots: &self.slots,
                lane_params: &self.lane_params,
                work: &self.work,
                inc_start: &self.inc_start,
                inc: &self.inc,
                gravity: &self.gravity,
                fixed: &self.fixed,
                mass: &self.mass,
                held: &self.held,
                energy_limit: &self.energy_limit,
                item_ranges: if team == 1 {
                    std::iter::once(0..self.work.len()).collect()
                } else {
                    self.item_ranges.clone()
                },
                slot_ranges: if team == 1 {
                    std::iter::once(0..self.q.len()).collect()
                } else {
                    self.slot_ranges.clone()
                },
                slot_list: &self.slot_list,
            },
            q: Shared::new(&mut self.q),
            v: Shared::new(&mut self.v),
            f: Shared::new(&mut self.f),
            a: Shared::new(&mut self.a),
            out: Shared::new(&mut self.out),
            stats: Shared::new(&mut self.stats),
            ys: self.ys.iter_mut().map(|y| Shared::new(y)).collect(),
            ws: self.ws.iter_mut().map(|w| Shared::new(w)).collect(),
            xs: Shared::new(&mut self.xs),
            serial: Shared::new(std::slice::from_mut(&mut self.serial)),
            team,
        };
        let barrier = SpinBarrier::new(team);
        let body = |me: usize| worker(&view, &barrier, me, (steps, accel_only), elements_done);
        if team == 1 {
            body(0);
        } else {
            pool.broadcast(|ctx| body(ctx.index()));
        }
        drop(view);
        match self.serial.error.take() {
            Some(mut d) => {
                let element = d.element;
                let real = self.divergence(element, d.time);
                d.reason = real.reason;
                d.element = real.element;
                Err(d)
            }
            None => Ok(()),
        }
    }
}

/// One team thread's loop over the substeps; `elements_done`: the first substep's element
/// pass is already in `out` and the stats (see `Serial::elements_at`).
fn worker<T: Scalar>(
    v: &View<T>,
    barrier: &SpinBarrier,
    me: usize,
    (steps, accel_only): (u64, bool),
    elements_done: bool,
) {
    let rounds = if accel_only { 1 } else { steps };
    for round in 0..rounds {
        if !(elements_done && round == 0) {
            elements(v, me);
        }
        barrier.wait();
        gather(v, me);
        barrier.wait();
        if me == 0 {
            // SAFETY: the other threads wait at the barrier; only this thread touches
            // the serial state, f, a, q and v until it arrives there.
            unsafe { serial_phase(v, accel_only, barrier) };
        }
        barrier.wait();
        if barrier.stop.load(Ordering::Acquire) {
            return;
        }
        solve(v, me, barrier, !accel_only);
        barrier.wait();
    }
}

/// Phase 1: this thread's work items.
fn elements<T: Scalar>(v: &View<T>, me: usize) {
    let b = &v.b;
    let alpha = b.model.mass_damping;
    let kinetic = (alpha > 0.0).then_some((b.model, b.order));
    // SAFETY: q and v are read-only in this phase; each work item's out range and stats
    // entry belong to the one thread whose item range holds it.
    let (q, vel) = unsafe { (v.q.read(), v.v.read()) };
    for i in b.item_ranges[me].clone() {
        let w = b.work[i];
        let out = unsafe { v.out.range_mut(w.start..w.end) };
        let st = eval_with_stats(
            w,
            q,
            vel,
            b.slots,
            b.lane_params,
            out,
            b.energy_limit,
            kinetic,
        );
        unsafe { *v.stats.at(i) = st };
    }
}

/// Phase 2: element forces into this thread's slots (fixed incidence order), plus gravity.
fn gather<T: Scalar>(v: &View<T>, me: usize) {
    let b = &v.b;
    // SAFETY: out is read-only in this phase; the slots of this thread's range of the
    // slot list are this thread's (each slot is in the list once).
    let out = unsafe { v.out.read() };
    for &s in &b.slot_list[b.slot_ranges[me].clone()] {
        let s = s as usize;
        let mut acc = b.gravity[s];
        for &e in &b.inc[b.inc_start[s] as usize..b.inc_start[s + 1] as usize] {
            let fe = out[(e >> 2) as usize].force[(e & 3) as usize];
            acc[0] += fe[0];
            acc[1] += fe[1];
            acc[2] += fe[2];
        }
        unsafe { *v.f.at(s) = acc };
    }
}

/// Phase 3 (first thread only): finishes the right-hand side and books the step.
///
/// # Safety
/// Every other team thread is waiting at the barrier.
unsafe fn serial_phase<T: Scalar>(v: &View<T>, accel_only: bool, barrier: &SpinBarrier) {
    let b = &v.b;
    // SAFETY: exclusive by the contract.
    let (serial, stats) = unsafe { (v.serial.at(0), v.stats.read()) };
    let (q, vel) = unsafe {
        (
            v.q.range_mut(0..b.fixed.len()),
            v.v.range_mut(0..b.fixed.len()),
        )
    };
    let (f, a) = unsafe {
        (
            v.f.range_mut(0..b.fixed.len()),
            v.a.range_mut(0..b.fixed.len()),
        )
    };
    let t = serial.t;
    let mut diss = 0.0;
    for st in stats {
        if let Some(i) = st.bad {
            serial.error = Some(Divergence {
                time: t,
                step: serial.steps,
                element: i,
                reason: String::new(),
            });
            barrier.stop.store(true, Ordering::Release);
            return;
        }
        diss += st.dissipation;
    }
    let model = b.model;
    let mut power_loads = 0.0;
    for l in &model.loads {
        if t >= l.start && t < l.end {
            let s = l.slot as usize;
            for c in 0..3 {
                f[s][c] += T::splat(l.force[c]);
                power_loads += l.force[c] * vel[s][c].to_f64();
            }
        }
    }
    // Prescribed accelerations of fixed pins, penalty forces of the others.
    for p in &model.pins {
        let s = p.slot as usize;
        let (x, xd, xdd) = p.target(t);
        match p.mode {
            PinMode::Fixed => a[s] = xdd.map(T::splat),
            PinMode::Penalty { stiffness, damping } => {
                for c in 0..3 {
                    let rel_v = xd[c] - vel[s][c].to_f64();
                    let fc = stiffness * (x[c] - q[s][c].to_f64()) + damping * rel_v;
                    f[s][c] += T::splat(fc);
                    diss += damping * rel_v * rel_v;
                }
            }
        }
    }
    let dt_anchor = t - serial.anchor_t0;
    for (i, an) in model.anchors.iter().enumerate() {
        let s = an.slot as usize;
        let (p, pv) = serial.anchor_target[i];
        let mut force = [0.0; 3];
        for c in 0..3 {
            let rel_v = pv[c] - vel[s][c].to_f64();
            force[c] =
                an.stiffness * (p[c] + pv[c] * dt_anchor - q[s][c].to_f64()) + an.damping * rel_v;
            f[s][c] += T::splat(force[c]);
            diss += an.damping * rel_v * rel_v;
        }
        serial.anchor_last[i] = force;
    }
    b.mass.subtract_coupling(a, f);
    if !b.held.is_empty() {
        // Held components land exactly on their target at the step's end: the
        // acceleration that the symplectic update (v += dt (a - alpha v), q += dt v) turns
        // into q_new = x(t + dt). The target is rounded to T first, so a still component
        // of an f32 run stays bit-still.
        let (dt, alpha) = (serial.dt, model.mass_damping);
        let t_new = (serial.steps + 1) as f64 * dt;
        b.held.apply(f, |k| {
            let h = &model.held[k];
            let (s, c) = (h.slot as usize, h.comp);
            let x_new = T::splat(h.target(t_new).0).to_f64();
            let (qc, vc) = (q[s][c].to_f64(), vel[s][c].to_f64());
            (x_new - qc - dt * vc) / (dt * dt) + alpha * vc
        });
    }
    if accel_only {
        serial.fresh = Some((serial.steps, diss, power_loads));
        serial.elements_at = Some(serial.steps);
    } else {
        let kinetic: f64 = stats.iter().map(|s| s.kinetic).sum();
        book_step(model, serial, q, vel, diss, power_loads, kinetic);
    }
}

/// Books a substep whose acceleration is known: energy accumulators, anchor reactions,
/// time, and the fixed pins' state at the new time (no later phase of this substep reads
/// a fixed slot; the next element pass does).
pub(super) fn book_step<T: Scalar>(
    model: &crate::net::model::NetModel,
    serial: &mut Serial,
    q: &mut [[T; 3]],
    vel: &mut [[T; 3]],
    diss: f64,
    power_loads: f64,
    kinetic: f64,
) {
    let dt = serial.dt;
    let alpha = model.mass_damping;
    if alpha > 0.0 {
        serial.dissipated += alpha * 2.0 * kinetic * dt;
    }
    serial.dissipated += diss * dt;
    serial.work_loads += power_loads * dt;
    for (sum, f) in serial.anchor_sum.iter_mut().zip(&serial.anchor_last) {
        for c in 0..3 {
            sum[c] += f[c];
        }
    }
    serial.anchor_count += 1;
    serial.t = serial.clock.at(serial.steps + 1, dt);
    for p in &model.pins {
        if p.mode == PinMode::Fixed {
            let (x, xd, _) = p.target(serial.t);
            q[p.slot as usize] = x.map(T::splat);
            vel[p.slot as usize] = xd.map(T::splat);
        }
    }
    serial.steps += 1;
}

/// Symplectic Euler update of one free slot.
#[inline(always)]
pub(super) fn update_slot<T: Scalar>(q: &mut [T; 3], v: &mut [T; 3], a: [T; 3], dt: T, alpha: T) {
    for c in 0..3 {
        v[c] += dt * (a[c] - alpha * v[c]);
        q[c] += dt * v[c];
    }
}

/// Phase 4: M a = f and (with `update`) the update, on this thread's slots or domain.
fn solve<T: Scalar>(v: &View<T>, me: usize, barrier: &SpinBarrier, update: bool) {
    let b = &v.b;
    // SAFETY: dt and the damping are only read (the serial phase is over).
    let dt = T::splat(unsafe { v.serial.read()[0].dt });
    let alpha = T::splat(b.model.mass_damping);
    // SAFETY (all writes below): each slot belongs to exactly one thread's range or
    // domain (the separator's to the last thread); f is read-only in this phase.
    let slot_write = |s: usize, acc: [T; 3]| unsafe {
        *v.a.at(s) = acc;
        if update {
            update_slot(v.q.at(s), v.v.at(s), acc, dt, alpha);
        }
    };
    let f = unsafe { v.f.read() };
    let Some(sp) = b.mass.split() else {
        let inv = b.mass.inverse_lumped();
        for &s in &b.slot_list[b.slot_ranges[me].clone()] {
            let s = s as usize;
            if !b.fixed[s] {
                let r = f[s];
                slot_write(s, [r[0] * inv[s], r[1] * inv[s], r[2] * inv[s]]);
            }
        }
        return;
    };
    let mine = |k: usize| k % v.team == me;
    if v.team == 1 && sp.domains.len() == 2 {
        // One thread: both domains' substitutions interleaved row by row, so the two
        // independent latency chains overlap (the same operations on each domain).
        let (y0, w0, y1, w1) = unsafe {
            (
                v.ys[0].range_mut(0..sp.domains[0].slots.len()),
                v.ws[0].range_mut(0..sp.sep_slots.len()),
                v.ys[1].range_mut(0..sp.domains[1].slots.len()),
                v.ws[1].range_mut(0..sp.sep_slots.len()),
            )
        };
        crate::net::mass::Domain::forward_pair(&sp.domains, f, [y0, y1], [w0, w1]);
    } else {
        for (k, d) in sp.domains.iter().enumerate() {
            if mine(k) {
                let (y, w) = unsafe {
                    (
                        v.ys[k].range_mut(0..d.slots.len()),
                        v.ws[k].range_mut(0..sp.sep_slots.len()),
                    )
                };
                d.forward(f, y, w);
            }
        }
    }
    barrier.wait();
    // The separator's slots lie in the last domain's blocks: its thread solves it.
    if me == v.team - 1 {
        // SAFETY: the domains' w are read-only now; xs is this thread's.
        let empty: &[[T; 4]] = &[];
        let mut ws = [empty; 2];
        for (k, w) in v.ws.iter().enumerate() {
            ws[k] = unsafe { w.read() };
        }
        let xs = unsafe { v.xs.range_mut(0..sp.sep_slots.len()) };
        sp.separator(f, &ws[..v.ws.len()], xs);
        for (x, &s) in xs.iter().zip(&sp.sep_slots) {
            slot_write(s as usize, [x[0], x[1], x[2]]);
        }
    }
    barrier.wait();
    let xs = unsafe { v.xs.read() };
    if v.team == 1 && sp.domains.len() == 2 {
        let (y0, y1) = unsafe {
            (
                v.ys[0].range_mut(0..sp.domains[0].slots.len()),
                v.ys[1].range_mut(0..sp.domains[1].slots.len()),
            )
        };
        crate::net::mass::Domain::backward_pair(&sp.domains, xs, [&mut *y0, &mut *y1]);
        for (d, y) in sp.domains.iter().zip([y0, y1]) {
            for (yk, &s) in y.iter().zip(&d.slots) {
                slot_write(s as usize, [yk[0], yk[1], yk[2]]);
            }
        }
        return;
    }
    for (k, d) in sp.domains.iter().enumerate() {
        if mine(k) {
            let y = unsafe { v.ys[k].range_mut(0..d.slots.len()) };
            d.backward(xs, y);
            for (yk, &s) in y.iter().zip(&d.slots) {
                slot_write(s as usize, [yk[0], yk[1], yk[2]]);
            }
        }
    }
}
