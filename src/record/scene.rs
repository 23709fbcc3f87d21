//! The 3D view of a run, in the `foxglove` crate's typed messages (protobuf):
//!
//! - [`POSITIONS_TOPIC`](super::POSITIONS_TOPIC): the net as a foxglove.PointCloud at
//!   `positions_interval`: fields x, y, z (FLOAT32) and `tension_bin` (UINT8: 0 when every
//!   element at the node is slack, else 1..=[`TENSION_BINS`], the bin of the largest tension
//!   of its elements over (0, T_max] of that instant). Foxglove draws it as is; colour it
//!   by `tension_bin` (the generated layout does) to see where the net is taut.
//! - [`SCENE_TOPIC`](super::SCENE_TOPIC): foxglove.SceneUpdate at `scene_interval` with
//!   entity `truss` (verticals, horizontals, diagonals as LINE_LIST primitives; antenna
//!   runs) and `probes` (one sphere per probe; metadata `sphere_<i>` -> the probe's name,
//!   any string: protobuf strings need no escaping). Frame "world", lifetime 0.
//!
//! Why the net is a point cloud and not line primitives: a LINE_LIST costs two Point3
//! messages (about 60 bytes) per element per update, and on jiang2020 the net lines alone
//! were 0.8 MB of a 2.5 MB recording, the same geometry as the point cloud a second time.
//!
//! Precision: the viewing geometry is quantised. A cloud coordinate is rounded to a grid of
//! 2^(floor(log2 extent) - 12) m, extent being the largest |coordinate| of that frame (at
//! most 1/4096 of it: 0.24 mm on the 2.5 m jiang2020 net, a quarter pixel in a 1000-pixel
//! view of the whole net), then stored as f32; the rounded values repeat from frame
//! to frame where the net is still, which zstd then stores almost for free (0.77 MB of f32
//! -> 0.48 MB on jiang2020). Scene coordinates are the nearest f32. The exact motion is on
//! the scalar topics (`/probe/<name>`, `/truss/*`) in f64.

use foxglove::messages::{
    Color, Duration, KeyValuePair, LinePrimitive, PackedElementField, Point3, PointCloud, Pose,
    Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3, line_primitive,
    packed_element_field,
};

/// Number of tension bins of the positive tensions (plus one for slack elements).
pub const TENSION_BINS: usize = 4;

/// One kind of truss rod: its name and segments.
#[derive(Clone, Debug)]
pub struct RodSet {
    /// "verticals", "horizontals" or "diagonals".
    pub name: &'static str,
    /// End points of every rod [m].
    pub segments: Vec<[[f64; 3]; 2]>,
}

/// What one scene update shows.
pub struct SceneFrame<'a> {
    /// Simulated time [s].
    pub t: f64,
    /// Net node positions [m].
    pub nodes: &'a [[f64; 3]],
    /// Truss rods.
    pub rods: &'a [RodSet],
    /// Probe names and node indices.
    pub probes: &'a [(String, u32)],
}

type Rgba = [f32; 4];

const PROBE: Rgba = [1.0, 0.85, 0.0, 1.0];

/// Colour of tension bin `i` of [`TENSION_BINS`]: blue to red.
pub fn bin_colour(i: usize) -> Rgba {
    let f = i as f32 / (TENSION_BINS - 1) as f32;
    [f, 0.25 * (1.0 - (2.0 * f - 1.0).abs()) + 0.1, 1.0 - f, 1.0]
}

fn rod_colour(name: &str) -> Rgba {
    match name {
        "verticals" => [0.2, 0.2, 0.2, 1.0],
        "horizontals" => [0.27, 0.51, 0.71, 1.0],
        _ => [1.0, 0.55, 0.0, 1.0],
    }
}

/// Bin of a tension: 0 for slack, 1..=TENSION_BINS over (0, t_max].
pub fn tension_bin(t: f64, t_max: f64) -> usize {
    if t.is_nan() || t <= 0.0 || t_max <= 0.0 {
        0
    } else {
        1 + (((t / t_max) * TENSION_BINS as f64) as usize).min(TENSION_BINS - 1)
    }
}

/// A foxglove timestamp of simulated time `t` [s] (saturating at u32::MAX seconds).
pub fn timestamp(t: f64) -> Timestamp {
    let ns = super::sim_time_ns(t);
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    Timestamp::new(sec, (ns % 1_000_000_000) as u32)
}

/// A scene coordinate: the nearest f32, non-finite as 0 (a viewer cannot draw it).
fn coordinate(x: f64) -> f64 {
    if x.is_finite() {
        f64::from(x as f32)
    } else {
        0.0
    }
}

fn point(p: &[f64; 3]) -> Point3 {
    Point3 {
        x: coordinate(p[0]),
        y: coordinate(p[1]),
        z: coordinate(p[2]),
    }
}

fn colour(c: Rgba) -> Color {
    Color {
        r: f64::from(c[0]),
        g: f64::from(c[1]),
        b: f64::from(c[2]),
        a: f64::from(c[3]),
    }
}

fn identity() -> Pose {
    Pose {
        position: Some(Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

fn entity(t: f64, id: &str, metadata: Vec<(String, String)>) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(t)),
        frame_id: "world".into(),
        id: id.into(),
        lifetime: Some(Duration::new(0, 0)),
        frame_locked: false,
        metadata: metadata
            .into_iter()
            .map(|(key, value)| KeyValuePair { key, value })
            .collect(),
        ..Default::default()
    }
}

fn line_list(thickness: f64, c: Rgba, points: Vec<Point3>) -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineList as i32,
        pose: Some(identity()),
        thickness,
        scale_invariant: true,
        points,
        color: Some(colour(c)),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// The foxglove.SceneUpdate of `frame`: the truss and the probes (the net is the point
/// cloud, see the module documentation).
pub fn scene_update(frame: &SceneFrame) -> SceneUpdate {
    let mut entities = Vec::new();
    if !frame.rods.is_empty() {
        let mut truss = entity(frame.t, "truss", Vec::new());
        for set in frame.rods {
            let points = set
                .segments
                .iter()
                .flat_map(|s| [point(&s[0]), point(&s[1])]);
            truss
                .lines
                .push(line_list(4.0, rod_colour(set.name), points.collect()));
        }
        entities.push(truss);
    }
    if !frame.probes.is_empty() {
        let names = frame
            .probes
            .iter()
            .enumerate()
            .map(|(i, (name, _))| (format!("sphere_{i}"), name.clone()))
            .collect();
        let mut probes = entity(frame.t, "probes", names);
        for (_, n) in frame.probes {
            let at = point(frame.nodes.get(*n as usize).unwrap_or(&[0.0; 3]));
            let mut pose = identity();
            pose.position = Some(Vector3 {
                x: at.x,
                y: at.y,
                z: at.z,
            });
            probes.spheres.push(SpherePrimitive {
                pose: Some(pose),
                size: Some(Vector3 {
                    x: 0.06,
                    y: 0.06,
                    z: 0.06,
                }),
                color: Some(colour(PROBE)),
            });
        }
        entities.push(probes);
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// Bytes a node takes in the point cloud: x, y, z as f32, then the tension bin (u8).
pub const POINT_STRIDE: usize = 13;

/// The tension bin of every node: the largest [`tension_bin`] of the elements `edges`
/// (node pairs) at it, over T_max = the largest finite tension; 0 for a node whose
/// elements are all slack (or that has none).
pub fn node_tension_bins(n_nodes: usize, edges: &[(u32, u32)], tensions: &[f64]) -> Vec<u8> {
    let t_max = tensions
        .iter()
        .copied()
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max);
    let mut bins = vec![0u8; n_nodes];
    for (&(a, b), &t) in edges.iter().zip(tensions) {
        let bin = tension_bin(t, t_max) as u8;
        for n in [a, b] {
            if let Some(slot) = bins.get_mut(n as usize) {
                *slot = (*slot).max(bin);
            }
        }
    }
    bins
}

/// The grid a frame's coordinates are rounded to: 2^(floor(log2 extent) - 12) m (see the
/// module documentation); 0 (no rounding) for an empty or non-finite frame.
pub fn cloud_grid(nodes: &[[f64; 3]]) -> f64 {
    let extent = nodes
        .iter()
        .flatten()
        .copied()
        .filter(|x| x.is_finite())
        .fold(0.0, |m: f64, x| m.max(x.abs()));
    if extent > 0.0 {
        2f64.powi(extent.log2().floor() as i32 - 12)
    } else {
        0.0
    }
}

/// The foxglove.PointCloud of the net nodes at time `t` (frame "world"): x, y, z FLOAT32
/// rounded to [`cloud_grid`], and `tension_bin` UINT8 (`bins[i]`, 0 where missing),
/// little-endian, [`POINT_STRIDE`] bytes a point; a non-finite coordinate is stored as NaN
/// (Foxglove skips such a point).
pub fn point_cloud(t: f64, nodes: &[[f64; 3]], bins: &[u8]) -> PointCloud {
    let grid = cloud_grid(nodes);
    let mut data = Vec::with_capacity(nodes.len() * POINT_STRIDE);
    for (i, p) in nodes.iter().enumerate() {
        for x in p {
            let v = match x.is_finite() {
                true if grid > 0.0 => ((x / grid).round() * grid) as f32,
                true => *x as f32,
                false => f32::NAN,
            };
            data.extend_from_slice(&v.to_le_bytes());
        }
        data.push(bins.get(i).copied().unwrap_or(0));
    }
    let field =
        |name: &str, offset: u32, kind: packed_element_field::NumericType| PackedElementField {
            name: name.into(),
            offset,
            r#type: kind as i32,
        };
    let float = packed_element_field::NumericType::Float32;
    PointCloud {
        timestamp: Some(timestamp(t)),
        frame_id: "world".into(),
        pose: Some(identity()),
        point_stride: POINT_STRIDE as u32,
        fields: vec![
            field("x", 0, float),
            field("y", 4, float),
            field("z", 8, float),
            field("tension_bin", 12, packed_element_field::NumericType::Uint8),
        ],
        data: data.into(),
    }
}

/// The node positions of a point cloud written by [`point_cloud`] (None if its layout is
/// not x, y, z FLOAT32 at offsets 0, 4, 8 of a [`POINT_STRIDE`]-byte point).
pub fn cloud_positions(cloud: &PointCloud) -> Option<Vec<[f64; 3]>> {
    let float = packed_element_field::NumericType::Float32 as i32;
    let layout: Vec<(&str, u32, i32)> = cloud
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.offset, f.r#type))
        .collect();
    if cloud.point_stride as usize != POINT_STRIDE
        || layout.get(..3) != Some(&[("x", 0, float), ("y", 4, float), ("z", 8, float)][..])
    {
        return None;
    }
    let value = |b: &[u8]| f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
    Some(
        cloud
            .data
            .chunks_exact(POINT_STRIDE)
            .map(|p| [value(&p[0..4]), value(&p[4..8]), value(&p[8..12])])
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bins_scene_and_cloud() {
        assert_eq!(tension_bin(-1.0, 4.0), 0);
        assert_eq!(tension_bin(0.0, 4.0), 0);
        assert_eq!(tension_bin(0.5, 4.0), 1);
        assert_eq!(tension_bin(1.5, 4.0), 2);
        assert_eq!(tension_bin(4.0, 4.0), TENSION_BINS);
        assert_eq!(tension_bin(f64::NAN, 4.0), 0);
        // Node 0: slack and 0.1 N of 2 N (bin 1); node 1: 2 N (top bin); node 3: none.
        let edges = [(0, 1), (1, 2), (2, 0), (0, 9)];
        let bins = node_tension_bins(4, &edges, &[-0.1, 2.0, 0.1, f64::NAN]);
        assert_eq!(bins, [1, TENSION_BINS as u8, TENSION_BINS as u8, 0]);

        let nodes = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.5]];
        let rods = [RodSet {
            name: "verticals",
            segments: vec![[[0.0; 3], [0.0, 0.0, -1.2]]],
        }];
        let probes = [("mid \"x\"\\\u{7}é".to_string(), 1)];
        let frame = SceneFrame {
            t: 1.25,
            nodes: &nodes,
            rods: &rods,
            probes: &probes,
        };
        let scene = scene_update(&frame);
        // The encoded message decodes to the same value (protobuf, no hand-built text).
        let bytes = prost::Message::encode_to_vec(&scene);
        let back: SceneUpdate = prost::Message::decode(bytes.as_slice()).unwrap();
        assert_eq!(back, scene);
        let ids: Vec<&str> = scene.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["truss", "probes"]);
        let stamp = scene.entities[0].timestamp.unwrap();
        assert_eq!((stamp.sec(), stamp.nsec()), (1, 250_000_000));
        let rod = &scene.entities[0].lines[0];
        assert_eq!(rod.r#type, line_primitive::Type::LineList as i32);
        assert_eq!(rod.points[1].z, f64::from(-1.2f32));
        assert_eq!(scene.entities[1].metadata[0].value, probes[0].0);
        assert_eq!(
            scene.entities[1].spheres[0]
                .pose
                .unwrap()
                .position
                .unwrap()
                .x,
            1.0
        );
    }

    #[test]
    fn cloud_rounds_to_its_grid_and_keeps_the_bins() {
        // Extent 3 m: grid 2^(1 - 12) = 0.49 mm, so every coordinate within half of it.
        let nodes = [
            [0.1, -2.0, f64::INFINITY],
            [1.0, 2.0, 3.0],
            [0.123456, 1e-7, -0.5],
        ];
        assert_eq!(cloud_grid(&nodes), 2f64.powi(-11));
        let cloud = point_cloud(0.5, &nodes, &[1, 4]);
        let back = cloud_positions(&cloud).unwrap();
        for (got, want) in back.iter().flatten().zip(nodes.iter().flatten()) {
            if want.is_finite() {
                assert!(
                    (got - want).abs() <= 2f64.powi(-12) * 1.0001,
                    "{got} vs {want}"
                );
            } else {
                assert!(got.is_nan());
            }
        }
        assert_eq!(back[1], [1.0, 2.0, 3.0], "grid points are exact");
        let bins: Vec<u8> = cloud
            .data
            .chunks_exact(POINT_STRIDE)
            .map(|p| p[12])
            .collect();
        assert_eq!(bins, [1, 4, 0]);
        assert_eq!(cloud_grid(&[]), 0.0);
    }
}
