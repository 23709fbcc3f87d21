#!/usr/bin/env python3
"""Bytes per message of every topic of a hoopsim recording, and a recording's size
extrapolated to a longer run at the scenario's cadence (README "Recording budget").

For each topic: messages, uncompressed payload bytes per message, and each payload
compressed alone with zstd level 9 (the recorder's level), an upper bound of what a
message costs in a chunk (a chunk also compresses across messages). With --extrapolate
SECONDS --interval I --positions P --scene S, the size of a run of SECONDS at those
cadences: payload bytes (compressed alone, or uncompressed with --raw) per record times
the records, plus 16 bytes of message index and 31 of MCAP message framing per message.

Usage: mcap_sizes.py RUN.mcap [--extrapolate 500 --interval 0.01 --positions 0.15 --scene 0.1 [--raw]]
Needs: pip install mcap zstandard
"""

import argparse
import collections

import zstandard
from mcap.reader import make_reader

ap = argparse.ArgumentParser()
ap.add_argument("path")
ap.add_argument("--extrapolate", type=float)
ap.add_argument("--interval", type=float, default=0.01)
ap.add_argument("--positions", type=float, default=0.05)
ap.add_argument("--scene", type=float, default=0.1)
ap.add_argument("--raw", action="store_true")
a = ap.parse_args()

raw = collections.Counter()
count = collections.Counter()
alone = collections.Counter()
cctx = zstandard.ZstdCompressor(level=9)
with open(a.path, "rb") as f:
    reader = make_reader(f)
    for _schema, channel, message in reader.iter_messages():
        raw[channel.topic] += len(message.data)
        count[channel.topic] += 1
        alone[channel.topic] += len(cctx.compress(message.data))
    summary = reader.get_summary()
compressed = sum(c.compressed_size for c in summary.chunk_indexes)
uncompressed = sum(c.uncompressed_size for c in summary.chunk_indexes)
print(f"{a.path}: {len(summary.chunk_indexes)} chunks, {compressed} bytes compressed of {uncompressed}")
print(f"  {'topic':28s} {'msgs':>7s} {'raw B/msg':>10s} {'zstd-9 alone B/msg':>19s}")
for t in sorted(raw):
    print(f"  {t:28s} {count[t]:7d} {raw[t] / count[t]:10.0f} {alone[t] / count[t]:19.0f}")
if a.extrapolate:
    per = raw if a.raw else alone
    total = 0.0
    for t in raw:
        if t in ("/events", "/log"):
            n = count[t]
        elif t == "/net/positions":
            n = a.extrapolate / a.positions + 1
        elif t == "/scene":
            n = a.extrapolate / a.scene + 1
        else:
            n = a.extrapolate / a.interval + 1
        total += n * (per[t] / count[t] + 16 + 31)
    kind = "uncompressed" if a.raw else "each message compressed alone"
    print(f"extrapolated to {a.extrapolate} s ({kind}): {total / 1e9:.3f} GB")
