//! Force-density form-finding (Schek 1974) of a net of straight single-element cables.
//!
//! Given a force density q_e = T_e / l_e per edge (from the design tensions and design
//! lengths) and fixed anchor nodes, the equilibrium positions of the free nodes solve the
//! linear system sum_e q_e (x_j - x_i) = 0 at every free node i. The net built there, with
//! stress-free lengths chosen for T_e' = q_e l_e', is an exact equilibrium of the deployed
//! state (without gravity), which the generated design geometry alone is not.

use crate::scenario::{CableSpec, NodeSpec, PointSpec};
use nalgebra::{DMatrix, DVector};
use std::collections::HashMap;

/// Moves the free nodes to the force-density equilibrium and resets every cable's
/// pretension to q_e l_e' (its tension there). Cables must be single segments between
/// two named nodes. Returns the largest node displacement [m].
pub fn force_density(
    nodes: &mut [NodeSpec],
    cables: &mut [CableSpec],
    fixed: &[String],
) -> Result<f64, String> {
    let index: HashMap<&str, usize> = nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.name.as_str(), i))
        .collect();
    let mut free_of = vec![usize::MAX; nodes.len()];
    let mut free = Vec::new();
    for (i, n) in nodes.iter().enumerate() {
        if !fixed.iter().any(|f| f == &n.name) {
            free_of[i] = free.len();
            free.push(i);
        }
    }
    let mut edges = Vec::with_capacity(cables.len());
    for c in cables.iter() {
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
        let (a, b) = (nodes[ends[0]].position, nodes[ends[1]].position);
        let l = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) + (b[2] - a[2]).powi(2)).sqrt();
        let t = c.pretension.unwrap_or(0.0);
        edges.push((ends[0], ends[1], t / l));
    }
    let nf = free.len();
    let mut d = DMatrix::<f64>::zeros(nf, nf);
    let mut rhs = [
        DVector::<f64>::zeros(nf),
        DVector::<f64>::zeros(nf),
        DVector::<f64>::zeros(nf),
    ];
    for &(a, b, q) in &edges {
        for (i, j) in [(a, b), (b, a)] {
            let fi = free_of[i];
            if fi == usize::MAX {
                continue;
            }
            d[(fi, fi)] += q;
            if free_of[j] != usize::MAX {
                d[(fi, free_of[j])] -= q;
            } else {
                for c in 0..3 {
                    rhs[c][fi] += q * nodes[j].position[c];
                }
            }
        }
    }
    let chol = d
        .cholesky()
        .ok_or("force-density matrix is singular: a free node without tensioned edges")?;
    let mut moved: f64 = 0.0;
    let sol: Vec<DVector<f64>> = rhs.iter().map(|r| chol.solve(r)).collect();
    for (k, &i) in free.iter().enumerate() {
        let p = &mut nodes[i].position;
        let new = [sol[0][k], sol[1][k], sol[2][k]];
        moved = moved.max(
            ((new[0] - p[0]).powi(2) + (new[1] - p[1]).powi(2) + (new[2] - p[2]).powi(2)).sqrt(),
        );
        *p = new;
    }
    for (c, &(a, b, q)) in cables.iter_mut().zip(&edges) {
        let (pa, pb) = (nodes[a].position, nodes[b].position);
        let l =
            ((pb[0] - pa[0]).powi(2) + (pb[1] - pa[1]).powi(2) + (pb[2] - pa[2]).powi(2)).sqrt();
        c.pretension = Some(q * l);
    }
    Ok(moved)
}
