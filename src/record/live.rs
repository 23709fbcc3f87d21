//! The live view (`hoopsim run --live [ADDR]`): a Foxglove WebSocket server that publishes
//! the run's topics while it goes on, so a long deployment can be watched in Foxglove
//! (Open connection -> Foxglove WebSocket -> `ws://ADDR`).
//!
//! # Same topics, same bytes
//!
//! Every channel the [`Recorder`](super::Recorder) registers is also created in the live
//! server's context with the same topic, message encoding, schema (name, encoding,
//! descriptor) and channel metadata; every message the writer thread encodes for the MCAP
//! file is handed, as the same bytes with the same log time (simulated time in ns), to the
//! server. Nothing is encoded twice and nothing of it runs on the simulation thread.
//!
//! # What it costs and what it never does
//!
//! - Nobody subscribed: publishing a message is one check of the channel's subscriber set
//!   (the `foxglove` crate's `RawChannel::has_sinks`), on the writer thread; the
//!   simulation thread does exactly what it does for the recording alone. The live view
//!   needs the recording (`--live` with `--no-record` is refused): it publishes what the
//!   writer thread encodes for the file.
//! - A slow client never stalls the run: the crate queues data messages per client in a
//!   bounded queue of [`CLIENT_BACKLOG`] messages and, when it is full, drops the oldest
//!   (`try_send`, never a blocking send). A client that also lets its control queue
//!   (advertisements, status) fill is disconnected by the crate.
//! - The MCAP file does not depend on the live view: the writer performs the same file
//!   operations with or without it (a test compares the files byte for byte).
//!
//! # Protocol
//!
//! The crate (0.30.3) negotiates the WebSocket subprotocols `foxglove.sdk.v1` (channel
//! advertisements with inline schemas, the Foxglove WebSocket protocol v1 messages) and
//! `foxglove.sdk.v1.1` (schemas in a connection-scoped table); a client offering only the
//! older name `foxglove.websocket.v1` is refused by the handshake (HTTP 400). Protobuf
//! schemas travel base64-encoded in the advertisement, JSON schemas as text.

use std::collections::BTreeMap;
use std::net::{SocketAddr, ToSocketAddrs};

/// Address of `--live` given without a value.
pub const DEFAULT_LIVE_ADDR: &str = "127.0.0.1:8765";

/// Data messages queued per client before the oldest are dropped (the crate's default,
/// set explicitly): a few seconds of a jiang2020 run's topics.
pub const CLIENT_BACKLOG: usize = 1024;

/// What can go wrong when starting the live view.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// The address does not name a host and port.
    #[error("address {addr:?}: {reason}")]
    Address {
        /// The address as given.
        addr: String,
        /// Why it was refused.
        reason: String,
    },
    /// The server could not listen there (port in use, no such local address ...).
    #[error("cannot serve the live view on {addr}: {reason}")]
    Bind {
        /// The address.
        addr: SocketAddr,
        /// The crate's error, with its OS error.
        reason: String,
    },
    /// This binary was built without the `live` cargo feature.
    #[error(
        "this hoopsim was built without the `live` cargo feature (cargo build --features live)"
    )]
    NotBuilt,
}

/// Parses `--live`'s ADDR: `HOST:PORT` with an IP address or a host name that resolves
/// locally (e.g. `localhost:8765`, `[::1]:9000`, `0.0.0.0:8765` to accept other machines);
/// port 0 picks a free port (the server reports the one it got).
pub fn parse_addr(addr: &str) -> Result<SocketAddr, LiveError> {
    let refuse = |reason: String| LiveError::Address {
        addr: addr.to_string(),
        reason,
    };
    if let Ok(a) = addr.parse::<SocketAddr>() {
        return Ok(a);
    }
    let Some((host, port)) = addr.rsplit_once(':') else {
        return Err(refuse(
            "must be HOST:PORT, e.g. 127.0.0.1:8765 (to give a scenario after --live, write --live=ADDR or put the scenario first)".into(),
        ));
    };
    if port.parse::<u16>().is_err() {
        return Err(refuse(format!("port {port:?} is not a number 0-65535")));
    }
    if host.is_empty() {
        return Err(refuse("the host is empty".into()));
    }
    match addr.to_socket_addrs() {
        Ok(mut found) => found
            .next()
            .ok_or_else(|| refuse(format!("host {host:?} has no address"))),
        Err(e) => Err(refuse(format!("host {host:?} does not resolve ({e})"))),
    }
}

/// A channel of the live server (an uninhabited type when the feature is off, so no code
/// path can hold one).
#[cfg(feature = "live")]
pub(crate) type LiveChannel = std::sync::Arc<foxglove::RawChannel>;
#[cfg(not(feature = "live"))]
pub(crate) enum LiveChannel {}

/// Hands one encoded message to the server's subscribers of `channel` (none: a check of
/// the subscriber set and nothing else). `log_time` is the simulated time in ns.
#[cfg(feature = "live")]
pub(crate) fn publish(channel: &LiveChannel, message: &[u8], log_time: u64) {
    if channel.has_sinks() {
        channel.log_with_meta(message, foxglove::PartialMetadata::with_log_time(log_time));
    }
}
#[cfg(not(feature = "live"))]
pub(crate) fn publish(channel: &LiveChannel, _: &[u8], _: u64) {
    match *channel {}
}

/// Whether a client is subscribed to `channel` now.
#[cfg(feature = "live")]
pub(crate) fn subscribed(channel: &LiveChannel) -> bool {
    channel.has_sinks()
}
#[cfg(not(feature = "live"))]
pub(crate) fn subscribed(channel: &LiveChannel) -> bool {
    match *channel {}
}

/// Where the [`Recorder`](super::Recorder) creates the live twins of its channels: the
/// server's context. Made only by [`LiveServer::sink`].
#[derive(Clone)]
pub struct LiveSink {
    #[cfg(feature = "live")]
    context: std::sync::Arc<foxglove::Context>,
    #[cfg(not(feature = "live"))]
    never: std::convert::Infallible,
}

impl std::fmt::Debug for LiveSink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveSink").finish_non_exhaustive()
    }
}

impl LiveSink {
    /// Creates the live twin of a recorded channel (advertised to connected clients at
    /// once) and stores it in `to.0` and `to.1` (the channel's slot and the recorder's list).
    #[cfg(feature = "live")]
    pub(crate) fn twin(
        &self,
        topic: &str,
        message_encoding: &str,
        schema: (&str, &str, &[u8]),
        metadata: &BTreeMap<String, String>,
        to: (&mut Option<LiveChannel>, &mut Vec<LiveChannel>),
    ) {
        let (name, encoding, data) = schema;
        let twin = self
            .context
            .channel_builder(topic)
            .message_encoding(message_encoding)
            .schema(foxglove::Schema::new(name, encoding, data.to_vec()))
            .metadata(metadata.clone())
            .build_raw()
            // The only error is a missing message encoding, and one is always given.
            .expect("a channel with a message encoding builds");
        to.1.push(std::sync::Arc::clone(&twin));
        *to.0 = Some(twin);
    }
    #[cfg(not(feature = "live"))]
    pub(crate) fn twin(
        &self,
        _: &str,
        _: &str,
        _: (&str, &str, &[u8]),
        _: &BTreeMap<String, String>,
        _: (&mut Option<LiveChannel>, &mut Vec<LiveChannel>),
    ) {
        match self.never {}
    }
}

/// The running live server. [`LiveServer::stop`] (or dropping it) shuts it down: the
/// listener closes, every client connection is closed and its tasks end.
pub struct LiveServer {
    #[cfg(feature = "live")]
    handle: Option<foxglove::WebSocketServerHandle>,
    #[cfg(feature = "live")]
    context: std::sync::Arc<foxglove::Context>,
    #[cfg(not(feature = "live"))]
    never: std::convert::Infallible,
    addr: SocketAddr,
}

impl LiveServer {
    /// Starts the server on `addr` (its own context and the crate's tokio runtime, whose
    /// threads sleep while no client is connected). Fails when the address cannot be bound.
    #[cfg(feature = "live")]
    pub fn start(addr: SocketAddr) -> Result<LiveServer, LiveError> {
        let context = foxglove::Context::new();
        let handle = context
            .websocket_server()
            .name(format!("hoopsim {}", crate::version::describe()))
            .bind(addr.ip().to_string(), addr.port())
            .message_backlog_size(CLIENT_BACKLOG)
            .start_blocking()
            .map_err(|e| LiveError::Bind {
                addr,
                reason: error_chain(&e),
            })?;
        let addr = SocketAddr::new(addr.ip(), handle.port());
        Ok(LiveServer {
            handle: Some(handle),
            context,
            addr,
        })
    }
    /// Refuses: the feature is off.
    #[cfg(not(feature = "live"))]
    pub fn start(_: SocketAddr) -> Result<LiveServer, LiveError> {
        Err(LiveError::NotBuilt)
    }

    /// The address it listens on (the port the OS picked for port 0).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The URL to open in Foxglove.
    pub fn url(&self) -> String {
        format!("ws://{}", self.addr)
    }

    /// Clients connected now.
    #[cfg(feature = "live")]
    pub fn clients(&self) -> usize {
        self.handle.as_ref().map_or(0, |h| h.client_count())
    }
    /// Clients connected now (none can be: no server exists without the feature).
    #[cfg(not(feature = "live"))]
    pub fn clients(&self) -> usize {
        match self.never {}
    }

    /// Where a recorder publishes.
    #[cfg(feature = "live")]
    pub fn sink(&self) -> LiveSink {
        LiveSink {
            context: std::sync::Arc::clone(&self.context),
        }
    }
    /// Where a recorder publishes (no server exists without the feature).
    #[cfg(not(feature = "live"))]
    pub fn sink(&self) -> LiveSink {
        match self.never {}
    }

    /// Shuts the server down and waits (at most [`STOP_WAIT`]) for its tasks to end: the
    /// clients get a close frame and the port is free when this returns.
    pub fn stop(mut self) {
        self.shutdown();
    }

    #[cfg(not(feature = "live"))]
    fn shutdown(&mut self) {}

    #[cfg(feature = "live")]
    fn shutdown(&mut self) {
        if let Some(handle) = self.handle.take() {
            let done = handle.stop();
            // `wait_blocking` must not run on a runtime thread; a helper thread keeps a
            // stuck task from holding up the end of the run.
            let (tx, rx) = std::sync::mpsc::channel();
            let waiter = std::thread::Builder::new()
                .name("hoopsim-live-stop".into())
                .spawn(move || {
                    done.wait_blocking();
                    let _ = tx.send(());
                });
            if waiter.is_ok() {
                let _ = rx.recv_timeout(STOP_WAIT);
            }
        }
    }
}

/// How long [`LiveServer::stop`] waits for the server's tasks: a reading client's close
/// takes milliseconds; a client that stopped reading never takes its close frame, and
/// the run then ends after this wait (the OS closes the socket at exit).
pub const STOP_WAIT: std::time::Duration = std::time::Duration::from_secs(1);

impl Drop for LiveServer {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// An error and its sources on one line.
#[cfg(feature = "live")]
fn error_chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        let c = cause.to_string();
        if !s.contains(&c) {
            s.push_str(": ");
            s.push_str(&c);
        }
        source = cause.source();
    }
    s
}
