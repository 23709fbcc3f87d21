//! A batch of nets as one net: the disjoint union of the variants' models, each variant's
//! slots, elements, groups, cables, pins, loads and anchors shifted into a range of its
//! own, so that the existing kernels (one invocation per element, per slot) run every
//! variant in one dispatch each, with the per-variant parameters (EA, EI, damping, stress-free
//! lengths, masses, loads, pins, initial state) in the ordinary per-element and per-slot
//! arrays: the batch index is the element or slot index divided by the variant's range.
//!
//! Why the union reproduces each variant's single run bit for bit: every kernel computes
//! an element or a slot from that element's or slot's data only; the GPU backend sorts
//! elements by (kind, model index), which keeps each variant's elements in its own single
//! order, so each slot's gather sums the same terms in the same order; a variant's groups
//! get group indices of their own, so no reduction segment mixes variants and each
//! variant's segments are its single run's; and each variant's slot range is padded to a
//! multiple of the reduction block ([`RWG`]) with massless, unconnected, unloaded slots
//! that stay at rest at the origin and add exact zeros, so its slot blocks are its single
//! run's blocks too.
//!
//! What a batch shares, and so must be equal across its variants: the step dt (the
//! caller picks one), the mass-proportional damping (`simulation.mass_damping`, one
//! uniform) and the mass kind; lumped mass only (the consistent-mass Chebyshev plan is
//! one for the whole net and the padding slots have no mass to precondition).

use crate::gpu::context::GpuError;
use crate::gpu::layout::RWG;
use crate::net::model::NetModel;
use crate::scenario::MassKind;
use std::ops::Range;

/// Where one variant lives in the union.
#[derive(Clone, Debug, PartialEq)]
pub struct VariantRanges {
    /// Its slots (the variant's slot s is union slot `slots.start + s`).
    pub slots: Range<usize>,
    /// Its slots with the padding up to the next multiple of RWG.
    pub padded: Range<usize>,
    /// Its elements (model order).
    pub elements: Range<usize>,
    /// Its groups.
    pub groups: Range<usize>,
    /// Its element reduction segments (the GPU backend's segments, in order).
    pub segments: Range<usize>,
    /// Its slot reduction blocks.
    pub blocks: Range<usize>,
    /// Its anchors (antenna nets: the union's anchor i of this variant is
    /// `anchors.start + i`, in the variant's order).
    pub anchors: Range<usize>,
}

/// The layout of a batch in its union model.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchLayout {
    /// One entry per variant, in order.
    pub variants: Vec<VariantRanges>,
}

/// Element reduction segments of a model as the GPU backend cuts them: each group's
/// elements in runs of up to RWG (see `NetData::new`).
fn segment_count(model: &NetModel) -> usize {
    let mut per_group = vec![0usize; model.groups.len()];
    for e in &model.elements {
        per_group[e.group as usize] += 1;
    }
    per_group.iter().map(|n| n.div_ceil(RWG as usize)).sum()
}

fn shift(s: u32, by: usize) -> u32 {
    s + by as u32
}

/// Refuses a batch the union cannot run as each variant's single run.
fn check(models: &[&NetModel]) -> Result<(), GpuError> {
    let Some(first) = models.first() else {
        return Err(GpuError::Unsupported(
            "an ensemble needs at least one variant".into(),
        ));
    };
    for (i, m) in models.iter().enumerate() {
        if m.mass_kind != MassKind::Lumped {
            return Err(GpuError::Unsupported(format!(
                "variant {i}: simulation.mass = consistent; GPU ensembles run lumped mass only (one Chebyshev plan would serve every variant, and the batch's padding slots have no mass to precondition)"
            )));
        }
        if m.mass_damping.to_bits() != first.mass_damping.to_bits() {
            return Err(GpuError::Unsupported(format!(
                "variant {i}: simulation.mass_damping = {} differs from variant 0's {}; a batch shares one mass-proportional damping (run the values as separate ensembles)",
                m.mass_damping, first.mass_damping
            )));
        }
    }
    Ok(())
}

/// The union of `models` and where each variant lives in it.
pub fn union_model(models: &[&NetModel]) -> Result<(NetModel, BatchLayout), GpuError> {
    check(models)?;
    let first = models[0];
    let total_slots: usize = models
        .iter()
        .map(|m| m.n_slots.div_ceil(RWG as usize) * RWG as usize)
        .sum();
    let mut u = NetModel {
        // Every slot counts as a node here: positions of the union are never read as
        // such (a variant's positions are the first n_nodes slots of its range).
        n_nodes: total_slots,
        n_slots: total_slots,
        elements: Vec::new(),
        groups: Vec::new(),
        cables: Vec::new(),
        pins: Vec::new(),
        held: Vec::new(),
        loads: Vec::new(),
        anchors: Vec::new(),
        probes: Vec::new(),
        q0: Vec::with_capacity(total_slots),
        v0: Vec::with_capacity(total_slots),
        gravity_load: Vec::with_capacity(total_slots),
        gravity: first.gravity,
        mass_kind: first.mass_kind,
        mass_damping: first.mass_damping,
        node_names: Default::default(),
    };
    let mut variants = Vec::with_capacity(models.len());
    let (mut segs, mut blocks) = (0usize, 0usize);
    for m in models {
        let so = u.q0.len();
        let eo = u.elements.len();
        let go = u.groups.len();
        let ao = u.anchors.len();
        let padded = m.n_slots.div_ceil(RWG as usize) * RWG as usize;
        u.elements.extend(m.elements.iter().map(|e| {
            let mut e = *e;
            e.slots = e.slots.map(|s| shift(s, so));
            e.group += go as u32;
            e
        }));
        u.groups.extend(m.groups.iter().cloned());
        u.cables.extend(m.cables.iter().map(|c| {
            let mut c = c.clone();
            c.nodes.iter_mut().for_each(|s| *s = shift(*s, so));
            c.gradient_slots.iter_mut().for_each(|s| *s = shift(*s, so));
            c.elements = c.elements.start + eo..c.elements.end + eo;
            c
        }));
        u.pins.extend(m.pins.iter().map(|p| {
            let mut p = *p;
            p.slot = shift(p.slot, so);
            p
        }));
        // Partial clamps are carried over so that the GPU backend refuses them with its own
        // message, exactly as a single GPU run of that variant would.
        u.held.extend(m.held.iter().map(|h| {
            let mut h = *h;
            h.slot = shift(h.slot, so);
            h
        }));
        u.loads.extend(m.loads.iter().map(|l| {
            let mut l = *l;
            l.slot = shift(l.slot, so);
            l
        }));
        u.anchors.extend(m.anchors.iter().map(|a| {
            let mut a = *a;
            a.slot = shift(a.slot, so);
            a
        }));
        let pad = padded - m.n_slots;
        u.q0.extend(
            m.q0.iter()
                .copied()
                .chain(std::iter::repeat_n([0.0; 3], pad)),
        );
        u.v0.extend(
            m.v0.iter()
                .copied()
                .chain(std::iter::repeat_n([0.0; 3], pad)),
        );
        u.gravity_load.extend(
            m.gravity_load
                .iter()
                .copied()
                .chain(std::iter::repeat_n([0.0; 3], pad)),
        );
        let ns = segment_count(m);
        let nb = padded / RWG as usize;
        variants.push(VariantRanges {
            slots: so..so + m.n_slots,
            padded: so..so + padded,
            elements: eo..eo + m.elements.len(),
            groups: go..go + m.groups.len(),
            segments: segs..segs + ns,
            blocks: blocks..blocks + nb,
            anchors: ao..ao + m.anchors.len(),
        });
        segs += ns;
        blocks += nb;
    }
    Ok((u, BatchLayout { variants }))
}
