//! `hoopsim export --csv`: one CSV per scalar topic, header with units, numbers that
//! round-trip bit-exactly to the JSON recorded in the MCAP.

use crate::common::{
    TempPath, exact_numbers, hoopsim, is_scalar_schema, messages, record, scenario, schemas,
};
use std::collections::BTreeMap;

/// Runs, exports, and compares every number of every scalar topic bit for bit.
fn export_round_trips(scenario_file: &str, until: &str, expect_topics: &[&str]) {
    let (mcap, _) = record(&scenario(scenario_file), until, &[]);
    let dir = TempPath::new("csv");
    let r = hoopsim(["export", mcap.str(), "--csv", dir.str()]).ok();

    let schemas = schemas(&mcap.path);
    let mut by_topic: BTreeMap<&str, Vec<&str>> = BTreeMap::new();
    let all = messages(&mcap.path);
    for m in &all {
        by_topic.entry(&m.topic).or_default().push(m.text());
    }
    let mut checked = 0;
    for (topic, (_, _, schema)) in &schemas {
        if !is_scalar_schema(schema) {
            continue;
        }
        let name = format!("{}.csv", topic.trim_start_matches('/').replace('/', "."));
        assert!(r.stdout.contains(&name), "{name} not listed:\n{}", r.stdout);
        let text =
            std::fs::read_to_string(dir.path.join(&name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut lines = text.lines();
        // Header: field names in schema order with the unit of each description.
        let header = lines.next().expect("header row");
        let expected: Vec<String> = schema["required"]
            .as_array()
            .unwrap()
            .iter()
            .map(|f| {
                let f = f.as_str().unwrap();
                let d = schema["properties"][f]["description"].as_str().unwrap();
                let unit = &d[d.rfind('[').unwrap()..];
                format!("{f} {unit}")
            })
            .collect();
        assert_eq!(header, expected.join(","), "{name}");
        assert!(header.starts_with("t [s],"), "{name}: {header}");
        let rows: Vec<&str> = lines.collect();
        let payloads = &by_topic[topic.as_str()];
        assert_eq!(rows.len(), payloads.len(), "{name}: rows vs messages");
        for (row, payload) in rows.iter().zip(payloads) {
            let csv: Vec<u64> = row
                .split(',')
                .map(|c| match c {
                    "" => f64::NAN.to_bits(),
                    _ => c.parse::<f64>().unwrap().to_bits(),
                })
                .collect();
            let json: Vec<u64> = exact_numbers(payload)
                .iter()
                .map(|x| {
                    if x.is_nan() {
                        f64::NAN.to_bits()
                    } else {
                        x.to_bits()
                    }
                })
                .collect();
            assert_eq!(csv, json, "{name}: {row} vs {payload}");
            checked += csv.len();
        }
    }
    for topic in expect_topics {
        let name = format!("{}.csv", topic.trim_start_matches('/').replace('/', "."));
        assert!(dir.path.join(&name).exists(), "{name} missing");
    }
    assert!(checked > 1000, "only {checked} numbers compared");
    // Non-flat topics are not exported.
    assert!(!dir.path.join("net.positions.csv").exists());
}

#[test]
fn taut_string_export_round_trips_exactly() {
    export_round_trips(
        "taut_string.toml",
        "0.01",
        &[
            "/energy",
            "/tension/string",
            "/probe/mid",
            "/probe/quarter",
            "/events",
        ],
    );
}

#[test]
fn jiang2020_export_round_trips_exactly() {
    export_round_trips(
        "jiang2020.toml",
        "0.2",
        &[
            "/energy",
            "/truss/theta",
            "/truss/theta_dot",
            "/truss/diagonal",
            "/truss/ring",
            "/drive/cable_tension",
            "/tension/tie",
            "/tension/front",
            "/tension/rear",
            "/probe/outer",
            "/probe/inner",
        ],
    );
}

#[test]
fn export_of_a_missing_file_fails_cleanly() {
    let dir = TempPath::new("csv-missing");
    let r = hoopsim(["export", "/nonexistent/run.mcap", "--csv", dir.str()]);
    assert_eq!(r.code, Some(1), "{}", r.describe());
    assert!(
        r.stderr.contains("/nonexistent/run.mcap"),
        "{}",
        r.describe()
    );
    assert!(!r.stderr.contains("panicked"), "{}", r.describe());
}
