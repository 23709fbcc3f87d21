//! [`Recorder`]: the MCAP writer behind the `record` module.
//!
//! # Two threads
//!
//! Encoding is not the simulation's business: on jiang2020 the JSON encoding, the MCAP
//! framing and the zstd compression cost 11-14% of the run when done inline, while the
//! solver runs on one core and the machine has more. So a [`Recorder`] is a thin handle on
//! the simulation thread and the work happens on a writer thread ("hoopsim-recorder"):
//!
//! - Every call copies only the raw numbers of its message (and its topic handle and
//!   simulated time) into a [`Batch`]: a command list plus flat `f64` and byte arenas. A
//!   scene update travels as a closure owning its numbers ([`Recorder::write_json_with`]),
//!   encoded on the writer thread.
//! - Full batches go through a bounded channel ([`QUEUE_BATCHES`] batches of at most
//!   [`BATCH_COMMANDS`] commands or about [`BATCH_BYTES`] bytes, a closure message closing
//!   its batch), so memory stays bounded: when the writer falls behind, `send` blocks the
//!   simulation (back-pressure); nothing is ever dropped. Emptied batches come back on a
//!   second channel and are reused, so steady state allocates no arenas.
//! - One FIFO channel and one writer keep the message order of the calls, and the writer
//!   performs exactly the MCAP operations the calls ask for, in that order: the file's
//!   bytes do not depend on thread timing (a test compares two recordings byte for byte).
//! - [`Recorder::flush`] is a synchronous round trip: it sends the open batch with a flush
//!   command and waits until the writer has closed the chunk and handed every byte to the
//!   OS. When it returns, a SIGKILL leaves everything recorded so far readable, exactly as
//!   when the writer ran inline; a checkpoint written after it matches the recording.
//! - Validation (unknown topics, field counts, duplicate or malformed topics) happens on
//!   the calling thread, so misuse is reported by the call that made it. An I/O error on
//!   the writer thread stops the writer; the simulation thread sees it at its next call
//!   (record, flush or finish) as that error. A writer panic closes the channels, so no
//!   call blocks on it: the next call joins the thread and reports the panic as
//!   [`RecordError::Writer`].
//!
//! Messages are protobuf: the scalar topics with a descriptor of their own (see `proto`),
//! positions, scene and log through the `foxglove` crate's typed messages. Only `/events`
//! is JSON, built with serde_json (so every string is escaped).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use mcap::McapError;
use mcap::records::{MessageHeader, Metadata};
use serde_json::{Value, json};

use super::live::{LiveChannel, LiveSink};
use super::{
    CHUNK_SIZE, EVENTS_TOPIC, EventLevel, LOG_TOPIC, METADATA_NAME, POSITIONS_TOPIC,
    RESERVED_METADATA_KEYS, RecordError, RunMetadata, live, proto, scene, sim_time_ns,
};

/// Batches the channel to the writer thread holds before `send` blocks the simulation.
pub const QUEUE_BATCHES: usize = 8;

/// Commands in a batch before it is sent: enough that a send (and a possible wake-up of
/// the writer) is paid once per several records, not once per message.
pub const BATCH_COMMANDS: usize = 512;

/// Payload bytes (numbers at 8 bytes, JSON bytes) after which a batch is sent, so the
/// queued data stays within about (QUEUE_BATCHES + 2) x BATCH_BYTES plus one message.
pub const BATCH_BYTES: usize = 256 << 10;

/// Gives every recorder its own number, so a [`TopicId`] of one recorder is refused by another
/// instead of silently writing to the wrong topic.
static NEXT_RECORDER: AtomicU32 = AtomicU32::new(0);

/// Handle of a scalar topic registered with [`Recorder::add_scalar_topic`].
///
/// A plain index is cheap to copy into the stepping loop; it remembers its recorder so misuse
/// is an error rather than a mislabelled series.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TopicId {
    recorder: u32,
    index: u32,
}

/// Handle of a topic whose messages the caller encodes (a JSON topic of
/// [`Recorder::add_json_topic`], or a Foxglove message of [`Recorder::add_foxglove_topic`]
/// such as the foxglove.SceneUpdate scene).
#[derive(Clone, Copy, Debug)]
pub struct RawTopicId {
    recorder: u32,
    index: u32,
}

/// An encoder run on the writer thread: appends one complete message to the buffer.
pub type MessageEncoder = Box<dyn FnOnce(&mut Vec<u8>) + Send>;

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

/// One call of the recorder, as queued for the writer thread. Numbers and bytes live in the
/// batch's arenas (`start`, `len` index them), so a message costs no allocation of its own.
enum Command {
    /// Registers a scalar topic (a protobuf channel).
    AddScalar(RawChannel),
    /// Registers a topic whose messages come encoded.
    AddRaw(RawChannel),
    /// `attach`: an attachment record.
    Attach {
        name: String,
        media_type: String,
        data: Vec<u8>,
    },
    /// `write_scalars`: values in `nums[start..start + len]`.
    Scalars {
        topic: u32,
        t: f64,
        start: usize,
        len: usize,
    },
    /// `write_positions`: x, y, z of every node in `nums[start..start + len]`, its tension
    /// bin in `bytes[bins..bins + len / 3]`.
    Positions {
        t: f64,
        start: usize,
        len: usize,
        bins: usize,
    },
    /// `write_raw`: the message in `bytes[start..start + len]`.
    Raw {
        topic: u32,
        t: f64,
        start: usize,
        len: usize,
    },
    /// `write_with`: the message is built by `encode` on the writer thread.
    Encode {
        topic: u32,
        t: f64,
        encode: MessageEncoder,
    },
    /// `log_event`: one message on /events and one on /log.
    Event {
        t: f64,
        level: EventLevel,
        message: String,
    },
    /// `write_metadata`.
    Metadata {
        name: String,
        metadata: BTreeMap<String, String>,
    },
    /// `flush`: close the chunk, hand the bytes to the OS, then acknowledge.
    Flush,
    /// `finish`: write the summary and stop.
    Finish,
}

/// What a channel is registered with: topic, schema and channel metadata (and its twin on
/// the live server, when there is one).
struct RawChannel {
    topic: String,
    schema_name: String,
    schema_encoding: &'static str,
    message_encoding: &'static str,
    schema: Vec<u8>,
    metadata: BTreeMap<String, String>,
    live: Option<LiveChannel>,
}

impl RawChannel {
    /// Gives the channel its live twin (same topic, encodings, schema and metadata) when
    /// the recorder publishes live, and keeps a handle in `twins` for
    /// [`Recorder::live_subscribed`].
    fn with_live(mut self, sink: Option<&LiveSink>, twins: &mut Vec<LiveChannel>) -> Self {
        if let Some(sink) = sink {
            let schema = (
                self.schema_name.as_str(),
                self.schema_encoding,
                self.schema.as_slice(),
            );
            let twin = (&mut self.live, twins);
            sink.twin(
                &self.topic,
                self.message_encoding,
                schema,
                &self.metadata,
                twin,
            );
        }
        self
    }
}

/// Commands and the arenas they index, sent to the writer as one unit.
#[derive(Default)]
struct Batch {
    commands: Vec<Command>,
    nums: Vec<f64>,
    bytes: Vec<u8>,
    /// Bytes held by the batch's encoder closures, as their callers declared them.
    held: usize,
}

impl Batch {
    /// Whether the batch should go now (see [`BATCH_COMMANDS`], [`BATCH_BYTES`]).
    fn full(&self) -> bool {
        self.commands.len() >= BATCH_COMMANDS
            || self.nums.len() * 8 + self.bytes.len() + self.held >= BATCH_BYTES
    }
}

/// What both threads see: the writer's first error, kept for the next call of the owner.
#[derive(Default)]
struct Shared {
    failed: AtomicBool,
    error: Mutex<Option<RecordError>>,
}

/// Records one simulation run into an MCAP file (protobuf messages, zstd chunks, indexed), the
/// encoding and writing done on a writer thread (see the module documentation).
///
/// Dropping a recorder without [`finish`](Self::finish) still writes the summary (the writer
/// finishes the file when the channel closes, and the drop waits for it), so a run that
/// panics leaves an indexed file; errors on that path are ignored.
pub struct Recorder {
    id: u32,
    path: PathBuf,
    bytes: Arc<AtomicU64>,
    /// Topic name and field count of every scalar topic, for validation on this thread.
    scalars: Vec<(String, usize)>,
    /// Topic names of the raw topics.
    json: Vec<String>,
    /// Message type names of the scalar topics, kept distinct.
    type_names: Vec<String>,
    /// The batch being filled.
    batch: Batch,
    /// To the writer; `None` once the writer has stopped (after an error) or finished.
    tx: Option<SyncSender<Batch>>,
    /// Emptied batches coming back for reuse.
    recycled: Receiver<Batch>,
    /// One `()` per completed flush.
    acks: Receiver<()>,
    /// Flushes asked for and not yet acknowledged ([`Self::flush_behind`]).
    unacked: usize,
    worker: Option<JoinHandle<()>>,
    shared: Arc<Shared>,
    /// Set by `finish`, so `Drop` does not finish a second time.
    finished: bool,
    /// The live server's context, when the run is published live (see `live`).
    live: Option<LiveSink>,
    /// The live twins of every channel, for [`Self::live_subscribed`].
    twins: Vec<LiveChannel>,
    /// While capturing ([`Recorder::begin_capture`]): the scalar records held back.
    capture: Option<HeldRecords>,
}

/// Scalar records held back ([`Recorder::begin_capture`]): each topic with its field
/// count, in call order, and all their values back to back (two vectors per sample instead
/// of one per record: a recorded antenna run samples at about every macro step).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeldRecords {
    topics: Vec<(TopicId, usize)>,
    values: Vec<f64>,
}

impl HeldRecords {
    /// Appends one record.
    pub fn push(&mut self, topic: TopicId, values: &[f64]) {
        self.topics.push((topic, values.len()));
        self.values.extend_from_slice(values);
    }

    /// Appends one record whose values `values` yields.
    pub fn push_iter(&mut self, topic: TopicId, values: impl Iterator<Item = f64>) {
        let before = self.values.len();
        self.values.extend(values);
        self.topics.push((topic, self.values.len() - before));
    }

    /// The records in call order.
    pub fn iter(&self) -> impl Iterator<Item = (TopicId, &[f64])> + '_ {
        let mut start = 0;
        self.topics.iter().map(move |&(topic, n)| {
            let v = &self.values[start..start + n];
            start += n;
            (topic, v)
        })
    }

    /// Drops every record, keeping the allocations.
    pub fn clear(&mut self) {
        self.topics.clear();
        self.values.clear();
    }
}

impl Recorder {
    /// Creates the file (truncating), writes header + metadata record, registers the fixed
    /// topics and starts the writer thread. zstd-compressed chunks.
    ///
    /// The metadata is checked before the file is touched, so a bad `extra` key leaves no file;
    /// everything up to here runs on the calling thread, so its errors come back from `create`.
    pub fn create(path: &Path, meta: &RunMetadata) -> Result<Self, RecordError> {
        Self::create_with_live(path, meta, None)
    }

    /// [`Self::create`], also publishing every channel and message on the live server of
    /// `live` (see `live`): the file's bytes are the same with or without it.
    pub fn create_with_live(
        path: &Path,
        meta: &RunMetadata,
        live: Option<LiveSink>,
    ) -> Result<Self, RecordError> {
        let metadata = metadata_map(meta)?;
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            what: "creating the file",
            source,
        })?;
        let bytes = Arc::new(AtomicU64::new(0));
        let salvage = super::salvage::Salvage::new(&file, Arc::clone(&bytes));
        let sink = Sink::new(file, Arc::clone(&bytes));
        // No zstd worker threads: the writer thread compresses, the solver owns the rest.
        let mut writer = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // Level 9 instead of 3: 2-6% smaller on protobuf doubles for 0.2 s of the writer
            // thread per jiang2020 run (off the solver's thread; see README).
            .compression_level(9)
            .chunk_size(Some(CHUNK_SIZE))
            .compression_threads(0)
            .library(format!("hoopsim {}", meta.version))
            .create(sink)
            .map_err(|e| mcap_error(path, "writing the header".into(), e))?;
        let name = METADATA_NAME.to_string();
        writer
            .write_metadata(&Metadata { name, metadata })
            .map_err(|e| mcap_error(path, "writing the metadata record".into(), e))?;
        // The scenario file itself, byte for byte, as an attachment a viewer can open.
        if !meta.scenario_text.is_empty() {
            let attachment = mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: meta.scenario_path.clone(),
                media_type: "application/toml".into(),
                data: std::borrow::Cow::Borrowed(meta.scenario_text.as_bytes()),
            };
            writer
                .attach(&attachment)
                .map_err(|e| mcap_error(path, "writing the scenario attachment".into(), e))?;
        }
        let mut out = Output::new(writer, path);
        let mut twins = Vec::new();
        let sink = live.as_ref();
        let positions = out.add_channel(
            foxglove_channel::<foxglove::messages::PointCloud>(POSITIONS_TOPIC)
                .with_live(sink, &mut twins),
        )?;
        let events = RawChannel {
            topic: EVENTS_TOPIC.into(),
            schema_name: "events".into(),
            schema_encoding: "jsonschema",
            message_encoding: "json",
            schema: serde_json::to_vec(&events_schema()).map_err(RecordError::Json)?,
            metadata: BTreeMap::new(),
            live: None,
        };
        let events = out.add_channel(events.with_live(sink, &mut twins))?;
        let log = out.add_channel(
            foxglove_channel::<foxglove::messages::Log>(LOG_TOPIC).with_live(sink, &mut twins),
        )?;
        let state = Writer {
            out,
            scalars: Vec::new(),
            positions,
            events,
            log,
            json: Vec::new(),
            salvage,
            finishing: false,
        };

        let (tx, rx) = std::sync::mpsc::sync_channel(QUEUE_BATCHES);
        let (recycle_tx, recycled) = std::sync::mpsc::sync_channel(QUEUE_BATCHES + 2);
        let (ack_tx, acks) = std::sync::mpsc::channel();
        let shared = Arc::new(Shared::default());
        let worker_shared = Arc::clone(&shared);
        let worker = std::thread::Builder::new()
            .name("hoopsim-recorder".into())
            .spawn(move || {
                if let Err(e) = state.run(rx, ack_tx, recycle_tx) {
                    // Stored before the thread ends; the owner joins before reading it.
                    *lock(&worker_shared.error) = Some(e);
                    worker_shared.failed.store(true, Ordering::Release);
                }
            })
            .map_err(|source| RecordError::Io {
                path: path.to_path_buf(),
                what: "starting the writer thread",
                source,
            })?;
        Ok(Self {
            id: NEXT_RECORDER.fetch_add(1, Ordering::Relaxed),
            path: path.to_path_buf(),
            bytes,
            scalars: Vec::new(),
            json: Vec::new(),
            type_names: Vec::new(),
            batch: Batch::default(),
            tx: Some(tx),
            recycled,
            acks,
            unacked: 0,
            worker: Some(worker),
            shared,
            finished: false,
            live,
            twins,
            capture: None,
        })
    }

    /// Whether a live client is subscribed to any topic of this recorder now.
    pub fn live_subscribed(&self) -> bool {
        self.twins.iter().any(live::subscribed)
    }

    /// Registers a scalar topic: a protobuf message `hoopsim.<TypeName>` of doubles, `t`
    /// (simulated time \[s\]) then `fields` in order (see `proto`). `fields` are (name,
    /// description) pairs; the description carries the unit, e.g.
    /// `("kinetic", "kinetic energy [J]")`, and is stored in the channel's metadata under the
    /// field's name ("t" maps to "simulated time [s]").
    ///
    /// The topic may be any string without control characters (quotes, backslashes and
    /// non-ASCII letters are fine: the type name is derived with [`proto::type_name_of`]);
    /// it may be registered once. Field names must be distinct protobuf identifiers and not
    /// "t".
    pub fn add_scalar_topic(
        &mut self,
        topic: &str,
        fields: &[(&str, &str)],
    ) -> Result<TopicId, RecordError> {
        let invalid = |reason| RecordError::InvalidTopic {
            topic: topic.to_string(),
            reason,
        };
        check_topic_name(topic)?;
        self.check_free(topic)?;
        let mut metadata = BTreeMap::new();
        metadata.insert(
            proto::TIME_FIELD.to_string(),
            "simulated time [s]".to_string(),
        );
        for &(name, description) in fields {
            proto::check_field_name(name).map_err(invalid)?;
            if metadata
                .insert(name.to_string(), description.to_string())
                .is_some()
            {
                return Err(invalid("field names must be distinct"));
            }
        }
        let index = u32::try_from(self.scalars.len()).map_err(|_| invalid("too many topics"))?;
        let type_name = self.unique_type_name(topic);
        let names: Vec<&str> = fields.iter().map(|f| f.0).collect();
        let schema = proto::scalar_descriptor(&type_name, &names);
        let channel = RawChannel {
            topic: topic.to_string(),
            schema_name: format!("{}.{type_name}", proto::PACKAGE),
            schema_encoding: "protobuf",
            message_encoding: "protobuf",
            schema,
            metadata,
            live: None,
        };
        let channel = channel.with_live(self.live.as_ref(), &mut self.twins);
        self.push(Command::AddScalar(channel))?;
        self.scalars.push((topic.to_string(), fields.len()));
        self.type_names.push(type_name);
        Ok(TopicId {
            recorder: self.id,
            index,
        })
    }

    /// [`proto::type_name_of`] the topic, with "_2", "_3", ... appended when another topic
    /// of this recorder already maps to it, so every schema names its own type.
    fn unique_type_name(&self, topic: &str) -> String {
        let base = proto::type_name_of(topic);
        let mut name = base.clone();
        let mut k = 1;
        while self.type_names.contains(&name) {
            k += 1;
            name = format!("{base}_{k}");
        }
        name
    }

    /// Stores `data` as an MCAP attachment (times 0, so reruns give the same bytes), e.g.
    /// the scenario file. Attachments sit between chunks, so this closes the open chunk.
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), RecordError> {
        self.push(Command::Attach {
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: data.to_vec(),
        })
    }

    /// Refuses a topic that is already registered.
    fn check_free(&self, topic: &str) -> Result<(), RecordError> {
        let taken = [POSITIONS_TOPIC, EVENTS_TOPIC, LOG_TOPIC].contains(&topic)
            || self.scalars.iter().any(|s| s.0 == topic)
            || self.json.iter().any(|c| c == topic);
        if taken {
            return Err(RecordError::DuplicateTopic(topic.to_string()));
        }
        Ok(())
    }

    /// Registers a JSON topic with a given schema (name and jsonschema text). Its messages
    /// carry their own timestamps and no `"t"` field; the caller builds the JSON
    /// ([`Self::write_raw`]) or hands over a builder ([`Self::write_with`]).
    pub fn add_json_topic(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: &str,
    ) -> Result<RawTopicId, RecordError> {
        self.add_raw_topic(RawChannel {
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            schema_encoding: "jsonschema",
            message_encoding: "json",
            schema: schema.as_bytes().to_vec(),
            metadata: BTreeMap::new(),
            live: None,
        })
    }

    /// Registers a topic of the Foxglove message type `T` (e.g.
    /// `foxglove::messages::SceneUpdate`): its protobuf schema from the `foxglove` crate,
    /// message encoding "protobuf". The caller encodes each message ([`Self::write_with`]).
    pub fn add_foxglove_topic<T: foxglove::Encode>(
        &mut self,
        topic: &str,
    ) -> Result<RawTopicId, RecordError> {
        self.add_raw_topic(foxglove_channel::<T>(topic))
    }

    fn add_raw_topic(&mut self, channel: RawChannel) -> Result<RawTopicId, RecordError> {
        let topic = channel.topic.clone();
        check_topic_name(&topic)?;
        self.check_free(&topic)?;
        let channel = channel.with_live(self.live.as_ref(), &mut self.twins);
        let index = u32::try_from(self.json.len()).map_err(|_| RecordError::InvalidTopic {
            topic: topic.clone(),
            reason: "too many topics",
        })?;
        self.push(Command::AddRaw(channel))?;
        self.json.push(topic);
        Ok(RawTopicId {
            recorder: self.id,
            index,
        })
    }

    /// The index of a JSON topic of this recorder.
    fn json_index(&self, topic: RawTopicId) -> Result<u32, RecordError> {
        if topic.recorder == self.id && (topic.index as usize) < self.json.len() {
            Ok(topic.index)
        } else {
            Err(RecordError::UnknownTopic(TopicId {
                recorder: topic.recorder,
                index: topic.index,
            }))
        }
    }

    /// Writes `message` (one complete message in the topic's encoding, not checked) on a
    /// topic of [`Self::add_json_topic`] or [`Self::add_foxglove_topic`], stamped `t_sim`.
    pub fn write_raw(
        &mut self,
        topic: RawTopicId,
        t_sim: f64,
        message: &[u8],
    ) -> Result<(), RecordError> {
        let topic = self.json_index(topic)?;
        let start = self.batch.bytes.len();
        self.batch.bytes.extend_from_slice(message);
        self.push(Command::Raw {
            topic,
            t: t_sim,
            start,
            len: message.len(),
        })
    }

    /// Writes the message that `encode` appends to the (empty) buffer it is given, on a
    /// topic of [`Self::add_json_topic`] or [`Self::add_foxglove_topic`], stamped with
    /// `t_sim`. `encode` runs on the writer thread, so the caller only moves the numbers it
    /// needs into the closure (a scene update: positions and tensions) and the encoding
    /// costs the simulation nothing.
    ///
    /// `holds` is what the closure's captured data weighs [bytes]: it counts towards the
    /// batch limits like the numbers of a scalar record, so the queue's memory stays
    /// bounded while several such messages share one batch (one send, one wake-up of the
    /// writer, per batch instead of per message).
    pub fn write_with(
        &mut self,
        topic: RawTopicId,
        t_sim: f64,
        holds: usize,
        encode: impl FnOnce(&mut Vec<u8>) + Send + 'static,
    ) -> Result<(), RecordError> {
        let topic = self.json_index(topic)?;
        self.batch.held += holds;
        self.push(Command::Encode {
            topic,
            t: t_sim,
            encode: Box::new(encode),
        })
    }

    /// Writes a metadata record (e.g. the net topology, the run summary). Metadata records
    /// sit between chunks, so this closes the open chunk first.
    pub fn write_metadata(
        &mut self,
        name: &str,
        metadata: BTreeMap<String, String>,
    ) -> Result<(), RecordError> {
        self.push(Command::Metadata {
            name: name.to_string(),
            metadata,
        })
    }

    /// Writes one message `t = t_sim, field_i = values[i], ...` stamped with `t_sim`.
    ///
    /// `values.len()` must equal the field count (else [`RecordError::FieldCount`]); non-finite
    /// values are stored as they are (protobuf doubles hold NaN and infinities).
    pub fn write_scalars(
        &mut self,
        topic: TopicId,
        t_sim: f64,
        values: &[f64],
    ) -> Result<(), RecordError> {
        let (name, expected) = match self.scalars.get(topic.index as usize) {
            Some(s) if topic.recorder == self.id => s,
            _ => return Err(RecordError::UnknownTopic(topic)),
        };
        let got = values.len();
        if *expected != got {
            return Err(RecordError::FieldCount {
                topic: name.clone(),
                expected: *expected,
                got,
            });
        }
        if let Some(held) = self.capture.as_mut() {
            held.push(topic, values);
            return Ok(());
        }
        let start = self.batch.nums.len();
        self.batch.nums.extend_from_slice(values);
        self.push(Command::Scalars {
            topic: topic.index,
            t: t_sim,
            start,
            len: got,
        })
    }

    /// From now until [`Recorder::end_capture`], [`Recorder::write_scalars`] checks its
    /// arguments and holds the values back instead of writing them: the run loop samples
    /// the state at the steps around a grid time and writes the interpolated record
    /// (`solver::grid`).
    pub fn begin_capture(&mut self) {
        self.capture = Some(HeldRecords::default());
    }

    /// The scalar records held back since [`Recorder::begin_capture`] (topic and values, in
    /// call order); writing goes on as usual.
    pub fn end_capture(&mut self) -> HeldRecords {
        self.capture.take().unwrap_or_default()
    }

    /// Node positions snapshot on "/net/positions" \[m\]: a foxglove.PointCloud (x, y, z as
    /// FLOAT32 and the tension bin of each node, see [`scene::point_cloud`]) stamped
    /// `t_sim`. `bins` has one entry per node ([`scene::node_tension_bins`]); missing
    /// entries are 0 (slack).
    pub fn write_positions(
        &mut self,
        t_sim: f64,
        positions: &[[f64; 3]],
        bins: &[u8],
    ) -> Result<(), RecordError> {
        let start = self.batch.nums.len();
        self.batch.nums.extend(positions.iter().flatten());
        let at = self.batch.bytes.len();
        let n = positions.len();
        self.batch
            .bytes
            .extend((0..n).map(|i| bins.get(i).copied().unwrap_or(0)));
        self.push(Command::Positions {
            t: t_sim,
            start,
            len: n * 3,
            bins: at,
        })
    }

    /// Event on "/events": `{"t": t, "level": "info"|"warning"|"error", "message": "..."}`
    /// (JSON built by serde_json), and the same event as a foxglove.Log message on "/log"
    /// (protobuf; level INFO = 2, WARNING = 3, ERROR = 4; name "hoopsim").
    pub fn log_event(
        &mut self,
        t_sim: f64,
        level: EventLevel,
        message: &str,
    ) -> Result<(), RecordError> {
        self.push(Command::Event {
            t: t_sim,
            level,
            message: message.to_string(),
        })
    }

    /// Ends the current chunk and hands all bytes to the OS, so a reader of a killed run sees
    /// everything written so far (no fsync: it survives the process, not a power cut).
    ///
    /// A round trip: it returns once the writer thread has written and flushed everything
    /// recorded before the call (or with the writer's error), so "flushed" means on disk for
    /// a killed process, as with an inline writer. Each flush closes a chunk, so call it at
    /// checkpoints (every few hundred steps or seconds), not every step: tiny chunks compress
    /// poorly and bloat the index. Where nothing waits on the bytes being written (no
    /// checkpoint to write after them), [`Self::flush_behind`] does the same without the
    /// wait.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.flush_behind()?;
        while self.unacked > 0 {
            match self.acks.recv() {
                Ok(()) => self.unacked -= 1,
                Err(_) => return Err(self.failure()),
            }
        }
        Ok(())
    }

    /// Asks the writer thread to end the current chunk and hand all bytes to the OS, and
    /// returns at once: the writer does it as soon as it has written what came before, while
    /// the simulation goes on (waiting for it cost jiang2020's run about 2 %: the writer
    /// compresses the chunk first). A killed process loses what the writer had not reached,
    /// as with [`Self::flush`] called a moment later; a writer error surfaces at the next
    /// call.
    pub fn flush_behind(&mut self) -> Result<(), RecordError> {
        self.push(Command::Flush)?;
        self.send()?;
        self.unacked += 1;
        while self.unacked > 0 && self.acks.try_recv().is_ok() {
            self.unacked -= 1;
        }
        Ok(())
    }

    /// Writes the summary/index and closes the file, waiting for the writer thread; consuming
    /// `self` makes a second finish impossible, and `Drop` then does nothing.
    pub fn finish(mut self) -> Result<(), RecordError> {
        self.finished = true;
        self.push(Command::Finish)?;
        self.send()?;
        self.tx = None;
        let joined = self.worker.take().map(JoinHandle::join);
        if let Some(e) = lock(&self.shared.error).take() {
            return Err(e);
        }
        match joined {
            Some(Err(payload)) => Err(self.panicked(&*payload)),
            _ => Ok(()),
        }
    }

    /// Bytes handed to the file so far, for a run summary. Exact after `flush`; in between it
    /// lags by what the writer thread and the open chunk's compressor still hold.
    pub fn bytes_written(&self) -> u64 {
        self.bytes.load(Ordering::Relaxed)
    }

    /// The file being written, for messages that point the user at it.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Queues a command, sending the batch when it is full. Fails with the writer's error
    /// once the writer has stopped.
    fn push(&mut self, command: Command) -> Result<(), RecordError> {
        if self.tx.is_none() {
            return Err(self.stopped());
        }
        if self.shared.failed.load(Ordering::Acquire) {
            return Err(self.failure());
        }
        self.batch.commands.push(command);
        if self.batch.full() {
            self.send()?;
        }
        Ok(())
    }

    /// Sends the open batch (blocking while the queue is full) and starts a new one from a
    /// recycled batch when there is one.
    fn send(&mut self) -> Result<(), RecordError> {
        if self.batch.commands.is_empty() {
            return Ok(());
        }
        let Some(tx) = &self.tx else {
            return Err(self.stopped());
        };
        let fresh = self.recycled.try_recv().unwrap_or_default();
        let batch = std::mem::replace(&mut self.batch, fresh);
        match tx.send(batch) {
            Ok(()) => Ok(()),
            Err(_) => Err(self.failure()),
        }
    }

    /// The writer has stopped: joins it and returns its error (once; later calls get
    /// [`Self::stopped`]), or the panic that ended it.
    fn failure(&mut self) -> RecordError {
        self.tx = None;
        let joined = self.worker.take().map(JoinHandle::join);
        if let Some(e) = lock(&self.shared.error).take() {
            return e;
        }
        match joined {
            Some(Err(payload)) => self.panicked(&*payload),
            _ => self.stopped(),
        }
    }

    fn stopped(&self) -> RecordError {
        RecordError::Writer {
            path: self.path.clone(),
            reason: "stopped after an earlier error".into(),
        }
    }

    fn panicked(&self, payload: &(dyn std::any::Any + Send)) -> RecordError {
        let message = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(no message)".into());
        RecordError::Writer {
            path: self.path.clone(),
            reason: format!("panicked: {message}"),
        }
    }
}

impl Drop for Recorder {
    /// Finishes a file whose owner never called `finish` (e.g. unwinding from a panic): sends
    /// what is queued, closes the channel (the writer then writes the summary) and waits.
    fn drop(&mut self) {
        if !self.finished {
            let _ = self.send();
            self.tx = None;
            if let Some(worker) = self.worker.take() {
                let _ = worker.join();
            }
        }
    }
}

/// Locks a mutex whose data stays valid even if a holder panicked.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// One registered MCAP channel, its next sequence number and its live twin.
struct Channel {
    id: u16,
    topic: String,
    sequence: u32,
    live: Option<LiveChannel>,
}

/// The writer thread's state: the MCAP output and the topic tables.
struct Writer {
    out: Output,
    scalars: Vec<Channel>,
    positions: Channel,
    events: Channel,
    log: Channel,
    json: Vec<Channel>,
    /// Closes the file at its last flush after a write error (see `salvage`).
    salvage: super::salvage::Salvage,
    /// Set once `finish` has been called on the mcap writer.
    finishing: bool,
}

/// What to do after a command.
enum Next {
    Continue,
    Stop,
}

impl Writer {
    /// The writer thread: applies batches in order until `Finish` or until the owner drops
    /// the channel (then it finishes the file too). The first error ends it: the file is
    /// then finished if the writer still can, else cut back to its last flush and closed
    /// there (`salvage`), and the error says which.
    fn run(
        mut self,
        rx: Receiver<Batch>,
        acks: Sender<()>,
        recycle: SyncSender<Batch>,
    ) -> Result<(), RecordError> {
        let Err(e) = self.apply_all(rx, acks, recycle) else {
            return Ok(());
        };
        let Writer {
            mut out,
            salvage,
            finishing,
            ..
        } = self;
        // A writer that failed outside `finish` (not on I/O) may still finish the file
        // whole. After a failed `finish` it must not be asked again: mcap's second
        // `finish` returns the first one's summary without writing it.
        if !finishing && out.writer.finish().is_ok() {
            return Err(e);
        }
        let path = out.path.clone();
        // The mcap writer's own drop would try to finish again: let it, before the cut.
        drop(out);
        Err(salvage.close(&path, e))
    }

    fn apply_all(
        &mut self,
        rx: Receiver<Batch>,
        acks: Sender<()>,
        recycle: SyncSender<Batch>,
    ) -> Result<(), RecordError> {
        while let Ok(mut batch) = rx.recv() {
            let mut commands = std::mem::take(&mut batch.commands);
            for command in commands.drain(..) {
                if let Next::Stop = self.apply(command, &batch, &acks)? {
                    return Ok(());
                }
            }
            batch.commands = commands;
            batch.nums.clear();
            batch.bytes.clear();
            batch.held = 0;
            let _ = recycle.try_send(batch);
        }
        self.finish()
    }

    fn apply(
        &mut self,
        command: Command,
        batch: &Batch,
        acks: &Sender<()>,
    ) -> Result<Next, RecordError> {
        match command {
            Command::AddScalar(raw) => {
                let channel = self.out.add_channel(raw)?;
                self.scalars.push(channel);
            }
            Command::AddRaw(raw) => {
                let channel = self.out.add_channel(raw)?;
                self.json.push(channel);
            }
            Command::Attach {
                name,
                media_type,
                data,
            } => {
                let out = &mut self.out;
                let what = format!("writing the attachment {name:?}");
                let attachment = mcap::Attachment {
                    log_time: 0,
                    create_time: 0,
                    name,
                    media_type,
                    data: std::borrow::Cow::Owned(data),
                };
                out.writer
                    .attach(&attachment)
                    .map_err(|e| mcap_error(&out.path, what, e))?;
            }
            Command::Scalars {
                topic,
                t,
                start,
                len,
            } => {
                let values = &batch.nums[start..start + len];
                self.out.buf.clear();
                proto::encode_scalars(&mut self.out.buf, t, values);
                self.out.emit(&mut self.scalars[topic as usize], t)?;
            }
            Command::Positions {
                t,
                start,
                len,
                bins,
            } => {
                let nodes: Vec<[f64; 3]> = batch.nums[start..start + len]
                    .chunks_exact(3)
                    .map(|c| [c[0], c[1], c[2]])
                    .collect();
                let bins = &batch.bytes[bins..bins + len / 3];
                self.out.buf.clear();
                let cloud = scene::point_cloud(t, &nodes, bins);
                prost::Message::encode(&cloud, &mut self.out.buf)
                    .map_err(|e| self.out.encode_error(POSITIONS_TOPIC, e))?;
                self.out.emit(&mut self.positions, t)?;
            }
            Command::Raw {
                topic,
                t,
                start,
                len,
            } => {
                self.out.buf.clear();
                self.out
                    .buf
                    .extend_from_slice(&batch.bytes[start..start + len]);
                self.out.emit(&mut self.json[topic as usize], t)?;
            }
            Command::Encode { topic, t, encode } => {
                self.out.buf.clear();
                encode(&mut self.out.buf);
                self.out.emit(&mut self.json[topic as usize], t)?;
            }
            Command::Event { t, level, message } => self.event(t, level, &message)?,
            Command::Metadata { name, metadata } => {
                let out = &mut self.out;
                let what = format!("writing the metadata record {name:?}");
                out.writer
                    .write_metadata(&Metadata { name, metadata })
                    .map_err(|e| mcap_error(&out.path, what, e))?;
            }
            Command::Flush => {
                let out = &mut self.out;
                out.writer
                    .flush()
                    .map_err(|e| mcap_error(&out.path, "flushing".into(), e))?;
                self.salvage.mark();
                // The owner waits for this; if it is gone there is no one to tell.
                let _ = acks.send(());
            }
            Command::Finish => {
                self.finish()?;
                return Ok(Next::Stop);
            }
        }
        Ok(Next::Continue)
    }

    fn event(&mut self, t_sim: f64, level: EventLevel, message: &str) -> Result<(), RecordError> {
        let buf = self.out.begin(t_sim)?;
        buf.extend_from_slice(format!(",\"level\":\"{}\",\"message\":", level.as_str()).as_bytes());
        serde_json::to_writer(&mut *buf, message).map_err(RecordError::Json)?;
        buf.push(b'}');
        self.out.emit(&mut self.events, t_sim)?;

        let log = foxglove::messages::Log {
            timestamp: Some(scene::timestamp(t_sim)),
            level: match level {
                EventLevel::Info => foxglove::messages::log::Level::Info,
                EventLevel::Warning => foxglove::messages::log::Level::Warning,
                EventLevel::Error => foxglove::messages::log::Level::Error,
            } as i32,
            message: message.to_string(),
            name: "hoopsim".into(),
            file: String::new(),
            line: 0,
        };
        self.out.buf.clear();
        prost::Message::encode(&log, &mut self.out.buf)
            .map_err(|e| self.out.encode_error(LOG_TOPIC, e))?;
        self.out.emit(&mut self.log, t_sim)
    }

    fn finish(&mut self) -> Result<(), RecordError> {
        self.finishing = true;
        let out = &mut self.out;
        let summary = out.writer.finish();
        summary
            .map(drop)
            .map_err(|e| mcap_error(&out.path, "writing the summary".into(), e))
    }
}

/// The writing half of the writer thread, apart from the topic tables so a message can be
/// built while its topic is borrowed.
struct Output {
    writer: mcap::Writer<Sink>,
    path: PathBuf,
    /// Reused message buffer.
    buf: Vec<u8>,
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

    /// Registers the schema and the channel of `raw`.
    fn add_channel(&mut self, raw: RawChannel) -> Result<Channel, RecordError> {
        let topic = raw.topic;
        let fail = |e| mcap_error(&self.path, format!("registering topic {topic:?}"), e);
        let writer = &mut self.writer;
        let schema_id = writer
            .add_schema(&raw.schema_name, raw.schema_encoding, &raw.schema)
            .map_err(fail)?;
        let id = writer
            .add_channel(schema_id, &topic, raw.message_encoding, &raw.metadata)
            .map_err(fail)?;
        Ok(Channel {
            id,
            topic,
            sequence: 0,
            live: raw.live,
        })
    }

    /// A protobuf encoding failure (not expected: the buffer grows as needed).
    fn encode_error(&self, topic: &str, e: prost::EncodeError) -> RecordError {
        RecordError::Writer {
            path: self.path.clone(),
            reason: format!("could not encode a message on {topic}: {e}"),
        }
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
        // The same bytes and log time to the live view's subscribers, if any (never
        // blocking: see `live`).
        if let Some(twin) = &channel.live {
            live::publish(twin, &self.buf, time);
        }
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

/// The channel of a Foxglove message type: the `foxglove` crate's schema (name, encoding
/// "protobuf", descriptor) and message encoding.
fn foxglove_channel<T: foxglove::Encode>(topic: &str) -> RawChannel {
    let schema = T::get_schema().expect("every foxglove message type has a schema");
    RawChannel {
        topic: topic.to_string(),
        schema_name: schema.name,
        schema_encoding: "protobuf",
        message_encoding: "protobuf",
        schema: schema.data.into_owned(),
        metadata: BTreeMap::new(),
        live: None,
    }
}

/// Refuses an empty topic, one without a name after the slashes, or one with a control
/// character (a viewer would show it garbled or not at all); every other string is a
/// valid MCAP topic and is stored as given.
pub fn check_topic_name(topic: &str) -> Result<(), RecordError> {
    let invalid = |reason| RecordError::InvalidTopic {
        topic: topic.to_string(),
        reason,
    };
    if topic.trim_matches('/').is_empty() {
        return Err(invalid("the topic has no name"));
    }
    if topic.chars().any(char::is_control) {
        return Err(invalid("topic names must not contain control characters"));
    }
    Ok(())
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
