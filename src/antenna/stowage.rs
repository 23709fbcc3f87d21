//! Stowability of an antenna (README "Stowability", docs/model.md section 5): the folded
//! state's stowed strain per cable group and the geometric lower bound from the corners'
//! folded positions, with the `failure_strain` warnings (the figures themselves are in
//! [`crate::outcome::stowage`]).
//!
//! The corners are the anchored net nodes (front corners on the upper joints or their
//! standoff points, rear corners on the lower joints), placed where the truss state puts
//! their anchor points: for the bound only the distances matter, so a synchronous state at
//! theta0 gives them without any fold.

use super::build::AntennaModel;
use super::schedule::anchor_motion;
use crate::outcome::stowage::{Stowage, group_strains, path_bound};
use crate::solver::prepare::Prepared;
use crate::state::SimState;
use crate::truss::dynamics::TrussState;
use std::path::Path;

/// Each group's `failure_strain` (model group order), from its material.
pub fn failure_strains(prep: &Prepared) -> Vec<Option<f64>> {
    let s = &prep.scenario;
    prep.model
        .groups
        .iter()
        .map(|g| {
            s.groups
                .iter()
                .find(|sg| sg.name == g.name)
                .and_then(|sg| s.materials.iter().find(|m| m.name == sg.material))
                .and_then(|m| m.failure_strain)
        })
        .collect()
}

/// The anchored corners (node, anchor point in `state`, node name).
pub fn corners(
    prep: &Prepared,
    a: &AntennaModel,
    state: &TrussState,
) -> Vec<(u32, [f64; 3], String)> {
    let c = a.truss.geom.configure(&state.theta);
    let (points, _) = anchor_motion(a, &c, state);
    let mut names = vec![String::new(); prep.model.n_nodes];
    for (name, &i) in &prep.model.node_names {
        if let Some(slot) = names.get_mut(i as usize) {
            *slot = name.clone();
        }
    }
    prep.model
        .anchors
        .iter()
        .zip(points)
        .map(|(an, p)| (an.slot, p, names[an.slot as usize].clone()))
        .collect()
}

/// Both figures: the stowed strain from `stowed` (net slots and the truss state they
/// belong to) when given, else only the bound, from a synchronous truss at theta0. None
/// without a net.
pub fn stowage(
    prep: &Prepared,
    a: &AntennaModel,
    stowed: Option<(&[[f64; 3]], &TrussState)>,
) -> Option<Stowage> {
    if a.anchor_joints.is_empty() {
        return None;
    }
    let failure = failure_strains(prep);
    let synchronous = TrussState::synchronous(a.truss.geom.n, a.theta0);
    let truss = stowed.map_or(&synchronous, |s| s.1);
    let bound = path_bound(&prep.model, &corners(prep, a, truss));
    let groups = stowed.map_or_else(Vec::new, |(q, _)| group_strains(&prep.model, q, &failure));
    Some(Stowage::new(groups, bound, &prep.model, &failure))
}

/// The stowability of a fold result (a state at t = 0 with its truss section), None for
/// any other state (a checkpoint: its net is no longer the stowed one).
pub fn of_start_state(prep: &Prepared, a: &AntennaModel, st: &SimState) -> Option<Stowage> {
    let truss = st.truss.as_ref().filter(|_| st.time == 0.0)?;
    stowage(prep, a, Some((&st.q, &truss.state)))
}

/// What `hoopsim check` prints: the bound always, the stowed strain from the fold cache
/// at `cache` when it holds the fold of this very scenario (a fold costs a damped run; check
/// builds nothing of that size), else a line saying how to get it.
pub fn check_lines(prep: &Prepared, cache: Option<&Path>) -> Vec<(String, String)> {
    let Some(a) = &prep.antenna else {
        return Vec::new();
    };
    let folded = cache.and_then(|p| super::fold_cache::cached(prep, p).map(|s| (p, s)));
    let s = match &folded {
        Some((_, st)) => of_start_state(prep, a, st),
        None => stowage(prep, a, None),
    };
    let Some(s) = s else {
        return Vec::new();
    };
    let mut lines = s.lines();
    match (&folded, cache) {
        (Some((p, _)), _) => lines.insert(
            0,
            (
                "stowed state".into(),
                format!("the fold cached in {}", p.display()),
            ),
        ),
        (None, p) => lines.insert(
            0,
            (
                "stowed strain".into(),
                format!(
                    "not known: no fold of this scenario cached{} (`hoopsim fold` or `hoopsim run` writes it); the bound below needs none",
                    p.map_or(String::new(), |p| format!(" in {}", p.display()))
                ),
            ),
        ),
    }
    lines
}
