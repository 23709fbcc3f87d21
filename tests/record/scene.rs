//! The recording of an antenna run read back with the mcap crate: every topic present with
//! its schema, timestamps monotone and equal to the recorded simulated time, expected
//! counts, and the foxglove.SceneUpdate scene and foxglove.Log events.

use crate::common::{TempPath, hoopsim, messages, record, scenario, schemas};
use std::collections::BTreeMap;

const SCENE_SCHEMA: &str = include_str!("../../foxglove/schemas/SceneUpdate.json");
const LOG_SCHEMA: &str = include_str!("../../foxglove/schemas/Log.json");

fn stamp_ns(ts: &serde_json::Value) -> u64 {
    ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap()
}

#[test]
fn antenna_recording_topics_times_counts_and_scene() {
    let (mcap, _) = record(&scenario("jiang2020.toml"), "0.5", &[]);
    let schemas = schemas(&mcap.path);
    let all = messages(&mcap.path);
    let mut by_topic: BTreeMap<&str, Vec<&crate::common::Msg>> = BTreeMap::new();
    for m in &all {
        by_topic.entry(&m.topic).or_default().push(m);
    }
    let cells = 12;
    let scalar_topics = [
        "/energy",
        "/truss/theta",
        "/truss/theta_dot",
        "/truss/diagonal",
        "/truss/ring",
        "/drive/spring_torque",
        "/drive/equivalent_force",
        "/drive/cable_tension",
        "/drive/attenuation",
        "/tension/front",
        "/tension/rear",
        "/tension/tie",
        "/tension/boundary",
        "/probe/outer",
        "/probe/inner",
    ];
    for topic in scalar_topics
        .iter()
        .chain(&["/net/positions", "/events", "/log", "/scene"])
    {
        let (name, encoding, _) = &schemas[*topic];
        assert_eq!(encoding, "jsonschema", "{topic}");
        let expected = match *topic {
            "/scene" => "foxglove.SceneUpdate".to_string(),
            "/log" => "foxglove.Log".to_string(),
            t => t.trim_start_matches('/').replace('/', "."),
        };
        assert_eq!(name, &expected, "{topic}");
        assert!(by_topic.contains_key(topic), "no messages on {topic}");
    }
    assert_eq!(
        schemas["/scene"].2,
        serde_json::from_str::<serde_json::Value>(SCENE_SCHEMA).unwrap()
    );
    assert_eq!(
        schemas["/log"].2,
        serde_json::from_str::<serde_json::Value>(LOG_SCHEMA).unwrap()
    );

    // Times: log = publish = the message's own simulated time, non-decreasing per topic.
    for (topic, msgs) in &by_topic {
        let mut last = 0;
        for m in msgs {
            assert_eq!(m.log_time, m.publish_time, "{topic}");
            assert!(m.log_time >= last, "{topic}: time goes back");
            last = m.log_time;
            let v = m.json();
            let own = match *topic {
                "/log" => stamp_ns(&v["timestamp"]),
                "/scene" => stamp_ns(&v["entities"][0]["timestamp"]),
                _ => (v["t"].as_f64().unwrap() * 1e9).round() as u64,
            };
            assert_eq!(m.log_time, own, "{topic}");
        }
    }
    // Counts: scalars every second macro step (the 10 ms interval over H = 10 dt ~ 5.1 ms,
    // rounded to 2 macro steps) from t = 0, positions every 0.05 s and the scene every
    // 0.1 s (the defaults) from t = 0 plus the end.
    let n_scalar = by_topic["/energy"].len();
    let last_t = by_topic["/energy"].last().unwrap().json()["t"]
        .as_f64()
        .unwrap();
    assert!((last_t - 0.5).abs() < 6e-3, "last record at {last_t}");
    for topic in scalar_topics {
        assert_eq!(by_topic[topic].len(), n_scalar, "{topic}");
    }
    assert!(
        (45..=55).contains(&n_scalar),
        "{n_scalar} scalar records in 0.5 s"
    );
    let n_scene = by_topic["/scene"].len();
    assert!(
        (5..=7).contains(&n_scene),
        "{n_scene} scene updates in 0.5 s"
    );
    let n_pos = by_topic["/net/positions"].len();
    assert!(
        (10..=12).contains(&n_pos),
        "{n_pos} position snapshots in 0.5 s"
    );
    assert_eq!(by_topic["/log"].len(), by_topic["/events"].len());
    let theta = by_topic["/truss/theta"][0].json();
    assert_eq!(theta.as_object().unwrap().len(), cells + 1);

    // The scene: the whole net binned by tension, 49 rods, two probe spheres.
    let nodes = by_topic["/net/positions"][0].json()["count"]
        .as_u64()
        .unwrap();
    let elements: usize = 1609;
    for m in &by_topic["/scene"] {
        let v = m.json();
        let ents = v["entities"].as_array().unwrap();
        let ids: Vec<&str> = ents.iter().map(|e| e["id"].as_str().unwrap()).collect();
        assert_eq!(ids, ["net", "truss", "probes"]);
        let net_lines = ents[0]["lines"].as_array().unwrap();
        assert!(!net_lines.is_empty() && net_lines.len() <= 5);
        let points: usize = net_lines
            .iter()
            .map(|l| l["points"].as_array().unwrap().len())
            .sum();
        assert_eq!(points, 2 * elements);
        assert!(net_lines.iter().all(|l| l["type"] == 2));
        let rods: Vec<usize> = ents[1]["lines"]
            .as_array()
            .unwrap()
            .iter()
            .map(|l| l["points"].as_array().unwrap().len() / 2)
            .collect();
        assert_eq!(
            rods,
            [cells + 1, 2 * cells, cells],
            "verticals, horizontals, diagonals"
        );
        assert_eq!(ents[2]["spheres"].as_array().unwrap().len(), 2);
    }
    assert!(nodes > 0);
    // The log says the run completed, at INFO level.
    let log = by_topic["/log"].last().unwrap().json();
    assert_eq!(log["level"], 2);
    assert_eq!(log["message"], "run completed");
}

#[test]
fn scene_interval_from_the_cli_and_the_scenario() {
    let taut = scenario("taut_string.toml");
    let (off, _) = record(&taut, "0.01", &["--scene-interval", "0"]);
    let counts = |p: &std::path::Path| {
        let mut c: BTreeMap<String, usize> = BTreeMap::new();
        for m in messages(p) {
            *c.entry(m.topic).or_default() += 1;
        }
        c
    };
    assert!(!counts(&off.path).contains_key("/scene"));
    let (fine, _) = record(&taut, "0.01", &["--scene-interval", "0.001"]);
    // t = 0, every ~0.001 s (a whole number of steps), and the end.
    let n = counts(&fine.path)["/scene"];
    assert!((11..=12).contains(&n), "{n} scene updates");
    // A plain cable scene: the net and the probes, no truss.
    let scene = messages(&fine.path)
        .into_iter()
        .find(|m| m.topic == "/scene")
        .unwrap();
    let ids: Vec<String> = scene.json()["entities"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["id"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(ids, ["net", "probes"]);

    let text = std::fs::read_to_string(&taut).unwrap();
    let file = TempPath::new("scene.toml");
    std::fs::write(
        &file.path,
        text.replace("[output]\n", "[output]\nscene_interval = 0.005\n"),
    )
    .unwrap();
    let (from_key, _) = record(file.str(), "0.01", &[]);
    let n = counts(&from_key.path)["/scene"];
    assert!((3..=4).contains(&n), "{n} scene updates");

    let bad = hoopsim([
        "run",
        &taut,
        "--until",
        "0.01",
        "--no-record",
        "--scene-interval",
        "-1",
    ]);
    assert_eq!(bad.code, Some(2), "{}", bad.describe());
    std::fs::write(
        &file.path,
        text.replace("[output]\n", "[output]\nscene_interval = -0.5\n"),
    )
    .unwrap();
    let bad = hoopsim(["check", file.str()]);
    assert_eq!(bad.code, Some(2), "{}", bad.describe());
    assert!(
        bad.stderr.contains("output.scene_interval"),
        "{}",
        bad.describe()
    );
}
