//! Stowability: how far the folded (stowed) net is stretched (docs/model.md section 5,
//! README "Stowability"). Two figures:
//!
//! - the largest stowed strain per cable group: every element's arc length l in the
//!   folded state against its stress-free length L0, eps = l / L0 - 1. This is the
//!   engineering strain of the element whatever the group's strain measure, so it compares
//!   directly with a cord's failure strain (aramid, graphite, steel cords: 1.5-3 %);
//! - a geometric lower bound that needs no fold at all: two net corners held by the truss
//!   (anchored nodes) sit at their folded distance d. Any chain of cords between them has
//!   a length of at least d (a curve is no shorter than its chord) while its stress-free
//!   length is the sum P of its elements' L0, so the L0-weighted mean strain along it is at
//!   least d / P - 1 and at least one of its elements is strained that much. The shortest
//!   net path (Dijkstra over the net graph with the stress-free lengths as weights) gives
//!   the sharpest such bound for a pair; the figure is the largest over all corner pairs.
//!   It holds for every stowed state with the corners where the truss puts them, however
//!   the net settles (to within the anchor springs' give, f / k_a).
//!
//! A group's material may give `failure_strain`; a warning names every group whose
//! largest stowed strain exceeds it and every group on the bounding path whose failure
//! strain the bound exceeds.

use crate::net::element::{GAUSS_W, GAUSS_XI};
use crate::net::model::NetModel;
use serde::{Deserialize, Serialize};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The stowed strain of one cable group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupStowage {
    /// Group name.
    pub name: String,
    /// Largest l / L0 - 1 over the group's elements in the stowed state [-] (negative:
    /// every element of the group is shorter than its stress-free length, i.e. slack).
    pub max_strain: f64,
    /// Index of that element (model order).
    pub element: usize,
    /// The material's `failure_strain`, if given [-].
    pub failure_strain: Option<f64>,
}

/// The geometric lower bound on the stowed strain from the shortest net path between two
/// corners.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PathBound {
    /// d / P - 1: some element on every net path between the two corners is strained at
    /// least this much when stowed [-] (negative: the path can hang slack).
    pub strain: f64,
    /// Name of the first corner node.
    pub from: String,
    /// Name of the second corner node.
    pub to: String,
    /// Stress-free length P of the shortest net path between them [m].
    pub path_length_m: f64,
    /// Their distance d in the folded state [m].
    pub folded_distance_m: f64,
    /// Elements on that path.
    pub elements: usize,
    /// Groups of the path's elements (model order, each once).
    pub groups: Vec<String>,
}

/// Both stowability figures and the warnings they raise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stowage {
    /// Largest stowed strain per group (empty when no stowed state is known: `check`
    /// without a fold cache, a run resumed from a checkpoint).
    pub groups: Vec<GroupStowage>,
    /// The geometric lower bound (None without two anchored corners).
    pub path_bound: Option<PathBound>,
    /// One line per figure that exceeds a failure strain.
    pub warnings: Vec<String>,
}

/// Arc length of element `e` in state `q` over its stress-free length, minus 1: the
/// L0-weighted mean of |r_x| - 1 by the elements' 5-point Gauss rule (exact to rounding
/// for a straight, uniformly stretched element, where |r_x| is constant).
pub fn element_strain(model: &NetModel, e: usize, q: &[[f64; 3]]) -> f64 {
    let el = &model.elements[e];
    let [ra, ga, rb, gb] = el.slots.map(|s| q[s as usize]);
    let l0 = el.l0;
    let mut mean = 0.0;
    for (&xi, &w) in GAUSS_XI.iter().zip(GAUSS_W.iter()) {
        // d/dx of the Hermite shape functions (x = xi L0).
        let d1 = (-6.0 * xi + 6.0 * xi * xi) / l0;
        let d2 = 1.0 - 4.0 * xi + 3.0 * xi * xi;
        let d3 = -d1;
        let d4 = -2.0 * xi + 3.0 * xi * xi;
        let rx: [f64; 3] = [0, 1, 2].map(|i| d1 * ra[i] + d2 * ga[i] + d3 * rb[i] + d4 * gb[i]);
        mean += w * (rx[0] * rx[0] + rx[1] * rx[1] + rx[2] * rx[2]).sqrt();
    }
    mean - 1.0
}

/// Largest stowed strain of every group of `model` in state `q`; `failure` is each
/// group's failure strain (model group order). Groups without elements are left out.
pub fn group_strains(
    model: &NetModel,
    q: &[[f64; 3]],
    failure: &[Option<f64>],
) -> Vec<GroupStowage> {
    let mut best: Vec<Option<(f64, usize)>> = vec![None; model.groups.len()];
    for (e, el) in model.elements.iter().enumerate() {
        let eps = element_strain(model, e, q);
        let b = &mut best[el.group as usize];
        if b.is_none_or(|(m, _)| eps > m) {
            *b = Some((eps, e));
        }
    }
    best.iter()
        .enumerate()
        .filter_map(|(g, b)| {
            b.map(|(max_strain, element)| GroupStowage {
                name: model.groups[g].name.clone(),
                max_strain,
                element,
                failure_strain: failure.get(g).copied().flatten(),
            })
        })
        .collect()
}

/// The net graph: per node, (neighbour, stress-free length, element).
fn graph(model: &NetModel) -> Vec<Vec<(u32, f64, u32)>> {
    let mut adj = vec![Vec::new(); model.n_nodes];
    for (e, el) in model.elements.iter().enumerate() {
        let (a, b) = (el.slots[0], el.slots[2]);
        adj[a as usize].push((b, el.l0, e as u32));
        adj[b as usize].push((a, el.l0, e as u32));
    }
    adj
}

/// Shortest stress-free path lengths from `source` to every node, and the element each
/// node was reached by (Dijkstra; lengths are > 0, so their f64 bit patterns order as
/// the numbers do).
fn dijkstra(adj: &[Vec<(u32, f64, u32)>], source: u32) -> (Vec<f64>, Vec<Option<u32>>) {
    let mut dist = vec![f64::INFINITY; adj.len()];
    let mut via = vec![None; adj.len()];
    let mut heap = BinaryHeap::new();
    dist[source as usize] = 0.0;
    heap.push(Reverse((0.0f64.to_bits(), source)));
    while let Some(Reverse((bits, u))) = heap.pop() {
        let d = f64::from_bits(bits);
        if d > dist[u as usize] {
            continue;
        }
        for &(v, w, e) in &adj[u as usize] {
            let nd = d + w;
            if nd < dist[v as usize] {
                dist[v as usize] = nd;
                via[v as usize] = Some(e);
                heap.push(Reverse((nd.to_bits(), v)));
            }
        }
    }
    (dist, via)
}

/// The geometric lower bound over every pair of `corners` (node, folded position, name).
pub fn path_bound(model: &NetModel, corners: &[(u32, [f64; 3], String)]) -> Option<PathBound> {
    let adj = graph(model);
    // (strain, i, j, P, d)
    let mut best: Option<(f64, usize, usize, f64, f64)> = None;
    for (i, ci) in corners.iter().enumerate() {
        let (dist, _) = dijkstra(&adj, ci.0);
        for (j, cj) in corners.iter().enumerate().skip(i + 1) {
            let p = dist[cj.0 as usize];
            if !(p.is_finite() && p > 0.0) {
                continue;
            }
            let d = (0..3)
                .map(|k| (ci.1[k] - cj.1[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            let strain = d / p - 1.0;
            if best.is_none_or(|b| strain > b.0) {
                best = Some((strain, i, j, p, d));
            }
        }
    }
    let (strain, i, j, p, d) = best?;
    let (_, via) = dijkstra(&adj, corners[i].0);
    let mut in_path = vec![false; model.groups.len()];
    let (mut node, mut elements) = (corners[j].0, 0usize);
    while node != corners[i].0 {
        let e = via[node as usize].expect("reached nodes have a predecessor") as usize;
        let el = &model.elements[e];
        in_path[el.group as usize] = true;
        elements += 1;
        node = if el.slots[0] == node {
            el.slots[2]
        } else {
            el.slots[0]
        };
    }
    Some(PathBound {
        strain,
        from: corners[i].2.clone(),
        to: corners[j].2.clone(),
        path_length_m: p,
        folded_distance_m: d,
        elements,
        groups: (0..in_path.len())
            .filter(|&g| in_path[g])
            .map(|g| model.groups[g].name.clone())
            .collect(),
    })
}

impl Stowage {
    /// Both figures with their warnings. `failure` is each group's failure strain (model
    /// group order).
    pub fn new(
        groups: Vec<GroupStowage>,
        path_bound: Option<PathBound>,
        model: &NetModel,
        failure: &[Option<f64>],
    ) -> Stowage {
        let mut warnings = Vec::new();
        for g in &groups {
            if let Some(f) = g.failure_strain
                && g.max_strain > f
            {
                warnings.push(format!(
                    "group {}: stowed strain {:.4} (element {}) exceeds its failure_strain {f}",
                    g.name, g.max_strain, g.element
                ));
            }
        }
        if let Some(b) = &path_bound {
            for name in &b.groups {
                let gi = model.groups.iter().position(|g| &g.name == name);
                if let Some(f) = gi.and_then(|g| failure.get(g).copied().flatten())
                    && b.strain > f
                {
                    warnings.push(format!(
                        "group {name}: the shortest net path {} -> {} ({:.4} m of cord for {:.4} m folded) forces a stowed strain of at least {:.4} on it, above its failure_strain {f}",
                        b.from, b.to, b.path_length_m, b.folded_distance_m, b.strain
                    ));
                }
            }
        }
        Stowage {
            groups,
            path_bound,
            warnings,
        }
    }

    /// Report lines ("key  value"), as `check` and the run summary print them.
    pub fn lines(&self) -> Vec<(String, String)> {
        let mut out = Vec::new();
        for g in &self.groups {
            let allowed = g
                .failure_strain
                .map_or(String::new(), |f| format!(" (failure_strain {f})"));
            out.push((
                "stowed strain".to_string(),
                format!(
                    "group {}: largest {:.4} (element {}){allowed}",
                    g.name, g.max_strain, g.element
                ),
            ));
        }
        if let Some(b) = &self.path_bound {
            out.push((
                "stowed strain bound".to_string(),
                format!(
                    "{:.4} at least: shortest net path {} -> {} is {:.4} m of cord ({} elements; {}) for a folded distance of {:.4} m",
                    b.strain,
                    b.from,
                    b.to,
                    b.path_length_m,
                    b.elements,
                    b.groups.join(", "),
                    b.folded_distance_m
                ),
            ));
        }
        for w in &self.warnings {
            out.push(("warning".to_string(), w.clone()));
        }
        out
    }
}

#[cfg(test)]
#[path = "stowage_tests.rs"]
mod tests;
