//! Recording of a simulation run into an [MCAP](https://mcap.dev) file.
//!
//! One file per run, readable by Foxglove and the `mcap` CLI, so a run can be plotted and
//! replayed without custom tooling. The output contract:
//!
//! - Header (library "hoopsim <version> (<commit>)"), then one metadata record named
//!   [`METADATA_NAME`] holding the [`RunMetadata`], then the scenario file as an attachment.
//! - Messages are protobuf (message and schema encoding `"protobuf"`, the schema a
//!   `FileDescriptorSet`), read natively by Foxglove and the official readers
//!   (`mcap-protobuf-support`): scalar topics ([`Recorder::add_scalar_topic`]) are messages
//!   `hoopsim.<Type>` of doubles, `t` first (see [`proto`]), their field descriptions with
//!   units in the channel metadata; [`POSITIONS_TOPIC`] is a foxglove.PointCloud,
//!   [`SCENE_TOPIC`] a foxglove.SceneUpdate and [`LOG_TOPIC`] a foxglove.Log, all from the
//!   `foxglove` crate's typed messages and schemas. Only [`EVENTS_TOPIC`] is JSON (with a
//!   jsonschema), built by serde_json.
//! - Every scalar and event message carries `t`, the simulated time \[s\]; Foxglove
//!   messages carry the same instant in their `timestamp`; log_time and publish_time are
//!   that instant in nanoseconds ([`sim_time_ns`]), one clock for all topics. Sequence
//!   numbers count from 0 per channel.
//! - Fixed topics [`POSITIONS_TOPIC`], [`EVENTS_TOPIC`] and [`LOG_TOPIC`] exist from
//!   creation.
//! - Metadata records: [`METADATA_NAME`] (the run), [`NET_METADATA_NAME`] (the net
//!   topology), and [`SUMMARY_METADATA_NAME`] (the run summary, written at the end).
//! - Messages go into zstd chunks of about [`CHUNK_SIZE`] uncompressed bytes; `finish` writes
//!   the summary (statistics, chunk and metadata indexes).
//! - Scalars are exact `f64` (non-finite values as they are); positions and scene
//!   coordinates are `f32` (for viewing). `/events` numbers are shortest round-trip JSON.
//!
//! # Killed runs
//!
//! [`Recorder::flush`] closes the open chunk and hands every byte to the OS (a round trip to
//! the writer thread: it returns once that is done, see `mcap_writer`). A file whose run
//! was killed afterwards has no summary or end magic, but everything up to the last flush reads
//! linearly:
//!
//! ```no_run
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let bytes = std::fs::read("killed-run.mcap")?;
//! let opts = mcap::read::Options::IgnoreEndMagic.into();
//! for message in mcap::MessageStream::new_with_options(&bytes, opts)? {
//!     let Ok(message) = message else { break }; // a chunk cut off after the last flush
//!     println!("{} at {} ns", message.channel.topic, message.log_time);
//! }
//! # Ok(())
//! # }
//! ```
//!
//! (`mcap recover` from the CLI rebuilds the index of such a file.)

pub mod cadence;
pub mod layout;
pub mod live;
mod mcap_writer;
pub mod proto;
pub mod read;
pub mod salvage;
pub mod scene;

pub use mcap_writer::{
    BATCH_BYTES, BATCH_COMMANDS, HeldRecords, MessageEncoder, QUEUE_BATCHES, RawTopicId, Recorder,
    TopicId, check_topic_name,
};

use std::path::PathBuf;

/// Topic of net node position snapshots, registered at creation.
pub const POSITIONS_TOPIC: &str = "/net/positions";

/// Topic of run events, registered at creation (a later change moves it to foxglove.Log).
pub const EVENTS_TOPIC: &str = "/events";

/// Topic of the events as foxglove.Log messages, registered at creation.
pub const LOG_TOPIC: &str = "/log";

/// Topic of the 3D scene (foxglove.SceneUpdate, protobuf), registered when the scene is on.
pub const SCENE_TOPIC: &str = "/scene";

/// Name of the metadata record of the net topology: keys "nodes" (count), "groups" (JSON
/// array of group names), "edges" (JSON array [a0, b0, a1, b1, ...] of the end nodes of
/// every element, indices into the `/net/positions` nodes) and "edge_groups" (JSON array,
/// group index of every element).
pub const NET_METADATA_NAME: &str = "net";

/// Name of the metadata record of the run summary, written at the end of a run.
pub const SUMMARY_METADATA_NAME: &str = "summary";

/// Name of the MCAP metadata record holding the [`RunMetadata`].
pub const METADATA_NAME: &str = "hoopsim";

/// Target uncompressed chunk size: large enough for zstd to compress well, small enough that
/// the chunk index stays fine-grained for seeking.
pub const CHUNK_SIZE: u64 = 1 << 20;

/// Keys of the metadata record filled from the named fields of [`RunMetadata`], in field
/// order; `extra` may not reuse them.
pub const RESERVED_METADATA_KEYS: [&str; 5] =
    ["scenario_path", "scenario_text", "version", "backend", "dt"];

/// Static facts about a run, stored as the MCAP metadata record named "hoopsim", so a
/// recording can be traced back to (and rerun from) its exact input.
#[derive(Clone, Debug, Default)]
pub struct RunMetadata {
    /// Path of the scenario file as given on the command line.
    pub scenario_path: String,
    /// Full text of the scenario file, so the recording stays self-contained.
    pub scenario_text: String,
    /// Simulator version that produced the file.
    pub version: String,
    /// Compute backend that ran the simulation.
    pub backend: String,
    /// Time step \[s\]; stored in shortest round-trip decimal form.
    pub dt: f64,
    /// Extra key/value facts (counts, precision, mass option ...), stored in the same metadata
    /// record. Keys must be distinct and not among [`RESERVED_METADATA_KEYS`].
    pub extra: Vec<(String, String)>,
}

/// Severity of a message on [`EVENTS_TOPIC`], so a viewer can filter warnings from chatter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventLevel {
    /// Progress and other normal facts.
    Info,
    /// Something suspicious that did not stop the run.
    Warning,
    /// A failure, typically the reason the run ended.
    Error,
}

impl EventLevel {
    /// The JSON spelling of the level ("info", "warning", "error").
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Info => "info",
            Self::Warning => "warning",
            Self::Error => "error",
        }
    }
}

/// Everything that can go wrong while recording; I/O failures are reported, never panicked on.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// A file operation failed outside the MCAP writer (e.g. creating the file).
    #[error("recording {}: {what} failed", path.display())]
    Io {
        /// The recording file.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed, usually on an I/O error underneath.
    #[error("recording {}: {what} failed", path.display())]
    Mcap {
        /// The recording file.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// The writer's error.
        #[source]
        source: mcap::McapError,
    },
    /// `write_scalars` got a different number of values than the topic has fields.
    #[error("topic {topic}: expected {expected} values, got {got}")]
    FieldCount {
        /// The topic written to.
        topic: String,
        /// Number of fields registered.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
    /// The topic is already registered (two series must not share a channel).
    #[error("topic {0} is already registered")]
    DuplicateTopic(String),
    /// A topic or its fields cannot be recorded as asked.
    #[error("cannot register topic {topic:?}: {reason}")]
    InvalidTopic {
        /// The topic asked for.
        topic: String,
        /// Why it was refused.
        reason: &'static str,
    },
    /// A [`TopicId`] that this recorder did not hand out.
    #[error("{0:?} was not registered with this recorder")]
    UnknownTopic(TopicId),
    /// A key of `RunMetadata::extra` repeats a fixed key or another extra key.
    #[error("metadata key {0:?} is given twice (or is reserved)")]
    DuplicateMetadataKey(String),
    /// The writer thread stopped: it panicked, or an earlier error (reported by the call
    /// that first saw it) ended it, so nothing more can be recorded.
    #[error("recording {}: the writer thread {reason}", path.display())]
    Writer {
        /// The recording file.
        path: PathBuf,
        /// "panicked: <message>" or "stopped after an earlier error".
        reason: String,
    },
    /// A write failed (`source`); the file was cut back to the end of its last flush and
    /// closed there (see `salvage`): a complete MCAP without summary section.
    #[error(
        "recording {}: a write failed; the file was cut back to its last flush ({kept} bytes) and closed there (readable, not indexed)",
        path.display()
    )]
    Salvaged {
        /// The recording file.
        path: PathBuf,
        /// Its length now [bytes].
        kept: u64,
        /// The write error.
        #[source]
        source: Box<RecordError>,
    },
    /// JSON encoding failed (not expected in practice: only numbers and strings are encoded).
    #[error("encoding a message as JSON failed")]
    Json(#[source] serde_json::Error),
}

/// Simulated time `t_sim` \[s\] as an MCAP timestamp \[ns\]: `(t_sim * 1e9).round()`, with
/// negative or NaN times clamped to 0 and huge ones saturating, so every topic shares one clock.
pub fn sim_time_ns(t_sim: f64) -> u64 {
    if t_sim > 0.0 {
        (t_sim * 1e9).round() as u64
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;
    use std::path::Path;
    use std::sync::atomic::{AtomicU32, Ordering};

    use serde_json::Value;

    /// A fresh path under the temp dir, unique per process and call.
    fn temp_path(name: &str) -> PathBuf {
        static N: AtomicU32 = AtomicU32::new(0);
        let n = N.fetch_add(1, Ordering::Relaxed);
        let pid = std::process::id();
        std::env::temp_dir().join(format!("hoopsim-record-{name}-{pid}-{n}.mcap"))
    }

    fn meta() -> RunMetadata {
        RunMetadata {
            scenario_path: "scenarios/hoop.toml".into(),
            scenario_text: "[net]\nrings = 3 # \"quoted\"\n".into(),
            version: "0.1.0".into(),
            backend: "cpu".into(),
            dt: 1e-3,
            extra: vec![
                ("nodes".into(), "3".into()),
                ("precision".into(), "f64".into()),
            ],
        }
    }

    /// Messages of a linear read grouped by topic, stopping at the first error.
    fn read_linear(bytes: &[u8]) -> HashMap<String, Vec<mcap::Message<'static>>> {
        let opts = mcap::read::Options::IgnoreEndMagic.into();
        let mut by_topic: HashMap<String, Vec<_>> = HashMap::new();
        for message in mcap::MessageStream::new_with_options(bytes, opts).unwrap() {
            let Ok(message) = message else { break };
            by_topic
                .entry(message.channel.topic.clone())
                .or_default()
                .push(message);
        }
        by_topic
    }

    fn topic_data(message: &mcap::Message) -> read::TopicData {
        read::TopicData::of_channel(&message.channel)
    }

    fn payload(message: &mcap::Message) -> Value {
        topic_data(message).decode(&message.data).expect("decodes")
    }

    /// The values of a scalar message exactly as stored, `t` first.
    fn exact_numbers(message: &mcap::Message) -> Vec<f64> {
        let n = topic_data(message)
            .scalar_fields
            .expect("a scalar topic")
            .len();
        proto::decode_scalars(&message.data, n).unwrap()
    }

    /// The node positions of a point cloud message.
    fn cloud(message: &mcap::Message) -> Vec<[f64; 3]> {
        let cloud: foxglove::messages::PointCloud =
            prost::Message::decode(message.data.as_ref()).unwrap();
        scene::cloud_positions(&cloud).unwrap()
    }

    /// Exact comparison that also tells -0.0 from 0.0.
    fn assert_same(got: &[f64], expected: &[f64]) {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(got), bits(expected), "{got:?} != {expected:?}");
    }

    fn energy(i: u64) -> [f64; 2] {
        [
            0.1 + i as f64 * std::f64::consts::PI,
            -1e300 / (i as f64 + 3.0),
        ]
    }

    fn node(i: u64, k: u64) -> [f64; 3] {
        [k as f64 * 0.1, -0.0, 1.0 / (i + k + 3) as f64]
    }

    #[test]
    fn round_trip_through_summary_and_stream() {
        let path = temp_path("roundtrip");
        let mut rec = Recorder::create(&path, &meta()).unwrap();
        let e = rec
            .add_scalar_topic(
                "/hoopsim/energy",
                &[
                    ("kinetic", "kinetic energy [J]"),
                    ("potential", "potential energy [J]"),
                ],
            )
            .unwrap();
        let a = rec
            .add_scalar_topic("/truss/angle", &[("theta", "hinge angle [rad]")])
            .unwrap();
        for i in 0..50u64 {
            let t = i as f64 * 1e-3;
            rec.write_scalars(e, t, &energy(i)).unwrap();
            if i % 2 == 0 {
                rec.write_scalars(a, t, &[5e-324 * i as f64]).unwrap();
            }
            if i % 10 == 0 {
                let nodes: Vec<_> = (0..3).map(|k| node(i, k)).collect();
                rec.write_positions(t, &nodes, &[]).unwrap();
            }
            if i == 25 {
                rec.flush().unwrap(); // a second chunk
            }
        }
        rec.log_event(0.049, EventLevel::Warning, "line \"one\"\nline two")
            .unwrap();
        assert!(rec.bytes_written() > 0);
        rec.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();

        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("summary section");
        assert!(summary.chunk_indexes.len() >= 2);
        assert!(
            summary
                .chunk_indexes
                .iter()
                .all(|c| c.compression == "zstd")
        );
        let stats = summary.stats.as_ref().unwrap();
        let expected = [
            ("/hoopsim/energy", 50),
            ("/truss/angle", 25),
            (POSITIONS_TOPIC, 5),
            (EVENTS_TOPIC, 1),
            (LOG_TOPIC, 1),
        ];
        assert_eq!(summary.channels.len(), expected.len());
        for (topic, count) in expected {
            let channel = summary
                .channels
                .values()
                .find(|c| c.topic == topic)
                .unwrap();
            let schema = channel.schema.as_ref().expect("schema");
            let (name, encoding) = match topic {
                LOG_TOPIC => ("foxglove.Log".to_string(), "protobuf"),
                POSITIONS_TOPIC => ("foxglove.PointCloud".to_string(), "protobuf"),
                EVENTS_TOPIC => ("events".to_string(), "json"),
                _ => (
                    format!("hoopsim.{}", proto::type_name_of(topic)),
                    "protobuf",
                ),
            };
            assert_eq!(schema.name, name);
            let schema_encoding = if encoding == "json" {
                "jsonschema"
            } else {
                encoding
            };
            assert_eq!(schema.encoding, schema_encoding);
            assert_eq!(channel.message_encoding, encoding);
            assert_eq!(stats.channel_message_counts[&channel.id], count, "{topic}");
        }
        assert_eq!(stats.message_count, 82);

        let energy_schema = summary
            .schemas
            .values()
            .find(|s| s.name == "hoopsim.hoopsim_energy");
        let fields = proto::scalar_fields(&energy_schema.unwrap().data).unwrap();
        assert_eq!(fields, ["t", "kinetic", "potential"]);
        let energy_channel = summary
            .channels
            .values()
            .find(|c| c.topic == "/hoopsim/energy")
            .unwrap();
        let descriptions: Vec<(&str, &str)> = energy_channel
            .metadata
            .iter()
            .map(|(k, v)| (k.as_str(), v.as_str()))
            .collect();
        assert_eq!(
            descriptions,
            [
                ("kinetic", "kinetic energy [J]"),
                ("potential", "potential energy [J]"),
                ("t", "simulated time [s]"),
            ]
        );

        let index = summary
            .metadata_indexes
            .iter()
            .find(|m| m.name == METADATA_NAME)
            .unwrap();
        let record = mcap::read::metadata(&bytes, index).unwrap();
        assert_eq!(record.metadata["scenario_text"], meta().scenario_text);
        assert_eq!(record.metadata["scenario_path"], "scenarios/hoop.toml");
        assert_eq!(record.metadata["dt"].parse::<f64>().unwrap(), 1e-3);
        assert_eq!(record.metadata["precision"], "f64");
        assert_eq!(record.metadata.len(), 7);

        let by_topic = read_linear(&bytes);
        let total: usize = by_topic.values().map(Vec::len).sum();
        assert_eq!(total, 82);
        for (topic, messages) in by_topic.iter() {
            for (seq, m) in messages.iter().enumerate() {
                assert_eq!(m.sequence as usize, seq, "{topic}");
                assert_eq!(m.publish_time, m.log_time);
                let v = payload(m);
                let own = match topic.as_str() {
                    LOG_TOPIC | POSITIONS_TOPIC => {
                        let ts = &v["timestamp"];
                        ts["sec"].as_u64().unwrap() * 1_000_000_000 + ts["nsec"].as_u64().unwrap()
                    }
                    _ => sim_time_ns(v["t"].as_f64().unwrap()),
                };
                assert_eq!(m.log_time, own, "{topic}");
            }
            assert!(messages.windows(2).all(|w| w[0].log_time <= w[1].log_time));
        }
        for (i, m) in by_topic["/hoopsim/energy"].iter().enumerate() {
            let i = i as u64;
            assert_eq!(m.log_time, i * 1_000_000);
            let json = payload(m);
            assert_eq!(json.as_object().unwrap().len(), 3);
            assert!(json["kinetic"].is_f64() && json["potential"].is_f64());
            let [kinetic, potential] = energy(i);
            assert_same(&exact_numbers(m), &[i as f64 * 1e-3, kinetic, potential]);
        }
        for (j, m) in by_topic["/truss/angle"].iter().enumerate() {
            assert_eq!(m.log_time, 2 * j as u64 * 1_000_000);
            assert!(payload(m)["theta"].is_f64());
            let i = 2 * j as u64;
            assert_same(&exact_numbers(m), &[i as f64 * 1e-3, 5e-324 * i as f64]);
        }
        for (j, m) in by_topic[POSITIONS_TOPIC].iter().enumerate() {
            let i = 10 * j as u64;
            assert_eq!(m.log_time, i * 1_000_000);
            // Viewing geometry: within half the cloud's grid (2^-14 m at this extent).
            let got: Vec<f64> = cloud(m).into_iter().flatten().collect();
            let expected: Vec<f64> = (0..3).flat_map(|k| node(i, k)).collect();
            assert_eq!(got.len(), expected.len());
            for (g, e) in got.iter().zip(&expected) {
                assert!((g - e).abs() <= 2f64.powi(-15), "{g} vs {e}");
            }
        }
        let event = payload(&by_topic[EVENTS_TOPIC][0]);
        assert_eq!(event["level"], "warning");
        assert_eq!(event["message"], "line \"one\"\nline two");
        assert_eq!(by_topic[EVENTS_TOPIC][0].log_time, 49_000_000);
        // The same event as foxglove.Log, stamped in its own timestamp field.
        let log = &by_topic[LOG_TOPIC][0];
        assert_eq!(log.log_time, 49_000_000);
        let log: foxglove::messages::Log = prost::Message::decode(log.data.as_ref()).unwrap();
        let stamp = log.timestamp.unwrap();
        assert_eq!((stamp.sec(), stamp.nsec()), (0, 49_000_000));
        assert_eq!(log.level, foxglove::messages::log::Level::Warning as i32);
        assert_eq!(log.message, "line \"one\"\nline two");
        assert_eq!(log.name, "hoopsim");
    }

    /// Counts per topic of a linear read.
    fn counts(bytes: &[u8]) -> HashMap<String, usize> {
        read_linear(bytes)
            .into_iter()
            .map(|(k, v)| (k, v.len()))
            .collect()
    }

    #[test]
    fn flushed_data_survives_a_kill_and_drop_finishes() {
        let path = temp_path("flush");
        let mut rec = Recorder::create(&path, &meta()).unwrap();
        let e = rec
            .add_scalar_topic("/energy", &[("total", "total energy [J]")])
            .unwrap();
        for i in 0..100 {
            rec.write_scalars(e, i as f64 * 0.01, &[i as f64]).unwrap();
        }
        rec.log_event(0.99, EventLevel::Info, "checkpoint").unwrap();
        rec.flush().unwrap();

        // The run "dies" here: the file has no summary and no end magic.
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(rec.bytes_written(), bytes.len() as u64);
        assert!(
            mcap::MessageStream::new(&bytes)
                .unwrap()
                .any(|m| m.is_err())
        );
        let seen = counts(&bytes);
        assert_eq!(seen["/energy"], 100);
        assert_eq!(seen[EVENTS_TOPIC], 1);
        let opts = mcap::read::Options::IgnoreEndMagic.into();
        let strict = mcap::MessageStream::new_with_options(&bytes, opts).unwrap();
        assert_eq!(strict.collect::<Result<Vec<_>, _>>().unwrap().len(), 102);

        // Messages after the flush sit in an open chunk: a reader still gets the flushed prefix.
        for i in 100..150 {
            rec.write_scalars(e, i as f64 * 0.01, &[i as f64]).unwrap();
        }
        let bytes = std::fs::read(&path).unwrap();
        assert!(counts(&bytes)["/energy"] >= 100);

        // Dropping without finish() writes the summary.
        drop(rec);
        let bytes = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let summary = mcap::Summary::read(&bytes)
            .unwrap()
            .expect("summary after drop");
        assert_eq!(summary.stats.unwrap().message_count, 152);
        assert_eq!(counts(&bytes)["/energy"], 150);
        assert!(mcap::MessageStream::new(&bytes).unwrap().all(|m| m.is_ok()));
    }

    #[test]
    fn misuse_is_reported_not_panicked() {
        let path = temp_path("misuse");
        let mut rec = Recorder::create(&path, &meta()).unwrap();
        let e = rec
            .add_scalar_topic("/e", &[("a", "a [J]"), ("b", "b [J]")])
            .unwrap();
        let err = rec.write_scalars(e, 0.0, &[1.0]).unwrap_err();
        assert_eq!(err.to_string(), "topic /e: expected 2 values, got 1");
        let dup =
            |r: Result<TopicId, RecordError>| matches!(r, Err(RecordError::DuplicateTopic(_)));
        assert!(dup(rec.add_scalar_topic("/e", &[])));
        assert!(dup(rec.add_scalar_topic(POSITIONS_TOPIC, &[])));
        let invalid =
            |r: Result<TopicId, RecordError>| matches!(r, Err(RecordError::InvalidTopic { .. }));
        assert!(invalid(rec.add_scalar_topic("/x", &[("t", "time")])));
        assert!(invalid(rec.add_scalar_topic("/x", &[("a", ""), ("a", "")])));
        assert!(invalid(rec.add_scalar_topic("/x", &[("", "")])));
        assert!(invalid(rec.add_scalar_topic("//", &[])));
        assert!(invalid(rec.add_scalar_topic("/x", &[("a b", "")])));
        assert!(invalid(rec.add_scalar_topic("/x", &[("é", "")])));
        assert!(invalid(rec.add_scalar_topic("/x\u{7}", &[])));
        assert!(invalid(rec.add_scalar_topic("/x\n", &[])));

        let other_path = temp_path("misuse-other");
        let mut other = Recorder::create(&other_path, &meta()).unwrap();
        let foreign = other
            .add_scalar_topic("/o", &[("a", ""), ("b", "")])
            .unwrap();
        let foreign = rec.write_scalars(foreign, 0.0, &[1.0, 2.0]);
        assert!(matches!(foreign, Err(RecordError::UnknownTopic(_))));
        other.finish().unwrap();
        std::fs::remove_file(&other_path).unwrap();

        // Non-finite values are kept (read back as null); negative times clamp to 0.
        rec.write_scalars(e, -1.0, &[f64::NAN, f64::NEG_INFINITY])
            .unwrap();
        rec.write_positions(0.5, &[[f64::INFINITY, 1.0, 2.0]], &[3])
            .unwrap();
        rec.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::remove_file(&path).unwrap();
        let by_topic = read_linear(&bytes);
        let m = &by_topic["/e"][0];
        assert_eq!(m.log_time, 0);
        assert_eq!(
            payload(m),
            serde_json::json!({"t": -1.0, "a": null, "b": null})
        );
        let p = cloud(&by_topic[POSITIONS_TOPIC][0]);
        assert!(p[0][0].is_nan() && p[0][1..] == [1.0, 2.0]);
        assert_eq!(by_topic[POSITIONS_TOPIC][0].log_time, 500_000_000);
    }

    #[test]
    fn bad_metadata_and_bad_paths_are_errors() {
        let path = temp_path("reserved");
        let mut bad = meta();
        bad.extra.push(("dt".into(), "2".into()));
        let err = Recorder::create(&path, &bad).err().unwrap();
        assert!(matches!(err, RecordError::DuplicateMetadataKey(ref k) if k == "dt"));
        assert!(!path.exists(), "no file for refused metadata");

        let missing = Path::new("/nonexistent-hoopsim-dir/run.mcap");
        let err = Recorder::create(missing, &meta()).err().unwrap();
        assert!(matches!(err, RecordError::Io { .. }));
        assert!(
            err.to_string()
                .contains("/nonexistent-hoopsim-dir/run.mcap"),
            "{err}"
        );
        assert!(std::error::Error::source(&err).is_some());
    }

    /// Writes a fixed sequence of calls (registrations, scalars, positions, a closure-built
    /// JSON message, events, metadata, flushes) and returns the file's bytes.
    fn scripted_recording(path: &Path, n: u64) -> Vec<u8> {
        let mut rec = Recorder::create(path, &meta()).unwrap();
        let e = rec
            .add_scalar_topic("/energy", &[("a", "a [J]"), ("b", "b [J]")])
            .unwrap();
        let j = rec.add_json_topic("/doc", "doc", "{}").unwrap();
        for i in 0..n {
            let t = i as f64 * 1e-3;
            rec.write_scalars(e, t, &energy(i)).unwrap();
            if i % 100 == 0 {
                let nodes: Vec<_> = (0..50).map(|k| node(i, k)).collect();
                rec.write_positions(t, &nodes, &[]).unwrap();
                rec.write_with(j, t, 8, move |buf| {
                    buf.extend_from_slice(format!("{{\"i\":{i}}}").as_bytes())
                })
                .unwrap();
                rec.write_raw(j, t, b"{\"raw\":true}").unwrap();
            }
            if i % 1000 == 999 {
                rec.log_event(t, EventLevel::Info, "tick").unwrap();
                rec.flush().unwrap();
            }
        }
        let summary = [("k".to_string(), "v".to_string())].into_iter().collect();
        rec.write_metadata(SUMMARY_METADATA_NAME, summary).unwrap();
        rec.finish().unwrap();
        let bytes = std::fs::read(path).unwrap();
        std::fs::remove_file(path).unwrap();
        bytes
    }

    #[test]
    fn file_content_does_not_depend_on_thread_timing() {
        // Far more messages than the queue holds, so the writer lags and back-pressure acts
        // differently in the two runs; the bytes must still be the same.
        let n = 4 * (QUEUE_BATCHES * BATCH_COMMANDS) as u64;
        let a = scripted_recording(&temp_path("det-a"), n);
        let b = scripted_recording(&temp_path("det-b"), n);
        assert!(a == b, "two recordings of the same calls differ");

        // Every message arrived, in call order, with gap-free sequences.
        let summary = mcap::Summary::read(&a).unwrap().expect("summary");
        let by_topic = read_linear(&a);
        assert_eq!(by_topic["/energy"].len() as u64, n);
        assert_eq!(by_topic["/doc"].len() as u64, 2 * n.div_ceil(100));
        for (topic, messages) in &by_topic {
            for (seq, m) in messages.iter().enumerate() {
                assert_eq!(m.sequence as usize, seq, "{topic}");
            }
        }
        for (i, m) in by_topic["/energy"].iter().enumerate() {
            assert_same(&exact_numbers(m)[1..], &energy(i as u64));
        }
        let docs: Vec<Value> = by_topic["/doc"].iter().map(payload).collect();
        assert_eq!(docs[0], serde_json::json!({"i": 0}));
        assert_eq!(docs[1], serde_json::json!({"raw": true}));
        assert_eq!(docs[2], serde_json::json!({"i": 100}));
        assert!(
            summary.chunk_indexes.len() >= 4,
            "one chunk per flush at least"
        );
        assert!(
            summary
                .metadata_indexes
                .iter()
                .any(|m| m.name == SUMMARY_METADATA_NAME)
        );
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn a_write_error_on_the_writer_thread_is_reported_at_the_next_call() {
        // /dev/full accepts the open and fails every write with ENOSPC; the header sits in
        // the file buffer, so the failure happens on the writer thread, later.
        let full = Path::new("/dev/full");
        if !full.exists() {
            return;
        }
        let mut rec = Recorder::create(full, &meta()).unwrap();
        let e = rec.add_scalar_topic("/e", &[("a", "a [J]")]).unwrap();
        let mut first = None;
        for i in 0..100_000 {
            if let Err(err) = rec.write_scalars(e, i as f64, &[i as f64]) {
                first = Some(err);
                break;
            }
            if i % 1000 == 0
                && let Err(err) = rec.flush()
            {
                first = Some(err);
                break;
            }
        }
        let err = first.expect("the full device is reported");
        assert!(matches!(err, RecordError::Mcap { .. }), "{err:?}");
        assert!(err.to_string().contains("/dev/full"), "{err}");
        // Reported once; later calls say the writer has stopped, without hanging.
        let later = rec.write_scalars(e, 0.0, &[0.0]).unwrap_err();
        assert!(matches!(later, RecordError::Writer { .. }), "{later:?}");
        assert!(matches!(rec.flush(), Err(RecordError::Writer { .. })));
        assert!(rec.finish().is_err());
    }

    #[test]
    fn a_writer_panic_is_an_error_not_a_hang() {
        let path = temp_path("panic");
        let mut rec = Recorder::create(&path, &meta()).unwrap();
        let j = rec.add_json_topic("/doc", "doc", "{}").unwrap();
        rec.write_with(j, 0.0, 0, |_| panic!("encoder exploded"))
            .unwrap();
        let err = rec.flush().unwrap_err();
        assert!(
            matches!(&err, RecordError::Writer { reason, .. } if reason.contains("encoder exploded")),
            "{err:?}"
        );
        assert!(matches!(
            rec.write_raw(j, 0.0, b"{}"),
            Err(RecordError::Writer { .. })
        ));
        drop(rec);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn recorder_can_move_to_a_writer_thread() {
        fn assert_send<T: Send>() {}
        assert_send::<Recorder>();
        assert_send::<RecordError>();
    }

    #[test]
    fn sim_time_is_rounded_and_clamped() {
        assert_eq!(sim_time_ns(0.0), 0);
        assert_eq!(sim_time_ns(1.5), 1_500_000_000);
        assert_eq!(sim_time_ns(3.0 * 1e-3), 3_000_000);
        assert_eq!(sim_time_ns(0.1 + 0.2), 300_000_000);
        assert_eq!(sim_time_ns(-2.0), 0);
        assert_eq!(sim_time_ns(f64::NAN), 0);
        assert_eq!(sim_time_ns(f64::INFINITY), u64::MAX);
    }
}
