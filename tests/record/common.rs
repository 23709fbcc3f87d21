//! Helpers of the recording tests: temp paths, running the binary, reading MCAP files.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// A path in the system temp dir, unique per process and call, removed (file or
/// directory) on drop.
pub struct TempPath {
    pub path: PathBuf,
}

impl TempPath {
    /// A fresh path (nothing created) named after `tag`.
    pub fn new(tag: &str) -> TempPath {
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let name = format!("hoopsim-record-{}-{n}-{tag}", std::process::id());
        let path = std::env::temp_dir().join(name);
        let _ = std::fs::remove_dir_all(&path);
        let _ = std::fs::remove_file(&path);
        TempPath { path }
    }

    pub fn str(&self) -> &str {
        self.path.to_str().expect("utf-8 temp path")
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
        let _ = std::fs::remove_file(&self.path);
    }
}

pub use crate::support::{Run, binary, hoopsim};

/// A scenario shipped in `scenarios/`.
pub fn scenario(name: &str) -> String {
    crate::support::scenario_path(name)
        .to_str()
        .expect("utf-8 path")
        .to_string()
}

/// Records `scenario` up to `until` seconds into a temp file (extra CLI args appended).
pub fn record(scenario_file: &str, until: &str, extra: &[&str]) -> (TempPath, Run) {
    let out = TempPath::new("run.mcap");
    let mut args = vec!["run", scenario_file, "--until", until, "--out", out.str()];
    if scenario_file.contains("jiang") || scenario_file.contains("antenna") {
        args.push("--no-fold-cache");
    }
    args.extend_from_slice(extra);
    let run = hoopsim(&args).ok();
    (out, run)
}

/// One message as the tests see it.
pub struct Msg {
    pub topic: String,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
    /// The payload decoded by the library's reader (protobuf or JSON).
    pub decoded: serde_json::Value,
}

impl Msg {
    /// The payload as JSON (scalars as `{"t": .., field: ..}`, Foxglove messages in their
    /// schema's field names).
    pub fn json(&self) -> serde_json::Value {
        self.decoded.clone()
    }
}

/// Every message of a finished MCAP file, in file order (the file must be indexed and
/// every message must read).
pub fn messages(path: &Path) -> Vec<Msg> {
    let bytes = std::fs::read(path).expect("read recording");
    mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("finished file has a summary");
    mcap::MessageStream::new(&bytes)
        .expect("message stream")
        .map(|m| {
            let m = m.expect("message reads");
            let decoded = hoopsim::record::read::TopicData::of_channel(&m.channel)
                .decode(&m.data)
                .unwrap_or_else(|| panic!("a message on {} does not decode", m.channel.topic));
            Msg {
                decoded,
                topic: m.channel.topic.clone(),
                log_time: m.log_time,
                publish_time: m.publish_time,
                data: m.data.into_owned(),
            }
        })
        .collect()
}

/// The schemas of a finished file by topic: (schema name, encoding, schema JSON).
pub fn schemas(
    path: &Path,
) -> std::collections::BTreeMap<String, (String, String, serde_json::Value)> {
    let bytes = std::fs::read(path).expect("read recording");
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    summary
        .channels
        .values()
        .map(|c| {
            let s = c.schema.as_ref().expect("every channel has a schema");
            let json = serde_json::from_slice(&s.data).unwrap_or(serde_json::Value::Null);
            (c.topic.clone(), (s.name.clone(), s.encoding.clone(), json))
        })
        .collect()
}

/// The exact values (`t` first) of every message of a scalar topic, decoded from the
/// protobuf payloads; None if `topic` is not a scalar topic.
pub fn scalar_rows(path: &Path, topic: &str) -> Option<(Vec<String>, Vec<Vec<f64>>)> {
    let rec = hoopsim::record::read::Recording::open(path).expect("recording reads");
    let data = rec.topics.get(topic)?;
    let names = data.scalar_fields.clone()?;
    let rows = data
        .messages
        .iter()
        .map(|(_, p)| hoopsim::record::proto::decode_scalars(p, names.len()).expect("decodes"))
        .collect();
    Some((names, rows))
}

/// The metadata record `name` of a finished MCAP file (through its summary's index).
pub fn metadata_record(path: &Path, name: &str) -> std::collections::BTreeMap<String, String> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let index = summary
        .metadata_indexes
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no {name} metadata record"));
    mcap::read::metadata(&bytes, index).unwrap().metadata
}
