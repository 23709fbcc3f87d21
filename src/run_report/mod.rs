//! `hoopsim report RUN.mcap --out report.html`: one self-contained HTML file of a run,
//! readable offline (no script, style sheet, font or image is fetched: the figures are
//! inline SVG, the style is inline, text uses the browser's sans-serif).
//!
//! Sections: warnings; the run summary (the "summary" metadata record); the outcome
//! metrics (every field of [`crate::outcome::Outcomes`] as stored in the recording,
//! tabulated generically, so fields added later appear without this code changing); the
//! energy check (|residual| / scale against 1 %, the project's bound for the antenna,
//! README "The paper's claims"); the stowability check (whatever the outcomes hold under a
//! key containing "stow"); every figure of `hoopsim plot` inline; the scenario text as run
//! (the MCAP attachment, `--set` applied) and the run's metadata.
//!
//! A killed run's file reads up to its last flush: it has no summary, and the report
//! says so among the warnings.

mod html;

use std::fmt::Write as _;
use std::path::Path;

use serde_json::Value;

use crate::error::HoopError;
use crate::record::read::{ReadError, Recording};
use html::{escape, nested_warnings, object_tables, value_cell};

/// The bound of the energy check: |residual| / energy scale [-].
pub const ENERGY_BOUND: f64 = 0.01;

/// What [`write_report`] wrote.
#[derive(Clone, Debug)]
pub struct ReportInfo {
    /// Bytes of the HTML file.
    pub bytes: usize,
    /// Figures inlined.
    pub figures: usize,
    /// Warnings listed.
    pub warnings: Vec<String>,
}

/// Writes the report of the recording `mcap` to `out`.
pub fn write_report(mcap: &Path, out: &Path) -> Result<ReportInfo, HoopError> {
    let rec = Recording::open(mcap).map_err(ReadError::into_hoop)?;
    let name = mcap.file_name().map_or_else(
        || mcap.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let (text, info) = report_html(&rec, &name)?;
    crate::safe_write::write_atomic(out, text.as_bytes()).map_err(|source| HoopError::Io {
        context: format!("cannot write {}", out.display()),
        source,
    })?;
    Ok(info)
}

/// The outcome metrics stored in the recording's summary, if it has one.
fn outcomes(rec: &Recording) -> Option<Value> {
    let s = rec.metadata.get(crate::record::SUMMARY_METADATA_NAME)?;
    serde_json::from_str(s.get("outcomes")?).ok()
}

/// Every warning the report lists, in order of importance.
fn warnings(rec: &Recording, outcomes: Option<&Value>) -> Vec<String> {
    let mut w = Vec::new();
    if !rec.finished {
        w.push(
            "the recording was not finished (a killed run): it reads up to its last flush"
                .to_string(),
        );
    }
    if !rec.clean {
        w.push("the recording is cut off mid-chunk: its last messages are lost".into());
    }
    let Some(o) = outcomes else {
        w.push("no run summary in the recording: outcome metrics unknown".into());
        return w;
    };
    let get = |k: &str| o.get(k).and_then(Value::as_str).unwrap_or("");
    if get("run") != "completed" {
        w.push(format!("the run ended {}", get("run")));
    }
    if let Some(d) = o.get("divergence").and_then(Value::as_str) {
        w.push(format!("divergence: {d}"));
    }
    let completion = get("completion");
    if !matches!(completion, "all_locked" | "finished") {
        w.push(format!("deployment {completion}"));
    }
    if let Some(cells) = o.get("unlocked_cells").and_then(Value::as_array)
        && !cells.is_empty()
    {
        let list: Vec<String> = cells.iter().map(|c| c["cell"].to_string()).collect();
        w.push(format!("cells not locked: {}", list.join(", ")));
    }
    if let Some(r) = o.get("energy_residual_relative").and_then(Value::as_f64)
        && (r.is_nan() || r.abs() > ENERGY_BOUND)
    {
        w.push(format!(
            "energy balance residual {:.3} % of the energy scale (bound {} %)",
            100.0 * r,
            100.0 * ENERGY_BOUND
        ));
    }
    for g in o
        .get("groups")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
    {
        if let Some(m) = g.get("breaking_margin").and_then(Value::as_f64)
            && m < 1.0
        {
            w.push(format!(
                "group {}: breaking margin {m:.3} < 1 (peak tension above the breaking load)",
                g["name"].as_str().unwrap_or("?")
            ));
        }
    }
    nested_warnings(o, &mut w);
    if let Some(ev) = rec.topics.get("/events") {
        for (_, payload) in &ev.messages {
            let Some(v) = ev.decode(payload) else {
                continue;
            };
            let level = v.get("level").and_then(Value::as_str).unwrap_or("");
            if level != "info" {
                w.push(format!(
                    "{level} at t = {} s: {}",
                    v["t"],
                    v["message"].as_str().unwrap_or("")
                ));
            }
        }
    }
    w
}

fn section(s: &mut String, id: &str, title: &str, body: &str) {
    let _ = write!(
        s,
        "<section id=\"{id}\"><h2>{}</h2>\n{body}</section>\n",
        escape(title)
    );
}

/// The energy check: residual, scale, ratio and verdict.
fn energy_check(o: Option<&Value>) -> String {
    let Some(o) = o else {
        return "<p>No run summary: the energy balance is unknown.</p>\n".into();
    };
    let mut s = String::from("<table class=\"kv\" id=\"energy-table\">\n");
    for k in [
        "energy_residual_j",
        "energy_scale_j",
        "energy_residual_relative",
    ] {
        if let Some(v) = o.get(k) {
            let _ = writeln!(
                s,
                "<tr><th>{k}</th>{}<td class=\"unit\">{}</td></tr>",
                value_cell(&format!("energy.{k}"), v),
                html::unit_of_key(k)
            );
        }
    }
    s.push_str("</table>\n");
    let r = o.get("energy_residual_relative").and_then(Value::as_f64);
    let verdict = match r {
        Some(r) if r.abs() <= ENERGY_BOUND => format!(
            "<p class=\"ok\" id=\"energy-verdict\">within the bound: |residual| / scale = {:.3} % &le; {} %</p>",
            100.0 * r.abs(),
            100.0 * ENERGY_BOUND
        ),
        Some(r) => format!(
            "<p class=\"bad\" id=\"energy-verdict\">outside the bound: |residual| / scale = {:.3} % &gt; {} %</p>",
            100.0 * r.abs(),
            100.0 * ENERGY_BOUND
        ),
        None => "<p class=\"bad\" id=\"energy-verdict\">no relative residual recorded</p>".into(),
    };
    s + &verdict
        + "\n<p>The residual is E - E0 - W + D: stored energy now minus at t = 0, minus the work of the springs, the motor and the loads, plus what damping dissipated (README \"Recording\", the /energy topic).</p>\n"
}

/// The stowability check: every outcome field whose key contains "stow".
fn stowability(o: Option<&Value>) -> String {
    let mut s = String::new();
    if let Some(Value::Object(map)) = o {
        for (k, v) in map.iter().filter(|(k, _)| k.contains("stow")) {
            match v {
                Value::Null => {
                    let _ = writeln!(
                        s,
                        "<p><code>{}</code>: not computed for this run.</p>",
                        escape(k)
                    );
                }
                _ => s.push_str(&object_tables(&format!("stow-{k}"), k, v)),
            }
        }
    }
    if s.is_empty() {
        s.push_str("<p>This run's outcome metrics hold no stowability figures.</p>\n");
    }
    s
}

const STYLE: &str = "body{font-family:sans-serif;margin:1.5em auto;max-width:1500px;color:#111}\
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;margin-top:1.6em}\
table{border-collapse:collapse;margin:0.6em 0}td,th{border:1px solid #ddd;padding:2px 8px;text-align:left;vertical-align:top}\
td.value{font-family:monospace}caption{text-align:left;font-weight:bold}\
.ok{color:#161}.bad{color:#a11;font-weight:bold}ul.warnings li{color:#a11}\
figure{margin:1em 0}figure svg{max-width:100%;height:auto;border:1px solid #eee}\
pre{background:#f6f6f6;padding:0.8em;overflow:auto;max-height:40em}";

/// The report as HTML text, with what it holds.
pub fn report_html(rec: &Recording, name: &str) -> Result<(String, ReportInfo), HoopError> {
    let o = outcomes(rec);
    let meta = rec.metadata.get(crate::record::METADATA_NAME);
    let summary = rec.metadata.get(crate::record::SUMMARY_METADATA_NAME);
    let warn = warnings(rec, o.as_ref());
    let figures = crate::plot::figures_svg(rec)?;
    let mut s = String::new();
    let _ = write!(
        s,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
<title>hoopsim report: {}</title><style>{STYLE}</style></head><body>\n<h1>hoopsim run report: {}</h1>\n",
        escape(name),
        escape(name)
    );
    let m = |k: &str| meta.and_then(|m| m.get(k)).cloned().unwrap_or_default();
    let _ = writeln!(
        s,
        "<p>scenario <code>{}</code>; {}; backend {}; completion <b id=\"completion\">{}</b></p>",
        escape(&m("scenario_path")),
        escape(&m("version")),
        escape(
            &summary
                .and_then(|x| x.get("backend"))
                .cloned()
                .unwrap_or_default()
        ),
        escape(
            summary
                .and_then(|x| x.get("completion"))
                .map_or("unknown", |c| c.as_str())
        ),
    );
    let mut body = String::new();
    if warn.is_empty() {
        body.push_str("<p class=\"ok\">None.</p>\n");
    } else {
        body.push_str("<ul class=\"warnings\">\n");
        for w in &warn {
            let _ = writeln!(body, "<li>{}</li>", escape(w));
        }
        body.push_str("</ul>\n");
    }
    section(&mut s, "warnings", "Warnings", &body);
    let mut body = String::new();
    if let Some(sum) = summary {
        body.push_str(
            "<table class=\"kv\" id=\"summary-table\"><tr><th>key</th><th>value</th></tr>\n",
        );
        for (k, v) in sum
            .iter()
            .filter(|(k, _)| !matches!(k.as_str(), "outcomes" | "probes"))
        {
            let _ = writeln!(
                body,
                "<tr><th>{}</th>{}</tr>",
                escape(k),
                html::json_text_cell(&format!("summary.{k}"), v)
            );
        }
        body.push_str("</table>\n");
    } else {
        body.push_str("<p>No summary record (the run did not finish).</p>\n");
    }
    section(&mut s, "summary", "Run summary", &body);
    let body = match &o {
        Some(v) => object_tables("outcomes-table", "", v),
        None => "<p>No outcome metrics.</p>\n".into(),
    };
    section(&mut s, "outcomes", "Outcome metrics", &body);
    section(&mut s, "energy", "Energy check", &energy_check(o.as_ref()));
    section(
        &mut s,
        "stowability",
        "Stowability check",
        &stowability(o.as_ref()),
    );
    let mut body = String::new();
    for (fname, title, svg) in &figures {
        let svg = svg
            .strip_prefix("<?xml version=\"1.0\" encoding=\"UTF-8\"?>")
            .unwrap_or(svg);
        let _ = writeln!(
            body,
            "<figure id=\"fig-{}\">{}<figcaption>{} (<code>{}</code>)</figcaption></figure>",
            escape(fname),
            svg.trim(),
            escape(title),
            escape(fname)
        );
    }
    if figures.is_empty() {
        body.push_str("<p>No recorded series to draw.</p>\n");
    }
    section(&mut s, "figures", "Figures", &body);
    let mut body = String::new();
    if let Some(ov) = meta.and_then(|m| m.get("overrides")) {
        let _ = writeln!(body, "<p>--set overrides: <code>{}</code></p>", escape(ov));
    }
    let _ = writeln!(
        body,
        "<pre id=\"scenario-text\">{}</pre>",
        escape(&m("scenario_text"))
    );
    section(&mut s, "scenario", "Scenario (as run)", &body);
    let mut body = String::from("<table class=\"kv\" id=\"run-table\">\n");
    for (k, v) in meta
        .into_iter()
        .flatten()
        .filter(|(k, _)| k.as_str() != "scenario_text")
    {
        let _ = writeln!(
            body,
            "<tr><th>{}</th><td>{}</td></tr>",
            escape(k),
            escape(v)
        );
    }
    body.push_str("</table>\n");
    section(&mut s, "run", "Run metadata", &body);
    s.push_str("</body></html>\n");
    let info = ReportInfo {
        bytes: s.len(),
        figures: figures.len(),
        warnings: warn,
    };
    Ok((s, info))
}
