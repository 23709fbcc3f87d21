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
//! Messages are JSON built by hand into one reused buffer on the writer thread (field
//! names are escaped once, at registration).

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

use super::{
    CHUNK_SIZE, EVENTS_TOPIC, EventLevel, LOG_SCHEMA, LOG_TOPIC, METADATA_NAME, POSITIONS_TOPIC,
    RESERVED_METADATA_KEYS, RecordError, RunMetadata, sim_time_ns,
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

/// An encoder run on the writer thread: appends one complete JSON document to the buffer.
pub type JsonEncoder = Box<dyn FnOnce(&mut Vec<u8>) + Send>;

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
    /// Registers a scalar topic: channel, schema and the JSON-escaped field names.
    AddScalar {
        topic: String,
        schema_name: String,
        schema: Vec<u8>,
        keys: Vec<String>,
    },
    /// Registers a JSON topic with a given schema.
    AddJson {
        topic: String,
        schema_name: String,
        schema: Vec<u8>,
    },
    /// `write_scalars`: values in `nums[start..start + len]`.
    Scalars {
        topic: u32,
        t: f64,
        start: usize,
        len: usize,
    },
    /// `write_positions`: x, y, z of every node in `nums[start..start + len]`.
    Positions { t: f64, start: usize, len: usize },
    /// `write_json`: the document in `bytes[start..start + len]`.
    Json {
        topic: u32,
        t: f64,
        start: usize,
        len: usize,
    },
    /// `write_json_with`: the document is built by `encode` on the writer thread.
    Encode {
        topic: u32,
        t: f64,
        encode: JsonEncoder,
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

/// Commands and the arenas they index, sent to the writer as one unit.
#[derive(Default)]
struct Batch {
    commands: Vec<Command>,
    nums: Vec<f64>,
    bytes: Vec<u8>,
}

impl Batch {
    /// Whether the batch should go now (see [`BATCH_COMMANDS`], [`BATCH_BYTES`]).
    fn full(&self) -> bool {
        self.commands.len() >= BATCH_COMMANDS
            || self.nums.len() * 8 + self.bytes.len() >= BATCH_BYTES
    }
}

/// What both threads see: the writer's first error, kept for the next call of the owner.
#[derive(Default)]
struct Shared {
    failed: AtomicBool,
    error: Mutex<Option<RecordError>>,
}

/// Records one simulation run into an MCAP file (JSON messages, zstd chunks, indexed), the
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
    /// Topic names of the JSON topics.
    json: Vec<String>,
    /// The batch being filled.
    batch: Batch,
    /// To the writer; `None` once the writer has stopped (after an error) or finished.
    tx: Option<SyncSender<Batch>>,
    /// Emptied batches coming back for reuse.
    recycled: Receiver<Batch>,
    /// One `()` per completed flush.
    acks: Receiver<()>,
    worker: Option<JoinHandle<()>>,
    shared: Arc<Shared>,
    /// Set by `finish`, so `Drop` does not finish a second time.
    finished: bool,
}

impl Recorder {
    /// Creates the file (truncating), writes header + metadata record, registers the fixed
    /// topics and starts the writer thread. zstd-compressed chunks.
    ///
    /// The metadata is checked before the file is touched, so a bad `extra` key leaves no file;
    /// everything up to here runs on the calling thread, so its errors come back from `create`.
    pub fn create(path: &Path, meta: &RunMetadata) -> Result<Self, RecordError> {
        let metadata = metadata_map(meta)?;
        let file = File::create(path).map_err(|source| RecordError::Io {
            path: path.to_path_buf(),
            what: "creating the file",
            source,
        })?;
        let bytes = Arc::new(AtomicU64::new(0));
        let sink = Sink::new(file, Arc::clone(&bytes));
        // No zstd worker threads: the writer thread compresses, the solver owns the rest.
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
        let state = Writer {
            out,
            scalars: Vec::new(),
            positions,
            events,
            log,
            json: Vec::new(),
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
            batch: Batch::default(),
            tx: Some(tx),
            recycled,
            acks,
            worker: Some(worker),
            shared,
            finished: false,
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
        let schema_name = schema_name(topic)?;
        let schema = serde_json::to_vec(&schema).map_err(RecordError::Json)?;
        let keys = fields
            .iter()
            .map(|f| Value::from(f.0).to_string())
            .collect();
        self.push(Command::AddScalar {
            topic: topic.to_string(),
            schema_name,
            schema,
            keys,
        })?;
        self.scalars.push((topic.to_string(), fields.len()));
        Ok(TopicId {
            recorder: self.id,
            index,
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

    /// Registers a JSON topic with a given schema (name and jsonschema text), for messages
    /// of an external format such as foxglove.SceneUpdate. Such messages carry their own
    /// timestamps and no `"t"` field; the caller builds the JSON ([`Self::write_json`]) or
    /// hands over a builder ([`Self::write_json_with`]).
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
        self.push(Command::AddJson {
            topic: topic.to_string(),
            schema_name: schema_name.to_string(),
            schema: schema.as_bytes().to_vec(),
        })?;
        self.json.push(topic.to_string());
        Ok(JsonTopicId {
            recorder: self.id,
            index,
        })
    }

    /// The index of a JSON topic of this recorder.
    fn json_index(&self, topic: JsonTopicId) -> Result<u32, RecordError> {
        if topic.recorder == self.id && (topic.index as usize) < self.json.len() {
            Ok(topic.index)
        } else {
            Err(RecordError::UnknownTopic(TopicId {
                recorder: topic.recorder,
                index: topic.index,
            }))
        }
    }

    /// Writes `json` (one complete JSON document, not checked) on a topic of
    /// [`Self::add_json_topic`], stamped with `t_sim`.
    pub fn write_json(
        &mut self,
        topic: JsonTopicId,
        t_sim: f64,
        json: &[u8],
    ) -> Result<(), RecordError> {
        let topic = self.json_index(topic)?;
        let start = self.batch.bytes.len();
        self.batch.bytes.extend_from_slice(json);
        self.push(Command::Json {
            topic,
            t: t_sim,
            start,
            len: json.len(),
        })
    }

    /// Writes the JSON document that `encode` appends to the (empty) buffer it is given, on
    /// a topic of [`Self::add_json_topic`], stamped with `t_sim`. `encode` runs on the writer
    /// thread, so the caller only moves the numbers it needs into the closure (a scene
    /// update: positions and tensions) and the encoding costs the simulation nothing.
    ///
    /// The closure's data is not counted by the batch limits, so the batch is sent at once:
    /// at most one such message per batch keeps the queue's memory bounded.
    pub fn write_json_with(
        &mut self,
        topic: JsonTopicId,
        t_sim: f64,
        encode: impl FnOnce(&mut Vec<u8>) + Send + 'static,
    ) -> Result<(), RecordError> {
        let topic = self.json_index(topic)?;
        self.push(Command::Encode {
            topic,
            t: t_sim,
            encode: Box::new(encode),
        })?;
        self.send()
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
        let start = self.batch.nums.len();
        self.batch.nums.extend_from_slice(values);
        self.push(Command::Scalars {
            topic: topic.index,
            t: t_sim,
            start,
            len: got,
        })
    }

    /// Node positions snapshot on "/net/positions":
    /// `{"t": t, "count": n, "positions": [x0, y0, z0, x1, ...]}` in metres.
    pub fn write_positions(
        &mut self,
        t_sim: f64,
        positions: &[[f64; 3]],
    ) -> Result<(), RecordError> {
        let start = self.batch.nums.len();
        self.batch.nums.extend(positions.iter().flatten());
        self.push(Command::Positions {
            t: t_sim,
            start,
            len: positions.len() * 3,
        })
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
    /// poorly and bloat the index.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.push(Command::Flush)?;
        self.send()?;
        match self.acks.recv() {
            Ok(()) => Ok(()),
            Err(_) => Err(self.failure()),
        }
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

/// The schema name of a topic: '/' replaced by '.', dots trimmed; an empty name is refused.
fn schema_name(topic: &str) -> Result<String, RecordError> {
    let name = topic.replace('/', ".").trim_matches('.').to_string();
    if name.is_empty() {
        return Err(RecordError::InvalidTopic {
            topic: topic.to_string(),
            reason: "the topic has no name",
        });
    }
    Ok(name)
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

/// The writer thread's state: the MCAP output and the topic tables.
struct Writer {
    out: Output,
    scalars: Vec<ScalarTopic>,
    positions: Channel,
    events: Channel,
    log: Channel,
    json: Vec<Channel>,
}

/// What to do after a command.
enum Next {
    Continue,
    Stop,
}

impl Writer {
    /// The writer thread: applies batches in order until `Finish` or until the owner drops
    /// the channel (then it finishes the file too). The first error ends it.
    fn run(
        mut self,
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
            Command::AddScalar {
                topic,
                schema_name,
                schema,
                keys,
            } => {
                let channel = self.out.add_raw_channel(&topic, &schema_name, &schema)?;
                self.scalars.push(ScalarTopic { channel, keys });
            }
            Command::AddJson {
                topic,
                schema_name,
                schema,
            } => {
                let channel = self.out.add_raw_channel(&topic, &schema_name, &schema)?;
                self.json.push(channel);
            }
            Command::Scalars {
                topic,
                t,
                start,
                len,
            } => {
                let scalar = &mut self.scalars[topic as usize];
                let values = &batch.nums[start..start + len];
                let buf = self.out.begin(t)?;
                for (key, &value) in scalar.keys.iter().zip(values) {
                    buf.push(b',');
                    buf.extend_from_slice(key.as_bytes());
                    buf.push(b':');
                    push_f64(buf, value)?;
                }
                buf.push(b'}');
                self.out.emit(&mut scalar.channel, t)?;
            }
            Command::Positions { t, start, len } => {
                let values = &batch.nums[start..start + len];
                let buf = self.out.begin(t)?;
                buf.extend_from_slice(format!(",\"count\":{},\"positions\":[", len / 3).as_bytes());
                for (i, &coordinate) in values.iter().enumerate() {
                    if i > 0 {
                        buf.push(b',');
                    }
                    push_f64(buf, coordinate)?;
                }
                buf.extend_from_slice(b"]}");
                self.out.emit(&mut self.positions, t)?;
            }
            Command::Json {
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

    fn finish(&mut self) -> Result<(), RecordError> {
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

    /// Registers a "jsonschema" schema named after `topic` and a "json" channel using it.
    fn add_channel(&mut self, topic: &str, schema: &Value) -> Result<Channel, RecordError> {
        let name = schema_name(topic)?;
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
