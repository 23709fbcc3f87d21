//! A Foxglove layout generated from a recording (`hoopsim layout RUN.mcap`), so every
//! panel shows what that run recorded: all 24 cells of antenna30m as well as the 12 of
//! jiang2020, every group and probe by its own name.
//!
//! Panels (current Foxglove config keys; the panel title is `foxglovePanelTitle`, not the
//! deprecated `title`):
//!
//! - `3D!scene`: the `/net/positions` point cloud coloured by `tension_bin` (turbo colour
//!   map, 0 slack to 4 the top quarter of that instant's tensions) and the `/scene`
//!   entities (truss, probes).
//! - `RosOut!log`: Foxglove's Log panel on `/log`.
//! - `Plot!<n>`: one plot per scalar topic, every field a series labelled in plain words
//!   ("cell 13", "mean"), the title the topic with its unit.
//!
//! Message paths quote a topic that holds anything but letters, digits, '_' and '/'
//! (`"/probe/mid \"x\"".speed`), escaping quotes and backslashes, so any probe name gives
//! a valid path.

use serde_json::{Value, json};

use super::read::Recording;
use super::{LOG_TOPIC, POSITIONS_TOPIC, SCENE_TOPIC};

/// A Foxglove message path of `field` on `topic` (quoted where needed, see the module doc).
pub fn message_path(topic: &str, field: &str) -> String {
    let plain = topic
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/');
    let topic = if plain {
        topic.to_string()
    } else {
        format!("\"{}\"", topic.replace('\\', "\\\\").replace('"', "\\\""))
    };
    if field.is_empty() {
        topic
    } else {
        format!("{topic}.{field}")
    }
}

/// The plot title of a scalar topic: the topic and the unit its fields share, if they do.
fn title(rec: &Recording, topic: &str, fields: &[String]) -> String {
    let units: Vec<Option<String>> = fields
        .iter()
        .map(|f| {
            rec.description(topic, f)
                .and_then(|d| super::read::unit_of(&d))
        })
        .collect();
    match units.first() {
        Some(Some(u)) if units.iter().all(|x| x.as_deref() == Some(u.as_str())) => {
            format!("{topic} [{u}]")
        }
        _ => topic.to_string(),
    }
}

fn plot(rec: &Recording, topic: &str) -> Option<Value> {
    let fields = rec.fields(topic);
    if fields.is_empty() {
        return None;
    }
    let paths: Vec<Value> = fields
        .iter()
        .map(|f| {
            json!({
                "value": message_path(topic, f),
                "enabled": true,
                "timestampMethod": "receiveTime",
                "label": f.replace('_', " "),
            })
        })
        .collect();
    Some(json!({
        "foxglovePanelTitle": title(rec, topic, &fields),
        "paths": paths,
        "showXAxisLabels": true,
        "showYAxisLabels": true,
        "showLegend": true,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": false,
        "isSynced": true,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
    }))
}

fn scene_panel(rec: &Recording) -> Value {
    let mut topics = serde_json::Map::new();
    if rec.topics.contains_key(SCENE_TOPIC) {
        topics.insert(SCENE_TOPIC.into(), json!({"visible": true}));
    }
    if rec.topics.contains_key(POSITIONS_TOPIC) {
        topics.insert(
            POSITIONS_TOPIC.into(),
            json!({
                "visible": true, "pointSize": 5, "pointShape": "circle",
                "colorMode": "colormap", "colorField": "tension_bin", "colorMap": "turbo",
                "explicitAlpha": 1, "minValue": 0, "maxValue": crate::record::scene::TENSION_BINS
            }),
        );
    }
    json!({
        "foxglovePanelTitle": "Deployment (net coloured by tension bin, truss, probes)",
        "cameraState": {
            "perspective": true, "distance": 9, "phi": 55, "thetaOffset": 30,
            "targetOffset": [0, 0, -1], "target": [0, 0, 0], "targetOrientation": [0, 0, 0, 1],
            "fovy": 45, "near": 0.01, "far": 5000
        },
        "followMode": "follow-pose",
        "followTf": "world",
        "scene": {"enableStats": false, "backgroundColor": "#ffffff"},
        "transforms": {},
        "topics": topics,
        "layers": {
            "grid": {
                "visible": true, "frameLocked": true, "label": "Grid", "instanceId": "grid",
                "layerId": "foxglove.Grid", "size": 10, "divisions": 20, "lineWidth": 1,
                "color": "#248eff", "position": [0, 0, -2.2], "rotation": [0, 0, 0], "order": 1
            }
        },
        "imageMode": {}
    })
}

/// A balanced split tree of `panels`, alternating row and column.
fn tree(panels: &[String], row: bool) -> Value {
    match panels {
        [] => Value::Null,
        [one] => Value::String(one.clone()),
        _ => {
            let mid = panels.len().div_ceil(2);
            json!({
                "direction": if row { "row" } else { "column" },
                "splitPercentage": 100.0 * mid as f64 / panels.len() as f64,
                "first": tree(&panels[..mid], !row),
                "second": tree(&panels[mid..], !row),
            })
        }
    }
}

/// The layout of a recording (see the module documentation).
pub fn layout_of(rec: &Recording) -> Value {
    let mut config = serde_json::Map::new();
    config.insert("3D!scene".into(), scene_panel(rec));
    config.insert(
        "RosOut!log".into(),
        json!({
            "foxglovePanelTitle": "Run events",
            "searchTerms": [],
            "minLogLevel": 1,
            "topicToRender": LOG_TOPIC,
        }),
    );
    let mut plots = Vec::new();
    for (topic, data, _) in rec.flat_topics() {
        if data.scalar_fields.is_none() {
            continue;
        }
        if let Some(panel) = plot(rec, topic) {
            let id = format!("Plot!{}", plots.len() + 1);
            config.insert(id.clone(), panel);
            plots.push(id);
        }
    }
    let left = json!({
        "direction": "column",
        "splitPercentage": 75,
        "first": "3D!scene",
        "second": "RosOut!log",
    });
    let layout = if plots.is_empty() {
        left
    } else {
        json!({
            "direction": "row",
            "splitPercentage": 40,
            "first": left,
            "second": tree(&plots, false),
        })
    };
    json!({
        "configById": config,
        "globalVariables": {},
        "userNodes": {},
        "playbackConfig": {"speed": 1},
        "layout": layout,
    })
}

/// Reads `recording` and writes its layout to `out`; returns the number of panels.
pub fn write_layout(
    recording: &std::path::Path,
    out: &std::path::Path,
) -> Result<usize, crate::error::HoopError> {
    let rec = Recording::open(recording).map_err(super::read::ReadError::into_hoop)?;
    let layout = layout_of(&rec);
    let panels = layout["configById"].as_object().map_or(0, |m| m.len());
    let mut text = serde_json::to_string_pretty(&layout).expect("a JSON value serialises");
    text.push('\n');
    std::fs::write(out, text).map_err(|source| crate::error::HoopError::Io {
        context: format!("cannot write {}", out.display()),
        source,
    })?;
    Ok(panels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_paths_quote_what_needs_it() {
        assert_eq!(
            message_path("/truss/theta", "cell_13"),
            "/truss/theta.cell_13"
        );
        assert_eq!(
            message_path("/probe/mid \"x\"", "speed"),
            "\"/probe/mid \\\"x\\\"\".speed"
        );
        assert_eq!(message_path("/probe/a\\b", ""), "\"/probe/a\\\\b\"");
        assert_eq!(message_path("/probe/é", "x"), "\"/probe/é\".x");
    }

    /// A recording with a `/truss/theta` topic of `cells` cells, a probe with quotes, and
    /// the fixed topics, read back and laid out.
    fn layout_for(cells: usize) -> Value {
        let path = std::env::temp_dir().join(format!(
            "hoopsim-layout-{cells}-{}.mcap",
            std::process::id()
        ));
        let mut rec = crate::record::Recorder::create(&path, &Default::default()).unwrap();
        let names: Vec<(String, String)> = (1..=cells)
            .map(|k| (format!("cell_{k}"), format!("angle of cell {k} [rad]")))
            .collect();
        let fields: Vec<(&str, &str)> = names
            .iter()
            .map(|(a, b)| (a.as_str(), b.as_str()))
            .collect();
        let theta = rec.add_scalar_topic("/truss/theta", &fields).unwrap();
        let probe = rec
            .add_scalar_topic("/probe/mid \"x\"", &[("speed", "speed [m/s]")])
            .unwrap();
        rec.write_scalars(theta, 0.0, &vec![0.5; cells]).unwrap();
        rec.write_scalars(probe, 0.0, &[1.0]).unwrap();
        rec.write_positions(0.0, &[[0.0, 0.0, 1.0]], &[0]).unwrap();
        rec.log_event(0.0, crate::record::EventLevel::Info, "start")
            .unwrap();
        rec.finish().unwrap();
        let read = Recording::open(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        layout_of(&read)
    }

    #[test]
    fn generated_layout_has_every_cell_the_log_panel_and_no_title() {
        for cells in [12, 24] {
            let layout = layout_for(cells);
            let config = layout["configById"].as_object().unwrap();
            assert_eq!(config["RosOut!log"]["topicToRender"], "/log");
            assert!(config.values().all(|p| p.get("title").is_none()));
            let paths: Vec<&str> = config
                .values()
                .flat_map(|p| p["paths"].as_array().into_iter().flatten())
                .map(|p| p["value"].as_str().unwrap())
                .collect();
            for k in 1..=cells {
                let want = format!("/truss/theta.cell_{k}");
                assert!(
                    paths.contains(&want.as_str()),
                    "{cells} cells: {want} missing"
                );
            }
            assert!(!paths.contains(&format!("/truss/theta.cell_{}", cells + 1).as_str()));
            assert!(
                paths.contains(&"\"/probe/mid \\\"x\\\"\".speed"),
                "{paths:?}"
            );
            let theta = config
                .values()
                .find(|p| p["foxglovePanelTitle"] == "/truss/theta [rad]")
                .expect("a theta plot titled with its unit");
            assert_eq!(theta["paths"].as_array().unwrap().len(), cells);
            assert_eq!(theta["paths"][cells - 1]["label"], format!("cell {cells}"));
            let scene = &config["3D!scene"]["topics"];
            assert_eq!(scene["/net/positions"]["colorField"], "tension_bin");
            // Every panel sits in the tree once.
            let tree = layout["layout"].to_string();
            for id in config.keys() {
                assert_eq!(tree.matches(&format!("\"{id}\"")).count(), 1, "{id}");
            }
        }
    }

    #[test]
    fn split_tree_holds_every_panel_once() {
        let panels: Vec<String> = (0..7).map(|i| format!("Plot!{i}")).collect();
        let text = tree(&panels, false).to_string();
        for p in &panels {
            assert_eq!(text.matches(&format!("\"{p}\"")).count(), 1, "{p}");
        }
    }
}
