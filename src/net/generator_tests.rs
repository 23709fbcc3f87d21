//! Tests of the net generator: counts against the closed formulas, geometry (surfaces,
//! anchors, lattice), topology (edges, ties) and the design tension carried by every
//! element once the generated cables go through `NetModel::build`.

use super::*;
use crate::net::element::{ElementParams, StrainMeasure, element_forces_dyn};
use crate::net::model::NetModel;
use crate::scenario::{PinDofs, PinKind, PinSpec, ProbeSpec, Scenario, parse_scenario};
use std::collections::HashMap;
use std::collections::HashSet;
use std::f64::consts::PI;

const L1: f64 = 1.2;
const Z_U: f64 = 0.7;
const CENTRE: [f64; 2] = [0.3, -0.2];

/// Deployed joints of an n-cell ring: a regular polygon of circumradius `radius`, off the
/// origin and rotated so nothing relies on a special placement; `clockwise` reverses it.
fn joints(n: usize, radius: f64, clockwise: bool) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let sense = if clockwise { -1.0 } else { 1.0 };
    let upper: Vec<[f64; 3]> = (0..n)
        .map(|j| {
            let a = 0.37 + sense * 2.0 * PI * j as f64 / n as f64;
            [
                CENTRE[0] + radius * a.cos(),
                CENTRE[1] + radius * a.sin(),
                Z_U,
            ]
        })
        .collect();
    let lower = upper.iter().map(|u| [u[0], u[1], u[2] - L1]).collect();
    (upper, lower)
}

fn design(m: usize, tie_elements: usize) -> NetDesign {
    NetDesign {
        focal_length_front: 2.3,
        focal_length_rear: 3.1,
        offset: 0.0,
        subdivision: m,
        tie_elements,
        tension_front: 5.0,
        tension_rear: 3.0,
        tension_tie: 0.75,
        tension_boundary: 12.0,
        group_front: "front".into(),
        group_rear: "rear".into(),
        group_tie: "tie".into(),
        group_boundary: "boundary".into(),
    }
}

fn position_map(net: &GeneratedNet) -> HashMap<&str, [f64; 3]> {
    net.nodes
        .iter()
        .map(|n| (n.name.as_str(), n.position))
        .collect()
}

fn endpoints(c: &CableSpec) -> (&str, &str) {
    match c.points.as_slice() {
        [PointSpec::Node(a), PointSpec::Node(b)] => (a, b),
        other => panic!("cable {} has points {other:?}", c.name),
    }
}

fn radius(p: [f64; 3]) -> f64 {
    (p[0] - CENTRE[0]).hypot(p[1] - CENTRE[1])
}

fn horizontal(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn paper_sizes_follow_the_closed_formulas() {
    let c = expected_counts(12, 6, 1);
    assert_eq!(c.nodes_per_net, 253);
    assert_eq!(c.front_elements + c.boundary_elements / 2, 684);
    assert_eq!(c.boundary_elements, 2 * 72);
    assert_eq!(c.tie_elements, 241);
    assert_eq!(c.total_elements, 1609);
    // A triangulated disc with n m^2 triangles: V - E + F = 1.
    for (n, m) in [(4, 1), (6, 3), (12, 6), (30, 9)] {
        let c = expected_counts(n, m, 1);
        let edges = c.front_elements + c.boundary_elements / 2;
        assert_eq!(c.nodes_per_net + n * m * m, edges + 1, "n = {n}, m = {m}");
    }
}

#[test]
fn generated_counts_equal_the_formulas() {
    for n in [4, 6, 12] {
        for m in [1, 2, 6] {
            for (tie_elements, clockwise) in [(1, false), (3, true)] {
                let (up, lo) = joints(n, 1.9, clockwise);
                let net = generate(&design(m, tie_elements), &up, &lo).unwrap();
                let want = expected_counts(n, m, tie_elements);
                assert_eq!(net.counts, want, "n = {n}, m = {m}");
                // Recount from the cables themselves, by group name.
                let per = |g: &str| -> usize {
                    net.cables
                        .iter()
                        .filter(|c| c.group == g)
                        .map(|c| c.elements)
                        .sum()
                };
                assert_eq!(per("front"), want.front_elements);
                assert_eq!(per("rear"), want.rear_elements);
                assert_eq!(per("boundary"), want.boundary_elements);
                assert_eq!(per("tie"), want.tie_elements);
                assert_eq!(net.nodes.len(), 2 * want.nodes_per_net);
                assert_eq!(net.anchors.len(), 2 * n);
            }
        }
    }
}

#[test]
fn every_node_lies_on_its_paraboloid() {
    let big_r = 1.9;
    for (n, m) in [(4, 2), (6, 1), (12, 6)] {
        let (up, lo) = joints(n, big_r, false);
        let d = design(m, 1);
        let net = generate(&d, &up, &lo).unwrap();
        for node in &net.nodes {
            let (p, r) = (node.position, radius(node.position));
            let z = match &node.name[..2] {
                "f_" => front_surface_z(&d, Z_U, big_r, p[0] - CENTRE[0], p[1] - CENTRE[1]),
                "r_" => rear_surface_z(&d, Z_U - L1, big_r, r),
                _ => panic!("node {} has no net prefix", node.name),
            };
            assert!(
                (p[2] - z).abs() < 1e-9,
                "{} at {p:?}, surface z {z}",
                node.name
            );
            assert!(r <= big_r * (1.0 + 1e-12), "{} outside the rim", node.name);
        }
    }
}

#[test]
fn corners_are_the_joints_and_only_they_are_anchored() {
    for (n, m) in [(4, 1), (6, 2), (12, 6)] {
        let (up, lo) = joints(n, 2.4, false);
        let net = generate(&design(m, 2), &up, &lo).unwrap();
        let pos = position_map(&net);
        let mut seen = HashSet::new();
        for a in &net.anchors {
            let joint = match a.joint {
                Joint::Upper(j) => up[j],
                Joint::Lower(j) => lo[j],
            };
            let p = pos[a.node.as_str()];
            for i in 0..3 {
                assert!(
                    (p[i] - joint[i]).abs() < 1e-12,
                    "{} vs {:?}",
                    a.node,
                    a.joint
                );
            }
            assert!(seen.insert(a.joint), "{:?} anchored twice", a.joint);
            let net_of_joint = if matches!(a.joint, Joint::Upper(_)) {
                "f_"
            } else {
                "r_"
            };
            assert!(
                a.node.starts_with(net_of_joint),
                "{} on {:?}",
                a.node,
                a.joint
            );
        }
        assert_eq!(seen.len(), 2 * n);
        // Corners found geometrically: a node over a joint's (x, y) is anchored, once.
        let anchored: Vec<&str> = net.anchors.iter().map(|a| a.node.as_str()).collect();
        for node in &net.nodes {
            let over_joint = up.iter().any(|u| horizontal(*u, node.position) < 1e-9);
            let times = anchored.iter().filter(|&&a| a == node.name).count();
            assert_eq!(times, usize::from(over_joint), "node {}", node.name);
        }
    }
}

#[test]
fn lattice_points_are_distinct_and_names_unique() {
    for (n, m) in [(4, 6), (12, 6), (6, 2)] {
        let (up, lo) = joints(n, 1.5, true);
        let net = generate(&design(m, 1), &up, &lo).unwrap();
        let names: HashSet<&str> = net.nodes.iter().map(|n| n.name.as_str()).collect();
        assert_eq!(names.len(), net.nodes.len(), "duplicate node names");
        let cables: HashSet<&str> = net.cables.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(cables.len(), net.cables.len(), "duplicate cable names");
        // The closest two lattice points of one net are a fraction of a spacing apart.
        let spacing = 1.5 * (PI / n as f64).sin().min(0.5) / m as f64;
        for prefix in ["f_", "r_"] {
            let pts: Vec<[f64; 3]> = net
                .nodes
                .iter()
                .filter(|x| x.name.starts_with(prefix))
                .map(|x| x.position)
                .collect();
            for (i, a) in pts.iter().enumerate() {
                for b in &pts[i + 1..] {
                    assert!(horizontal(*a, *b) > 0.5 * spacing, "{a:?} ~ {b:?}");
                }
            }
        }
    }
}

#[test]
fn edges_are_lattice_steps_once_each_and_the_rim_closes() {
    let big_r = 2.0;
    for (n, m) in [(4, 1), (6, 2), (12, 6)] {
        let (up, lo) = joints(n, big_r, false);
        let net = generate(&design(m, 2), &up, &lo).unwrap();
        let pos = position_map(&net);
        let side = 2.0 * big_r * (PI / n as f64).sin();
        let mut pairs = HashSet::new();
        let mut rim_length = [0.0; 2];
        for c in &net.cables {
            let (a, b) = endpoints(c);
            let (pa, pb) = (pos[a], pos[b]);
            assert!(pairs.insert((a.min(b), a.max(b))), "edge {a}-{b} twice");
            if c.group == "tie" {
                assert!(
                    horizontal(pa, pb) < 1e-15 && pa[2] > pb[2],
                    "tie {}",
                    c.name
                );
                assert_eq!((&a[..2], &b[..2], c.elements), ("f_", "r_", 2));
                assert_eq!(c.pretension, Some(0.75));
                continue;
            }
            assert_eq!(a[..2], b[..2], "edge {} joins the two nets", c.name);
            assert_eq!(c.elements, 1);
            let h = horizontal(pa, pb);
            let step_r = (h - big_r / m as f64).abs() < 1e-9;
            let step_side = (h - side / m as f64).abs() < 1e-9;
            assert!(step_r || step_side, "edge {} of plan length {h}", c.name);
            if c.group == "boundary" {
                assert!(step_side, "rim edge {} is not along a side", c.name);
                rim_length[usize::from(a.starts_with("r_"))] += h;
                assert_eq!(c.pretension, Some(12.0));
            }
        }
        for l in rim_length {
            assert!((l - n as f64 * side).abs() < 1e-9, "rim length {l}");
        }
        let ties = net.cables.iter().filter(|c| c.group == "tie").count();
        assert_eq!(ties, expected_counts(n, m, 1).tie_elements);
    }
}

#[test]
fn probes_are_the_centre_and_a_free_rim_node() {
    let big_r = 1.7;
    let (up, lo) = joints(12, big_r, false);
    let net = generate(&design(6, 1), &up, &lo).unwrap();
    let pos = position_map(&net);
    assert!(radius(pos[net.probe_inner.as_str()]) < 1e-12);
    let outer = pos[net.probe_outer.as_str()];
    assert!(net.probe_outer.starts_with("f_"));
    assert!((radius(outer) - big_r * (PI / 12.0).cos()).abs() < 1e-9);
    assert!(net.anchors.iter().all(|a| a.node != net.probe_outer));
}

#[test]
fn crossing_apexes_are_refused() {
    let (up, lo) = joints(12, 1.9, false);
    let mut d = design(6, 1);
    // Sags R^2/(4F) = 0.9025 m each: 1.8 m > L1 = 1.2 m.
    d.focal_length_front = 1.0;
    d.focal_length_rear = 1.0;
    let e = generate(&d, &up, &lo).unwrap_err();
    assert!(e.contains("net.focal_length_front"), "{e}");
    // The hinted bound is the exact threshold: just above it the nets clear each other.
    let need = 1.9 * 1.9 / (4.0 * L1 - 1.9 * 1.9 / d.focal_length_rear);
    d.focal_length_front = need * 0.999;
    assert!(generate(&d, &up, &lo).is_err());
    d.focal_length_front = need * 1.001;
    assert!(generate(&d, &up, &lo).is_ok());
}

#[test]
fn bad_inputs_are_refused() {
    let (up, lo) = joints(6, 1.9, false);
    let mut d = design(0, 1);
    assert!(
        generate(&d, &up, &lo)
            .unwrap_err()
            .contains("net.subdivision")
    );
    d.subdivision = 2;
    d.focal_length_rear = -1.0;
    assert!(
        generate(&d, &up, &lo)
            .unwrap_err()
            .contains("net.focal_length_rear")
    );
    let d = design(2, 1);
    assert!(generate(&d, &up, &lo[..5]).is_err());
    let mut bent = up.clone();
    bent[3][0] += 1e-3;
    assert!(generate(&d, &bent, &lo).is_err());
    let mut swapped = up.clone();
    swapped.swap(1, 2);
    let lo_swapped: Vec<_> = swapped.iter().map(|u| [u[0], u[1], u[2] - L1]).collect();
    assert!(generate(&d, &swapped, &lo_swapped).is_err());
    assert!(generate(&d, &lo, &up).is_err(), "rims upside down");
}

/// A scenario with the four groups on `strain`. Validation wants a cable, so the text has
/// a placeholder that the generated cables replace.
fn scenario_with_groups(strain: &str) -> Scenario {
    let text = format!(
        r#"
[simulation]
duration = 1.0

[[material]]
name = "net"
EA = 800.0
rhoA = 0.004

[[material]]
name = "edge"
EA = 3000.0
rhoA = 0.01

[[group]]
name = "front"
material = "net"
strain = "{strain}"

[[group]]
name = "rear"
material = "net"
strain = "{strain}"

[[group]]
name = "tie"
material = "net"
strain = "{strain}"

[[group]]
name = "boundary"
material = "edge"
strain = "{strain}"

[[cable]]
name = "placeholder"
group = "front"
points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
elements = 1
"#
    );
    parse_scenario(&text).unwrap()
}

fn push_net(s: &mut Scenario, net: &GeneratedNet) {
    s.cables.clear();
    s.nodes.extend(net.nodes.iter().cloned());
    s.cables.extend(net.cables.iter().cloned());
    s.pins.extend(net.anchors.iter().map(|a| PinSpec {
        node: Some(a.node.clone()),
        cable: None,
        at: None,
        dofs: PinDofs::position(),
        kind: PinKind::Fixed,
        stiffness: None,
        damping: 0.0,
        motion: None,
    }));
    for (name, node) in [("outer", &net.probe_outer), ("inner", &net.probe_inner)] {
        s.probes.push(ProbeSpec {
            name: name.into(),
            node: Some(node.clone()),
            cable: None,
            at: None,
        });
    }
}

#[test]
fn the_design_state_carries_the_design_tensions() {
    for (strain, measure) in [
        ("engineering", StrainMeasure::Engineering),
        ("green", StrainMeasure::Green),
    ] {
        for (n, m, tie_elements) in [(6, 2, 3), (12, 6, 1)] {
            let (up, lo) = joints(n, 1.9, false);
            let d = design(m, tie_elements);
            let net = generate(&d, &up, &lo).unwrap();
            let mut s = scenario_with_groups(strain);
            push_net(&mut s, &net);
            let model = NetModel::build(&s).unwrap();
            assert_eq!(model.elements.len(), net.counts.total_elements);
            assert_eq!(model.pins.len(), 2 * n);
            let design_tension = |group: &str| match group {
                "front" => d.tension_front,
                "rear" => d.tension_rear,
                "tie" => d.tension_tie,
                "boundary" => d.tension_boundary,
                other => panic!("unexpected group {other}"),
            };
            let still = [[0.0; 3]; 4];
            for (k, e) in model.elements.iter().enumerate() {
                let g = &model.groups[e.group as usize];
                assert_eq!(g.strain, measure);
                let p = ElementParams {
                    l0: e.l0,
                    ea: g.ea,
                    ei: 0.0,
                    beta_axial: g.beta_axial,
                    beta_bending: 0.0,
                    tension_only: 0.0,
                    material_curvature: 0.0,
                };
                let q = e.slots.map(|sl| model.q0[sl as usize]);
                let out = element_forces_dyn(&q, &still, &p, g.strain, false);
                let want = design_tension(&g.name);
                assert!(
                    (out.tension - want).abs() <= 1e-9 * want,
                    "{strain}: element {k} ({}) carries {} N, design {want} N",
                    g.name,
                    out.tension
                );
            }
            let (f, energy) = crate::net::assembly::internal_forces(
                &model,
                &model.q0,
                &vec![[0.0; 3]; model.n_slots],
            );
            assert!(f.iter().flatten().all(|x| x.is_finite()) && energy > 0.0);
        }
    }
}

#[test]
fn the_generated_net_passes_scenario_validation_as_text() {
    let (up, lo) = joints(6, 1.9, false);
    let net = generate(&design(3, 2), &up, &lo).unwrap();
    let mut text = String::from(
        "[simulation]\nduration = 1.0\n[[material]]\nname = \"m\"\nEA = 500.0\nrhoA = 0.01\n",
    );
    for g in ["front", "rear", "tie", "boundary"] {
        text += &format!("[[group]]\nname = \"{g}\"\nmaterial = \"m\"\n");
    }
    for n in &net.nodes {
        let [x, y, z] = n.position;
        text += &format!(
            "[[node]]\nname = \"{}\"\nposition = [{x:?}, {y:?}, {z:?}]\n",
            n.name
        );
    }
    for c in &net.cables {
        let (a, b) = endpoints(c);
        text += &format!(
            "[[cable]]\nname = \"{}\"\ngroup = \"{}\"\npoints = [\"{a}\", \"{b}\"]\nelements = {}\npretension = {:?}\n",
            c.name,
            c.group,
            c.elements,
            c.pretension.unwrap()
        );
    }
    for a in &net.anchors {
        text += &format!("[[pin]]\nnode = \"{}\"\n", a.node);
    }
    let s = parse_scenario(&text).unwrap();
    let model = NetModel::build(&s).unwrap();
    assert_eq!(model.elements.len(), net.counts.total_elements);
    assert_eq!(
        model.q0[..net.nodes.len()],
        net.nodes.iter().map(|n| n.position).collect::<Vec<_>>()[..]
    );
}

/// An offset front net is a section of its parent paraboloid (axis parallel to z through
/// C - d e_x): z - ((x - a_x)^2 + (y - a_y)^2) / (4 F_f) is one constant over every front
/// node, corners included; the corners hang the standoff d (R - dx) / (2 F_f) below their
/// joints (so the rim lies on a tilted plane, touching z_u only at dx = +R); the rear net
/// is untouched; and d = 0 gives the centred paraboloid of the radial formula
/// z_u - (R^2 - r^2) / (4 F_f), r = hypot(dx, dy), evaluated independently here (to
/// 1e-12 m: the generator squares dx and dy separately, which differs from hypot^2 by
/// rounding only), with the corners exactly at their joints.
#[test]
fn offset_front_net_is_a_section_of_its_parent_paraboloid() {
    let big_r = 1.9;
    let d_off = 0.4;
    for (n, m) in [(4, 2), (12, 6)] {
        let (up, lo) = joints(n, big_r, false);
        let mut d = design(m, 1);
        d.offset = 0.0;
        let centred = generate(&d, &up, &lo).unwrap();
        for a in &centred.anchors {
            assert_eq!(a.drop, 0.0, "{}", a.node);
        }
        for node in centred.nodes.iter().filter(|n| n.name.starts_with("f_")) {
            let p = node.position;
            let r = (p[0] - CENTRE[0]).hypot(p[1] - CENTRE[1]);
            let z = Z_U - (big_r * big_r - r * r) / (4.0 * d.focal_length_front);
            assert!(
                (p[2] - z).abs() < 1e-12,
                "{} at {p:?}, radial z {z}",
                node.name
            );
        }
        d.offset = d_off;
        let net = generate(&d, &up, &lo).unwrap();
        let axis = [CENTRE[0] - d_off, CENTRE[1]];
        let parent = |p: [f64; 3]| {
            p[2] - ((p[0] - axis[0]).powi(2) + (p[1] - axis[1]).powi(2))
                / (4.0 * d.focal_length_front)
        };
        let c0 = parent(net.nodes[0].position);
        for (node, plain) in net.nodes.iter().zip(&centred.nodes) {
            if node.name.starts_with("f_") {
                let off = parent(node.position) - c0;
                assert!(
                    off.abs() < 1e-9,
                    "{} off the parent paraboloid by {off:e}",
                    node.name
                );
            } else {
                assert_eq!(
                    node.position, plain.position,
                    "rear node {} moved",
                    node.name
                );
            }
        }
        let pos = position_map(&net);
        let mut max_drop = 0.0f64;
        for a in &net.anchors {
            let p = pos[a.node.as_str()];
            match a.joint {
                Joint::Upper(j) => {
                    let want =
                        d_off * (big_r - (up[j][0] - CENTRE[0])) / (2.0 * d.focal_length_front);
                    assert!(
                        (a.drop - want).abs() < 1e-12,
                        "{}: drop {} vs {want}",
                        a.node,
                        a.drop
                    );
                    assert!(horizontal(p, up[j]) < 1e-12);
                    assert!(
                        (up[j][2] - a.drop - p[2]).abs() < 1e-12,
                        "{} is not drop below U_{j}",
                        a.node
                    );
                    max_drop = max_drop.max(a.drop);
                }
                Joint::Lower(j) => {
                    assert_eq!(a.drop, 0.0);
                    assert_eq!(p, lo[j]);
                }
            }
        }
        // The joint farthest along -x drops nearly d R / F_f (exactly at dx = -R).
        assert!(max_drop > 0.9 * d_off * big_r / d.focal_length_front);
        assert!(max_drop <= d_off * big_r / d.focal_length_front * (1.0 + 1e-12));
    }
}

#[test]
fn offsets_that_cross_the_nets_are_refused() {
    let (up, lo) = joints(12, 1.9, false);
    let mut d = design(3, 1);
    d.offset = -0.1;
    assert!(generate(&d, &up, &lo).unwrap_err().contains("net.offset"));
    // Least front - rear height L1 - ((R+d)^2 - (dx+d)^2)/(4 F_f) - (R^2 - dx^2)/(4 F_r),
    // dx = -d F_r / (F_f + F_r): find where it reaches 0 by bisection, then check both sides.
    let gap = |off: f64| {
        let mut dd = d.clone();
        dd.offset = off;
        least_net_gap(&dd, Z_U, Z_U - L1, 1.9).0
    };
    let (mut a, mut b) = (0.0, 10.0);
    assert!(gap(a) > 0.0 && gap(b) < 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (a + b);
        if gap(mid) > 0.0 { a = mid } else { b = mid }
    }
    // Just below the limit the net exists, and every front node still lies above the rear
    // node it is tied to (checked on the generated nodes, not through least_net_gap).
    d.offset = a * 0.999;
    let net = generate(&d, &up, &lo).unwrap();
    let pos = position_map(&net);
    let mut least = f64::INFINITY;
    for node in net.nodes.iter().filter(|n| n.name.starts_with("f_")) {
        if let Some(rear) = pos.get(format!("r_{}", &node.name[2..]).as_str()) {
            least = least.min(node.position[2] - rear[2]);
        }
    }
    assert!(least > 0.0, "front below rear by {least}");
    d.offset = b * 1.001;
    let e = generate(&d, &up, &lo).unwrap_err();
    assert!(e.contains("net.offset") && e.contains("rear net"), "{e}");
}
