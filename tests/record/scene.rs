//! The recording of an antenna run read back with the mcap crate: every topic present with
//! its schema, timestamps monotone and equal to the recorded simulated time, expected
//! counts, and the foxglove.SceneUpdate scene, foxglove.PointCloud positions and
//! foxglove.Log events (protobuf, the `foxglove` crate's schemas).

use crate::common::{TempPath, hoopsim, messages, record, scenario, schemas};
use foxglove::Encode;
use foxglove::messages::{Log, PointCloud, SceneUpdate};
use prost::Message as _;
use std::collections::BTreeMap;

fn stamp_ns(ts: Option<foxglove::messages::Timestamp>) -> u64 {
    let ts = ts.expect("timestamp");
    u64::from(ts.sec()) * 1_000_000_000 + u64::from(ts.nsec())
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
        let expected = match *topic {
            "/scene" => "foxglove.SceneUpdate".to_string(),
            "/log" => "foxglove.Log".to_string(),
            "/net/positions" => "foxglove.PointCloud".to_string(),
            "/events" => "events".to_string(),
            t => format!("hoopsim.{}", t.trim_start_matches('/').replace('/', "_")),
        };
        let expected_encoding = if *topic == "/events" {
            "jsonschema"
        } else {
            "protobuf"
        };
        assert_eq!(encoding, expected_encoding, "{topic}");
        assert_eq!(name, &expected, "{topic}");
        assert!(by_topic.contains_key(topic), "no messages on {topic}");
    }
    // The Foxglove topics carry the foxglove crate's own schemas, byte for byte.
    let bytes = std::fs::read(&mcap.path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let schema_data = |topic: &str| {
        let c = summary
            .channels
            .values()
            .find(|c| c.topic == topic)
            .unwrap();
        c.schema.as_ref().unwrap().data.to_vec()
    };
    assert_eq!(
        schema_data("/scene"),
        SceneUpdate::get_schema().unwrap().data.to_vec()
    );
    assert_eq!(
        schema_data("/log"),
        Log::get_schema().unwrap().data.to_vec()
    );
    assert_eq!(
        schema_data("/net/positions"),
        PointCloud::get_schema().unwrap().data.to_vec()
    );

    // Times: log = publish = the message's own simulated time, non-decreasing per topic.
    for (topic, msgs) in &by_topic {
        let mut last = 0;
        for m in msgs {
            assert_eq!(m.log_time, m.publish_time, "{topic}");
            assert!(m.log_time >= last, "{topic}: time goes back");
            last = m.log_time;
            let own = match *topic {
                "/log" => stamp_ns(Log::decode(m.data.as_slice()).unwrap().timestamp),
                "/net/positions" => {
                    stamp_ns(PointCloud::decode(m.data.as_slice()).unwrap().timestamp)
                }
                "/scene" => {
                    let scene = SceneUpdate::decode(m.data.as_slice()).unwrap();
                    let stamps: Vec<u64> = scene
                        .entities
                        .iter()
                        .map(|e| stamp_ns(e.timestamp))
                        .collect();
                    assert!(stamps.windows(2).all(|w| w[0] == w[1]), "{stamps:?}");
                    stamps[0]
                }
                _ => (m.json()["t"].as_f64().unwrap() * 1e9).round() as u64,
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
    // The net: a point cloud of every node with its tension bin, some taut at the end.
    let cloud =
        PointCloud::decode(by_topic["/net/positions"].last().unwrap().data.as_slice()).unwrap();
    let nodes = hoopsim::record::scene::cloud_positions(&cloud)
        .unwrap()
        .len();
    assert_eq!(nodes, 506);
    let bins: Vec<u8> = cloud.data.chunks_exact(13).map(|p| p[12]).collect();
    assert!(
        bins.iter().all(|&b| b <= 4) && bins.contains(&4),
        "{bins:?}"
    );
    // The scene: 49 rods and two probe spheres.
    for m in &by_topic["/scene"] {
        let scene = SceneUpdate::decode(m.data.as_slice()).unwrap();
        let ents = &scene.entities;
        let ids: Vec<&str> = ents.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["truss", "probes"]);
        let rods: Vec<usize> = ents[0].lines.iter().map(|l| l.points.len() / 2).collect();
        assert_eq!(
            rods,
            [cells + 1, 2 * cells, cells],
            "verticals, horizontals, diagonals"
        );
        assert!(ents[0].lines.iter().all(|l| l.r#type == 2), "LINE_LIST");
        assert_eq!(ents[1].spheres.len(), 2);
    }
    // The log says the run completed, at INFO level, then how the deployment ended: 0.5 s
    // of a ~5 s deployment leaves every cell unlocked and still moving, "incomplete", a
    // WARNING.
    let logs: Vec<Log> = by_topic["/log"]
        .iter()
        .map(|m| Log::decode(m.data.as_slice()).unwrap())
        .collect();
    let n = logs.len();
    assert!(n >= 2, "{n} log messages");
    assert_eq!(
        logs[n - 2].level,
        foxglove::messages::log::Level::Info as i32
    );
    assert_eq!(logs[n - 2].message, "run completed");
    assert_eq!(
        logs[n - 1].level,
        foxglove::messages::log::Level::Warning as i32
    );
    assert!(
        logs[n - 1].message.starts_with("deployment incomplete"),
        "{}",
        logs[n - 1].message
    );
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
    // A plain cable scene: the probes, no truss.
    let scene = messages(&fine.path)
        .into_iter()
        .find(|m| m.topic == "/scene")
        .unwrap();
    let ids: Vec<String> = SceneUpdate::decode(scene.data.as_slice())
        .unwrap()
        .entities
        .iter()
        .map(|e| e.id.clone())
        .collect();
    assert_eq!(ids, ["probes"]);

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
