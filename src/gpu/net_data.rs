//! Host-side static arrays of a net in the GPU layout, built once from the model.
//!
//! The element order, the incidence list and the lumped mass are the CPU backend's: elements
//! sorted by (kind, model index), so the per-slot gather sums the same terms in the same
//! order on both backends; slot -> (internal element * 4 + local) in CSR form.

use super::context::GpuError;
use super::layout::*;
use crate::net::element::StrainMeasure;
pub use crate::net::model::incidence;
use crate::net::model::{NetModel, PinMode};

/// Static data of one net.
pub struct NetData {
    /// internal element -> model element.
    pub order: Vec<u32>,
    /// Per internal element.
    pub elems: Vec<ElemParams>,
    /// [begin, end) of each kind in internal order.
    pub kinds: [(u32, u32); 4],
    /// Per slot.
    pub slots: Vec<SlotInfo>,
    /// CSR incidence (internal element * 4 + local).
    pub inc: Vec<u32>,
    /// Gravity load per slot, flattened xyz.
    pub gravity: Vec<f32>,
    /// Loads sorted by slot (stable: model order within a slot), and their model index.
    pub loads: Vec<(usize, LoadInfo)>,
    /// Per pin (model order).
    pub pins: Vec<PinInfo>,
    /// Per anchor (model order).
    pub anchors: Vec<AnchorInfo>,
    /// Element reduction segments (by group, up to RWG each).
    pub segs: Vec<ElemSeg>,
    /// Internal element indices sorted by group.
    pub glist: Vec<u32>,
    /// Per-slot mass (lumped) or mass diagonal (consistent), f64.
    pub diag: Vec<f64>,
    /// Fixed slots.
    pub fixed: Vec<bool>,
}

/// Kind index of a group, as the CPU backend sorts: (engineering) * 2 + (no bending).
pub fn kind_of(model: &NetModel, e: usize) -> usize {
    let g = &model.groups[model.elements[e].group as usize];
    (g.strain == StrainMeasure::Engineering) as usize * 2 + (!g.bending) as usize
}

/// Splits an f64 into a two-float (hi + lo represents it to ~2^-48 relative).
pub fn split(x: f64) -> (f32, f32) {
    let hi = x as f32;
    (hi, (x - hi as f64) as f32)
}

impl NetData {
    /// Builds the arrays; refuses what the GPU backend does not implement.
    pub fn new(model: &NetModel) -> Result<NetData, GpuError> {
        let n = model.n_slots;
        let mut order: Vec<u32> = (0..model.elements.len() as u32).collect();
        order.sort_by_key(|&i| (kind_of(model, i as usize), i));
        let mut kinds = [(0u32, 0u32); 4];
        for k in 0..4 {
            let b = order.partition_point(|&i| kind_of(model, i as usize) < k) as u32;
            let e = order.partition_point(|&i| kind_of(model, i as usize) <= k) as u32;
            kinds[k] = (b, e);
        }
        let elems: Vec<ElemParams> = order
            .iter()
            .map(|&i| {
                let e = &model.elements[i as usize];
                let g = &model.groups[e.group as usize];
                ElemParams {
                    slots: e.slots,
                    l0: e.l0 as f32,
                    ea: g.ea as f32,
                    ei: if g.bending { g.ei as f32 } else { 0.0 },
                    beta_axial: g.beta_axial as f32,
                    beta_bending: g.beta_bending as f32,
                    tension_only: if g.tension_only { 1.0 } else { 0.0 },
                    material_curvature: g.curvature.flag() as f32,
                    _pad0: 0.0,
                    _pad1: 0.0,
                    _pad2: 0.0,
                    energy_limit: (50.0 * (g.ea * e.l0 + g.ei / e.l0)) as f32,
                    mass_m: (g.rho_a * e.l0 / 420.0) as f32,
                }
            })
            .collect();
        let (start, inc) = incidence(&elems.iter().map(|e| e.slots).collect::<Vec<_>>(), n);
        // Lumped mass per slot (also at fixed slots: the kinetic energy counts them), or
        // the diagonal of the consistent mass (the Jacobi preconditioner).
        let mass = crate::net::mass::slot_diagonal(model);
        if let Some(h) = model.held.first() {
            return Err(GpuError::Unsupported(format!(
                "pin[{}].dofs holds part of a slot (a partial clamp); the GPU backend holds whole slots only (\"position\", \"position+gradient\"): run it with --backend cpu or simulation.integrator = \"implicit\"",
                h.entry
            )));
        }
        let fixed = model.fixed_mask();
        let mut pin_of = vec![NONE; n];
        for (i, p) in model.pins.iter().enumerate() {
            pin_of[p.slot as usize] = i as u32;
        }
        let mut anchor_of = vec![NONE; n];
        for (i, a) in model.anchors.iter().enumerate() {
            if anchor_of[a.slot as usize] != NONE {
                return Err(GpuError::Unsupported(format!(
                    "two anchors on slot {}: the GPU backend holds one anchor per slot",
                    a.slot
                )));
            }
            anchor_of[a.slot as usize] = i as u32;
        }
        let mut loads: Vec<(usize, LoadInfo)> = model
            .loads
            .iter()
            .enumerate()
            .map(|(i, l)| {
                (
                    i,
                    LoadInfo {
                        force: l.force.map(|x| x as f32),
                        first: 0,
                        end: 0,
                    },
                )
            })
            .collect();
        loads.sort_by_key(|(i, _)| model.loads[*i].slot);
        let mut load_range = vec![(0u32, 0u32); n];
        for (k, (i, _)) in loads.iter().enumerate() {
            let s = model.loads[*i].slot as usize;
            if load_range[s].1 == 0 {
                load_range[s] = (k as u32, k as u32 + 1);
            } else {
                load_range[s].1 = k as u32 + 1;
            }
        }
        let slots = (0..n)
            .map(|s| SlotInfo {
                mass: mass[s] as f32,
                inv_mass: if fixed[s] || mass[s] == 0.0 {
                    0.0
                } else {
                    // The CPU's lumped solve: 1/m in f64, rounded once.
                    (1.0 / mass[s]) as f32
                },
                pin: pin_of[s],
                anchor: anchor_of[s],
                inc_begin: start[s],
                inc_end: start[s + 1],
                load_begin: load_range[s].0,
                load_end: load_range[s].1,
            })
            .collect();
        let gravity = model
            .gravity_load
            .iter()
            .flat_map(|g| g.map(|x| x as f32))
            .collect();
        let pins = model
            .pins
            .iter()
            .map(|p| match p.mode {
                PinMode::Fixed => PinInfo {
                    mode: PIN_FIXED,
                    moving: !matches!(p.motion, crate::net::model::Motion::Still) as u32,
                    stiffness: 0.0,
                    damping: 0.0,
                },
                PinMode::Penalty { stiffness, damping } => PinInfo {
                    mode: PIN_PENALTY,
                    moving: !matches!(p.motion, crate::net::model::Motion::Still) as u32,
                    stiffness: stiffness as f32,
                    damping: damping as f32,
                },
            })
            .collect();
        let anchors = model
            .anchors
            .iter()
            .map(|a| AnchorInfo {
                stiffness: a.stiffness as f32,
                damping: a.damping as f32,
            })
            .collect();
        let mut glist: Vec<u32> = (0..order.len() as u32).collect();
        glist.sort_by_key(|&ie| (model.elements[order[ie as usize] as usize].group, ie));
        let mut segs = Vec::new();
        let mut k = 0;
        while k < glist.len() {
            let g = model.elements[order[glist[k] as usize] as usize].group;
            let mut end = k;
            while end < glist.len()
                && end - k < RWG as usize
                && model.elements[order[glist[end] as usize] as usize].group == g
            {
                end += 1;
            }
            segs.push(ElemSeg {
                group: g,
                begin: k as u32,
                end: end as u32,
                _pad: 0,
            });
            k = end;
        }
        Ok(NetData {
            order,
            elems,
            kinds,
            slots,
            inc,
            gravity,
            loads,
            pins,
            anchors,
            segs,
            glist,
            diag: mass,
            fixed,
        })
    }
}
