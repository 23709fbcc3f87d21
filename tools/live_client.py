#!/usr/bin/env python3
"""A minimal Foxglove WebSocket client for tools/live-bench.sh (Python standard library
only): connects to `hoopsim run --live` with the subprotocol foxglove.sdk.v1, subscribes
to every channel advertised (also those advertised later, e.g. an antenna's scalar topics
after its fold), and either reads every message until the server closes the connection,
printing the count and bytes, or with --stall reads nothing more once the scalar topics
are subscribed (a client that has stopped reading; end it with a signal).

    tools/live_client.py 127.0.0.1:8765 [--stall]
"""
import base64
import json
import os
import socket
import struct
import sys
import time

FIXED = {"/net/positions", "/events", "/log", "/scene"}


class Connection:
    def __init__(self, addr):
        host, port = addr.rsplit(":", 1)
        self.sock = socket.create_connection((host, int(port)))
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: {addr}\r\nUpgrade: websocket\r\n"
                f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
            ).encode()
        )
        self.buf = b""
        while b"\r\n\r\n" not in self.buf:
            self._more()
        head, self.buf = self.buf.split(b"\r\n\r\n", 1)
        if b" 101 " not in head.split(b"\r\n")[0]:
            sys.exit(f"live_client: handshake refused: {head.decode(errors='replace')}")

    def _more(self):
        data = self.sock.recv(1 << 16)
        if not data:
            raise EOFError
        self.buf += data

    def frame(self):
        """(opcode, payload) of the next frame (server frames are not masked)."""
        while True:
            b = self.buf
            if len(b) >= 2:
                n, at = b[1] & 0x7F, 2
                if n == 126 and len(b) >= 4:
                    n, at = struct.unpack(">H", b[2:4])[0], 4
                elif n == 127 and len(b) >= 10:
                    n, at = struct.unpack(">Q", b[2:10])[0], 10
                if (b[1] & 0x7F) < 126 or at > 2:
                    if len(b) >= at + n:
                        self.buf = b[at + n :]
                        return b[0] & 0x0F, b[at : at + n]
            self._more()

    def send_text(self, text):
        data = text.encode()
        mask = os.urandom(4)
        n = len(data)
        if n < 126:
            head = bytes([0x81, 0x80 | n])
        elif n < 65536:
            head = bytes([0x81, 0x80 | 126]) + struct.pack(">H", n)
        else:
            head = bytes([0x81, 0x80 | 127]) + struct.pack(">Q", n)
        masked = bytes(c ^ mask[i % 4] for i, c in enumerate(data))
        self.sock.sendall(head + mask + masked)


def main():
    if len(sys.argv) < 2:
        sys.exit("usage: live_client.py HOST:PORT [--stall]")
    stall = "--stall" in sys.argv[2:]
    conn = Connection(sys.argv[1])
    start = time.time()
    subs = messages = size = 0
    try:
        while True:
            op, data = conn.frame()
            if op == 1:
                v = json.loads(data)
                if v.get("op") != "advertise":
                    continue
                sub = []
                for c in v["channels"]:
                    sub.append({"id": subs, "channelId": c["id"]})
                    subs += 1
                conn.send_text(json.dumps({"op": "subscribe", "subscriptions": sub}))
                if stall and any(c["topic"] not in FIXED for c in v["channels"]):
                    print(f"live_client: subscribed to {subs} channels; not reading", flush=True)
                    time.sleep(1e6)
            elif op == 2:
                messages += 1
                size += len(data)
            elif op == 8:
                break
    except (EOFError, ConnectionError):
        pass
    except Exception as e:  # noqa: BLE001 - report, then still print the counts
        print(f"live_client: error {e!r}", file=sys.stderr)
    print(
        f"live_client: {messages} messages, {size} bytes in {time.time() - start:.2f} s "
        f"({subs} subscriptions)"
    )


if __name__ == "__main__":
    main()
