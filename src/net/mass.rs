//! The net's mass matrix and its solve.
//!
//! M is constant (docs/model.md section 3), identical for x, y and z, so it is assembled once
//! at slot level (one scalar per slot pair) and factored once. With fixed pins the free
//! block M_ff is factored and the coupling M_fp a_p of prescribed accelerations moved to
//! the right-hand side: solving with the full M and zeroing pinned accelerations would let
//! the coupling terms leak (docs/model.md section 4).
//!
//! Consistent mass uses an envelope (skyline) Cholesky factor after a reverse
//! Cuthill-McKee ordering: fill stays inside the envelope, and for cables and nets the
//! envelope is narrow. Lumped (HRZ) mass is a diagonal.

use super::element::{consistent_mass, lumped_mass};
use super::envelope::Envelope;
use super::model::NetModel;
use super::real::Scalar;
use crate::scenario::MassKind;
use std::collections::BTreeMap;

/// The mass matrix of the free slots is not positive definite: the slot where the
/// factorisation (or the lumped diagonal) found a pivot that is zero, negative or not
/// finite. Model admission (`net::admit`) refuses the inputs known to cause it (orphan
/// nodes, masses out of range); this is the last line, an error and never a panic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MassNotPositive {
    /// The slot of the failing pivot.
    pub slot: u32,
    /// The pivot (squared diagonal of L, or the lumped mass) [kg or kg m^2].
    pub pivot: f64,
}

impl MassNotPositive {
    /// The scenario key responsible and a message naming the element and cable at the
    /// slot: the first element that uses it, its cable, and whether it is a node or a
    /// gradient slot.
    pub fn describe(
        &self,
        model: &NetModel,
        s: &crate::scenario::Scenario,
    ) -> crate::scenario::ScenarioError {
        let found = model.elements.iter().enumerate().find_map(|(ei, e)| {
            let at = e.slots.iter().position(|&x| x == self.slot)?;
            let ci = model.cables.iter().position(|c| c.elements.contains(&ei))?;
            Some((ei, ci, at))
        });
        let pivot = crate::net::admit::num(self.pivot);
        match found {
            Some((ei, ci, at)) => {
                let key = if ci < s.cables.len() {
                    format!("cable[{ci}].points")
                } else {
                    "net".to_string()
                };
                let which = if at % 2 == 0 { "node" } else { "gradient" };
                crate::scenario::ScenarioError::new(
                    key,
                    format!(
                        "the mass matrix is not positive definite at the {which} slot {} of element {ei} (cable \"{}\"): pivot {pivot}; check the cable's rhoA, lengths and coordinates",
                        self.slot, model.cables[ci].name
                    ),
                )
            }
            None => crate::scenario::ScenarioError::new(
                "node",
                format!(
                    "the mass matrix is not positive definite at slot {}, which no element uses (pivot {pivot})",
                    self.slot
                ),
            ),
        }
    }
}

/// Factored mass matrix of the free slots, ready to solve M_ff a = f each step.
#[derive(Clone, Debug)]
pub struct MassSolver<T> {
    /// Consistent option: the free slots split into independent domains and a separator.
    split: Option<Split<T>>,
    /// Inverse lumped mass per slot (lumped option).
    inv_diag: Vec<T>,
    /// (free slot, fixed slot, M entry): the coupling block M_fp.
    coupling: Vec<(u32, u32, T)>,
}

/// Free slots of at least this many (and a separator of at most [`MAX_SEPARATOR`] slots)
/// split the consistent factor into two domains. The split depends on the model only,
/// never on the thread count, so every thread count computes the same bits.
pub const SPLIT_MIN_SLOTS: usize = 1024;
/// Largest separator kept (its Schur complement is formed densely at setup).
pub const MAX_SEPARATOR: usize = 1024;

/// The consistent factor in arrow form: ordering the free slots as domain 0, domain 1,
/// separator, L = [L_0 0 0; 0 L_1 0; B_0 B_1 L_S]. The domains share no mass entry, so
/// their forward and backward solves are independent and run in parallel; only the
/// separator (the slots of one side that touch the other) is solved serially, with
/// L_S the Cholesky factor of the Schur complement M_SS - sum_k B_k B_k^T.
#[derive(Clone, Debug)]
pub struct Split<T> {
    /// Per domain: slots in solve order, factor, coupling rows B_k.
    pub domains: Vec<Domain<T>>,
    /// Separator slots in solve order.
    pub sep_slots: Vec<u32>,
    /// Factor of the separator's Schur complement.
    pub sep: Envelope<T>,
}

/// One domain of the split factor.
#[derive(Clone, Debug)]
pub struct Domain<T> {
    /// Slots in solve order.
    pub slots: Vec<u32>,
    /// Factor of the domain block.
    pub factor: Envelope<T>,
    /// Row j of B_k (separator slot j) spans local columns `border_first[j]..len`.
    border_first: Vec<u32>,
    /// Start of row j in `border`.
    border_start: Vec<usize>,
    border: Vec<T>,
}

impl<T: Scalar> Domain<T> {
    /// Loads the domain's right-hand side, runs L_k y = b_k and accumulates w = B_k y.
    pub fn forward(&self, rhs: &[[T; 3]], y: &mut [[T; 4]], w: &mut [[T; 4]]) {
        self.load(rhs, y);
        self.factor.forward(y);
        self.border_product(y, w);
    }

    /// Loads the right-hand side of the domain's slots into y.
    fn load(&self, rhs: &[[T; 3]], y: &mut [[T; 4]]) {
        let z = T::splat(0.0);
        for (yk, &s) in y.iter_mut().zip(&self.slots) {
            let r = rhs[s as usize];
            *yk = [r[0], r[1], r[2], z];
        }
    }

    /// w = B_k y (after the forward substitution).
    fn border_product(&self, y: &[[T; 4]], w: &mut [[T; 4]]) {
        let z = T::splat(0.0);
        for (j, wj) in w.iter_mut().enumerate() {
            let (c0, start) = (self.border_first[j] as usize, self.border_start[j]);
            let row = &self.border[start..start + y.len() - c0];
            let mut acc = [z; 4];
            for (lv, yk) in row.iter().zip(&y[c0..]) {
                for c in 0..4 {
                    acc[c] += *lv * yk[c];
                }
            }
            *wj = acc;
        }
    }

    /// y -= B_k^T x_S.
    fn subtract_border(&self, xs: &[[T; 4]], y: &mut [[T; 4]]) {
        for (j, xj) in xs.iter().enumerate() {
            let (c0, start) = (self.border_first[j] as usize, self.border_start[j]);
            let row = &self.border[start..start + y.len() - c0];
            for (lv, yk) in row.iter().zip(&mut y[c0..]) {
                for c in 0..4 {
                    yk[c] -= *lv * xj[c];
                }
            }
        }
    }

    /// [`Domain::forward`] of both domains of a split on one thread, the two
    /// substitutions interleaved (same bits as two calls).
    pub fn forward_pair(
        d: &[Domain<T>],
        rhs: &[[T; 3]],
        y: [&mut [[T; 4]]; 2],
        w: [&mut [[T; 4]]; 2],
    ) {
        let [y0, y1] = y;
        let [w0, w1] = w;
        d[0].load(rhs, y0);
        d[1].load(rhs, y1);
        Envelope::forward_pair([&d[0].factor, &d[1].factor], [&mut *y0, &mut *y1]);
        d[0].border_product(y0, w0);
        d[1].border_product(y1, w1);
    }

    /// [`Domain::backward`] of both domains on one thread, interleaved (same bits).
    pub fn backward_pair(d: &[Domain<T>], xs: &[[T; 4]], y: [&mut [[T; 4]]; 2]) {
        let [y0, y1] = y;
        d[0].subtract_border(xs, y0);
        d[1].subtract_border(xs, y1);
        Envelope::backward_pair([&d[0].factor, &d[1].factor], [y0, y1]);
    }

    /// Runs L_k^T x_k = y_k - B_k^T x_S in place (x_S: the separator solution).
    pub fn backward(&self, xs: &[[T; 4]], y: &mut [[T; 4]]) {
        self.subtract_border(xs, y);
        self.factor.backward(y);
    }
}

impl<T: Scalar> Split<T> {
    /// Separator solve: y_S = b_S - sum_k w_k (domain order), L_S L_S^T x_S = y_S.
    pub fn separator(&self, rhs: &[[T; 3]], w: &[&[[T; 4]]], xs: &mut [[T; 4]]) {
        let z = T::splat(0.0);
        for (j, (x, &s)) in xs.iter_mut().zip(&self.sep_slots).enumerate() {
            let r = rhs[s as usize];
            let mut acc = [r[0], r[1], r[2], z];
            for wk in w {
                for c in 0..4 {
                    acc[c] -= wk[j][c];
                }
            }
            *x = acc;
        }
        self.sep.forward(xs);
        self.sep.backward(xs);
    }
}

/// Per-slot diagonal mass of `model` in slot order, fixed slots included (the kinetic
/// energy counts them): with lumped mass the lumped slot masses, with consistent mass the
/// diagonal of the consistent matrix (the GPU's Jacobi preconditioner) [kg or kg m^2].
/// Summed element by element in model order, so every backend gets the same bits.
pub fn slot_diagonal(model: &NetModel) -> Vec<f64> {
    let consistent = model.mass_kind == MassKind::Consistent;
    let mut mass = vec![0.0f64; model.n_slots];
    for e in &model.elements {
        let rho_a = model.groups[e.group as usize].rho_a;
        let m = if consistent {
            let c = consistent_mass(rho_a, e.l0);
            [c[0][0], c[1][1], c[2][2], c[3][3]]
        } else {
            lumped_mass(rho_a, e.l0)
        };
        for (s, me) in e.slots.iter().zip(m) {
            mass[*s as usize] += me;
        }
    }
    mass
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
    /// Fails, naming the slot, when M_ff is not positive definite.
    pub fn new(
        model: &NetModel,
        kind: MassKind,
        fixed: &[bool],
    ) -> Result<MassSolver<T>, MassNotPositive> {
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
                    let inv = 1.0 / v;
                    if !(v > 0.0 && inv.is_finite()) {
                        return Err(MassNotPositive { slot: i, pivot: v });
                    }
                    inv_diag[i as usize] = T::splat(inv);
                }
            }
            return Ok(MassSolver {
                split: None,
                inv_diag,
                coupling,
            });
        }
        let mut adj = vec![Vec::new(); n];
        for &(i, j) in m.keys() {
            if i != j {
                adj[i as usize].push(j);
                adj[j as usize].push(i);
            }
        }
        let order = rcm_order(n, &free, &adj);
        Ok(MassSolver {
            split: Some(split_factor(&m, order, &adj)?),
            inv_diag: Vec::new(),
            coupling,
        })
    }

    /// The split consistent factor (None for lumped mass).
    pub fn split(&self) -> Option<&Split<T>> {
        self.split.as_ref()
    }

    /// Inverse lumped mass per slot, 0 at fixed slots (empty for consistent mass).
    pub fn inverse_lumped(&self) -> &[T] {
        &self.inv_diag
    }

    /// Number of stored factor entries (memory and cost of a solve).
    pub fn factor_len(&self) -> usize {
        match &self.split {
            Some(sp) => {
                sp.sep.stored()
                    + sp.domains
                        .iter()
                        .map(|d| d.factor.stored() + d.border.len())
                        .sum::<usize>()
            }
            None => self.inv_diag.len(),
        }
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

    /// Solves M_ff a_f = rhs_f, writing a_f into `out` (fixed slots untouched). The
    /// serial form of the phases the CPU backend runs in parallel (same bits).
    pub fn solve(&self, rhs: &[[T; 3]], out: &mut [[T; 3]]) {
        let Some(sp) = &self.split else {
            for (s, (o, r)) in out.iter_mut().zip(rhs).enumerate() {
                let inv = self.inv_diag[s];
                if inv != T::splat(0.0) {
                    *o = [r[0] * inv, r[1] * inv, r[2] * inv];
                }
            }
            return;
        };
        let z = [T::splat(0.0); 4];
        let mut ys: Vec<Vec<[T; 4]>> = sp.domains.iter().map(|d| vec![z; d.slots.len()]).collect();
        let mut ws: Vec<Vec<[T; 4]>> = sp
            .domains
            .iter()
            .map(|_| vec![z; sp.sep_slots.len()])
            .collect();
        let mut xs = vec![z; sp.sep_slots.len()];
        for (k, d) in sp.domains.iter().enumerate() {
            d.forward(rhs, &mut ys[k], &mut ws[k]);
        }
        let wr: Vec<&[[T; 4]]> = ws.iter().map(|w| w.as_slice()).collect();
        sp.separator(rhs, &wr, &mut xs);
        for (j, &s) in sp.sep_slots.iter().enumerate() {
            out[s as usize] = [xs[j][0], xs[j][1], xs[j][2]];
        }
        for (k, d) in sp.domains.iter().enumerate() {
            d.backward(&xs, &mut ys[k]);
            for (y, &s) in ys[k].iter().zip(&d.slots) {
                out[s as usize] = [y[0], y[1], y[2]];
            }
        }
    }

    /// Diagonal entry of M_ff^-1 at a free slot (the compliance a point force sees);
    /// used to bound penalty-spring frequencies.
    /// O(1) for lumped mass (one entry); a full solve, O(factor entries), for consistent
    /// mass.
    pub fn inverse_diagonal(&self, slot: u32, n_slots: usize) -> f64 {
        if self.split.is_none() {
            return self.inv_diag[slot as usize].to_f64();
        }
        let mut rhs = vec![[T::splat(0.0); 3]; n_slots];
        rhs[slot as usize] = [T::splat(1.0); 3];
        let mut out = vec![[T::splat(0.0); 3]; n_slots];
        self.solve(&rhs, &mut out);
        out[slot as usize][0].to_f64()
    }
}

/// Splits the free slots (in RCM order) into two domains and a separator and factors the
/// arrow form; one domain (no separator) when the net is small or the separator large.
fn split_factor<T: Scalar>(
    m: &BTreeMap<(u32, u32), f64>,
    order: Vec<u32>,
    adj: &[Vec<u32>],
) -> Result<Split<T>, MassNotPositive> {
    let nf = order.len();
    let n = adj.len();
    // side[s]: 0 or 1 for the domains, 2 for the separator, u8::MAX for fixed slots.
    let mut side = vec![u8::MAX; n];
    let cut = nf / 2;
    for (k, &s) in order.iter().enumerate() {
        side[s as usize] = (k >= cut) as u8;
    }
    // The separator: slots of the second half that touch the first. The second half is
    // walked in reverse so its separator-adjacent slots come last in its solve order (the
    // first half's already do): the coupling rows B_k then span a band-wide tail only.
    let mut sep: Vec<u32> = order[cut..]
        .iter()
        .copied()
        .filter(|&s| adj[s as usize].iter().any(|&w| side[w as usize] == 0))
        .collect();
    let split = nf >= SPLIT_MIN_SLOTS && !sep.is_empty() && sep.len() <= MAX_SEPARATOR;
    let (d0, d1): (Vec<u32>, Vec<u32>) = if split {
        for &s in &sep {
            side[s as usize] = 2;
        }
        let d1 = order[cut..]
            .iter()
            .rev()
            .copied()
            .filter(|&s| side[s as usize] == 1)
            .collect();
        (order[..cut].to_vec(), d1)
    } else {
        sep.clear();
        (order, Vec::new())
    };
    let mut pos = vec![u32::MAX; n];
    for list in [&d0, &d1, &sep] {
        for (k, &s) in list.iter().enumerate() {
            pos[s as usize] = k as u32;
        }
    }
    if !split {
        side.iter_mut().for_each(|x| {
            if *x != u8::MAX {
                *x = 0
            }
        });
    }
    // Blocks: within-domain entries, domain-separator couplings, separator entries.
    let mut inner: [Vec<(u32, u32, f64)>; 2] = [Vec::new(), Vec::new()];
    let mut border: [Vec<Vec<(u32, f64)>>; 2] =
        [vec![Vec::new(); sep.len()], vec![Vec::new(); sep.len()]];
    let ns = sep.len();
    let mut schur = vec![0.0f64; ns * ns];
    for (&(i, j), &v) in m {
        let (si, sj) = (side[i as usize], side[j as usize]);
        if si == u8::MAX || sj == u8::MAX {
            continue;
        }
        let (pi, pj) = (pos[i as usize], pos[j as usize]);
        match (si, sj) {
            (2, 2) => {
                let (r, c) = (pi.max(pj) as usize, pi.min(pj) as usize);
                schur[r * ns + c] += v;
            }
            (2, k) => border[k as usize][pi as usize].push((pj, v)),
            (k, 2) => border[k as usize][pj as usize].push((pi, v)),
            (k, l) => {
                assert!(k == l, "mass entry couples the two domains");
                inner[k as usize].push((pi.max(pj), pi.min(pj), v));
            }
        }
    }
    let mut domains = Vec::new();
    for (k, slots) in [d0, d1].into_iter().enumerate() {
        if slots.is_empty() {
            continue;
        }
        let (factor, f64_factor) =
            Envelope::<T>::factor(slots.len(), &inner[k]).map_err(|e| MassNotPositive {
                slot: slots[e.row],
                pivot: e.pivot,
            })?;
        let mut rows = Vec::with_capacity(ns);
        for entries in &border[k] {
            rows.push(f64_factor.forward_sparse(entries));
        }
        // Schur complement: M_SS - B_k B_k^T (lower triangle).
        for a in 0..ns {
            for b in 0..=a {
                let (ca, za) = &rows[a];
                let (cb, zb) = &rows[b];
                let c0 = (*ca).max(*cb);
                let mut dot = 0.0;
                for c in c0..slots.len() {
                    dot += za[c - ca] * zb[c - cb];
                }
                schur[a * ns + b] -= dot;
            }
        }
        let mut border_first = Vec::with_capacity(ns);
        let mut border_start = Vec::with_capacity(ns);
        let mut values = Vec::new();
        for (c0, z) in rows {
            border_first.push(c0 as u32);
            border_start.push(values.len());
            values.extend(z.iter().map(|&x| T::splat(x)));
        }
        domains.push(Domain {
            slots,
            factor,
            border_first,
            border_start,
            border: values,
        });
    }
    let sep_entries: Vec<(u32, u32, f64)> = (0..ns)
        .flat_map(|a| (0..=a).map(move |b| (a, b)))
        .filter(|&(a, b)| a == b || schur[a * ns + b] != 0.0)
        .map(|(a, b)| (a as u32, b as u32, schur[a * ns + b]))
        .collect();
    let (sep_factor, _) = Envelope::<T>::factor(ns, &sep_entries).map_err(|e| MassNotPositive {
        slot: sep[e.row],
        pivot: e.pivot,
    })?;
    Ok(Split {
        domains,
        sep_slots: sep,
        sep: sep_factor,
    })
}
