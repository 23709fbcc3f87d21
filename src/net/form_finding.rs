//! Force-density form-finding (Schek 1974) of a net of straight single-element cables.
//!
//! Given a force density q_e = T_e / l_e per edge (from the design tensions and design
//! lengths) and fixed anchor nodes, the equilibrium positions of the free nodes solve the
//! linear system sum_e q_e (x_j - x_i) = 0 at every free node i. The net built there, with
//! stress-free lengths chosen for T_e' = q_e l_e', is an exact equilibrium of the deployed
//! state (without gravity), which the generated design geometry alone is not.
//!
//! The force-density matrix D (a weighted graph Laplacian restricted to the free nodes)
//! has about 7 entries per row, so it is assembled sparse and factored once by a sparse
//! Cholesky (faer, fill-reducing AMD ordering); the three coordinates are one solve with
//! three right-hand sides. A dense factor held n^2 entries (117 GB at 120 000 free nodes)
//! and took n^3/3 operations; the sparse one is near linear on these nets (README,
//! "Scaling").

use crate::scenario::{CableSpec, NodeSpec, PointSpec};
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{Mat, Side};
use std::collections::{HashMap, HashSet};

/// One edge of the force-density network: its end nodes and force density q [N/m].
pub type Edge = (usize, usize, f64);

/// The edges, each node's free index (`usize::MAX` for a fixed node), the free nodes.
pub type Network = (Vec<Edge>, Vec<usize>, Vec<usize>);

/// Moves the free nodes to the force-density equilibrium and resets every cable's
/// pretension to q_e l_e' (its tension there). Cables must be single segments between
/// two named nodes. Returns the largest node displacement [m].
pub fn force_density(
    nodes: &mut [NodeSpec],
    cables: &mut [CableSpec],
    fixed: &[String],
) -> Result<f64, String> {
    let (edges, free_of, free) = edges_of(nodes, cables, fixed)?;
    let sol = solve_sparse(nodes, &edges, &free_of, free.len())?;
    Ok(apply(nodes, cables, &edges, &free, &sol))
}

/// The edges (with their force densities), each node's free index (`usize::MAX` for a
/// fixed node) and the free nodes in order.
pub fn edges_of(
    nodes: &[NodeSpec],
    cables: &[CableSpec],
    fixed: &[String],
) -> Result<Network, String> {
    let index: HashMap<&str, usize> = nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.name.as_str(), i))
        .collect();
    let fixed: HashSet<&str> = fixed.iter().map(String::as_str).collect();
    let mut free_of = vec![usize::MAX; nodes.len()];
    let mut free = Vec::new();
    for (i, n) in nodes.iter().enumerate() {
        if !fixed.contains(n.name.as_str()) {
            free_of[i] = free.len();
            free.push(i);
        }
    }
    let mut edges = Vec::with_capacity(cables.len());
    for c in cables {
        let ends: Vec<usize> = c
            .points
            .iter()
            .map(|p| match p {
                PointSpec::Node(name) => index
                    .get(name.as_str())
                    .copied()
                    .ok_or_else(|| format!("cable {} names unknown node {name}", c.name)),
                PointSpec::Coord(_) => Err(format!("cable {} is not between named nodes", c.name)),
            })
            .collect::<Result<_, _>>()?;
        if ends.len() != 2 {
            return Err(format!(
                "cable {} has {} points; form-finding needs single segments",
                c.name,
                ends.len()
            ));
        }
        let l = dist(nodes[ends[0]].position, nodes[ends[1]].position);
        let t = c.pretension.unwrap_or(0.0);
        edges.push((ends[0], ends[1], t / l));
    }
    Ok((edges, free_of, free))
}

/// The free nodes' equilibrium coordinates, column c holding coordinate c: D x = b with
/// D and b assembled from the edges, factored by a sparse Cholesky.
pub fn solve_sparse(
    nodes: &[NodeSpec],
    edges: &[Edge],
    free_of: &[usize],
    nf: usize,
) -> Result<Mat<f64>, String> {
    let mut triplets = Vec::with_capacity(4 * edges.len());
    let mut rhs = Mat::<f64>::zeros(nf, 3);
    for &(a, b, q) in edges {
        for (i, j) in [(a, b), (b, a)] {
            let fi = free_of[i];
            if fi == usize::MAX {
                continue;
            }
            // Duplicate (row, col) triplets are summed by faer.
            triplets.push(Triplet::new(fi, fi, q));
            if free_of[j] != usize::MAX {
                triplets.push(Triplet::new(fi, free_of[j], -q));
            } else {
                for c in 0..3 {
                    rhs[(fi, c)] += q * nodes[j].position[c];
                }
            }
        }
    }
    let d = SparseColMat::<usize, f64>::try_new_from_triplets(nf, nf, &triplets)
        .map_err(|e| format!("force-density matrix could not be assembled: {e:?}"))?;
    let llt = d.sp_cholesky(Side::Lower).map_err(|_| {
        "force-density matrix is singular: a free node without tensioned edges".to_string()
    })?;
    llt.solve_in_place(rhs.as_mut());
    if rhs.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return Err("force-density solve gave non-finite positions".into());
    }
    Ok(rhs)
}

/// Moves the free nodes to `sol` and resets the pretensions to q_e l_e'; the largest
/// displacement [m].
fn apply(
    nodes: &mut [NodeSpec],
    cables: &mut [CableSpec],
    edges: &[Edge],
    free: &[usize],
    sol: &Mat<f64>,
) -> f64 {
    let mut moved: f64 = 0.0;
    for (k, &i) in free.iter().enumerate() {
        let p = &mut nodes[i].position;
        let new = [sol[(k, 0)], sol[(k, 1)], sol[(k, 2)]];
        moved = moved.max(dist(new, *p));
        *p = new;
    }
    for (c, &(a, b, q)) in cables.iter_mut().zip(edges) {
        c.pretension = Some(q * dist(nodes[a].position, nodes[b].position));
    }
    moved
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt()
}

#[cfg(test)]
#[path = "form_finding_tests.rs"]
mod tests;
