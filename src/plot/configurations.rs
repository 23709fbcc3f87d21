//! The configuration figure (cf. Fig. 6): net chords and truss rods at chosen times, top
//! and side view, from `/net/positions`, the "net" metadata record and `/scene`.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use prost::Message as _;

use super::draw::{FONT, draw_error};
use super::{Figure, PanelInfo, PlotOptions};
use crate::error::HoopError;
use crate::record::read::Recording;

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

/// Group names by index, from the "net" metadata record.
pub(crate) fn group_names(rec: &Recording) -> Vec<String> {
    rec.metadata
        .get(crate::record::NET_METADATA_NAME)
        .and_then(|m| m.get("groups"))
        .and_then(|g| serde_json::from_str(g).ok())
        .unwrap_or_default()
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

/// Colour of net group `g` in the configuration drawings.
fn group_colour(g: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(80, 80, 80),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
    ];
    C[g % C.len()]
}

const PANEL: u32 = 420;

const NAME: &str = "fig06_configurations";
const TITLE: &str = "Configurations (cf. Fig. 6)";
const VIEWS: [View<'static>; 2] = [(0, 1, "top view (x-y)"), (0, 2, "side view (x-z)")];

/// Common equal-aspect axis ranges of every snapshot (x, y, z) and the data's y extent.
fn ranges(snaps: &[Snapshot]) -> ([(f64, f64); 3], (f64, f64)) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut grow = |p: &[f64; 3]| {
        for k in 0..3 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    };
    for s in snaps {
        s.net.iter().flat_map(|e| &e.1).for_each(&mut grow);
        s.rods.iter().flatten().for_each(&mut grow);
        s.points.iter().for_each(&mut grow);
    }
    // One span for every axis keeps the aspect ratio true.
    let span = (0..3)
        .map(|k| hi[k] - lo[k])
        .filter(|s| s.is_finite())
        .fold(0.0, f64::max)
        .max(1e-6)
        * 1.08;
    let range = |k: usize| {
        let c = 0.5 * (lo[k] + hi[k]);
        if c.is_finite() {
            (c - 0.5 * span, c + 0.5 * span)
        } else {
            (-0.5, 0.5)
        }
    };
    ([range(0), range(1), range(2)], (lo[1], hi[1]))
}

fn size(snaps: &[Snapshot]) -> (u32, u32) {
    (PANEL * snaps.len() as u32, 2 * PANEL + 40)
}

/// Draws the configuration snapshots: one column per time, top view (x-y) above side
/// view (x-z), common equal-aspect ranges so the unfolding reads across columns.
pub(crate) fn draw(
    snaps: &[Snapshot],
    groups: &[String],
    dir: &Path,
    opts: &PlotOptions,
) -> Result<Figure, HoopError> {
    let (range, data_y) = ranges(snaps);
    let mut files = Vec::new();
    if opts.png {
        let path = dir.join(format!("{NAME}.png"));
        let root = BitMapBackend::new(&path, size(snaps)).into_drawing_area();
        draw_configurations(&root, snaps, groups, &range).map_err(draw_error(&path))?;
        root.present().map_err(draw_error(&path))?;
        files.push(path.clone());
    }
    if opts.svg {
        let path = dir.join(format!("{NAME}.svg"));
        let svg = draw_svg(snaps, groups)?.2;
        super::draw::write_file(&path, &svg)?;
        files.push(path);
    }
    Ok(Figure {
        name: NAME.into(),
        title: TITLE.into(),
        files,
        x_label: "x [m]".into(),
        panels: vec![PanelInfo {
            y_label: "y [m]".into(),
            x_range: range[0],
            y_range: range[1],
            data_y,
            series: groups.to_vec(),
        }],
        markers: Vec::new(),
    })
}

/// The configuration figure as SVG text: (name, title, SVG).
pub(crate) fn draw_svg(
    snaps: &[Snapshot],
    groups: &[String],
) -> Result<(String, String, String), HoopError> {
    let (range, _) = ranges(snaps);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size(snaps)).into_drawing_area();
        draw_configurations(&root, snaps, groups, &range).map_err(draw_error(Path::new(NAME)))?;
        root.present().map_err(draw_error(Path::new(NAME)))?;
    }
    Ok((NAME.into(), TITLE.into(), svg))
}

type View<'a> = (usize, usize, &'a str);

fn draw_configurations<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    snaps: &[Snapshot],
    groups: &[String],
    range: &[(f64, f64); 3],
) -> Result<(), String> {
    let (title, views) = (TITLE, &VIEWS);
    let s = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(s)?;
    let root = root
        .margin(8, 0, 0, 0)
        .titled(title, (FONT, 26))
        .map_err(s)?;
    let panels = root.split_evenly((views.len(), snaps.len()));
    let axis = ["x [m]", "y [m]", "z [m]"];
    for (row, view) in views.iter().enumerate() {
        for (col, snap) in snaps.iter().enumerate() {
            let area = &panels[row * snaps.len() + col];
            let (a, b) = (range[view.0], range[view.1]);
            let mut ctx = ChartBuilder::on(area)
                .caption(format!("t = {:.2} s, {}", snap.t, view.2), (FONT, 17))
                .margin(8)
                .x_label_area_size(36)
                .y_label_area_size(48)
                .build_cartesian_2d(a.0..a.1, b.0..b.1)
                .map_err(s)?;
            ctx.configure_mesh()
                .x_desc(axis[view.0])
                .y_desc(axis[view.1])
                .label_style((FONT, 12))
                .axis_desc_style((FONT, 14))
                .x_labels(5)
                .y_labels(5)
                .light_line_style(RGBColor(240, 240, 240))
                .draw()
                .map_err(s)?;
            let pick = |p: &[f64; 3]| (p[view.0], p[view.1]);
            let n_groups = snap.net.iter().map(|e| e.0 + 1).max().unwrap_or(0);
            for g in 0..n_groups {
                let style = group_colour(g).stroke_width(1);
                let series = ctx
                    .draw_series(
                        snap.net
                            .iter()
                            .filter(|e| e.0 == g)
                            .map(|e| PathElement::new(vec![pick(&e.1[0]), pick(&e.1[1])], style)),
                    )
                    .map_err(s)?;
                let label = groups.get(g).cloned().unwrap_or(format!("group {g}"));
                series
                    .label(label)
                    .legend(move |(px, py)| PathElement::new(vec![(px, py), (px + 16, py)], style));
            }
            let rod = BLACK.stroke_width(2);
            ctx.draw_series(
                snap.rods
                    .iter()
                    .map(|r| PathElement::new(vec![pick(&r[0]), pick(&r[1])], rod)),
            )
            .map_err(s)?;
            ctx.draw_series(
                snap.points
                    .iter()
                    .map(|p| Circle::new(pick(p), 2, group_colour(0).filled())),
            )
            .map_err(s)?;
            if row == 0 && col == 0 && !snap.net.is_empty() {
                ctx.configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.85))
                    .border_style(BLACK)
                    .label_font((FONT, 12))
                    .draw()
                    .map_err(s)?;
            }
        }
    }
    Ok(())
}
