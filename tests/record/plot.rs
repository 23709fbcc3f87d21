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

#[test]
fn antenna_figures_span_the_recorded_data() {
    let (mcap, _) = record(&scenario("jiang2020.toml"), "1.5", &[]);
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
        "fig09_tie_tension",
        "fig10_net_tension",
        "fig12_probe_outer",
        "fig13_probe_inner",
        "energy",
    ] {
        assert!(
            names.contains(&expected),
            "{expected} missing from {names:?}"
        );
    }
    for f in &figures {
        check_files(f);
        assert!(
            f.x_range.0 < f.x_range.1 && f.y_range.0 < f.y_range.1,
            "{f:?}"
        );
    }
    for (name, topic) in [
        ("fig08_theta", "/truss/theta"),
        ("fig07_diagonal", "/truss/diagonal"),
    ] {
        let fig = figures.iter().find(|f| f.name == name).unwrap();
        let (lo, hi) = recorded_range(&mcap.path, topic, "cell_");
        assert!(hi > lo, "{topic}: flat data {lo}..{hi}");
        assert!(
            fig.y_range.0 <= lo && fig.y_range.1 >= hi,
            "{name}: axis {:?} does not span the recorded {lo}..{hi}",
            fig.y_range
        );
        // Spans it tightly: at most 10% padding each side.
        let pad = 0.1 * (hi - lo);
        assert!(
            fig.y_range.0 >= lo - pad && fig.y_range.1 <= hi + pad,
            "{name}: {:?}",
            fig.y_range
        );
        assert_eq!((fig.data_y.0, fig.data_y.1), (lo, hi), "{name}");
        assert!(
            fig.x_range.0 <= 0.0 && fig.x_range.1 >= 1.5 - 1e-2,
            "{name}: {:?}",
            fig.x_range
        );
    }
    let config = figures
        .iter()
        .find(|f| f.name == "fig06_configurations")
        .unwrap();
    // The top view holds a net about 3.9 m across once deployed; at 1.2 s it is smaller
    // but the range must cover the recorded nodes.
    assert!(config.x_range.1 - config.x_range.0 > 0.5, "{config:?}");
}

#[test]
fn plain_cable_figures_and_the_cli() {
    let (mcap, _) = record(&scenario("taut_string.toml"), "0.01", &[]);
    let dir = TempPath::new("plots-cli");
    let r = hoopsim(["plot", mcap.str(), "--out", dir.str(), "--times", "0,0.01"]).ok();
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
