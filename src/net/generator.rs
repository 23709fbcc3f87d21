//! The antenna's front and rear cable nets, generated in the deployed design geometry
//! (docs/model.md sections 3 and 6.6), as scenario nodes and cables that [`NetModel::build`]
//! meshes like any hand-written cable.
//!
//! # Geometry
//!
//! The truss's upper joints U_j (j = 0..n-1) form a regular n-gon in the plane z = z_u, the
//! lower joints D_j = U_j - L1 e_z a copy at z_l = z_u - L1. C is the centroid of the upper
//! joints' (x, y), R their circumradius, r the horizontal distance from C. Boresight is +z.
//!
//! - Front net: the paraboloid opening towards +z through the upper rim,
//!   z = z_u - (R^2 - r^2) / (4 F_f); its apex lies R^2 / (4 F_f) below the rim.
//!   With an offset d > 0 the front net is the offset section of a parent paraboloid of
//!   focal length F_f whose axis (parallel to z, like the verticals) passes through
//!   C - d e_x: z = z_u - ((R + d)^2 - ((x - c_x + d)^2 + (y - c_y)^2)) / (4 F_f). The
//!   aperture's rim then lies on a tilted plane, highest at x - c_x = +R (where it touches
//!   z_u) and lower by s = d (R - (x - c_x)) / (2 F_f) elsewhere: each front corner node
//!   hangs that standoff s_j below its upper joint, on the vertical rod's line (verticals
//!   stay parallel to z, so such a point moves exactly like the joint). d = 0 is the
//!   centred net above.
//! - Rear net: its mirror through the lower rim, z = z_l + (R^2 - r^2) / (4 F_r).
//!
//! Both bulge towards the middle, so the gap between them is smallest at the centre; the
//! front apex must stay above the rear apex, else [`generate`] refuses the design.
//!
//! # Grid
//!
//! A three-direction grid on n fan sectors. Sector j is the triangle (C, P_j, P_{j+1}), P
//! the joints' (x, y), indices mod n; its lattice points are
//! C + (b/m)(P_j - C) + (c/m)(P_{j+1} - C) for integers b, c >= 0, b + c <= m. A point is
//! identified by an integer key, never by comparing floats: the centre is one key; a point
//! with b = 0 lies on the radial line of P_{j+1}, which sector j+1 owns as its c = 0 line,
//! so it is keyed (j+1, c, 0); every other point is keyed (j, b, c). Corner points
//! (j, m, 0) are the joints themselves (their positions are copied, not recomputed). The
//! (x, y) of a lattice point is shared by its front and rear nodes; z comes from the
//! surface at the point's radius.
//!
//! Edges are the three lattice directions in each sector: (b,c)-(b+1,c), (b,c)-(b,c+1) and
//! (b+1,c)-(b,c+1). The second direction at b = 0 runs along radial line j+1, owned by
//! sector j+1 as its first direction at c = 0, so it is skipped: each edge appears once.
//! Edges of the third direction with b + c = m - 1 lie on the rim chord P_j P_{j+1} and
//! form the boundary group. Each edge is a one-element cable with its group's design
//! tension; every front node but the n corners is tied to the rear node below it by a
//! vertical cable of `tie_elements` elements.
//!
//! # Names
//!
//! Nodes: `f_c` / `r_c` for the centres, `f_{j}_{b}_{c}` / `r_{j}_{b}_{c}` for the keyed
//! lattice points (b >= 1, so the corner at joint j is `f_{j}_{m}_0`). Edge cables are
//! named `{node a}--{node b}`; the tie below front node `f_X` is `t_X`.
//!
//! [`NetModel::build`]: crate::net::model::NetModel::build

use crate::scenario::{CableSpec, NodeSpec, PointSpec};

/// Parameters of the generated net (from the scenario's `[net]` table, validated there and
/// re-checked here so a bad value cannot produce a degenerate net).
#[derive(Clone, Debug, PartialEq)]
pub struct NetDesign {
    /// Focal length F_f of the front paraboloid [m], > 0.
    pub focal_length_front: f64,
    /// Focal length F_r of the rear paraboloid [m], > 0.
    pub focal_length_rear: f64,
    /// Offset d >= 0 of the front net's parent paraboloid axis from the ring axis, towards
    /// -x [m] (0: a centred reflector).
    pub offset: f64,
    /// m >= 1: each fan sector triangle (C, U_j, U_{j+1}) is split into m^2 triangles.
    pub subdivision: usize,
    /// Elements per tie cable (>= 1), so ties can vibrate laterally.
    pub tie_elements: usize,
    /// Design tension of the front-net cables [N].
    pub tension_front: f64,
    /// Design tension of the rear-net cables [N].
    pub tension_rear: f64,
    /// Design tension of the ties [N].
    pub tension_tie: f64,
    /// Design tension of the rim (boundary) cables of both nets [N].
    pub tension_boundary: f64,
    /// `[[group]]` of the front-net cables (material, strain measure, options).
    pub group_front: String,
    /// `[[group]]` of the rear-net cables.
    pub group_rear: String,
    /// `[[group]]` of the ties.
    pub group_tie: String,
    /// `[[group]]` of the rim cables of both nets.
    pub group_boundary: String,
}

/// A truss joint a net node is attached to, by index around the ring.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Joint {
    /// Upper joint U_j (front net corners).
    Upper(usize),
    /// Lower joint D_j (rear net corners).
    Lower(usize),
}

/// A net node that the coupling ties to a truss joint (docs/model.md section 4).
#[derive(Clone, Debug, PartialEq)]
pub struct NetAnchor {
    /// Node name, as in [`GeneratedNet::nodes`].
    pub node: String,
    /// The joint it follows.
    pub joint: Joint,
    /// How far below the joint, along its vertical rod, the node is held [m]: the
    /// standoff of an offset front net (0 for the centred nets and the rear net).
    pub drop: f64,
}

/// Sizes of the generated net, per group, so `hoopsim check` and the tests can compare
/// them with the closed formulas of [`expected_counts`]. The element counts are disjoint:
/// `front_elements` and `rear_elements` exclude the rim cables, `boundary_elements` holds
/// the rim cables of both nets.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NetCounts {
    /// Nodes of one net (front or rear): 1 + n m (m + 1) / 2.
    pub nodes_per_net: usize,
    /// Front-net elements off the rim: n (3 m (m + 1) / 2 - 2 m).
    pub front_elements: usize,
    /// Rear-net elements off the rim (same formula).
    pub rear_elements: usize,
    /// Rim elements of both nets: 2 n m.
    pub boundary_elements: usize,
    /// Tie elements: (nodes_per_net - n) tie_elements.
    pub tie_elements: usize,
    /// Sum of the four.
    pub total_elements: usize,
}

/// What [`generate`] returns: scenario entries plus what the coupling and the recorder
/// need to know about them.
#[derive(Clone, Debug)]
pub struct GeneratedNet {
    /// Front nodes, then rear nodes, each net starting with its centre.
    pub nodes: Vec<NodeSpec>,
    /// Front edges, rear edges, then ties.
    pub cables: Vec<CableSpec>,
    /// Front corners to upper joints, then rear corners to lower joints (2 n entries).
    pub anchors: Vec<NetAnchor>,
    /// Counts of what was generated.
    pub counts: NetCounts,
    /// A front-net node near the rim (the paper's "node 1"): the rim node of sector 0
    /// nearest the midpoint of the chord U_0 U_1, the rim node farthest from the anchored
    /// joints. With m = 1 the net has no node between the centre and the joints, and this
    /// is the centre.
    pub probe_outer: String,
    /// The front-net centre node (the paper's "node 2").
    pub probe_inner: String,
}

/// Global identity of a lattice point (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Key {
    Centre,
    /// Sector, b >= 1, c >= 0, b + c <= m.
    Point(usize, usize, usize),
}

impl Key {
    /// Canonical key of point (b, c) of sector j.
    fn of(n: usize, j: usize, b: usize, c: usize) -> Key {
        match (b, c) {
            (0, 0) => Key::Centre,
            (0, c) => Key::Point((j + 1) % n, c, 0),
            (b, c) => Key::Point(j, b, c),
        }
    }
    fn name(self, prefix: &str) -> String {
        match self {
            Key::Centre => format!("{prefix}_c"),
            Key::Point(j, b, c) => format!("{prefix}_{j}_{b}_{c}"),
        }
    }
}

/// Expected counts from the closed formulas (used by `hoopsim check` and the tests), for n
/// cells, subdivision m and `tie_elements` elements per tie.
pub fn expected_counts(n: usize, m: usize, tie_elements: usize) -> NetCounts {
    let nodes_per_net = 1 + n * m * (m + 1) / 2;
    let per_net = n * (3 * m * (m + 1) / 2 - m);
    let rim = n * m;
    let ties = (nodes_per_net - n) * tie_elements;
    NetCounts {
        nodes_per_net,
        front_elements: per_net - rim,
        rear_elements: per_net - rim,
        boundary_elements: 2 * rim,
        tie_elements: ties,
        total_elements: 2 * per_net + ties,
    }
}

/// Design surface of the front net at (dx, dy) from the polygon centre:
/// z_u - ((R + d)^2 - ((dx + d)^2 + dy^2)) / (4 F_f), R the rim radius, d the offset
/// (d = 0: z_u - (R^2 - r^2) / (4 F_f)). For tests and reports.
pub fn front_surface_z(design: &NetDesign, z_u: f64, rim_radius: f64, dx: f64, dy: f64) -> f64 {
    let d = design.offset;
    let reach = rim_radius + d;
    z_u - (reach * reach - ((dx + d) * (dx + d) + dy * dy)) / (4.0 * design.focal_length_front)
}

/// Lowest point of front minus rear surface over the aperture disc (r <= R), as (value,
/// dx) at dy = 0: the tie length there must stay positive. The difference is a convex
/// quadratic, least at dx = -d F_r / (F_f + F_r) clamped to the disc.
pub fn least_net_gap(design: &NetDesign, z_u: f64, z_l: f64, rim_radius: f64) -> (f64, f64) {
    least_gap_of(
        design.focal_length_front,
        design.focal_length_rear,
        design.offset,
        z_u - z_l,
        rim_radius,
    )
}

/// [`least_net_gap`] from the bare numbers (focal lengths, offset, truss height, rim
/// radius), for the scenario validation, which has no `NetDesign` yet.
pub fn least_gap_of(ff: f64, fr: f64, offset: f64, height: f64, rim_radius: f64) -> (f64, f64) {
    let (d, r) = (offset, rim_radius);
    let dx = (-d * fr / (ff + fr)).max(-r);
    let gap = height
        - ((r + d) * (r + d) - (dx + d) * (dx + d)) / (4.0 * ff)
        - (r * r - dx * dx) / (4.0 * fr);
    (gap, dx)
}

/// Design surface of the rear net, z at horizontal radius r from the polygon centre:
/// z_l + (R^2 - r^2) / (4 F_r), R the rim radius. For tests and reports.
pub fn rear_surface_z(design: &NetDesign, z_l: f64, rim_radius: f64, r: f64) -> f64 {
    z_l + (rim_radius * rim_radius - r * r) / (4.0 * design.focal_length_rear)
}

/// The rim polygon as checked by [`rim`]: centre, radius, rim heights.
struct Rim {
    centre: [f64; 2],
    radius: f64,
    z_u: f64,
    z_l: f64,
}

/// Checks the joints form the stated geometry (two regular n-gons, one above the other)
/// and returns it; the grid and the surfaces are only meaningful for that shape.
fn rim(upper: &[[f64; 3]], lower: &[[f64; 3]]) -> Result<Rim, String> {
    let n = upper.len();
    if n < 3 || lower.len() != n {
        return Err(format!(
            "net generator: {n} upper and {} lower joints; need the same number, at least 3",
            lower.len()
        ));
    }
    let mean =
        |f: &dyn Fn(&[f64; 3]) -> f64, v: &[[f64; 3]]| v.iter().map(f).sum::<f64>() / n as f64;
    let centre = [mean(&|p| p[0], upper), mean(&|p| p[1], upper)];
    let radius_of = |p: &[f64; 3]| (p[0] - centre[0]).hypot(p[1] - centre[1]);
    let radius = mean(&radius_of, upper);
    let (z_u, z_l) = (mean(&|p| p[2], upper), mean(&|p| p[2], lower));
    let tol = 1e-9 * radius.max(1.0);
    let side = 2.0 * radius * (std::f64::consts::PI / n as f64).sin();
    let mut turn = 0.0;
    for j in 0..n {
        let (u, d, next) = (upper[j], lower[j], upper[(j + 1) % n]);
        let cross =
            (u[0] - centre[0]) * (next[1] - centre[1]) - (u[1] - centre[1]) * (next[0] - centre[0]);
        let bad = if !(u.iter().chain(&d).all(|x| x.is_finite()) && radius > 0.0) {
            Some("is not finite or the polygon has no size")
        } else if (radius_of(&u) - radius).abs() > tol || (u[2] - z_u).abs() > tol {
            Some("is off the circle of the other upper joints")
        } else if ((next[0] - u[0]).hypot(next[1] - u[1]) - side).abs() > tol
            || (j > 0 && cross * turn <= 0.0)
        {
            Some("and the next one do not make a side of a regular polygon")
        } else if (d[0] - u[0]).hypot(d[1] - u[1]) > tol || (d[2] - z_l).abs() > tol {
            Some("has a lower joint not straight below it at the common lower height")
        } else {
            None
        };
        if let Some(why) = bad {
            return Err(format!(
                "net generator: upper joint {j} at {u:?} {why} (lower joint {d:?}); the net is \
                 generated on the deployed design state, two regular {n}-gons"
            ));
        }
        turn = cross;
    }
    if z_l >= z_u {
        return Err(format!(
            "net generator: lower rim z = {z_l} m is not below upper rim z = {z_u} m"
        ));
    }
    Ok(Rim {
        centre,
        radius,
        z_u,
        z_l,
    })
}

/// Builds the front and rear nets, their ties and anchors in the deployed design state.
/// `upper[j]`, `lower[j]`: deployed joint positions (j = 0..n-1), a regular polygon each.
/// Errors name the `[net]` key at fault, or say how the joints fail the stated geometry.
pub fn generate(
    design: &NetDesign,
    upper: &[[f64; 3]],
    lower: &[[f64; 3]],
) -> Result<GeneratedNet, String> {
    let (m, k_tie) = (design.subdivision, design.tie_elements);
    for (key, f) in [
        ("net.focal_length_front", design.focal_length_front),
        ("net.focal_length_rear", design.focal_length_rear),
    ] {
        if !(f.is_finite() && f > 0.0) {
            return Err(format!("`{key}`: value {f}; must be a finite length > 0 m"));
        }
    }
    for (key, v) in [("net.subdivision", m), ("net.tie_elements", k_tie)] {
        if v == 0 {
            return Err(format!("`{key}`: value 0; must be an integer >= 1"));
        }
    }
    let rim = rim(upper, lower)?;
    let n = upper.len();
    let (big_r, c0) = (rim.radius, rim.centre);
    if !(design.offset.is_finite() && design.offset >= 0.0) {
        return Err(format!(
            "`net.offset`: value {}; must be a finite distance >= 0 m",
            design.offset
        ));
    }
    let front_apex = front_surface_z(design, rim.z_u, big_r, 0.0, 0.0);
    let rear_apex = rear_surface_z(design, rim.z_l, big_r, 0.0);
    if design.offset == 0.0 && front_apex <= rear_apex {
        let need =
            big_r * big_r / (4.0 * (rim.z_u - rim.z_l) - big_r * big_r / design.focal_length_rear);
        let hint = if need > 0.0 {
            format!("with this rear focal length, F_f must exceed {need:.6} m")
        } else {
            "the rear sag R^2/(4 F_r) alone reaches the truss height; raise both".into()
        };
        return Err(format!(
            "`net.focal_length_front`: value {} m with net.focal_length_rear = {} m puts the \
             front apex (z = {front_apex:.6} m) at or below the rear apex (z = {rear_apex:.6} m): \
             the sags R^2/(4 F_f) + R^2/(4 F_r) must stay below the truss height {:.6} m \
             (R = {big_r:.6} m); {hint}",
            design.focal_length_front,
            design.focal_length_rear,
            rim.z_u - rim.z_l
        ));
    }
    let (gap, at) = least_net_gap(design, rim.z_u, rim.z_l, big_r);
    if gap <= 0.0 {
        return Err(format!(
            "`net.offset`: value {} m (focal lengths {} and {} m, rim radius {big_r:.6} m, truss \
             height {:.6} m) brings the front net down to the rear net (least front - rear \
             height {gap:.6} m at {at:.6} m from the centre along x); lower the offset or \
             lengthen the focal lengths",
            design.offset,
            design.focal_length_front,
            design.focal_length_rear,
            rim.z_u - rim.z_l
        ));
    }

    // Lattice points in a fixed order: centre, then per sector b = 1..m, c = 0..m-b.
    let mut keys = vec![Key::Centre];
    for j in 0..n {
        for b in 1..=m {
            keys.extend((0..=m - b).map(|c| Key::Point(j, b, c)));
        }
    }
    let xy = |key: Key| -> [f64; 2] {
        let Key::Point(j, b, c) = key else {
            return c0;
        };
        let (p, q) = (upper[j], upper[(j + 1) % n]);
        let (fb, fc) = (b as f64 / m as f64, c as f64 / m as f64);
        [0, 1].map(|i| c0[i] + fb * (p[i] - c0[i]) + fc * (q[i] - c0[i]))
    };
    let corner = |key: Key| match key {
        Key::Point(j, b, _) if b == m => Some(j),
        _ => None,
    };
    let mut nodes = Vec::with_capacity(2 * keys.len());
    let mut anchors = Vec::with_capacity(2 * n);
    for (front, joints) in [(true, upper), (false, lower)] {
        for &key in &keys {
            let name = key.name(if front { "f" } else { "r" });
            let position = if let Some(j) = corner(key) {
                let node = name.clone();
                let p = joints[j];
                // The standoff d (R - dx) / (2 F_f): the front surface's depth below z_u
                // at a rim point, exactly 0 for a centred net.
                let (joint, drop) = match front {
                    true => (
                        Joint::Upper(j),
                        (design.offset * (big_r - (p[0] - c0[0]))
                            / (2.0 * design.focal_length_front))
                            .max(0.0),
                    ),
                    false => (Joint::Lower(j), 0.0),
                };
                anchors.push(NetAnchor { node, joint, drop });
                [p[0], p[1], p[2] - drop]
            } else {
                let [x, y] = xy(key);
                let (dx, dy) = (x - c0[0], y - c0[1]);
                let z = match front {
                    true => front_surface_z(design, rim.z_u, big_r, dx, dy),
                    false => rear_surface_z(design, rim.z_l, big_r, dx.hypot(dy)),
                };
                [x, y, z]
            };
            nodes.push(NodeSpec { name, position });
        }
    }

    let edge = |name_a: String, name_b: String, group: &str, t: f64, elements: usize| CableSpec {
        name: format!("{name_a}--{name_b}"),
        group: group.to_string(),
        points: vec![PointSpec::Node(name_a), PointSpec::Node(name_b)],
        elements,
        pretension: Some(t),
        stress_free_length: None,
    };
    let mut cables = Vec::new();
    // Elements per group: front, rear, boundary.
    let mut per = [0usize; 3];
    for (net, prefix, group, tension) in [
        (0, "f", &design.group_front, design.tension_front),
        (1, "r", &design.group_rear, design.tension_rear),
    ] {
        for j in 0..n {
            for b in 0..m {
                for c in 0..m - b {
                    let at = |bb, cc| Key::of(n, j, bb, cc).name(prefix);
                    let rim_edge = b + c == m - 1;
                    let mut push = |a: String, z: String, on_rim: bool| {
                        let (g, t, kind) = if on_rim {
                            (&design.group_boundary, design.tension_boundary, 2)
                        } else {
                            (group, tension, net)
                        };
                        per[kind] += 1;
                        cables.push(edge(a, z, g, t, 1));
                    };
                    push(at(b, c), at(b + 1, c), false);
                    if b > 0 {
                        push(at(b, c), at(b, c + 1), false);
                    }
                    push(at(b + 1, c), at(b, c + 1), rim_edge);
                }
            }
        }
    }
    let mut ties = 0;
    for &key in keys.iter().filter(|&&k| corner(k).is_none()) {
        let (f, r) = (key.name("f"), key.name("r"));
        let mut tie = edge(f, r, &design.group_tie, design.tension_tie, k_tie);
        tie.name = key.name("t");
        cables.push(tie);
        ties += k_tie;
    }

    let counts = NetCounts {
        nodes_per_net: keys.len(),
        front_elements: per[0],
        rear_elements: per[1],
        boundary_elements: per[2],
        tie_elements: ties,
        total_elements: per.iter().sum::<usize>() + ties,
    };
    let outer = if m >= 2 {
        Key::Point(0, m - m / 2, m / 2)
    } else {
        Key::Centre
    };
    Ok(GeneratedNet {
        nodes,
        cables,
        anchors,
        counts,
        probe_outer: outer.name("f"),
        probe_inner: Key::Centre.name("f"),
    })
}

#[cfg(test)]
#[path = "generator_tests.rs"]
mod tests;
