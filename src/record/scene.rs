//! The 3D scene on [`SCENE_TOPIC`](super::SCENE_TOPIC): foxglove.SceneUpdate messages in
//! JSON, built by hand into a reused buffer.
//!
//! Entities (frame "world", lifetime 0 = until replaced by the next update of the same id):
//!
//! - `net`: the element chords as LINE_LIST primitives binned by element tension: one grey
//!   primitive for slack elements (T <= 0) and [`TENSION_BINS`] primitives of equal width
//!   over (0, T_max] of that instant, coloured blue (low) to red (high). The entity's
//!   metadata gives each bin's range in N.
//! - `truss`: the rods of an antenna as LINE_LIST primitives: verticals, horizontals,
//!   diagonals (absent for plain cable scenarios).
//! - `probes`: one sphere per probe node.
//!
//! Coordinates are written as the nearest `f32` (shortest form): the scene is for viewing,
//! the exact positions are on `/net/positions`.

use std::io::Write as _;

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
    /// End nodes of every element (indices into `nodes`).
    pub edges: &'a [(u32, u32)],
    /// Tension of every element [N].
    pub tensions: &'a [f64],
    /// Truss rods.
    pub rods: &'a [RodSet],
    /// Probe names and node indices.
    pub probes: &'a [(String, u32)],
}

type Rgba = [f32; 4];

const SLACK: Rgba = [0.6, 0.6, 0.6, 0.8];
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

fn num(buf: &mut Vec<u8>, x: f64) {
    if x.is_finite() {
        let _ = serde_json::to_writer(&mut *buf, &(x as f32));
    } else {
        buf.push(b'0');
    }
}

fn vec3(buf: &mut Vec<u8>, p: &[f64; 3]) {
    buf.extend_from_slice(b"{\"x\":");
    num(buf, p[0]);
    buf.extend_from_slice(b",\"y\":");
    num(buf, p[1]);
    buf.extend_from_slice(b",\"z\":");
    num(buf, p[2]);
    buf.push(b'}');
}

fn colour(buf: &mut Vec<u8>, c: Rgba) {
    let _ = write!(
        buf,
        "{{\"r\":{},\"g\":{},\"b\":{},\"a\":{}}}",
        c[0], c[1], c[2], c[3]
    );
}

const POSE: &[u8] =
    b"{\"position\":{\"x\":0,\"y\":0,\"z\":0},\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}}";

/// Starts an entity: everything up to the `lines` array, with empty arrays for the
/// primitive kinds it does not use.
fn begin_entity(buf: &mut Vec<u8>, ns: u64, id: &str, metadata: &[(String, String)]) {
    let _ = write!(
        buf,
        "{{\"timestamp\":{{\"sec\":{},\"nsec\":{}}},\"frame_id\":\"world\",\"id\":\"{id}\",\
         \"lifetime\":{{\"sec\":0,\"nsec\":0}},\"frame_locked\":false,\"metadata\":[",
        ns / 1_000_000_000,
        ns % 1_000_000_000
    );
    for (i, (k, v)) in metadata.iter().enumerate() {
        if i > 0 {
            buf.push(b',');
        }
        let _ = write!(buf, "{{\"key\":\"{k}\",\"value\":\"{v}\"}}");
    }
    buf.extend_from_slice(
        b"],\"arrows\":[],\"cubes\":[],\"cylinders\":[],\"triangles\":[],\"texts\":[],\"models\":[]",
    );
}

/// One LINE_LIST primitive (type 2) with `segments` as point pairs.
fn line_list<'a>(
    buf: &mut Vec<u8>,
    first: bool,
    thickness: f64,
    c: Rgba,
    segments: impl Iterator<Item = (&'a [f64; 3], &'a [f64; 3])>,
) {
    if !first {
        buf.push(b',');
    }
    buf.extend_from_slice(b"{\"type\":2,\"pose\":");
    buf.extend_from_slice(POSE);
    let _ = write!(
        buf,
        ",\"thickness\":{thickness},\"scale_invariant\":true,\"points\":["
    );
    for (i, (a, b)) in segments.enumerate() {
        if i > 0 {
            buf.push(b',');
        }
        vec3(buf, a);
        buf.push(b',');
        vec3(buf, b);
    }
    buf.extend_from_slice(b"],\"color\":");
    colour(buf, c);
    buf.extend_from_slice(b",\"colors\":[],\"indices\":[]}");
}

/// Writes the foxglove.SceneUpdate JSON of `frame` into `buf` (cleared first).
pub fn scene_update_json(frame: &SceneFrame, buf: &mut Vec<u8>) {
    buf.clear();
    let ns = super::sim_time_ns(frame.t);
    let t_max = frame
        .tensions
        .iter()
        .copied()
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max);
    let bins: Vec<usize> = frame
        .tensions
        .iter()
        .map(|&t| tension_bin(t, t_max))
        .collect();
    let width = t_max / TENSION_BINS as f64;
    let mut metadata = vec![("slack".to_string(), "T <= 0 N (grey)".to_string())];
    for i in 0..TENSION_BINS {
        metadata.push((
            format!("bin_{}", i + 1),
            format!(
                "{:.4} < T <= {:.4} N",
                i as f64 * width,
                (i + 1) as f64 * width
            ),
        ));
    }
    metadata.push(("t_max".to_string(), format!("{t_max:.6} N")));

    buf.extend_from_slice(b"{\"deletions\":[],\"entities\":[");
    begin_entity(buf, ns, "net", &metadata);
    buf.extend_from_slice(b",\"spheres\":[],\"lines\":[");
    let node = |i: u32| frame.nodes.get(i as usize);
    let mut first = true;
    for bin in 0..=TENSION_BINS {
        if !bins.contains(&bin) {
            continue;
        }
        let c = if bin == 0 { SLACK } else { bin_colour(bin - 1) };
        let segments = frame
            .edges
            .iter()
            .zip(&bins)
            .filter(|(_, b)| **b == bin)
            .filter_map(|((a, b), _)| Some((node(*a)?, node(*b)?)));
        line_list(buf, first, 1.5, c, segments);
        first = false;
    }
    buf.extend_from_slice(b"]}");

    if !frame.rods.is_empty() {
        buf.push(b',');
        begin_entity(buf, ns, "truss", &[]);
        buf.extend_from_slice(b",\"spheres\":[],\"lines\":[");
        for (i, set) in frame.rods.iter().enumerate() {
            let segments = set.segments.iter().map(|s| (&s[0], &s[1]));
            line_list(buf, i == 0, 4.0, rod_colour(set.name), segments);
        }
        buf.extend_from_slice(b"]}");
    }

    if !frame.probes.is_empty() {
        buf.push(b',');
        let names: Vec<(String, String)> = frame
            .probes
            .iter()
            .enumerate()
            .map(|(i, (name, _))| (format!("sphere_{i}"), name.clone()))
            .collect();
        begin_entity(buf, ns, "probes", &names);
        buf.extend_from_slice(b",\"lines\":[],\"spheres\":[");
        for (i, (_, n)) in frame.probes.iter().enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            buf.extend_from_slice(b"{\"pose\":{\"position\":");
            vec3(buf, node(*n).unwrap_or(&[0.0; 3]));
            buf.extend_from_slice(
                b",\"orientation\":{\"x\":0,\"y\":0,\"z\":0,\"w\":1}},\"size\":{\"x\":0.06,\"y\":0.06,\"z\":0.06},\"color\":",
            );
            colour(buf, PROBE);
            buf.push(b'}');
        }
        buf.extend_from_slice(b"]}");
    }
    buf.extend_from_slice(b"]}");
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;

    #[test]
    fn bins_and_json_shape() {
        assert_eq!(tension_bin(-1.0, 4.0), 0);
        assert_eq!(tension_bin(0.0, 4.0), 0);
        assert_eq!(tension_bin(0.5, 4.0), 1);
        assert_eq!(tension_bin(1.5, 4.0), 2);
        assert_eq!(tension_bin(4.0, 4.0), TENSION_BINS);
        assert_eq!(tension_bin(f64::NAN, 4.0), 0);

        let nodes = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.5]];
        let edges = [(0, 1), (1, 2), (2, 0)];
        let tensions = [-0.1, 2.0, 0.1];
        let rods = [RodSet {
            name: "verticals",
            segments: vec![[[0.0; 3], [0.0, 0.0, -1.2]]],
        }];
        let probes = [("mid".to_string(), 1)];
        let frame = SceneFrame {
            t: 1.25,
            nodes: &nodes,
            edges: &edges,
            tensions: &tensions,
            rods: &rods,
            probes: &probes,
        };
        let mut buf = Vec::new();
        scene_update_json(&frame, &mut buf);
        let v: Value = serde_json::from_slice(&buf).expect("valid JSON");
        let entities = v["entities"].as_array().unwrap();
        assert_eq!(entities.len(), 3);
        assert_eq!(entities[0]["id"], "net");
        assert_eq!(entities[0]["timestamp"]["sec"], 1);
        assert_eq!(entities[0]["timestamp"]["nsec"], 250_000_000);
        let lines = entities[0]["lines"].as_array().unwrap();
        // Slack, lowest bin (0.1 N) and top bin (2 N): three primitives of one segment each.
        assert_eq!(lines.len(), 3);
        assert!(
            lines
                .iter()
                .all(|l| l["type"] == 2 && l["points"].as_array().unwrap().len() == 2)
        );
        assert_eq!(entities[1]["id"], "truss");
        assert_eq!(entities[2]["spheres"][0]["pose"]["position"]["x"], 1.0);
    }
}
