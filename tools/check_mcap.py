#!/usr/bin/env python3
"""Reads hoopsim recordings with the official MCAP Python readers and validates them.

For every file given:
- the summary (statistics, channels, schemas) is present and the message count matches;
- every channel is protobuf (schema and message encoding "protobuf") except /events
  (json with a jsonschema);
- every protobuf message decodes with the official decoder (mcap-protobuf-support, which
  builds the classes from the file's own descriptors) with no unknown fields;
- /scene, /net/positions and /log carry foxglove.SceneUpdate, foxglove.PointCloud and
  foxglove.Log and also parse with Foxglove's published classes
  (foxglove-schemas-protobuf) to the same message;
- every /events message validates against its channel's jsonschema;
- log_time == publish_time, non-decreasing per channel, and equal to the message's own
  time (field "t" in s, or foxglove's timestamp {sec, nsec}; every entity of a scene
  update on the same instant) rounded to ns;
- scalar channels carry a description with a unit for every field (channel metadata).

With --layout, every topic and message path the Foxglove layout shows exists.

Usage: check_mcap.py RUN.mcap [RUN2.mcap ...] [--expect-topic /scene ...] [--layout L.json]
Exit status 0 when every check passes; prints one summary line per file.
"""

import argparse
import json
import re
import sys

import jsonschema
from google.protobuf import unknown_fields
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

class JsonDecoderFactory(McapDecoderFactory):
    """Decodes the one JSON topic (/events) to a dict."""

    def decoder_for(self, message_encoding, schema):
        return json.loads if message_encoding == "json" else None


def factories():
    """Fresh decoder factories for each file: mcap-protobuf-support caches the classes it
    builds by schema name, so a factory shared across recordings would decode one file's
    messages with another file's descriptors (hoopsim's scalar schemas differ per run:
    one field per cell or probe)."""
    return [DecoderFactory(), JsonDecoderFactory()]

OFFICIAL = {"/scene": SceneUpdate, "/net/positions": PointCloud, "/log": Log}


def stamp_ns(ts):
    return ts.seconds * 1_000_000_000 + ts.nanos


def message_time_ns(topic, decoded):
    if topic == "/scene":
        stamps = {stamp_ns(e.timestamp) for e in decoded.entities}
        assert len(stamps) == 1, f"entities of one update disagree on the time: {stamps}"
        return stamps.pop()
    if topic in ("/log", "/net/positions"):
        return stamp_ns(decoded.timestamp)
    t = decoded["t"] if isinstance(decoded, dict) else decoded.t
    return 0 if t <= 0 else round(t * 1e9)


def check(path, expect_topics):
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=factories())
        summary = reader.get_summary()
        assert summary is not None, "no summary section (file not finished)"
        assert summary.statistics is not None, "no statistics"
        validators = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas[channel.schema_id]
            if channel.topic == "/events":
                assert schema.encoding == "jsonschema", schema.encoding
                assert channel.message_encoding == "json", channel.message_encoding
                own = json.loads(schema.data)
                jsonschema.Draft202012Validator.check_schema(own)
                validators[cid] = jsonschema.Draft202012Validator(own)
                continue
            assert schema.encoding == "protobuf", f"{channel.topic}: {schema.encoding}"
            assert channel.message_encoding == "protobuf", channel.topic
            if channel.topic in OFFICIAL:
                want = OFFICIAL[channel.topic].DESCRIPTOR.full_name
                assert schema.name == want, f"{channel.topic}: schema {schema.name} != {want}"
            else:
                assert schema.name.startswith("hoopsim."), schema.name
                for field, text in channel.metadata.items():
                    assert re.search(r"\[[^\]]*\]\s*$", text), (
                        f"{channel.topic}: field {field} description {text!r} has no unit")
        counts = {}
        last = {}
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = [a.name for a in reader.iter_attachments()]
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                log_time_order=False):
            topic = channel.topic
            if topic == "/events":
                errors = sorted(validators[channel.id].iter_errors(decoded), key=str)
                assert not errors, f"{topic} seq {message.sequence}: {errors[0].message}"
            else:
                # Nothing the descriptor does not know (an unknown field would mean the
                # schema and the bytes disagree).
                assert not unknown_fields.UnknownFieldSet(decoded), f"{topic}: unknown fields"
                if topic in OFFICIAL:
                    official = OFFICIAL[topic]()
                    official.ParseFromString(message.data)
                    assert official.SerializeToString() == decoded.SerializeToString(), topic
            assert message.log_time == message.publish_time, topic
            assert message.log_time >= last.get(channel.id, 0), f"{topic}: time goes back"
            last[channel.id] = message.log_time
            want = message_time_ns(topic, decoded)
            assert message.log_time == want, f"{topic}: log_time {message.log_time} != {want}"
            counts[topic] = counts.get(topic, 0) + 1
        total = sum(counts.values())
        assert total == summary.statistics.message_count, (total, summary.statistics.message_count)
        for topic in expect_topics:
            assert counts.get(topic, 0) > 0, f"no messages on {topic}: {sorted(counts)}"
        assert "hoopsim" in metadata, f"no hoopsim metadata record: {sorted(metadata)}"
        assert attachments, "no scenario attachment"
    print(f"{path}: {total} messages on {len(counts)} topics decoded and valid "
          f"({counts.get('/scene', 0)} scene updates; metadata {sorted(metadata)}; "
          f"attachments {attachments})")


def schema_fields(paths):
    """Topic -> set of top-level message fields, over all the given files (protobuf
    descriptors through the official decoder's classes, jsonschema properties)."""
    fields = {}
    for path in paths:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=factories())
            summary = reader.get_summary()
            for channel in summary.channels.values():
                fields.setdefault(channel.topic, set())
            for _, channel, _, decoded in reader.iter_decoded_messages(log_time_order=False):
                have = fields[channel.topic]
                if isinstance(decoded, dict) or channel.message_encoding == "json":
                    continue
                have.update(f.name for f in decoded.DESCRIPTOR.fields)
    return fields


def split_path(value):
    """A Foxglove message path "/topic.field" or '"/to\\"pic".field' -> (topic, field)."""
    if value.startswith('"'):
        m = re.match(r'"((?:[^"\\]|\\.)*)"(?:\.(.*))?$', value)
        assert m, f"malformed quoted message path {value!r}"
        topic = re.sub(r"\\(.)", r"\1", m.group(1))
        return topic, m.group(2) or ""
    topic, _, field = value.partition(".")
    return topic, field


def check_layout(layout_path, paths):
    """Every topic and message path the Foxglove layout shows exists in the recordings:
    Plot panels' "/topic.field" values, RawMessages panels' topicPath, Log panels'
    topicToRender and the 3D panels' subscribed topics; no panel uses the deprecated
    "title" key."""
    with open(layout_path) as f:
        layout = json.load(f)
    fields = schema_fields(paths)
    wanted = []
    for panel, cfg in layout["configById"].items():
        kind = panel.split("!")[0]
        assert "title" not in cfg, f"layout panel {panel}: deprecated key 'title'"
        if kind == "Plot":
            for p in cfg["paths"]:
                topic, field = split_path(p["value"])
                wanted.append((panel, topic, field))
        elif kind == "RawMessages":
            wanted.append((panel, split_path(cfg["topicPath"])[0], ""))
        elif kind == "RosOut":
            wanted.append((panel, cfg["topicToRender"], ""))
        elif kind == "3D":
            wanted.extend((panel, t, "") for t in cfg.get("topics", {}))
    assert wanted, "the layout shows nothing"
    for panel, topic, field in wanted:
        assert topic in fields, f"layout panel {panel}: topic {topic} is in no recording"
        assert not field or field in fields[topic], (
            f"layout panel {panel}: {topic} has no field {field!r} ({sorted(fields[topic])})")
    print(f"{layout_path}: {len(wanted)} topic paths of {len(layout['configById'])} panels found")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="+")
    ap.add_argument("--expect-topic", action="append", default=[])
    ap.add_argument("--layout", action="append", default=[],
                    help="Foxglove layout whose topic paths must exist in the files")
    args = ap.parse_args()
    failed = 0
    for path in args.files:
        try:
            check(path, args.expect_topic)
        except AssertionError as e:
            failed += 1
            print(f"{path}: FAILED: {e}", file=sys.stderr)
    print(f"{len(args.files) - failed} recordings passed, {failed} failed")
    for layout in args.layout:
        try:
            check_layout(layout, args.files)
        except AssertionError as e:
            failed += 1
            print(f"{layout}: FAILED: {e}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
