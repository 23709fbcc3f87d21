//! Stowability figures on a net whose lengths are known by hand: three named nodes
//! A (0, 0, 0), B (1, 0, 0), C (0.5, 1, 0); cable "ab" (group a) straight from A to B in 4
//! elements; cables "ac" and "cb" (group b) straight, one element each. Straight,
//! uniformly stretched elements have |r_x| = l / L0 everywhere, so the Gauss rule gives
//! the strain to rounding (bound 1e-12).

use super::*;
use crate::scenario::parse_scenario;

fn net(ab_free_length: f64) -> NetModel {
    let text = format!(
        r#"
[simulation]
duration = 0.1
[[material]]
name = "cord"
EA = 1.0e3
rhoA = 0.01
[[group]]
name = "a"
material = "cord"
[[group]]
name = "b"
material = "cord"
[[node]]
name = "A"
position = [0.0, 0.0, 0.0]
[[node]]
name = "B"
position = [1.0, 0.0, 0.0]
[[node]]
name = "C"
position = [0.5, 1.0, 0.0]
[[cable]]
name = "ab"
group = "a"
points = ["A", "B"]
elements = 4
stress_free_length = {ab_free_length}
[[cable]]
name = "ac"
group = "b"
points = ["A", "C"]
elements = 1
stress_free_length = 1.0
[[cable]]
name = "cb"
group = "b"
points = ["C", "B"]
elements = 1
stress_free_length = 1.0
"#
    );
    NetModel::build(&parse_scenario(&text).unwrap()).unwrap()
}

fn corners(m: &NetModel, b: [f64; 3]) -> Vec<(u32, [f64; 3], String)> {
    vec![
        (m.node_names["A"], [0.0; 3], "A".into()),
        (m.node_names["B"], b, "B".into()),
        (m.node_names["C"], [0.5, 1.0, 0.0], "C".into()),
    ]
}

#[test]
fn stowed_strain_of_straight_elements_is_chord_over_free_length() {
    let m = net(0.8);
    let g = group_strains(&m, &m.q0, &[None, None]);
    assert_eq!(g.len(), 2);
    // ab: 0.25 m drawn per element over 0.2 m free; ac, cb: sqrt(1.25) m over 1 m.
    assert_eq!(g[0].name, "a");
    assert!((g[0].max_strain - 0.25).abs() < 1e-12, "{g:?}");
    assert!(
        (g[1].max_strain - (1.25f64.sqrt() - 1.0)).abs() < 1e-12,
        "{g:?}"
    );
    assert_eq!(m.elements[g[0].element].group, 0);
    assert_eq!(m.elements[g[1].element].group, 1);
    // Moved rigidly, nothing changes: a translation of every position slot.
    let mut q = m.q0.clone();
    for p in q.iter_mut().take(m.n_nodes) {
        p[2] += 3.0;
    }
    let h = group_strains(&m, &q, &[None, None]);
    assert!((h[0].max_strain - 0.25).abs() < 1e-12);
}

#[test]
fn path_bound_takes_the_shortest_net_path() {
    // B folded out to (1.2, 0, 0): A-B is 1.2 m apart with 0.8 m of cord (via ab) or 2 m
    // (via C): bound 1.2 / 0.8 - 1 = 0.5; A-C: 1.118 / 1.0 - 1; B-C: 1.2207 / 1.0 - 1.
    let m = net(0.8);
    let b = path_bound(&m, &corners(&m, [1.2, 0.0, 0.0])).unwrap();
    assert!((b.strain - 0.5).abs() < 1e-12, "{b:?}");
    assert_eq!((b.from.as_str(), b.to.as_str()), ("A", "B"));
    assert!((b.path_length_m - 0.8).abs() < 1e-12 && (b.folded_distance_m - 1.2).abs() < 1e-12);
    assert_eq!((b.elements, b.groups.clone()), (4, vec!["a".to_string()]));
    // With 3 m of cord on ab, the shortest A-B path runs through C (2 m): A-B gives
    // 1.2 / 2 - 1 = -0.4, and the largest over the pairs is B-C, sqrt(0.7^2 + 1) - 1.
    let m = net(3.0);
    let b = path_bound(&m, &corners(&m, [1.2, 0.0, 0.0])).unwrap();
    let bc = (0.49f64 + 1.0).sqrt() - 1.0;
    assert!((b.strain - bc).abs() < 1e-12, "{b:?}");
    assert_eq!((b.from.as_str(), b.to.as_str()), ("B", "C"));
    assert_eq!((b.elements, b.groups.clone()), (1, vec!["b".to_string()]));
    let two = path_bound(&m, &corners(&m, [1.2, 0.0, 0.0])[..2]).unwrap();
    assert!((two.strain + 0.4).abs() < 1e-12, "{two:?}");
    assert_eq!(two.elements, 2);
    assert_eq!(two.groups, vec!["b".to_string()]);
}

#[test]
fn warnings_follow_the_failure_strain() {
    let m = net(0.8);
    let c = corners(&m, [1.2, 0.0, 0.0]);
    let warn = |fail: [Option<f64>; 2]| {
        let s = Stowage::new(
            group_strains(&m, &m.q0, &fail),
            path_bound(&m, &c),
            &m,
            &fail,
        );
        s.warnings
    };
    // Group a: stowed 0.25, bound 0.5 on its path; group b: stowed 0.118, not on the path.
    assert!(warn([None, None]).is_empty());
    assert!(warn([Some(0.6), Some(0.2)]).is_empty());
    let w = warn([Some(0.3), None]);
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(
        w[0].contains("group a") && w[0].contains("at least 0.5000"),
        "{w:?}"
    );
    let w = warn([Some(0.2), Some(0.1)]);
    assert_eq!(w.len(), 3, "{w:?}");
    assert!(w[0].contains("group a: stowed strain 0.2500"), "{w:?}");
    assert!(w[1].contains("group b: stowed strain 0.1180"), "{w:?}");
}
