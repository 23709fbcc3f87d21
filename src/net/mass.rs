//! The net's mass matrix and its solve.
//!
//! M is constant (model.md section 3), identical for x, y and z, so it is assembled once
//! at slot level (one scalar per slot pair) and factored once. With fixed pins the free
//! block M_ff is factored and the coupling M_fp a_p of prescribed accelerations moved to
//! the right-hand side: solving with the full M and zeroing pinned accelerations would let
//! the coupling terms leak (model.md section 4).
//!
//! Consistent mass uses an envelope (skyline) Cholesky factor after a reverse
//! Cuthill-McKee ordering: fill stays inside the envelope, and for cables and nets the
//! envelope is narrow. Lumped (HRZ) mass is a diagonal.

use super::element::{consistent_mass, lumped_mass};
use super::model::NetModel;
use super::real::Scalar;
use crate::scenario::MassKind;
use std::collections::BTreeMap;

/// Factored mass matrix of the free slots, ready to solve M_ff a = f each step.
#[derive(Clone, Debug)]
pub struct MassSolver<T> {
    kind: MassKind,
    /// Solve order position -> slot.
    order: Vec<u32>,
    /// First column of each envelope row.
    first: Vec<u32>,
    /// Start of each row's envelope in `values`.
    row_start: Vec<usize>,
    /// Envelope values of L, row by row, diagonal last.
    values: Vec<T>,
    /// 1 / L_rr (multiplying is cheaper than dividing in the per-step solve).
    inv_pivot: Vec<T>,
    /// Inverse lumped mass per slot (lumped option).
    inv_diag: Vec<T>,
    /// (free slot, fixed slot, M entry): the coupling block M_fp.
    coupling: Vec<(u32, u32, T)>,
}

/// The assembled slot-level mass matrix, lower triangle, as an ordered map (setup only).
pub fn assemble(model: &NetModel, kind: MassKind) -> BTreeMap<(u32, u32), f64> {
    let mut m = BTreeMap::new();
    for e in &model.elements {
        let rho_a = model.groups[e.group as usize].rho_a;
        match kind {
            MassKind::Consistent => {
                let me = consistent_mass(rho_a, e.l0);
                for a in 0..4 {
                    for b in 0..4 {
                        let (i, j) = (e.slots[a], e.slots[b]);
                        if i >= j {
                            *m.entry((i, j)).or_insert(0.0) += me[a][b];
                        }
                    }
                }
            }
            MassKind::Lumped => {
                let md = lumped_mass(rho_a, e.l0);
                for a in 0..4 {
                    let i = e.slots[a];
                    *m.entry((i, i)).or_insert(0.0) += md[a];
                }
            }
        }
    }
    m
}

/// Reverse Cuthill-McKee order of the free slots (fewer envelope entries, less fill).
pub(crate) fn rcm_order(n: usize, free: &[bool], adj: &[Vec<u32>]) -> Vec<u32> {
    let mut visited = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut by_degree: Vec<u32> = (0..n as u32).filter(|&i| free[i as usize]).collect();
    by_degree.sort_by_key(|&i| (adj[i as usize].len(), i));
    for &start in &by_degree {
        if visited[start as usize] {
            continue;
        }
        visited[start as usize] = true;
        let head = order.len();
        order.push(start);
        let mut k = head;
        while k < order.len() {
            let v = order[k] as usize;
            let mut next: Vec<u32> = adj[v]
                .iter()
                .copied()
                .filter(|&w| free[w as usize] && !visited[w as usize])
                .collect();
            next.sort_by_key(|&w| (adj[w as usize].len(), w));
            for w in next {
                visited[w as usize] = true;
                order.push(w);
            }
            k += 1;
        }
    }
    order.reverse();
    order
}

impl<T: Scalar> MassSolver<T> {
    /// Assembles and factors the mass of the free slots (`fixed[slot]` marks eliminated ones).
    pub fn new(model: &NetModel, kind: MassKind, fixed: &[bool]) -> MassSolver<T> {
        let n = model.n_slots;
        let m = assemble(model, kind);
        let free: Vec<bool> = fixed.iter().map(|f| !f).collect();
        let mut coupling = Vec::new();
        for (&(i, j), &v) in &m {
            if i != j && (fixed[i as usize] != fixed[j as usize]) {
                let (f, p) = if fixed[i as usize] { (j, i) } else { (i, j) };
                coupling.push((f, p, T::splat(v)));
            }
        }
        if kind == MassKind::Lumped {
            let mut inv_diag = vec![T::splat(0.0); n];
            for (&(i, j), &v) in &m {
                if i == j && free[i as usize] {
                    inv_diag[i as usize] = T::splat(1.0 / v);
                }
            }
            return MassSolver {
                kind,
                order: Vec::new(),
                first: Vec::new(),
                row_start: Vec::new(),
                values: Vec::new(),
                inv_pivot: Vec::new(),
                inv_diag,
                coupling,
            };
        }
        let mut adj = vec![Vec::new(); n];
        for &(i, j) in m.keys() {
            if i != j {
                adj[i as usize].push(j);
                adj[j as usize].push(i);
            }
        }
        let order = rcm_order(n, &free, &adj);
        let mut pos = vec![u32::MAX; n];
        for (k, &s) in order.iter().enumerate() {
            pos[s as usize] = k as u32;
        }
        let nf = order.len();
        let mut first: Vec<u32> = (0..nf as u32).collect();
        for &(i, j) in m.keys() {
            let (pi, pj) = (pos[i as usize], pos[j as usize]);
            if pi != u32::MAX && pj != u32::MAX {
                let (r, c) = if pi > pj { (pi, pj) } else { (pj, pi) };
                first[r as usize] = first[r as usize].min(c);
            }
        }
        let mut row_start = Vec::with_capacity(nf + 1);
        let mut total = 0;
        for r in 0..nf {
            row_start.push(total);
            total += r - first[r] as usize + 1;
        }
        row_start.push(total);
        let mut l = vec![0.0f64; total];
        for (&(i, j), &v) in &m {
            let (pi, pj) = (pos[i as usize], pos[j as usize]);
            if pi != u32::MAX && pj != u32::MAX {
                let (r, c) = if pi > pj { (pi, pj) } else { (pj, pi) };
                l[row_start[r as usize] + (c - first[r as usize]) as usize] = v;
            }
        }
        // Envelope Cholesky, in f64 whatever T is.
        for r in 0..nf {
            let fr = first[r] as usize;
            for c in fr..=r {
                let fc = first[c] as usize;
                let k0 = fr.max(fc);
                let mut s = l[row_start[r] + c - fr];
                for k in k0..c {
                    s -= l[row_start[r] + k - fr] * l[row_start[c] + k - fc];
                }
                if c == r {
                    assert!(s > 0.0, "mass matrix is not positive definite (row {r})");
                    l[row_start[r] + c - fr] = s.sqrt();
                } else {
                    l[row_start[r] + c - fr] = s / l[row_start[c + 1] - 1];
                }
            }
        }
        let inv_pivot = (0..nf)
            .map(|r| T::splat(1.0 / l[row_start[r + 1] - 1]))
            .collect();
        MassSolver {
            kind,
            order,
            first,
            row_start,
            values: l.into_iter().map(T::splat).collect(),
            inv_pivot,
            inv_diag: Vec::new(),
            coupling,
        }
    }

    /// Number of stored factor entries (memory and cost of a solve).
    pub fn factor_len(&self) -> usize {
        self.values.len().max(self.inv_diag.len())
    }

    /// Subtracts M_fp a_p from the right-hand side of the free slots.
    pub fn subtract_coupling(&self, accel: &[[T; 3]], rhs: &mut [[T; 3]]) {
        for &(f, p, v) in &self.coupling {
            let a = accel[p as usize];
            let r = &mut rhs[f as usize];
            for c in 0..3 {
                r[c] -= v * a[c];
            }
        }
    }

    /// Solves M_ff a_f = rhs_f, writing a_f into `out` (fixed slots untouched).
    pub fn solve(&self, rhs: &[[T; 3]], out: &mut [[T; 3]], scratch: &mut Vec<[T; 4]>) {
        if self.kind == MassKind::Lumped {
            for (s, (o, r)) in out.iter_mut().zip(rhs).enumerate() {
                let inv = self.inv_diag[s];
                if inv != T::splat(0.0) {
                    *o = [r[0] * inv, r[1] * inv, r[2] * inv];
                }
            }
            return;
        }
        let nf = self.order.len();
        scratch.clear();
        // Padded to four components so the row updates vectorise (the fourth is unused).
        let z = T::splat(0.0);
        scratch.extend(self.order.iter().map(|&s| {
            let r = rhs[s as usize];
            [r[0], r[1], r[2], z]
        }));
        let y = scratch.as_mut_slice();
        assert!(y.len() == nf && self.first.len() == nf && self.row_start.len() == nf + 1);
        assert!(self.values.len() == self.row_start[nf] && self.inv_pivot.len() == nf);
        let (yp, vp) = (y.as_mut_ptr(), self.values.as_ptr());
        // SAFETY: established in `new` and re-checked above: row r's envelope spans columns
        // first[r] ..= r (first[r] <= r < nf) and its entries are
        // values[row_start[r] .. row_start[r+1]] with the diagonal last, so every index
        // below is in bounds; `y` is only accessed through `yp` inside these loops.
        // Unchecked indexing removes the per-entry bounds checks of this innermost loop,
        // which runs twice per slot per substep.
        unsafe {
            // Forward: L y = b.
            for r in 0..nf {
                let fr = *self.first.get_unchecked(r) as usize;
                let start = *self.row_start.get_unchecked(r);
                let mut acc = *yp.add(r);
                for k in 0..r - fr {
                    let lv = *vp.add(start + k);
                    let yk = &*yp.add(fr + k);
                    for c in 0..4 {
                        acc[c] -= lv * yk[c];
                    }
                }
                let d = *self.inv_pivot.get_unchecked(r);
                *yp.add(r) = acc.map(|x| x * d);
            }
            // Backward: L^T x = y (column sweeps over the rows of L).
            for r in (0..nf).rev() {
                let fr = *self.first.get_unchecked(r) as usize;
                let start = *self.row_start.get_unchecked(r);
                let d = *self.inv_pivot.get_unchecked(r);
                let xr = (*yp.add(r)).map(|x| x * d);
                *yp.add(r) = xr;
                for k in 0..r - fr {
                    let lv = *vp.add(start + k);
                    let yk = &mut *yp.add(fr + k);
                    for c in 0..4 {
                        yk[c] -= lv * xr[c];
                    }
                }
            }
        }
        for (k, &s) in self.order.iter().enumerate() {
            out[s as usize] = [y[k][0], y[k][1], y[k][2]];
        }
    }

    /// Diagonal entry of M_ff^-1 at a free slot (the compliance a point force sees);
    /// used to bound penalty-spring frequencies.
    pub fn inverse_diagonal(&self, slot: u32, n_slots: usize) -> f64 {
        let mut rhs = vec![[T::splat(0.0); 3]; n_slots];
        rhs[slot as usize] = [T::splat(1.0); 3];
        let mut out = vec![[T::splat(0.0); 3]; n_slots];
        self.solve(&rhs, &mut out, &mut Vec::new());
        out[slot as usize][0].to_f64()
    }
}
