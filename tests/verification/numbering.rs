//! Node numbering (README "Node numbering"): `[[node]]` entries first, in file order; then
//! each cable's new nodes in order along it, its coordinate points and interior nodes
//! alike, cable after cable. Probes and every output name nodes by these indices.

use super::common::*;

#[test]
fn nodes_are_numbered_in_order_along_each_cable() {
    let prep = prepare(
        r#"[simulation]
duration = 0.001

[[material]]
name = "m"
EA = 1.0e5
rhoA = 0.01

[[group]]
name = "g"
material = "m"

[[node]]
name = "hub"
position = [0.0, 0.0, 0.0]

[[cable]]
name = "first"
group = "g"
points = [[0.0, 0.0, 1.0], [3.0, 0.0, 1.0], [3.0, 3.0, 1.0]]
elements = 3

[[cable]]
name = "second"
group = "g"
points = ["hub", [0.0, 2.0, 0.0]]
elements = 2
"#,
    );
    let m = &prep.model;
    // hub = 0; "first": 7 nodes (3 points, 2 x 2 interior) = 1..=7 in order; "second":
    // hub then its interior node and end point = 8, 9.
    assert_eq!(m.cables[0].nodes, (1..=7).collect::<Vec<u32>>());
    assert_eq!(m.cables[1].nodes, vec![0, 8, 9]);
    let x = |n: u32| m.q0[n as usize];
    let expected_first = [
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [2.0, 0.0, 1.0],
        [3.0, 0.0, 1.0],
        [3.0, 1.0, 1.0],
        [3.0, 2.0, 1.0],
        [3.0, 3.0, 1.0],
    ];
    for (k, e) in expected_first.iter().enumerate() {
        let p = x(1 + k as u32);
        assert!(
            (0..3).all(|c| (p[c] - e[c]).abs() < 1e-12),
            "node {}: {p:?}, expected {e:?}",
            1 + k
        );
    }
    assert_eq!(x(9), [0.0, 2.0, 0.0]);
    assert_eq!(m.n_nodes, 10);
}
