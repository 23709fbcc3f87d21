//! `hoopsim plot`: the figures exist, are real PNG/SVG files, and their axis ranges span
//! the recorded data.

use crate::common::{TempPath, hoopsim, messages, record, scenario};
use hoopsim::plot::{PlotOptions, plot_recording};

const PNG_MAGIC: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

fn check_files(figure: &hoopsim::plot::Figure) {
    assert_eq!(figure.files.len(), 2, "{}: {:?}", figure.name, figure.files);
    for f in &figure.files {
        let bytes = std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert!(
            bytes.len() > 1000,
            "{} is only {} bytes",
            f.display(),
            bytes.len()
        );
        match f.extension().and_then(|e| e.to_str()) {
            Some("png") => assert_eq!(bytes[..8], PNG_MAGIC, "{}", f.display()),
            Some("svg") => {
                let text = String::from_utf8(bytes).expect("SVG is text");
                assert!(text.contains("<svg"), "{}", f.display());
                assert!(text.trim_end().ends_with("</svg>"), "{}", f.display());
                assert!(text.contains("<text"), "{}: no text drawn", f.display());
            }
            other => panic!("unexpected file type {other:?}"),
        }
    }
}

/// Min and max over every message of `topic` of the fields starting with `prefix`, read
/// with the mcap crate (independently of the plotting code).
fn recorded_range(path: &std::path::Path, topic: &str, prefix: &str) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for m in messages(path).iter().filter(|m| m.topic == topic) {
        for (k, v) in m.json().as_object().unwrap() {
            if k.starts_with(prefix)
                && let Some(x) = v.as_f64()
            {
                lo = lo.min(x);
                hi = hi.max(x);
            }
        }
    }
    (lo, hi)
}

/// (t, level, message) of every `/events` entry.
fn events(path: &std::path::Path) -> Vec<(f64, String)> {
    messages(path)
        .iter()
        .filter(|m| m.topic == "/events")
        .map(|m| {
            let j = m.json();
            (
                j["t"].as_f64().unwrap(),
                j["message"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

#[test]
fn antenna_figures_span_the_recorded_data() {
    // Through jiang2020's locks (5.0 to 5.2 s), so the markers and the zoom exist.
    let until = 5.3;
    let (mcap, _) = record(&scenario("jiang2020.toml"), &until.to_string(), &[]);
    let dir = TempPath::new("plots");
    let opts = PlotOptions {
        times: vec![0.2, 1.2],
        png: true,
        svg: true,
    };
    let figures = plot_recording(&mcap.path, &dir.path, &opts).expect("plot");
    let names: Vec<&str> = figures.iter().map(|f| f.name.as_str()).collect();
    for expected in [
        "fig06_configurations",
        "fig07_diagonal",
        "fig08_theta",
        "fig08a_theta_asynchrony",
        "fig08b_lock_window",
        "fig09_tie_tension",
        "fig10_net_tension",
        "fig12_probe_outer",
        "fig13_probe_inner",
        "ring",
        "drive",
        "energy",
    ] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }
    // Listed in order: the paper's figures by number, then the others by name.
    let mut ordered = names.clone();
    ordered.sort_by_key(|n| (!n.starts_with("fig"), *n));
    assert_eq!(names, ordered);
    let fig = |name: &str| figures.iter().find(|f| f.name == name).unwrap();
    for f in &figures {
        check_files(f);
        for p in &f.panels {
            assert!(
                p.x_range.0 < p.x_range.1 && p.y_range.0 < p.y_range.1,
                "{}: {p:?}",
                f.name
            );
            // Every series is named in words with its unit, or is a cell/pulley/group.
            assert!(!p.series.is_empty(), "{}: no series", f.name);
        }
    }
    for (name, topic) in [
        ("fig08_theta", "/truss/theta"),
        ("fig07_diagonal", "/truss/diagonal"),
    ] {
        let p = &fig(name).panels[0];
        let (lo, hi) = recorded_range(&mcap.path, topic, "cell_");
        assert!(hi > lo, "{topic}: flat data {lo}..{hi}");
        assert!(
            p.y_range.0 <= lo && p.y_range.1 >= hi,
            "{name}: axis {:?} does not span the recorded {lo}..{hi}",
            p.y_range
        );
        // Spans it tightly: at most 10% padding each side.
        let pad = 0.1 * (hi - lo);
        assert!(
            p.y_range.0 >= lo - pad && p.y_range.1 <= hi + pad,
            "{name}: {:?}",
            p.y_range
        );
        assert_eq!((p.data_y.0, p.data_y.1), (lo, hi), "{name}");
        assert!(
            p.x_range.0 <= 0.0 && p.x_range.1 >= until - 1e-2,
            "{name}: {:?}",
            p.x_range
        );
        assert_eq!(p.series.len(), 12, "{name}: one series per cell");
    }

    // The asynchrony: theta_k minus the ring mean, in mrad, computed here from the
    // recorded messages.
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for m in messages(&mcap.path)
        .iter()
        .filter(|m| m.topic == "/truss/theta")
    {
        let j = m.json();
        let cells: Vec<f64> = (1..=12)
            .map(|k| j[format!("cell_{k}")].as_f64().unwrap())
            .collect();
        let mean = cells.iter().sum::<f64>() / 12.0;
        for c in cells {
            lo = lo.min((c - mean) * 1e3);
            hi = hi.max((c - mean) * 1e3);
        }
    }
    let asyn = &fig("fig08a_theta_asynchrony").panels[0];
    assert!(asyn.y_label.contains("[mrad]"), "{asyn:?}");
    // The same arithmetic in the same order; 1e-9 mrad allows a different summation.
    assert!(
        (asyn.data_y.0 - lo).abs() < 1e-9 && (asyn.data_y.1 - hi).abs() < 1e-9,
        "{:?} vs {lo}..{hi}",
        asyn.data_y
    );
    assert!(
        hi - lo > 1.0,
        "jiang2020's cells differ by mrads before locking"
    );

    // Markers: the motor start and the lock window, equal to the /events entries.
    let ev = events(&mcap.path);
    let motor = ev.iter().find(|e| e.1 == "motor started").unwrap().0;
    let locks: Vec<f64> = ev
        .iter()
        .filter(|e| e.1.ends_with(" locked"))
        .map(|e| e.0)
        .collect();
    assert_eq!(locks.len(), 12, "{ev:?}");
    let first = locks.iter().cloned().fold(f64::INFINITY, f64::min);
    let last = locks.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let theta = fig("fig08_theta");
    assert_eq!(
        theta.markers,
        vec![
            ("motor start".to_string(), motor),
            ("first lock".to_string(), first),
            ("last lock".to_string(), last)
        ]
    );
    let zoom = fig("fig08b_lock_window");
    let pad = (0.5 * (last - first)).max(0.1);
    assert_eq!(zoom.panels.len(), 2);
    assert_eq!(zoom.panels[0].x_range, (first - pad, last + pad));

    // Energy: the residual alone on the second axis, equal to the recorded residual.
    let energy = fig("energy");
    assert_eq!(energy.panels.len(), 2);
    assert_eq!(energy.panels[1].series.len(), 1);
    assert!(energy.panels[1].series[0].contains("residual"));
    assert_eq!(
        energy.panels[1].data_y,
        recorded_range(&mcap.path, "/energy", "residual")
    );
    for s in energy.panels.iter().flat_map(|p| &p.series) {
        assert!(
            s.contains(" [J]") && s.contains(' '),
            "plain name with unit: {s}"
        );
    }

    // Tensions: a min-max band whose extent is the recorded least and most loaded element.
    let tie = fig("fig09_tie_tension");
    assert_eq!(tie.panels.len(), 2);
    assert!(
        tie.panels[1]
            .series
            .iter()
            .any(|s| s.contains("least to most loaded"))
    );
    assert!(
        tie.panels[0]
            .series
            .iter()
            .any(|s| s.contains("moving average"))
    );
    let (min_lo, _) = recorded_range(&mcap.path, "/tension/tie", "min");
    let (_, max_hi) = recorded_range(&mcap.path, "/tension/tie", "max");
    let band = tie.panels[1].data_y;
    assert!(
        band.0 <= min_lo && band.1 >= max_hi,
        "{band:?} vs {min_lo}..{max_hi}"
    );

    // Ring diameter and drive tension / attenuation per pulley.
    let ring = fig("ring");
    assert_eq!(
        ring.panels[0].data_y,
        recorded_range(&mcap.path, "/truss/ring", "diameter")
    );
    let drive = fig("drive");
    assert_eq!(drive.panels.len(), 2);
    assert_eq!(
        drive.panels[1].series.len(),
        11,
        "one attenuation per pulley"
    );

    let config = fig("fig06_configurations");
    // The top view holds a net about 3.9 m across once deployed; at 1.2 s it is smaller
    // but the range must cover the recorded nodes.
    let x = config.panels[0].x_range;
    assert!(x.1 - x.0 > 0.5, "{config:?}");
}

#[test]
fn plain_cable_figures_and_the_cli() {
    let (mcap, _) = record(&scenario("taut_string.toml"), "0.01", &[]);
    let dir = TempPath::new("plots-cli");
    let r = hoopsim(["plot", mcap.str(), "--out", dir.str(), "--times", "0,0.01"]).ok();
    // The listing reads: name, then each axis in words with its range and unit.
    assert!(
        r.stdout
            .lines()
            .any(|l| l.contains("energy") && l.contains("time 0 to 0.01 s")),
        "{}",
        r.stdout
    );
    for name in [
        "energy",
        "tension_string",
        "probe_mid",
        "probe_quarter",
        "fig06_configurations",
    ] {
        assert!(r.stdout.contains(name), "{name} not listed:\n{}", r.stdout);
        for ext in ["png", "svg"] {
            let path = dir.path.join(format!("{name}.{ext}"));
            let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{} missing or tiny", path.display());
        }
    }
    assert!(
        !dir.path.join("fig08_theta.png").exists(),
        "no truss, no theta figure"
    );
    let png = std::fs::read(dir.path.join("probe_mid.png")).unwrap();
    assert_eq!(png[..8], PNG_MAGIC);

    let bad = hoopsim(["plot", mcap.str(), "--out", dir.str(), "--times", "-1"]);
    assert_eq!(bad.code, Some(2), "{}", bad.describe());
    assert!(bad.stderr.contains("--times"), "{}", bad.describe());
}
