//! `hoopsim report`: a self-contained HTML file, loaded in a real headless Chromium: no
//! console message, the figures render (a screenshot with the figures' colours), and the
//! numbers in the page (after the browser parsed it) equal the run's summary record.
//!
//! Chromium: `$HOOPSIM_CHROMIUM`, else `chromium`, `chromium-browser` or `google-chrome`
//! on PATH (Debian: `apt-get install chromium`; .ci/run installs it). Without one the
//! test prints SKIPPED and passes, unless REQUIRE_CHROMIUM=1 (then it fails).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{TempPath, hoopsim, metadata_record, record, scenario};

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("HOOPSIM_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |d| d.join(name)))
        .find(|p| p.is_file())
}

/// Loads `page` in headless Chromium: (the DOM after parsing, stderr, screenshot PNG).
fn load(chrome: &Path, page: &Path, shot: &Path, height: u32) -> (String, String, Vec<u8>) {
    let out = Command::new(chrome)
        .args([
            "--headless",
            "--disable-gpu",
            "--no-sandbox",
            "--no-first-run",
            "--hide-scrollbars",
            "--enable-logging=stderr",
            "--v=0",
            &format!("--window-size=1400,{height}"),
            &format!("--screenshot={}", shot.display()),
            "--dump-dom",
        ])
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("start chromium");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "chromium failed: {stderr}");
    let png = std::fs::read(shot).unwrap_or_else(|e| panic!("no screenshot: {e}\n{stderr}"));
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr,
        png,
    )
}

/// Console messages in Chromium's log (`INFO:CONSOLE:...] "message", source: ...`).
fn console_lines(stderr: &str) -> Vec<&str> {
    stderr.lines().filter(|l| l.contains(":CONSOLE")).collect()
}

/// Pixels of a screenshot that are clearly coloured (max - min channel > 60): the figures'
/// curves; the text is black and grey, the background white.
fn coloured_pixels(png: &[u8]) -> usize {
    let decoder = png::Decoder::new(std::io::Cursor::new(png));
    let mut reader = decoder.read_info().expect("a PNG screenshot");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("PNG frame");
    let channels = info.color_type.samples();
    assert!(channels >= 3, "{:?}", info.color_type);
    buf[..info.buffer_size()]
        .chunks_exact(channels)
        .filter(|p| {
            let (lo, hi) = (p[..3].iter().min().unwrap(), p[..3].iter().max().unwrap());
            hi - lo > 60
        })
        .count()
}

fn unescape(s: &str) -> String {
    s.replace("&quot;", "\"")
        .replace("&#39;", "'")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&")
}

/// Every `data-key="K" data-value="V"` pair of the DOM.
fn cells(dom: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for part in dom.split("data-key=\"").skip(1) {
        let (key, rest) = part.split_once('"').unwrap();
        let value = rest
            .trim_start()
            .strip_prefix("data-value=\"")
            .and_then(|r| r.split_once('"'))
            .map(|(v, _)| v)
            .unwrap_or_else(|| panic!("{key}: no data-value"));
        out.insert(unescape(key), unescape(value));
    }
    out
}

/// The leaves of the outcome JSON as the page keys them: objects dotted, lists of objects
/// indexed (`groups[0].name`), other lists whole.
fn leaves(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, serde_json::Value)>) {
    use serde_json::Value;
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Object(m) => m.iter().for_each(|(k, x)| leaves(&join(k), x, out)),
        Value::Array(a) if !a.is_empty() && a.iter().all(Value::is_object) => {
            for (i, x) in a.iter().enumerate() {
                leaves(&format!("{prefix}[{i}]"), x, out);
            }
        }
        other => out.push((prefix.to_string(), other.clone())),
    }
}

#[test]
fn report_loads_in_chromium_renders_and_equals_the_summary() {
    // Through the locks of jiang2020 (5.0 to 5.2 s), so lock times are in the summary.
    let (mcap, _) = record(&scenario("jiang2020.toml"), "5.3", &[]);
    let dir = TempPath::new("report");
    std::fs::create_dir_all(&dir.path).unwrap();
    let page = dir.path.join("report.html");
    let page_s = page.to_str().unwrap();
    let r = hoopsim(["report", mcap.str(), "--out", page_s]).ok();
    assert!(r.stdout.contains("report.html"), "{}", r.stdout);
    let html = std::fs::read_to_string(&page).unwrap();

    // Self-contained: nothing is fetched (the SVG namespace URI is a name, not a fetch).
    for needle in ["<script src", "<link", "src=", "href=", "url(", "@import"] {
        assert!(!html.contains(needle), "the report references {needle}");
    }
    let figures = html.matches("<figure id=\"fig-").count();
    assert!(figures >= 13, "{figures} figures");
    assert_eq!(html.matches("<svg").count(), figures);

    let Some(chrome) = chromium() else {
        assert!(
            std::env::var_os("REQUIRE_CHROMIUM").is_none(),
            "REQUIRE_CHROMIUM is set but no chromium was found"
        );
        eprintln!("SKIPPED: no chromium (apt-get install chromium, or HOOPSIM_CHROMIUM=path)");
        return;
    };

    // The console check can fail: a page with a console error and an exception shows both.
    let bad = dir.path.join("bad.html");
    std::fs::write(
        &bad,
        "<!DOCTYPE html><html><body><script>console.error('planted'); nope();</script></body></html>",
    )
    .unwrap();
    let (_, stderr, _) = load(&chrome, &bad, &dir.path.join("bad.png"), 400);
    let planted = console_lines(&stderr);
    assert!(
        planted.iter().any(|l| l.contains("planted")) && planted.iter().any(|l| l.contains("nope")),
        "the console detection missed the planted errors:\n{stderr}"
    );

    let (dom, stderr, png) = load(&chrome, &page, &dir.path.join("report.png"), 5000);
    assert!(
        console_lines(&stderr).is_empty(),
        "console messages: {:?}",
        console_lines(&stderr)
    );
    assert!(
        dom.contains("<section id=\"figures\">"),
        "DOM: {}",
        &dom[..dom.len().min(500)]
    );
    assert_eq!(
        dom.matches("<svg").count(),
        figures,
        "figures in the parsed DOM"
    );
    // The first screen holds the tables and the first figures: their colours must show.
    // One figure's curves alone cover well over 2000 px at this size.
    let coloured = coloured_pixels(&png);
    assert!(
        coloured > 20_000,
        "only {coloured} coloured pixels: the figures did not render"
    );

    // Every number of the page equals the run's summary record, read here with the mcap
    // crate (not the library's reader).
    let summary = metadata_record(&mcap.path, "summary");
    let page_cells = cells(&dom);
    for (k, v) in summary
        .iter()
        .filter(|(k, _)| !matches!(k.as_str(), "outcomes" | "probes"))
    {
        assert_eq!(
            page_cells.get(&format!("summary.{k}")),
            Some(v),
            "summary key {k}"
        );
    }
    let outcomes: serde_json::Value = serde_json::from_str(&summary["outcomes"]).unwrap();
    let mut expected = Vec::new();
    leaves("", &outcomes, &mut expected);
    assert!(expected.len() > 20, "{expected:?}");
    for (k, v) in &expected {
        let shown = page_cells
            .get(k)
            .unwrap_or_else(|| panic!("outcome {k} missing from the page"));
        let shown: serde_json::Value = match v {
            serde_json::Value::String(_) => serde_json::Value::String(shown.clone()),
            _ => serde_json::from_str(shown).unwrap_or_else(|e| panic!("{k}: {shown}: {e}")),
        };
        assert_eq!(&shown, v, "outcome {k}");
    }
    let lock_times = &outcomes["lock_times_s"];
    assert_eq!(lock_times.as_array().map(Vec::len), Some(12));
    assert!(
        lock_times[0].is_f64(),
        "cell 1 locked by 5.3 s: {lock_times}"
    );
    assert_eq!(
        page_cells["energy.energy_residual_relative"],
        outcomes["energy_residual_relative"].to_string()
    );
}
