//! Element evaluation of the CPU backend: one work item (a run of elements of one kind)
//! in SIMD lanes, and the per-item sums the substep needs (dissipation, kinetic energy,
//! the first unphysical element), so no serial pass over all elements remains.

use crate::net::element::{
    ElementOutput, ElementParams, consistent_mass, element_forces_with, lumped_mass,
};
use crate::net::model::NetModel;
use crate::net::real::{Real, Scalar};
use crate::scenario::MassKind;

/// One evaluated element, in internal (kind-sorted) order.
#[derive(Clone, Copy, Debug)]
pub struct ElemOut<T> {
    pub force: [[T; 3]; 4],
    pub tension: T,
    pub energy: T,
    pub dissipation: T,
}

/// A contiguous run of internal elements of one kind.
#[derive(Clone, Copy, Debug)]
pub struct WorkItem {
    /// First internal element.
    pub start: usize,
    /// One past the last internal element.
    pub end: usize,
    /// Index of the item's first lane batch in `lane_params`.
    pub lane_base: usize,
    /// Green strain (else engineering strain).
    pub green: bool,
    /// With bending.
    pub bending: bool,
    /// Bending with its Kelvin-Voigt term (`damping_bending` > 0 in some lane's group).
    pub bend_damping: bool,
}

/// Sums over one work item, in element order (so the totals, summed over items in item
/// order, do not depend on which thread evaluated which item).
#[derive(Clone, Copy, Debug, Default)]
pub struct ItemStats {
    /// Damping power of the item's elements [W].
    pub dissipation: f64,
    /// Kinetic energy 1/2 v^T M_e v of the item's elements [J] (only when mass damping
    /// needs it).
    pub kinetic: f64,
    /// First internal element of the item with a non-finite or unphysical energy.
    pub bad: Option<usize>,
}

/// Evaluates a work item and returns its sums.
#[allow(clippy::too_many_arguments)]
pub fn eval_with_stats<T: Scalar>(
    w: WorkItem,
    q: &[[T; 3]],
    v: &[[T; 3]],
    slots: &[[u32; 4]],
    lane_params: &[ElementParams<T::Lanes>],
    out: &mut [ElemOut<T>],
    energy_limit: &[f64],
    kinetic: Option<(&NetModel, &[u32])>,
) -> ItemStats {
    let args = (w, q, v, slots, lane_params);
    match (w.green, w.bending, w.bend_damping) {
        (true, true, true) => eval_item::<T, true, true, true>(args, out),
        (true, true, false) => eval_item::<T, true, true, false>(args, out),
        (true, false, _) => eval_item::<T, true, false, false>(args, out),
        (false, true, true) => eval_item::<T, false, true, true>(args, out),
        (false, true, false) => eval_item::<T, false, true, false>(args, out),
        (false, false, _) => eval_item::<T, false, false, false>(args, out),
    }
    let mut st = ItemStats::default();
    for (k, o) in out.iter().enumerate() {
        let en = o.energy.to_f64();
        let f0 = o.force[0][0].to_f64() + o.force[1][0].to_f64() + o.force[3][2].to_f64();
        if !en.is_finite() || !f0.is_finite() || en > energy_limit[w.start + k] {
            st.bad = Some(w.start + k);
            break;
        }
        st.dissipation += o.dissipation.to_f64();
    }
    if let Some((model, order)) = kinetic {
        for &me in &order[w.start..w.end] {
            st.kinetic += element_kinetic(model, me as usize, v);
        }
    }
    st
}

/// 1/2 v_e^T M_e v_e of one model element, in f64.
pub fn element_kinetic<T: Scalar>(model: &NetModel, me: usize, vel: &[[T; 3]]) -> f64 {
    let e = &model.elements[me];
    let rho_a = model.groups[e.group as usize].rho_a;
    let v = e.slots.map(|s| vel[s as usize].map(|x| x.to_f64()));
    let mut ke = 0.0;
    match model.mass_kind {
        MassKind::Consistent => {
            let m = consistent_mass(rho_a, e.l0);
            for a in 0..4 {
                for b in 0..4 {
                    ke +=
                        0.5 * m[a][b] * (v[a][0] * v[b][0] + v[a][1] * v[b][1] + v[a][2] * v[b][2]);
                }
            }
        }
        MassKind::Lumped => {
            let m = lumped_mass(rho_a, e.l0);
            for a in 0..4 {
                ke += 0.5 * m[a] * (v[a][0] * v[a][0] + v[a][1] * v[a][1] + v[a][2] * v[a][2]);
            }
        }
    }
    ke
}

/// What a work item reads: the item, q, v, the element slots and the lane parameters.
type ItemInputs<'a, T> = (
    WorkItem,
    &'a [[T; 3]],
    &'a [[T; 3]],
    &'a [[u32; 4]],
    &'a [ElementParams<<T as Scalar>::Lanes>],
);

/// Evaluates one work item in SIMD lanes (partial tail lanes repeat the first element).
fn eval_item<T: Scalar, const GREEN: bool, const BENDING: bool, const BEND_DAMPING: bool>(
    (w, q, v, slots, lane_params): ItemInputs<T>,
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
        let r: ElementOutput<T::Lanes> = element_forces_with::<
            T::Lanes,
            GREEN,
            BENDING,
            BEND_DAMPING,
        >(&e, &ed, &lane_params[batch]);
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
