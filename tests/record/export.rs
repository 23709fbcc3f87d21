//! `hoopsim export --csv`: one CSV per scalar topic, header with units, numbers that
//! round-trip bit-exactly to the doubles recorded (protobuf) in the MCAP.

use crate::common::{TempPath, hoopsim, record, scalar_rows, scenario};

/// Runs, exports, and compares every number of every scalar topic bit for bit.
fn export_round_trips(scenario_file: &str, until: &str, expect_topics: &[&str]) {
    let (mcap, _) = record(&scenario(scenario_file), until, &[]);
    let dir = TempPath::new("csv");
    let r = hoopsim(["export", mcap.str(), "--csv", dir.str()]).ok();

    let bytes = std::fs::read(&mcap.path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut checked = 0;
    for channel in summary.channels.values() {
        let topic = channel.topic.as_str();
        let Some((fields, messages)) = scalar_rows(&mcap.path, topic) else {
            continue;
        };
        let name = format!("{}.csv", topic.trim_start_matches('/').replace('/', "."));
        assert!(r.stdout.contains(&name), "{name} not listed:\n{}", r.stdout);
        let text =
            std::fs::read_to_string(dir.path.join(&name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let mut lines = text.lines();
        // Header: field names in field order with the unit of each description (from the
        // channel metadata).
        let header = lines.next().expect("header row");
        let expected: Vec<String> = fields
            .iter()
            .map(|f| {
                let d = &channel.metadata[f];
                let unit = &d[d.rfind('[').unwrap()..];
                format!("{f} {unit}")
            })
            .collect();
        assert_eq!(header, expected.join(","), "{name}");
        assert!(header.starts_with("t [s],"), "{name}: {header}");
        let rows: Vec<&str> = lines.collect();
        assert_eq!(rows.len(), messages.len(), "{name}: rows vs messages");
        let canonical = |x: f64| {
            if x.is_nan() {
                f64::NAN.to_bits()
            } else {
                x.to_bits()
            }
        };
        for (row, values) in rows.iter().zip(&messages) {
            let csv: Vec<u64> = row
                .split(',')
                .map(|c| match c {
                    "" => f64::NAN.to_bits(),
                    _ => c.parse::<f64>().unwrap().to_bits(),
                })
                .collect();
            let recorded: Vec<u64> = values
                .iter()
                .map(|&x| {
                    if x.is_finite() {
                        canonical(x)
                    } else {
                        f64::NAN.to_bits()
                    }
                })
                .collect();
            assert_eq!(csv, recorded, "{name}: {row} vs {values:?}");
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

/// `export --grid`: rows at exactly t = k step, each value between the two records around
/// it (linear interpolation), the events at their own times; bad steps refused (exit 2).
#[test]
fn export_onto_a_requested_grid() {
    // taut_string records every 1e-4 s on its own step; a 3e-4 s grid skips records.
    let (mcap, _) = record(&scenario("taut_string.toml"), "0.01", &[]);
    let dir = TempPath::new("csv-grid");
    hoopsim(["export", mcap.str(), "--csv", dir.str(), "--grid", "3e-4"]).ok();
    let (fields, recorded) = scalar_rows(&mcap.path, "/energy").unwrap();
    let text = std::fs::read_to_string(dir.path.join("energy.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let t_end = recorded.last().unwrap()[0];
    assert_eq!(rows.len(), (t_end / 3e-4 + 1e-9).floor() as usize + 1);
    let k = fields.iter().position(|f| f == "kinetic").unwrap();
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], i as f64 * 3e-4, "row {i}");
        let j = recorded.partition_point(|r| r[0] <= row[0] + 1e-15).max(1) - 1;
        let a = &recorded[j];
        let b = recorded.get(j + 1).unwrap_or(a);
        let (lo, hi) = (a[k].min(b[k]), a[k].max(b[k]));
        assert!(
            row[k] >= lo - 1e-12 * hi.abs() && row[k] <= hi + 1e-12 * hi.abs(),
            "t {}: {} outside [{lo}, {hi}]",
            row[0],
            row[k]
        );
    }
    for bad in ["0", "-1", "nan", "inf", "1e-30"] {
        let r = hoopsim(["export", mcap.str(), "--csv", dir.str(), "--grid", bad]);
        assert_eq!(r.code, Some(2), "--grid {bad}: {}", r.describe());
        assert!(r.stderr.contains("--grid"), "{}", r.describe());
    }
}
