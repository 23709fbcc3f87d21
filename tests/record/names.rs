//! Names that reach a recording: group and probe names with quotes, backslashes and
//! non-ASCII letters give valid topics, schemas, scene metadata, CSV files and layout
//! paths; a control character is refused at validation (exit 2, naming the key).

use crate::common::{TempPath, hoopsim, messages, record, scenario};
use foxglove::messages::SceneUpdate;
use prost::Message as _;

/// Every awkward kind of printable name: quotes, backslashes, spaces, non-ASCII.
const GROUP: &str = "st\"ring\\ ü";
const PROBES: [&str; 2] = ["q \"uote\" \\ back", "mitte ñ 角 ✓"];

/// taut_string with the group and the probes renamed (TOML basic-string escaping).
fn renamed(group: &str, probes: [&str; 2]) -> String {
    let text = std::fs::read_to_string(scenario("taut_string.toml")).unwrap();
    let toml = |s: &str| toml_string(s);
    text.replace("name = \"string\"", &format!("name = {}", toml(group)))
        .replace("group = \"string\"", &format!("group = {}", toml(group)))
        .replace("name = \"quarter\"", &format!("name = {}", toml(probes[0])))
        .replace("name = \"mid\"", &format!("name = {}", toml(probes[1])))
}

fn toml_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => out.push_str(&format!("\\u{:04X}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

#[test]
fn awkward_names_give_a_valid_recording_csv_and_layout() {
    let file = TempPath::new("names.toml");
    std::fs::write(&file.path, renamed(GROUP, PROBES)).unwrap();
    let (mcap, run) = record(file.str(), "0.01", &["--scene-interval", "0.005"]);
    assert_eq!(run.code, Some(0), "{}", run.describe());

    // Every message decodes (messages() panics otherwise) on topics named as given.
    let all = messages(&mcap.path);
    let topics: std::collections::BTreeSet<&str> = all.iter().map(|m| m.topic.as_str()).collect();
    let wanted = [
        format!("/tension/{GROUP}"),
        format!("/probe/{}", PROBES[0]),
        format!("/probe/{}", PROBES[1]),
    ];
    for t in &wanted {
        assert!(topics.contains(t.as_str()), "{t:?} missing from {topics:?}");
    }
    let probe = all.iter().find(|m| m.topic == wanted[1]).unwrap().json();
    assert!(probe["x"].is_f64() && probe["speed"].is_f64(), "{probe}");
    // The scene names the probes exactly (protobuf strings, no escaping to go wrong).
    let scene = all.iter().find(|m| m.topic == "/scene").unwrap();
    let scene = SceneUpdate::decode(scene.data.as_slice()).unwrap();
    let probes = scene.entities.iter().find(|e| e.id == "probes").unwrap();
    let names: Vec<&str> = probes.metadata.iter().map(|kv| kv.value.as_str()).collect();
    assert_eq!(names, PROBES);

    // CSV: one file per topic, named after it.
    let dir = TempPath::new("names-csv");
    let r = hoopsim(["export", mcap.str(), "--csv", dir.str()]).ok();
    let csv = dir.path.join(format!("probe.{}.csv", PROBES[0]));
    assert!(csv.exists(), "{}\n{}", csv.display(), r.stdout);

    // Layout: the quoted message paths name the topics exactly.
    let layout = TempPath::new("names.layout.json");
    hoopsim(["layout", mcap.str(), "--out", layout.str()]).ok();
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&layout.path).unwrap()).unwrap();
    let paths: Vec<String> = layout["configById"]
        .as_object()
        .unwrap()
        .values()
        .flat_map(|p| p["paths"].as_array().cloned().unwrap_or_default())
        .map(|p| p["value"].as_str().unwrap().to_string())
        .collect();
    for topic in &wanted {
        let quoted = hoopsim::record::layout::message_path(topic, "");
        assert!(quoted.starts_with('"'), "{quoted}");
        assert!(
            paths.iter().any(|p| p.starts_with(&format!("{quoted}."))),
            "{quoted} not in {paths:?}"
        );
    }
}

#[test]
fn a_control_character_in_a_name_is_refused_with_the_key() {
    for (group, probes, key) in [
        ("string", ["bell\u{7}", "mid"], "probe[0].name"),
        ("string", ["quarter", "tab\there"], "probe[1].name"),
        ("new\nline", ["quarter", "mid"], "group[0].name"),
    ] {
        let file = TempPath::new("control.toml");
        std::fs::write(&file.path, renamed(group, probes)).unwrap();
        let r = hoopsim(["check", file.str()]);
        assert_eq!(r.code, Some(2), "{}", r.describe());
        assert!(r.stderr.contains(key), "{key}: {}", r.describe());
        assert!(r.stderr.contains("control character"), "{}", r.describe());
    }
}
