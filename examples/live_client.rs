//! A minimal Foxglove WebSocket client for measuring `hoopsim run --live`
//! (tools/live-bench.sh): connects with the subprotocol `foxglove.sdk.v1`, subscribes to
//! every channel advertised, and either reads every message (counting messages and bytes
//! until the server closes the connection) or, with `--stall`, reads nothing after
//! subscribing (a client that has stopped reading; end it with a signal).
//!
//! `cargo run --release --example live_client -- 127.0.0.1:8765 [--stall]`

use std::net::TcpStream;
use std::time::{Duration, Instant};

use serde_json::{Value, json};
use tungstenite::Message;
use tungstenite::client::IntoClientRequest;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(addr) = args.first() else {
        eprintln!("usage: live_client HOST:PORT [--stall]");
        std::process::exit(2);
    };
    let stall = args.iter().any(|a| a == "--stall");
    let stream = TcpStream::connect(addr).unwrap_or_else(|e| {
        eprintln!("live_client: cannot connect to {addr}: {e}");
        std::process::exit(1);
    });
    let mut request = format!("ws://{addr}").into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (mut ws, _) = tungstenite::client(request, stream).unwrap_or_else(|e| {
        eprintln!("live_client: handshake failed: {e}");
        std::process::exit(1);
    });
    let start = Instant::now();
    let mut next_sub = 0u32;
    let (mut messages, mut bytes) = (0u64, 0u64);
    loop {
        let msg = match ws.read() {
            Ok(m) => m,
            Err(_) => break, // closed by the server (the run ended)
        };
        match msg {
            Message::Text(text) => {
                let v: Value = serde_json::from_str(&text).unwrap_or_default();
                if v["op"] != "advertise" {
                    continue;
                }
                let subscriptions: Vec<Value> = v["channels"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .map(|c| {
                        next_sub += 1;
                        json!({"id": next_sub, "channelId": c["id"]})
                    })
                    .collect();
                let sub = json!({"op": "subscribe", "subscriptions": subscriptions});
                if ws.send(Message::text(sub.to_string())).is_err() {
                    break;
                }
                if stall {
                    eprintln!("live_client: subscribed to {next_sub} channels; not reading");
                    loop {
                        std::thread::sleep(Duration::from_secs(3600));
                    }
                }
            }
            Message::Binary(b) => {
                messages += 1;
                bytes += b.len() as u64;
            }
            _ => {}
        }
    }
    println!(
        "live_client: {messages} messages, {bytes} bytes in {:.2} s ({next_sub} subscriptions)",
        start.elapsed().as_secs_f64()
    );
}
