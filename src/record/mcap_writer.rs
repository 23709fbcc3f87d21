//! [`Recorder`]: the MCAP writer behind the `record` module.
//!
//! Messages are JSON built by hand into one reused buffer (field names are escaped once, at
//! registration), so a step costs no allocation beyond what the mcap writer itself does.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, AtomicU64, Ordering};

use mcap::McapError;
use mcap::records::{MessageHeader, Metadata};
use serde_json::{Value, json};

use super::{
    CHUNK_SIZE, EVENTS_TOPIC, EventLevel, LOG_SCHEMA, LOG_TOPIC, METADATA_NAME, POSITIONS_TOPIC,
    RESERVED_METADATA_KEYS, RecordError, RunMetadata, sim_time_ns,
};

/// Gives every recorder its own number, so a [`TopicId`] of one recorder is refused by another
/// instead of silently writing to the wrong topic.
static NEXT_RECORDER: AtomicU32 = AtomicU32::new(0);

/// Handle of a scalar topic registered with [`Recorder::add_scalar_topic`].
///
/// A plain index is cheap to copy into the stepping loop; it remembers its recorder so misuse
/// is an error rather than a mislabelled series.
#[derive(Clone, Copy, Debug)]
pub struct TopicId {
    recorder: u32,
    index: u32,
}

/// Handle of a JSON topic with a schema of its own, registered with
/// [`Recorder::add_json_topic`] (e.g. the foxglove.SceneUpdate scene).
#[derive(Clone, Copy, Debug)]
pub struct JsonTopicId {
    recorder: u32,
    index: u32,
}

/// The file sink: a `BufWriter<File>` that remembers the furthest byte handed to it, so
/// [`Recorder::bytes_written`] needs neither a syscall nor access into the mcap writer.
struct Sink {
    inner: BufWriter<File>,
    pos: u64,
    high: Arc<AtomicU64>,
}

impl Sink {
    fn new(file: File, high: Arc<AtomicU64>) -> Self {
        Self {
            inner: BufWriter::new(file),
            pos: 0,
            high,
        }
    }
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.high.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for Sink {
    fn seek(&mut self, to: SeekFrom) -> io::Result<u64> {
        self.pos = self.inner.seek(to)?;
        Ok(self.pos)
    }

    /// Answered from the tracked position: `BufWriter::seek` would flush the buffer each time.
    fn stream_position(&mut self) -> io::Result<u64> {
        Ok(self.pos)
    }
}

/// One registered MCAP channel and its next sequence number.
struct Channel {
    id: u16,
    topic: String,
    sequence: u32,
}

/// A scalar topic: its channel and its field names, already JSON-escaped with quotes.
struct ScalarTopic {
    channel: Channel,
    keys: Vec<String>,
}

/// Records one simulation run into an MCAP file (JSON messages, zstd chunks, indexed).
///
/// Dropping a recorder without [`finish`](Self::finish) still tries to write the summary, so a
/// run that panics leaves an indexed file; errors on that path are ignored.
pub struct Recorder {
    out: Output,
    /// Set by `finish`, so `Drop` does not finish a second time.
    finished: bool,
    id: u32,
    bytes: Arc<AtomicU64>,
    scalars: Vec<ScalarTopic>,
    positions: Channel,
    events: Channel,
    log: Channel,
    json: Vec<Channel>,
}

/// The writing half of a recorder, apart from the topic tables so a message can be built while
/// its topic is borrowed.
struct Output {
    writer: mcap::Writer<Sink>,
    path: PathBuf,
    /// Reused message buffer.
    buf: Vec<u8>,
}

impl Recorder {
    /// Creates the file (truncating), writes header + metadata record. zstd-compressed chunks.
    ///
    /// The metadata is checked before the file is touched, so a bad `extra` key leaves no file.
    pub fn create(path: &Path, meta: &RunMetadata) -> Result<Self, RecordError> {
        let metadata = metadata_map(meta)?;
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            what: "creating the file",
            source,
        })?;
        let bytes = Arc::new(AtomicU64::new(0));
        let sink = Sink::new(file, Arc::clone(&bytes));
        // No zstd worker threads: the solver owns the cores.
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .compression_threads(0)
            .library(format!("hoopsim {}", meta.version))
            .create(sink)
            .map_err(|e| mcap_error(path, "writing the header".into(), e))?;
        let name = METADATA_NAME.to_string();
        writer
            .write_metadata(&Metadata { name, metadata })
            .map_err(|e| mcap_error(path, "writing the metadata record".into(), e))?;
        let mut out = Output::new(writer, path);
        let positions = out.add_channel(POSITIONS_TOPIC, &positions_schema())?;
        let events = out.add_channel(EVENTS_TOPIC, &events_schema())?;
        let log = out.add_raw_channel(LOG_TOPIC, "foxglove.Log", LOG_SCHEMA.as_bytes())?;
        let id = NEXT_RECORDER.fetch_add(1, Ordering::Relaxed);
        let scalars = Vec::new();
        Ok(Self {
            out,
            finished: false,
            id,
            bytes,
            scalars,
            positions,
            events,
            log,
            json: Vec::new(),
        })
    }

    /// Registers a JSON topic (message_encoding "json", schema encoding "jsonschema").
    /// `fields` are (name, description) pairs; the description carries the unit, e.g.
    /// `("kinetic", "kinetic energy [J]")`.
    ///
    /// The schema is an object with a required number property `"t"` (simulated time \[s\]) and
    /// one required `number`-or-`null` property per field (null marks a non-finite value).
    /// Its name is the topic with '/' replaced by '.', dots trimmed: "/hoopsim/energy" gives
    /// "hoopsim.energy". A topic may be registered once; field names must be distinct, non-empty
    /// and not "t".
    pub fn add_scalar_topic(
        &mut self,
        topic: &str,
        fields: &[(&str, &str)],
    ) -> Result<TopicId, RecordError> {
        let invalid = |reason| RecordError::InvalidTopic {
            topic: topic.to_string(),
            reason,
        };
        self.check_free(topic)?;
        let mut properties = serde_json::Map::new();
        properties.insert("t".into(), time_property());
        for &(name, description) in fields {
            if name.is_empty() || properties.contains_key(name) {
                return Err(invalid(
                    "field names must be non-empty, distinct and not \"t\"",
                ));
            }
            let property = json!({"type": ["number", "null"], "description": description});
            properties.insert(name.to_string(), property);
        }
        let required: Vec<&str> = std::iter::once("t")
            .chain(fields.iter().map(|f| f.0))
            .collect();
        let schema = json!({
            "type": "object",
            "title": topic,
            "description": "hoopsim scalar series; null marks a value that was not finite",
            "properties": properties,
            "required": required,
        });
        let index = u32::try_from(self.scalars.len()).map_err(|_| invalid("too many topics"))?;
        let channel = self.out.add_channel(topic, &schema)?;
        let keys = fields
            .iter()
            .map(|f| Value::from(f.0).to_string())
            .collect();
        self.scalars.push(ScalarTopic { channel, keys });
        Ok(TopicId {
            recorder: self.id,
            index,
        })
    }

    /// Refuses a topic that is already registered.
    fn check_free(&self, topic: &str) -> Result<(), RecordError> {
        let taken = [POSITIONS_TOPIC, EVENTS_TOPIC, LOG_TOPIC].contains(&topic)
            || self.scalars.iter().any(|s| s.channel.topic == topic)
            || self.json.iter().any(|c| c.topic == topic);
        if taken {
            return Err(RecordError::DuplicateTopic(topic.to_string()));
        }
        Ok(())
    }

    /// Registers a JSON topic with a given schema (name and jsonschema text), for messages
    /// of an external format such as foxglove.SceneUpdate. Such messages carry their own
    /// timestamps and no `"t"` field; the caller builds the JSON ([`Self::write_json`]).
    pub fn add_json_topic(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<JsonTopicId, RecordError> {
        self.check_free(topic)?;
        let index = u32::try_from(self.json.len()).map_err(|_| RecordError::InvalidTopic {
            topic: topic.to_string(),
            reason: "too many topics",
        })?;
        let channel = self
            .out
            .add_raw_channel(topic, schema_name, schema.as_bytes())?;
        self.json.push(channel);
        Ok(JsonTopicId {
            recorder: self.id,
            index,
        })
    }

    /// Writes `json` (one complete JSON document, not checked) on a topic of
    /// [`Self::add_json_topic`], stamped with `t_sim`.
    pub fn write_json(
        &mut self,
        topic: JsonTopicId,
        t_sim: f64,
        json: &[u8],
    ) -> Result<(), RecordError> {
        let channel = match self.json.get_mut(topic.index as usize) {
            Some(c) if topic.recorder == self.id => c,
            _ => {
                return Err(RecordError::UnknownTopic(TopicId {
                    recorder: topic.recorder,
                    index: topic.index,
                }));
            }
        };
        self.out.buf.clear();
        self.out.buf.extend_from_slice(json);
        self.out.emit(channel, t_sim)
    }

    /// Writes a metadata record (e.g. the net topology, the run summary). Metadata records
    /// sit between chunks, so this closes the open chunk first.
    pub fn write_metadata(
        &mut self,
        name: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        let out = &mut self.out;
        let name = name.to_string();
        let what = format!("writing the metadata record {name:?}");
        out.writer
            .write_metadata(&Metadata { name, metadata })
            .map_err(|e| mcap_error(&out.path, what, e))
    }

    /// Writes one message `{"t": t_sim, field_i: values[i], ...}` stamped with `t_sim`.
    ///
    /// `values.len()` must equal the field count (else [`RecordError::FieldCount`]); non-finite
    /// values are written as JSON null, as the schema says.
    pub fn write_scalars(
        &mut self,
        topic: TopicId,
        t_sim: f64,
        values: &[f64],
    ) -> Result<(), RecordError> {
        let scalar = match self.scalars.get_mut(topic.index as usize) {
            Some(s) if topic.recorder == self.id => s,
            _ => return Err(RecordError::UnknownTopic(topic)),
        };
        let (expected, got) = (scalar.keys.len(), values.len());
        if expected != got {
            let topic = scalar.channel.topic.clone();
            return Err(RecordError::FieldCount {
                topic,
                expected,
                got,
            });
        }
        let buf = self.out.begin(t_sim)?;
        for (key, &value) in scalar.keys.iter().zip(values) {
            buf.push(b',');
            buf.extend_from_slice(key.as_bytes());
            buf.push(b':');
            push_f64(buf, value)?;
        }
        buf.push(b'}');
        self.out.emit(&mut scalar.channel, t_sim)
    }

    /// Node positions snapshot on "/net/positions":
    /// `{"t": t, "count": n, "positions": [x0, y0, z0, x1, ...]}` in metres.
    pub fn write_positions(
        &mut self,
        t_sim: f64,
        positions: &[[f64; 3]],
    ) -> Result<(), RecordError> {
        let buf = self.out.begin(t_sim)?;
        buf.extend_from_slice(format!(",\"count\":{},\"positions\":[", positions.len()).as_bytes());
        for (i, &coordinate) in positions.iter().flatten().enumerate() {
            if i > 0 {
                buf.push(b',');
            }
            push_f64(buf, coordinate)?;
        }
        buf.extend_from_slice(b"]}");
        self.out.emit(&mut self.positions, t_sim)
    }

    /// Event on "/events": `{"t": t, "level": "info"|"warning"|"error", "message": "..."}`,
    /// and the same event as a foxglove.Log message on "/log" (level INFO = 2,
    /// WARNING = 3, ERROR = 4; name "hoopsim").
    pub fn log_event(
        &mut self,
        t_sim: f64,
        level: EventLevel,
        message: &str,
    ) -> Result<(), RecordError> {
        let buf = self.out.begin(t_sim)?;
        buf.extend_from_slice(format!(",\"level\":\"{}\",\"message\":", level.as_str()).as_bytes());
        serde_json::to_writer(&mut *buf, message).map_err(RecordError::Json)?;
        buf.push(b'}');
        self.out.emit(&mut self.events, t_sim)?;

        let ns = sim_time_ns(t_sim);
        let code = match level {
            EventLevel::Info => 2,
            EventLevel::Warning => 3,
            EventLevel::Error => 4,
        };
        let buf = &mut self.out.buf;
        buf.clear();
        buf.extend_from_slice(
            format!(
                "{{\"timestamp\":{{\"sec\":{},\"nsec\":{}}},\"level\":{code},\"message\":",
                ns / 1_000_000_000,
                ns % 1_000_000_000
            )
            .as_bytes(),
        );
        serde_json::to_writer(&mut *buf, message).map_err(RecordError::Json)?;
        buf.extend_from_slice(b",\"name\":\"hoopsim\",\"file\":\"\",\"line\":0}");
        self.out.emit(&mut self.log, t_sim)
    }

    /// Ends the current chunk and hands all bytes to the OS, so a reader of a killed run sees
    /// everything written so far (no fsync: it survives the process, not a power cut).
    ///
    /// Each flush closes a chunk, so call it at checkpoints (every few hundred steps or
    /// seconds), not every step: tiny chunks compress poorly and bloat the index.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        let out = &mut self.out;
        out.writer
            .flush()
            .map_err(|e| mcap_error(&out.path, "flushing".into(), e))
    }

    /// Writes the summary/index and closes the file; consuming `self` makes a second finish
    /// impossible, and `Drop` then does nothing.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.finished = true;
        let out = &mut self.out;
        let summary = out.writer.finish();
        summary
            .map(drop)
            .map_err(|e| mcap_error(&out.path, "writing the summary".into(), e))
    }

    /// Bytes handed to the file so far, for a run summary. Exact after `flush`; in between it
    /// lags by what the open chunk's compressor still holds.
    pub fn bytes_written(&self) -> u64 {
        self.bytes.load(Ordering::Relaxed)
    }

    /// The file being written, for messages that point the user at it.
    pub fn path(&self) -> &Path {
        &self.out.path
    }
}

impl Drop for Recorder {
    /// Finishes a file whose owner never called `finish` (e.g. unwinding from a panic).
    fn drop(&mut self) {
        if !self.finished {
            let _ = self.out.writer.finish();
        }
    }
}

impl Output {
    fn new(writer: mcap::Writer<Sink>, path: &Path) -> Self {
        let buf = Vec::with_capacity(4096);
        Self {
            writer,
            path: path.to_path_buf(),
            buf,
        }
    }

    /// Registers a "jsonschema" schema named after `topic` and a "json" channel using it.
    fn add_channel(&mut self, topic: &str, schema: &Value) -> Result<Channel, RecordError> {
        let name = topic.replace('/', ".").trim_matches('.').to_string();
        if name.is_empty() {
            let topic = topic.to_string();
            return Err(RecordError::InvalidTopic {
                topic,
                reason: "the topic has no name",
            });
        }
        let data = serde_json::to_vec(schema).map_err(RecordError::Json)?;
        let fail = |e| mcap_error(&self.path, format!("registering topic {topic}"), e);
        let writer = &mut self.writer;
        let schema_id = writer
            .add_schema(&name, "jsonschema", &data)
            .map_err(fail)?;
        let id = (writer.add_channel(schema_id, topic, "json", &BTreeMap::new())).map_err(fail)?;
        Ok(Channel {
            id,
            topic: topic.to_string(),
            sequence: 0,
        })
    }

    /// Registers a schema given as bytes (encoding "jsonschema") and a "json" channel.
    fn add_raw_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &[u8],
    ) -> Result<Channel, RecordError> {
        let fail = |e| mcap_error(&self.path, format!("registering topic {topic}"), e);
        let writer = &mut self.writer;
        let schema_id = writer
            .add_schema(schema_name, "jsonschema", schema)
            .map_err(fail)?;
        let id = (writer.add_channel(schema_id, topic, "json", &BTreeMap::new())).map_err(fail)?;
        Ok(Channel {
            id,
            topic: topic.to_string(),
            sequence: 0,
        })
    }

    /// Starts a message in the buffer: `{"t":<t_sim>`.
    fn begin(&mut self, t_sim: f64) -> Result<&mut Vec<u8>, RecordError> {
        self.buf.clear();
        self.buf.extend_from_slice(b"{\"t\":");
        push_f64(&mut self.buf, t_sim)?;
        Ok(&mut self.buf)
    }

    /// Writes the buffer as the next message on `channel`, log_time = publish_time = `t_sim`.
    fn emit(&mut self, channel: &mut Channel, t_sim: f64) -> Result<(), RecordError> {
        let time = sim_time_ns(t_sim);
        let (channel_id, sequence) = (channel.id, channel.sequence);
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: time,
            publish_time: time,
        };
        let what = || format!("writing a message on {}", channel.topic);
        let written = self.writer.write_to_known_channel(&header, &self.buf);
        written.map_err(|e| mcap_error(&self.path, what(), e))?;
        channel.sequence = sequence.wrapping_add(1);
        Ok(())
    }
}

/// Wraps an mcap error with the file and what was being done.
fn mcap_error(path: &Path, what: String, source: McapError) -> RecordError {
    RecordError::Mcap {
        path: path.to_path_buf(),
        what,
        source,
    }
}

/// Builds the metadata record: the fixed keys, then `extra`, refusing keys that would clash.
fn metadata_map(meta: &RunMetadata) -> Result<BTreeMap<String, String>, RecordError> {
    let dt = meta.dt.to_string();
    let fixed = [
        &meta.scenario_path,
        &meta.scenario_text,
        &meta.version,
        &meta.backend,
        &dt,
    ];
    let mut map: BTreeMap<String, String> = RESERVED_METADATA_KEYS
        .iter()
        .map(|k| k.to_string())
        .zip(fixed.map(Clone::clone))
        .collect();
    for (key, value) in &meta.extra {
        if map.insert(key.clone(), value.clone()).is_some() {
            return Err(RecordError::DuplicateMetadataKey(key.clone()));
        }
    }
    Ok(map)
}

/// Appends `value` as a JSON number (shortest round-trip form), or `null` if it is not finite.
fn push_f64(buf: &mut Vec<u8>, value: f64) -> Result<(), RecordError> {
    if value.is_finite() {
        serde_json::to_writer(&mut *buf, &value).map_err(RecordError::Json)
    } else {
        buf.extend_from_slice(b"null");
        Ok(())
    }
}
/// Schema property of the shared clock field `"t"`.
fn time_property() -> Value {
    json!({"type": "number", "description": "simulated time [s]"})
}

/// Schema of "/net/positions".
fn positions_schema() -> Value {
    json!({
        "type": "object",
        "title": POSITIONS_TOPIC,
        "description": "cable-net node positions, world frame",
        "properties": {
            "t": time_property(),
            "count": {"type": "integer", "minimum": 0, "description": "number of nodes n"},
            "positions": {
                "type": "array",
                "items": {"type": ["number", "null"]},
                "description": "flattened [x0, y0, z0, x1, ...], 3*count values [m]; \
                                null marks a non-finite coordinate",
            },
        },
        "required": ["t", "count", "positions"],
    })
}

/// Schema of "/events".
fn events_schema() -> Value {
    json!({
        "type": "object",
        "title": EVENTS_TOPIC,
        "description": "run events (diagnostics, warnings, errors)",
        "properties": {
            "t": time_property(),
            "level": {"type": "string", "enum": ["info", "warning", "error"]},
            "message": {"type": "string"},
        },
        "required": ["t", "level", "message"],
    })
}
