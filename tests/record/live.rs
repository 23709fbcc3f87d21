//! The live view (`run --live`) on a real child process: a WebSocket client speaking the
//! Foxglove protocol (subprotocol `foxglove.sdk.v1`, the one the `foxglove` crate 0.30.3
//! negotiates) receives serverInfo and the advertisements, subscribes, and decodes binary
//! message data with the schemas it was given; the messages and schemas are those of the
//! MCAP file; SIGTERM and the end of the run close the connection and the file; a client
//! that never reads does not hold up the run.

use crate::common::{TempPath, binary, scenario};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, TcpStream};
use std::process::{Child, Stdio};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use prost::Message as _;
use serde_json::{Value, json};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;

type Socket = tungstenite::WebSocket<TcpStream>;

/// A run with `--live 127.0.0.1:0` and the address it printed. Every stderr line is
/// passed on through the receiver (so the pipe never fills).
fn start_live(args: &[&str]) -> (Child, SocketAddr, Receiver<String>) {
    let mut child = binary()
        .args(args)
        .args(["--live", "127.0.0.1:0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn hoopsim");
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut seen = Vec::new();
    let addr = loop {
        // Generous: the wait ends at the line, not at the timeout.
        let line = rx
            .recv_timeout(Duration::from_secs(60))
            .unwrap_or_else(|_| panic!("no live-view line; stderr so far: {seen:?}"));
        if let Some(rest) = line.strip_prefix("hoopsim: live view on ws://") {
            let addr = rest.split_whitespace().next().unwrap();
            break addr.parse().unwrap();
        }
        seen.push(line);
    };
    (child, addr, rx)
}

/// Opens the WebSocket offering `subprotocols`; returns the socket and the negotiated one.
fn connect(addr: SocketAddr, subprotocols: &str) -> Result<(Socket, String), tungstenite::Error> {
    let stream = TcpStream::connect_timeout(&addr, Duration::from_secs(10)).unwrap();
    stream
        .set_read_timeout(Some(Duration::from_secs(20)))
        .unwrap();
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", subprotocols.parse().unwrap());
    let (socket, response) = tungstenite::client(request, stream).map_err(|e| match e {
        tungstenite::HandshakeError::Failure(e) => e,
        tungstenite::HandshakeError::Interrupted(_) => unreachable!("blocking stream"),
    })?;
    let chosen = response
        .headers()
        .get("Sec-WebSocket-Protocol")
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default();
    Ok((socket, chosen))
}

/// One advertised channel.
#[derive(Clone, Debug)]
struct Advertised {
    id: u64,
    encoding: String,
    schema_name: String,
    schema_encoding: String,
    /// The schema as bytes (base64 decoded for protobuf).
    schema: Vec<u8>,
}

/// Reads until serverInfo and the advertisement of every topic of `wanted` came.
fn read_advertisements(ws: &mut Socket, wanted: &[&str]) -> BTreeMap<String, Advertised> {
    let mut info = None;
    let mut channels = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    while info.is_none() || !wanted.iter().all(|t| channels.contains_key(*t)) {
        assert!(Instant::now() < deadline, "advertised so far: {channels:?}");
        let Message::Text(text) = ws.read().expect("server message") else {
            continue;
        };
        let v: Value = serde_json::from_str(&text).unwrap();
        match v["op"].as_str().unwrap() {
            "serverInfo" => info = Some(v),
            "advertise" => {
                for c in v["channels"].as_array().unwrap() {
                    let schema = c["schema"].as_str().unwrap();
                    let schema_encoding = c["schemaEncoding"].as_str().unwrap().to_string();
                    let schema = if schema_encoding == "protobuf" {
                        use base64::Engine as _;
                        base64::engine::general_purpose::STANDARD
                            .decode(schema)
                            .unwrap()
                    } else {
                        schema.as_bytes().to_vec()
                    };
                    let a = Advertised {
                        id: c["id"].as_u64().unwrap(),
                        encoding: c["encoding"].as_str().unwrap().to_string(),
                        schema_name: c["schemaName"].as_str().unwrap().to_string(),
                        schema_encoding,
                        schema,
                    };
                    channels.insert(c["topic"].as_str().unwrap().to_string(), a);
                }
            }
            _ => {}
        }
    }
    let info = info.unwrap();
    assert!(
        info["name"].as_str().unwrap().starts_with("hoopsim "),
        "{info}"
    );
    channels
}

/// Subscribes to `topics` (subscription ids 0, 1, ...).
fn subscribe(ws: &mut Socket, channels: &BTreeMap<String, Advertised>, topics: &[&str]) {
    let subscriptions: Vec<Value> = topics
        .iter()
        .enumerate()
        .map(|(i, t)| json!({"id": i, "channelId": channels[*t].id}))
        .collect();
    let msg = json!({"op": "subscribe", "subscriptions": subscriptions}).to_string();
    ws.send(Message::text(msg)).unwrap();
}

/// Answers the crate's refusal of a subscription by subscribing again. The `foxglove`
/// crate (0.30.3) enqueues a channel's advertisement before it records the channel as
/// advertised to that client, so a client that subscribes the moment the advertisement
/// arrives can be told `Unknown channel ID` (a status message; the subscription is
/// dropped). Seen here under load: the test then waited for messages that never came
/// until the run ended and the server closed the connection. A real client (Foxglove)
/// subscribes when a panel asks, long after; this one asks again, with the same id.
fn resubscribe_if_refused(ws: &mut Socket, text: &str, subscribed: &[u64]) {
    let v: Value = serde_json::from_str(text).unwrap();
    if v["op"] != "status" {
        return;
    }
    let Some(channel) = v["message"]
        .as_str()
        .and_then(|m| m.strip_prefix("Unknown channel ID: "))
        .and_then(|id| id.trim().parse::<u64>().ok())
    else {
        return;
    };
    if let Some(sub) = subscribed.iter().position(|&c| c == channel) {
        eprintln!(
            "the server refused the subscription to channel {channel} (the crate's race): subscribing again"
        );
        std::thread::sleep(Duration::from_millis(20));
        let msg = json!({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel}]});
        ws.send(Message::text(msg.to_string())).unwrap();
    }
}

/// Binary message data (opcode 1): subscription id, log time [ns], payload.
fn message_data(bytes: &[u8]) -> (u32, u64, Vec<u8>) {
    assert_eq!(bytes[0], 1, "opcode of message data");
    let id = u32::from_le_bytes(bytes[1..5].try_into().unwrap());
    let time = u64::from_le_bytes(bytes[5..13].try_into().unwrap());
    (id, time, bytes[13..].to_vec())
}

/// Decodes a message with an advertised protobuf schema, generically: the message type is
/// looked up in the advertised FileDescriptorSet by the schema name, and every field of
/// it that is a double (the scalar topics have nothing else) is read from the wire format
/// by its number. Returns the values by field name.
fn decode_doubles(schema: &Advertised, payload: &[u8]) -> BTreeMap<String, f64> {
    let set = prost_types::FileDescriptorSet::decode(schema.schema.as_slice()).unwrap();
    let (package, name) = schema.schema_name.rsplit_once('.').unwrap();
    let message = set
        .file
        .iter()
        .filter(|f| f.package() == package)
        .flat_map(|f| &f.message_type)
        .find(|m| m.name() == name)
        .unwrap_or_else(|| panic!("{} not in its descriptor", schema.schema_name));
    let by_number: BTreeMap<i32, &str> = message
        .field
        .iter()
        .map(|f| {
            assert_eq!(
                f.r#type(),
                prost_types::field_descriptor_proto::Type::Double
            );
            (f.number(), f.name())
        })
        .collect();
    let mut values = BTreeMap::new();
    let mut rest = payload;
    while !rest.is_empty() {
        let key = prost::encoding::decode_varint(&mut rest).unwrap();
        assert_eq!(key & 7, 1, "a double is a 64-bit field");
        let value = f64::from_le_bytes(rest[..8].try_into().unwrap());
        rest = &rest[8..];
        values.insert(by_number[&((key >> 3) as i32)].to_string(), value);
    }
    assert_eq!(values.len(), by_number.len(), "every field present");
    values
}

/// Reads until the connection ends: a close frame or end of stream; a timeout fails.
fn wait_for_close(ws: &mut Socket) {
    loop {
        match ws.read() {
            Ok(Message::Close(_)) => {}
            Ok(_) => {}
            Err(tungstenite::Error::ConnectionClosed | tungstenite::Error::AlreadyClosed) => {
                return;
            }
            Err(tungstenite::Error::Io(e)) => {
                let ended = [
                    std::io::ErrorKind::UnexpectedEof,
                    std::io::ErrorKind::ConnectionReset,
                    std::io::ErrorKind::BrokenPipe,
                ];
                assert!(ended.contains(&e.kind()), "not closed: {e}");
                return;
            }
            Err(tungstenite::Error::Protocol(_)) => return, // closed without a handshake
            Err(e) => panic!("{e}"),
        }
    }
}

/// Waits for the child's exit (at most `limit`) and returns its code.
fn wait_exit(child: &mut Child, limit: Duration) -> Option<i32> {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return status.code();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("the run did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The MCAP's schema bytes and (log_time -> payload) per topic.
type McapTopics = BTreeMap<String, (Vec<u8>, BTreeMap<u64, Vec<u8>>)>;

fn mcap_topics(bytes: &[u8]) -> McapTopics {
    let mut topics = McapTopics::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap().data.to_vec();
        let entry = topics
            .entry(m.channel.topic.clone())
            .or_insert_with(|| (schema, BTreeMap::new()));
        entry.1.insert(m.log_time, m.data.to_vec());
    }
    topics
}

/// The file's bytes up to the run summary's metadata record (the one record that holds
/// wall-clock figures), walking the MCAP framing: magic, then (opcode, u64 length, body).
fn before_the_summary(bytes: &[u8]) -> &[u8] {
    const METADATA: u8 = 0x0C;
    let mut at = 8;
    while at + 9 <= bytes.len() {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        let body = &bytes[at + 9..at + 9 + len];
        if bytes[at] == METADATA {
            let n = u32::from_le_bytes(body[..4].try_into().unwrap()) as usize;
            if &body[4..4 + n] == b"summary" {
                return &bytes[..at];
            }
        }
        at += 9 + len;
    }
    panic!("no summary metadata record");
}

const POSITIONS: &str = "/net/positions";
const ENERGY: &str = "/energy";

#[test]
fn a_foxglove_client_subscribes_and_decodes_then_sigterm_closes_both_ends() {
    let out = TempPath::new("live.mcap");
    // 6000 s of simulated swinging: minutes of wall time, ended by SIGTERM far sooner (600 s
    // ran out in 15 s on this machine before the test had what it waits for, once the
    // crate's refusal above had dropped a subscription).
    let run = [
        "run",
        &scenario("swinging_cable.toml"),
        "--until",
        "6000",
        "--out",
        out.str(),
    ];
    let (mut child, addr, stderr) = start_live(&run);

    // The crate speaks foxglove.sdk.v1 / v1.1; the older protocol name alone is refused.
    assert!(connect(addr, "foxglove.websocket.v1").is_err());
    let (mut ws, chosen) = connect(addr, "foxglove.websocket.v1, foxglove.sdk.v1").unwrap();
    assert_eq!(chosen, "foxglove.sdk.v1");
    let channels = read_advertisements(&mut ws, &[POSITIONS, ENERGY]);
    let (cloud, energy) = (&channels[POSITIONS], &channels[ENERGY]);
    assert_eq!(
        (cloud.encoding.as_str(), cloud.schema_name.as_str()),
        ("protobuf", "foxglove.PointCloud")
    );
    assert_eq!(
        (energy.encoding.as_str(), energy.schema_encoding.as_str()),
        ("protobuf", "protobuf")
    );
    let subscribed = [POSITIONS, ENERGY].map(|t| channels[t].id);
    subscribe(&mut ws, &channels, &[POSITIONS, ENERGY]);

    let mut got: [Vec<(u64, Vec<u8>)>; 2] = [Vec::new(), Vec::new()];
    let deadline = Instant::now() + Duration::from_secs(60);
    while got.iter().any(|g| g.len() < 2) {
        assert!(
            Instant::now() < deadline,
            "messages so far: {:?}",
            got.map(|g| g.len())
        );
        match ws.read() {
            Ok(Message::Binary(bytes)) => {
                let (sub, time, payload) = message_data(&bytes);
                got[sub as usize].push((time, payload));
            }
            Ok(Message::Close(frame)) => {
                std::thread::sleep(Duration::from_secs(2));
                let status = child.try_wait().unwrap();
                let lines: Vec<String> = stderr.try_iter().collect();
                panic!(
                    "the server closed the connection ({frame:?}) after {:?} messages; the run: {status:?}, its stderr: {lines:#?}",
                    got.map(|g| g.len())
                );
            }
            Ok(Message::Text(text)) => resubscribe_if_refused(&mut ws, &text, &subscribed),
            Ok(_) => {}
            Err(e) => panic!("{e}"),
        }
    }
    // SIGTERM mid-run: exit 143, the file finished, the connection closed.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    assert_eq!(wait_exit(&mut child, Duration::from_secs(60)), Some(143));
    wait_for_close(&mut ws);

    // The scalar topic decodes with its advertised descriptor; `t` is the log time.
    for (time, payload) in &got[1] {
        let values = decode_doubles(energy, payload);
        assert_eq!(hoopsim::record::sim_time_ns(values["t"]), *time);
        assert!(values.values().all(|v| v.is_finite()), "{values:?}");
    }
    // The positions decode as the foxglove.PointCloud advertised: one point per node.
    let nodes = {
        let file = crate::support::scenario_path("swinging_cable.toml");
        let prep = hoopsim::solver::run::Prepared::from_file(&file, &Default::default()).unwrap();
        prep.model.n_nodes
    };
    for (time, payload) in &got[0] {
        let pc = foxglove::messages::PointCloud::decode(payload.as_slice()).unwrap();
        let stamp = pc.timestamp.unwrap();
        assert_eq!(
            stamp.sec() as u64 * 1_000_000_000 + stamp.nsec() as u64,
            *time
        );
        let points = hoopsim::record::scene::cloud_positions(&pc).unwrap();
        assert_eq!(points.len(), nodes);
        assert!(points.iter().flatten().all(|x| x.is_finite()));
    }

    // Same schemas and the same bytes as the recording, which SIGTERM left finished.
    let bytes = std::fs::read(&out.path).unwrap();
    assert!(
        matches!(mcap::Summary::read(&bytes), Ok(Some(_))),
        "summary written"
    );
    let recorded = mcap_topics(&bytes);
    for (topic, messages) in [(POSITIONS, &got[0]), (ENERGY, &got[1])] {
        let (schema, by_time) = &recorded[topic];
        assert_eq!(schema, &channels[topic].schema, "{topic}: schema");
        for (time, payload) in messages {
            assert_eq!(by_time.get(time), Some(payload), "{topic} at {time} ns");
        }
    }
}

#[test]
fn a_client_that_never_reads_does_not_hold_up_the_run_and_the_end_closes_it() {
    // A run that ends by itself after a few seconds, publishing every topic to a client
    // that subscribes to all of them and then reads nothing (a small receive buffer, so
    // the TCP window closes early and the server's per-client queue fills): the crate drops
    // the oldest queued messages, so the run ends as it would unwatched. Records every
    // 0.5 ms: 16 000 messages per scalar topic (about 6 MB), far more than the queue
    // (1024) and the socket buffers hold.
    let out = TempPath::new("stalled.mcap");
    let run = [
        "run",
        &scenario("swinging_cable.toml"),
        "--until",
        "8",
        "--set",
        "output.interval=0.0005",
        "--out",
        out.str(),
    ];
    let (mut child, addr, _stderr) = start_live(&run);
    let (mut ws, _) = connect(addr, "foxglove.sdk.v1").unwrap();
    let channels = read_advertisements(&mut ws, &[POSITIONS, ENERGY]);
    let topics: Vec<&str> = channels.keys().map(String::as_str).collect();
    subscribe(&mut ws, &channels, &topics);
    {
        use std::os::fd::AsRawFd;
        let size: libc::c_int = 4096;
        let fd = ws.get_ref().as_raw_fd();
        // SAFETY: a valid socket and a c_int option value of the stated size.
        let rc = unsafe {
            libc::setsockopt(
                fd,
                libc::SOL_SOCKET,
                libc::SO_RCVBUF,
                (&size as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            )
        };
        assert_eq!(rc, 0);
    }
    // Not reading: the run must still end, with exit 0 and a finished file.
    assert_eq!(wait_exit(&mut child, Duration::from_secs(120)), Some(0));
    let bytes = std::fs::read(&out.path).unwrap();
    assert!(matches!(mcap::Summary::read(&bytes), Ok(Some(_))));
    // The server closed the connection when the run ended: what was queued, then the end.
    // Fewer messages arrive than were recorded: the queue dropped some (else this run
    // did not test a full queue: make it publish more).
    let mut received = 0usize;
    loop {
        match ws.read() {
            Ok(Message::Binary(_)) => received += 1,
            Ok(_) => {}
            Err(_) => break,
        }
    }
    let recorded: usize = mcap_topics(&bytes).values().map(|(_, m)| m.len()).sum();
    // Some arrived (the subscription came before the end) and fewer than were recorded.
    assert!(
        received > 0 && received < recorded,
        "received {received} of {recorded}"
    );

    // The same run without --live writes the same bytes, up to the summary (wall time).
    let plain = TempPath::new("plain.mcap");
    let mut args = run.to_vec();
    *args.last_mut().unwrap() = plain.str();
    let status = binary().args(&args).stdout(Stdio::null()).status().unwrap();
    assert!(status.success());
    let plain = std::fs::read(&plain.path).unwrap();
    assert!(
        before_the_summary(&bytes) == before_the_summary(&plain),
        "the recording differs with --live and a subscribed client"
    );
}

#[test]
fn bad_live_addresses_are_exit_2_naming_the_option() {
    for (args, says) in [
        (vec!["--live", "8765"], "HOST:PORT"),
        (vec!["--live", "127.0.0.1:70000"], "not a number"),
        (vec!["--no-record", "--live"], "--no-record"),
    ] {
        let output = binary()
            .args(["run", &scenario("taut_string.toml")])
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("--live") && stderr.contains(says),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn addresses_parse_or_are_refused_with_the_reason() {
    use hoopsim::record::live::parse_addr;
    assert_eq!(
        parse_addr("127.0.0.1:8765").unwrap(),
        "127.0.0.1:8765".parse().unwrap()
    );
    assert_eq!(parse_addr("[::1]:0").unwrap(), "[::1]:0".parse().unwrap());
    assert!(parse_addr("localhost:8765").unwrap().ip().is_loopback());
    for (bad, says) in [
        ("8765", "HOST:PORT"),
        ("scenarios/jiang2020.toml", "HOST:PORT"),
        ("127.0.0.1:99999", "not a number"),
        ("127.0.0.1:", "not a number"),
        (":8765", "host is empty"),
        ("no-such-host.invalid:8765", "does not resolve"),
    ] {
        let e = parse_addr(bad).unwrap_err().to_string();
        assert!(e.contains(says) && e.contains(bad), "{bad}: {e}");
    }
}

#[test]
fn a_taken_port_is_exit_2_naming_the_option_and_the_address() {
    let first = hoopsim::record::live::LiveServer::start("127.0.0.1:0".parse().unwrap()).unwrap();
    let taken = first.addr().to_string();
    let output = binary()
        .args(["run", &scenario("taut_string.toml"), "--live", &taken])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--live") && stderr.contains(&taken) && stderr.contains("cannot serve"),
        "{stderr}"
    );
    first.stop();
}
