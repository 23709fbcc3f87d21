//! Helpers shared by the CLI tests: temp files, running the binary, reading its output.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A path in the system temp dir, unique per process and call, removed on drop.
pub struct TempFile {
    pub path: PathBuf,
}

impl TempFile {
    /// A fresh path (nothing written) named after `tag`, ending in `.ext`.
    pub fn new(tag: &str, ext: &str) -> TempFile {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let name = format!("hoopsim-cli-{}-{n}-{tag}.{ext}", std::process::id());
        let path = std::env::temp_dir().join(name);
        let _ = std::fs::remove_file(&path);
        TempFile { path }
    }

    /// A `.toml` file holding `text`.
    pub fn with_text(tag: &str, text: &str) -> TempFile {
        let f = TempFile::new(tag, "toml");
        std::fs::write(&f.path, text).expect("write temp scenario");
        f
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

pub use crate::support::{hoopsim, scenario_path as shipped_scenario};

/// The first token after `label` on the report line that starts with it, e.g.
/// "total mass          1.5e-1 kg" gives "1.5e-1".
pub fn report_field<'a>(report: &'a str, label: &str) -> &'a str {
    report
        .lines()
        .find_map(|l| {
            let rest = l.strip_prefix(label)?;
            rest.starts_with(char::is_whitespace)
                .then(|| rest.split_whitespace().next())
                .flatten()
        })
        .unwrap_or_else(|| panic!("no line \"{label} ...\" in the report:\n{report}"))
}

/// The number after `label` on the report line that starts with it.
pub fn report_number(report: &str, label: &str) -> f64 {
    let field = report_field(report, label);
    field
        .parse()
        .unwrap_or_else(|e| panic!("\"{label}\" value {field:?} is not a number ({e})"))
}

/// Every message of a finished MCAP file as (topic, payload decoded to JSON), in file order.
///
/// Fails the test unless the file has a summary with statistics (it was finished), every
/// message reads without error, and the count matches the statistics.
pub fn read_mcap(path: &Path) -> Vec<(String, serde_json::Value)> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("read {}: {e}", path.display()));
    let summary = mcap::Summary::read(&bytes)
        .unwrap_or_else(|e| panic!("summary of {}: {e}", path.display()))
        .unwrap_or_else(|| panic!("{} has no summary: not finished", path.display()));
    let stats = summary.stats.expect("summary has statistics");
    let mut messages = Vec::new();
    for (i, m) in mcap::MessageStream::new(&bytes)
        .expect("open message stream")
        .enumerate()
    {
        let m = m.unwrap_or_else(|e| panic!("message {i} of {}: {e}", path.display()));
        let value = hoopsim::record::read::TopicData::of_channel(&m.channel)
            .decode(&m.data)
            .unwrap_or_else(|| panic!("message {i} on {} does not decode", m.channel.topic));
        messages.push((m.channel.topic.clone(), value));
    }
    assert_eq!(
        messages.len() as u64,
        stats.message_count,
        "messages read vs. statistics of {}",
        path.display()
    );
    messages
}

/// Message count per topic.
pub fn topic_counts(messages: &[(String, serde_json::Value)]) -> HashMap<&str, usize> {
    let mut counts = HashMap::new();
    for (topic, _) in messages {
        *counts.entry(topic.as_str()).or_insert(0) += 1;
    }
    counts
}

/// A small valid scenario that the refusal tests (bad_input, extremes) break in one place.
pub const BASE: &str = r#"[simulation]
duration = 0.01

[[material]]
name = "wire"
EA = 1.0e5
rhoA = 0.01

[[group]]
name = "g"
material = "wire"

[[node]]
name = "a"
position = [0.0, 0.0, 0.0]

[[cable]]
name = "c"
group = "g"
points = ["a", [1.0, 0.0, 0.0]]
elements = 4
pretension = 10.0

[[pin]]
node = "a"

[[pin]]
cable = "c"
at = 1.0
"#;

/// BASE with the first `from` replaced by `to`; `from` must occur, so no case is a no-op.
pub fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "{from:?} is not in the base scenario");
    BASE.replacen(from, to, 1)
}
