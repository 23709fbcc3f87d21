//! The sparse force-density solve against the former dense one (nalgebra Cholesky) and
//! against the equilibrium it must satisfy.

use super::*;
use nalgebra::{DMatrix, DVector};

/// A polar net: `rings` rings of `spokes` nodes, spokes and ring cords, the outer ring
/// fixed on a wavy boundary (z = 0.3 sin 3 phi), tensions varied deterministically over a
/// factor 4 so the force densities are not uniform.
fn polar_net(rings: usize, spokes: usize) -> (Vec<NodeSpec>, Vec<CableSpec>, Vec<String>) {
    let name = |r: usize, s: usize| format!("n{r}_{s}");
    let mut nodes = vec![NodeSpec {
        name: "centre".into(),
        position: [0.05, -0.02, 0.1],
    }];
    for r in 1..=rings {
        for s in 0..spokes {
            let phi = std::f64::consts::TAU * s as f64 / spokes as f64;
            let rad = r as f64 / rings as f64;
            let z = if r == rings {
                0.3 * (3.0 * phi).sin()
            } else {
                0.0
            };
            nodes.push(NodeSpec {
                name: name(r, s),
                position: [rad * phi.cos(), rad * phi.sin(), z],
            });
        }
    }
    let mut cables = Vec::new();
    let mut cable = |a: String, b: String, k: usize| {
        cables.push(CableSpec {
            name: format!("c{}", cables.len()),
            group: "g".into(),
            points: vec![PointSpec::Node(a), PointSpec::Node(b)],
            elements: 1,
            pretension: Some(1.0 + 3.0 * ((k * 7919) % 13) as f64 / 12.0),
            stress_free_length: None,
        });
    };
    let mut k = 0;
    for s in 0..spokes {
        cable("centre".into(), name(1, s), k);
        k += 1;
        for r in 1..=rings {
            if r < rings {
                cable(name(r, s), name(r + 1, s), k);
                k += 1;
            }
            cable(name(r, s), name(r, (s + 1) % spokes), k);
            k += 1;
        }
    }
    let fixed = (0..spokes).map(|s| name(rings, s)).collect();
    (nodes, cables, fixed)
}

/// The former implementation: the dense force-density matrix and nalgebra's Cholesky.
fn solve_dense(nodes: &[NodeSpec], edges: &[Edge], free_of: &[usize], nf: usize) -> Vec<[f64; 3]> {
    let mut d = DMatrix::<f64>::zeros(nf, nf);
    let mut rhs = [DVector::zeros(nf), DVector::zeros(nf), DVector::zeros(nf)];
    for &(a, b, q) in edges {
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
    let chol = d.cholesky().expect("SPD");
    let sol: Vec<DVector<f64>> = rhs.iter().map(|r| chol.solve(r)).collect();
    (0..nf).map(|k| [sol[0][k], sol[1][k], sol[2][k]]).collect()
}

#[test]
fn sparse_solve_matches_the_dense_one_and_is_an_equilibrium() {
    let (mut nodes, mut cables, fixed) = polar_net(9, 16);
    let (edges, free_of, free) = edges_of(&nodes, &cables, &fixed).unwrap();
    assert_eq!(free.len(), 1 + 8 * 16);
    let dense = solve_dense(&nodes, &edges, &free_of, free.len());
    let moved = force_density(&mut nodes, &mut cables, &fixed).unwrap();
    assert!(
        moved > 1e-3,
        "the wavy boundary must move the free nodes ({moved})"
    );
    // Both are backward-stable Cholesky solves of the same SPD system (condition number
    // ~ (q_max / q_min) (rings)^2 ~ 4 x 10^2 here), so they agree to ~1e3 eps |x| ~ 1e-13 m;
    // 1e-11 m leaves two orders for the different elimination orders.
    let mut worst: f64 = 0.0;
    for (k, &i) in free.iter().enumerate() {
        for c in 0..3 {
            worst = worst.max((nodes[i].position[c] - dense[k][c]).abs());
        }
    }
    assert!(worst < 1e-11, "sparse and dense differ by {worst:.3e} m");
    // Equilibrium: at every free node the net force sum_e q_e (x_j - x_i) vanishes to
    // rounding, relative to the tension scale sum_e q_e (|x_i| + |x_j|) there.
    let mut force = vec![[0.0f64; 3]; nodes.len()];
    let mut scale = vec![0.0f64; nodes.len()];
    for &(a, b, q) in &edges {
        let (pa, pb) = (nodes[a].position, nodes[b].position);
        for c in 0..3 {
            force[a][c] += q * (pb[c] - pa[c]);
            force[b][c] += q * (pa[c] - pb[c]);
        }
        let s = q * (dist(pa, [0.0; 3]) + dist(pb, [0.0; 3]));
        scale[a] += s;
        scale[b] += s;
    }
    for &i in &free {
        let f = dist(force[i], [0.0; 3]);
        assert!(f < 1e-13 * scale[i], "node {i}: residual {f:.3e} N");
    }
    // The pretensions are reset to q l' at the new lengths.
    for (c, &(a, b, q)) in cables.iter().zip(&edges) {
        let t = q * dist(nodes[a].position, nodes[b].position);
        assert!((c.pretension.unwrap() - t).abs() <= 1e-15 * t.max(1.0));
    }
}

#[test]
fn a_free_node_without_tensioned_edges_is_refused() {
    let (mut nodes, mut cables, fixed) = polar_net(3, 6);
    for c in cables.iter_mut() {
        if matches!(&c.points[0], PointSpec::Node(n) if n == "centre") {
            c.pretension = Some(0.0);
        }
    }
    let e = force_density(&mut nodes, &mut cables, &fixed).unwrap_err();
    assert!(e.contains("singular"), "{e}");
}
