//! `hoopsim plot RUN.mcap --out DIR`: the paper's figures as PNG and SVG files.
//!
//! From a recording (finished, or killed: it reads up to the last flush), in the manner
//! of Jiang & Bai (2020):
//!
//! | file | content | paper |
//! | --- | --- | --- |
//! | `fig06_configurations` | net (and truss rods, from `/scene`) at chosen times, top and side view | Fig. 6 |
//! | `fig07_diagonal` | diagonal length of every cell vs time (`/truss/diagonal`) | Fig. 7 |
//! | `fig08_theta` | cell angle theta of every cell vs time (`/truss/theta`) | Fig. 8 |
//! | `fig09_tie_tension` | mean tie tension vs time | Fig. 9 |
//! | `fig10_net_tension` | mean front and rear net tension vs time | Fig. 10 |
//! | `fig12_probe_outer`, `fig13_probe_inner` | velocity of the outer / inner probe node | Figs. 12-13 |
//! | `energy` | every field of `/energy` | - |
//! | `tension_<group>` | mean, max, min tension of a group (plain cable scenarios) | - |
//! | `probe_<name>` | velocity of any other probe | - |
//!
//! A recording without `/truss` topics (a plain cable scenario) gets what exists: energy,
//! tensions, probes and configurations. Every figure reports its axis ranges
//! ([`Figure`]), so a test can check that they span the recorded data.

pub(crate) mod draw;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use prost::Message as _;

use crate::error::HoopError;
use crate::record::read::{ReadError, Recording, unit_of};

pub use draw::font_path;

/// Options of `hoopsim plot`.
#[derive(Clone, Debug, Default)]
pub struct PlotOptions {
    /// Times of the configuration drawings [s]; empty: four evenly spaced snapshots.
    pub times: Vec<f64>,
    /// Write PNG files.
    pub png: bool,
    /// Write SVG files.
    pub svg: bool,
}

/// One figure written by [`plot_recording`].
#[derive(Clone, Debug)]
pub struct Figure {
    /// File stem, e.g. "fig08_theta".
    pub name: String,
    /// Title drawn on it.
    pub title: String,
    /// Files written (PNG and/or SVG).
    pub files: Vec<PathBuf>,
    /// Axis ranges (x, y) of the first panel.
    pub x_range: (f64, f64),
    /// Y axis range of the first panel.
    pub y_range: (f64, f64),
    /// Smallest and largest plotted y value (NaN-free), for time histories.
    pub data_y: (f64, f64),
}

/// One curve of a time-history chart.
#[derive(Clone, Debug)]
pub(crate) struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
}

/// A time-history chart before drawing.
#[derive(Clone, Debug)]
pub(crate) struct Chart {
    pub name: String,
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub curves: Vec<Curve>,
}

/// One configuration snapshot: line segments of the net and the truss.
#[derive(Clone, Debug)]
pub(crate) struct Snapshot {
    pub t: f64,
    /// (group index, segment) of every net element chord.
    pub net: Vec<(usize, [[f64; 3]; 2])>,
    /// Truss rod segments.
    pub rods: Vec<[[f64; 3]; 2]>,
    /// Net nodes drawn as points when the recording has no edge list.
    pub points: Vec<[f64; 3]>,
}

/// Writes the figures of the recording `mcap` into `dir` (created if needed).
pub fn plot_recording(
    mcap: &Path,
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Vec<Figure>, HoopError> {
    let rec = Recording::open(mcap).map_err(ReadError::into_hoop)?;
    std::fs::create_dir_all(dir).map_err(|source| HoopError::Io {
        context: format!("cannot create {}", dir.display()),
        source,
    })?;
    draw::ensure_font()?;
    let mut figures = Vec::new();
    for chart in charts(&rec) {
        if chart.curves.iter().all(|c| c.points.is_empty()) {
            continue;
        }
        figures.push(draw::time_history(&chart, dir, opts)?);
    }
    let snapshots = snapshots(&rec, &opts.times);
    if !snapshots.is_empty() {
        figures.push(draw::configurations(
            &snapshots,
            &group_names(&rec),
            dir,
            opts,
        )?);
    }
    Ok(figures)
}

/// Roles of the net groups of an antenna scenario, from the scenario text stored in the
/// recording: (front, rear, tie). Defaults when the keys are absent.
fn net_roles(rec: &Recording) -> Option<(String, String, String)> {
    let text = rec
        .metadata
        .get(crate::record::METADATA_NAME)?
        .get("scenario_text")?;
    let doc: toml::Table = toml::from_str(text).ok()?;
    let net = doc.get("net")?.as_table()?;
    let get = |k: &str, d: &str| net.get(k).and_then(|v| v.as_str()).unwrap_or(d).to_string();
    Some((
        get("group_front", "front"),
        get("group_rear", "rear"),
        get("group_tie", "tie"),
    ))
}

/// Group names by index, from the "net" metadata record.
fn group_names(rec: &Recording) -> Vec<String> {
    rec.metadata
        .get(crate::record::NET_METADATA_NAME)
        .and_then(|m| m.get("groups"))
        .and_then(|g| serde_json::from_str(g).ok())
        .unwrap_or_default()
}

/// Description of a field in a topic's schema.
fn description(rec: &Recording, topic: &str, field: &str) -> String {
    rec.description(topic, field)
        .filter(|d| !d.is_empty())
        .unwrap_or_else(|| field.to_string())
}

/// "quantity [unit]" axis label from the unit of a field's description.
fn axis_label(rec: &Recording, topic: &str, field: &str, quantity: &str) -> String {
    match unit_of(&description(rec, topic, field)) {
        Some(u) => format!("{quantity} [{u}]"),
        None => quantity.to_string(),
    }
}

fn curve(rec: &Recording, topic: &str, field: &str, label: &str) -> Curve {
    Curve {
        label: label.to_string(),
        points: rec.series(topic, field).unwrap_or_default(),
        dashed: false,
    }
}

/// A chart with one curve per cell of a `/truss/...` topic.
fn per_cell(
    rec: &Recording,
    topic: &str,
    name: &str,
    title: &str,
    quantity: &str,
) -> Option<Chart> {
    let fields = rec.fields(topic);
    let first = fields.first()?;
    let curves = fields
        .iter()
        .map(|f| curve(rec, topic, f, &f.replace("cell_", "cell ")))
        .collect();
    Some(Chart {
        name: name.into(),
        title: title.into(),
        x_label: "time [s]".into(),
        y_label: axis_label(rec, topic, first, quantity),
        curves,
    })
}

fn velocity(rec: &Recording, topic: &str, name: &str, title: &str) -> Chart {
    let curves = ["vx", "vy", "vz", "speed"]
        .iter()
        .map(|f| {
            let mut c = curve(rec, topic, f, f);
            c.dashed = *f == "speed";
            c
        })
        .collect();
    Chart {
        name: name.into(),
        title: title.into(),
        x_label: "time [s]".into(),
        y_label: axis_label(rec, topic, "speed", "velocity"),
        curves,
    }
}

/// Every time-history chart the recording supports.
pub(crate) fn charts(rec: &Recording) -> Vec<Chart> {
    let mut out = Vec::new();
    out.extend(per_cell(
        rec,
        "/truss/diagonal",
        "fig07_diagonal",
        "Diagonal length of each cell (cf. Fig. 7)",
        "diagonal length",
    ));
    out.extend(per_cell(
        rec,
        "/truss/theta",
        "fig08_theta",
        "Cell angle theta (cf. Fig. 8)",
        "theta",
    ));
    let tension = |g: &str| format!("/tension/{g}");
    let antenna = rec.topics.contains_key("/truss/theta");
    let roles = antenna.then(|| net_roles(rec)).flatten();
    let mut plotted_groups = Vec::new();
    if let Some((front, rear, tie)) = &roles {
        if rec.topics.contains_key(&tension(tie)) {
            out.push(Chart {
                name: "fig09_tie_tension".into(),
                title: format!("Mean tension of the ties, group {tie} (cf. Fig. 9)"),
                x_label: "time [s]".into(),
                y_label: axis_label(rec, &tension(tie), "mean", "mean tension"),
                curves: vec![curve(rec, &tension(tie), "mean", &format!("{tie} mean"))],
            });
            plotted_groups.push(tie.clone());
        }
        let net: Vec<Curve> = [front, rear]
            .iter()
            .filter(|g| rec.topics.contains_key(&tension(g)))
            .map(|g| curve(rec, &tension(g), "mean", &format!("{g} net mean")))
            .collect();
        if !net.is_empty() {
            out.push(Chart {
                name: "fig10_net_tension".into(),
                title: "Mean tension of the front and rear nets (cf. Fig. 10)".into(),
                x_label: "time [s]".into(),
                y_label: "mean tension [N]".into(),
                curves: net,
            });
            plotted_groups.push(front.clone());
            plotted_groups.push(rear.clone());
        }
    }
    for topic in rec.topics.keys() {
        let Some(g) = topic.strip_prefix("/tension/") else {
            continue;
        };
        if plotted_groups.iter().any(|p| p == g) {
            continue;
        }
        let curves = ["mean", "max", "min"]
            .iter()
            .map(|f| {
                let mut c = curve(rec, topic, f, f);
                c.dashed = *f != "mean";
                c
            })
            .collect();
        out.push(Chart {
            name: format!("tension_{g}"),
            title: format!("Tension of group {g}"),
            x_label: "time [s]".into(),
            y_label: axis_label(rec, topic, "mean", "tension"),
            curves,
        });
    }
    for topic in rec.topics.keys() {
        let Some(p) = topic.strip_prefix("/probe/") else {
            continue;
        };
        let (name, title) = match (antenna, p) {
            (true, "outer") => (
                "fig12_probe_outer".to_string(),
                "Velocity of the outer net node (cf. Fig. 12)".to_string(),
            ),
            (true, "inner") => (
                "fig13_probe_inner".to_string(),
                "Velocity of the inner net node (cf. Fig. 13)".to_string(),
            ),
            _ => (format!("probe_{p}"), format!("Velocity of probe {p}")),
        };
        out.push(velocity(rec, topic, &name, &title));
    }
    if rec.topics.contains_key("/energy") {
        let curves = rec
            .fields("/energy")
            .iter()
            .map(|f| curve(rec, "/energy", f, f))
            .collect();
        out.push(Chart {
            name: "energy".into(),
            title: "Energies and balance residual".into(),
            x_label: "time [s]".into(),
            y_label: "energy [J]".into(),
            curves,
        });
    }
    out
}

/// The (t, payload) of the message of `topic` nearest in time to `t`.
fn nearest<'a>(rec: &'a Recording, topic: &str, t: f64) -> Option<(f64, &'a [u8])> {
    let ns = crate::record::sim_time_ns(t);
    let msgs = &rec.topics.get(topic)?.messages;
    let best = msgs.iter().min_by_key(|(time, _)| time.abs_diff(ns))?;
    Some((best.0 as f64 * 1e-9, best.1.as_slice()))
}

fn point(p: &foxglove::messages::Point3) -> [f64; 3] {
    [p.x, p.y, p.z]
}

/// Configuration snapshots at `times` (or four evenly spaced ones) from `/net/positions`,
/// with element chords from the "net" metadata record and truss rods from `/scene`.
pub(crate) fn snapshots(rec: &Recording, times: &[f64]) -> Vec<Snapshot> {
    let Some(pos) = rec.topics.get(crate::record::POSITIONS_TOPIC) else {
        return Vec::new();
    };
    if pos.messages.is_empty() {
        return Vec::new();
    }
    let times: Vec<f64> = if times.is_empty() {
        let n = pos.messages.len();
        let picks: Vec<usize> = if n <= 4 {
            (0..n).collect()
        } else {
            (0..4).map(|i| i * (n - 1) / 3).collect()
        };
        picks
            .iter()
            .map(|&i| pos.messages[i].0 as f64 * 1e-9)
            .collect()
    } else {
        times.to_vec()
    };
    let net_meta: BTreeMap<String, String> = rec
        .metadata
        .get(crate::record::NET_METADATA_NAME)
        .cloned()
        .unwrap_or_default();
    let parse = |k: &str| -> Vec<usize> {
        net_meta
            .get(k)
            .and_then(|s| serde_json::from_str(s).ok())
            .unwrap_or_default()
    };
    let edges = parse("edges");
    let edge_groups = parse("edge_groups");
    let mut out = Vec::new();
    for &want in &times {
        let Some((t, payload)) = nearest(rec, crate::record::POSITIONS_TOPIC, want) else {
            continue;
        };
        let Ok(cloud) = foxglove::messages::PointCloud::decode(payload) else {
            continue;
        };
        let Some(nodes) = crate::record::scene::cloud_positions(&cloud) else {
            continue;
        };
        let mut snap = Snapshot {
            t,
            net: Vec::new(),
            rods: Vec::new(),
            points: Vec::new(),
        };
        for (k, e) in edges.chunks_exact(2).enumerate() {
            if let (Some(a), Some(b)) = (nodes.get(e[0]), nodes.get(e[1])) {
                snap.net
                    .push((edge_groups.get(k).copied().unwrap_or(0), [*a, *b]));
            }
        }
        if snap.net.is_empty() {
            snap.points = nodes;
        }
        if let Some((_, scene)) = nearest(rec, crate::record::SCENE_TOPIC, snap.t)
            && let Ok(scene) = foxglove::messages::SceneUpdate::decode(scene)
        {
            for entity in scene.entities.iter().filter(|e| e.id == "truss") {
                for line in &entity.lines {
                    let pts: Vec<[f64; 3]> = line.points.iter().map(point).collect();
                    snap.rods.extend(pts.chunks_exact(2).map(|c| [c[0], c[1]]));
                }
            }
        }
        out.push(snap);
    }
    out
}
