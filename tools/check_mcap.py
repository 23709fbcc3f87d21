#!/usr/bin/env python3
"""Reads hoopsim recordings with the official mcap Python reader and validates them.

For every file given:
- the summary (statistics, channels, schemas) is present and the message count matches;
- every channel has a jsonschema schema and the json message encoding;
- every message parses as JSON and validates against its channel's schema;
- log_time == publish_time, non-decreasing per channel, and equal to the message's own
  time ("t" in s, or foxglove's timestamp {sec, nsec}) rounded to ns;
- /scene messages validate against Foxglove's official foxglove.SceneUpdate schema and
  /log messages against foxglove.Log (the copies in foxglove/schemas/, taken from the
  @foxglove/schemas package), whatever schema the file itself carries.

Usage: check_mcap.py RUN.mcap [RUN2.mcap ...] [--expect-topic /scene ...]
Exit status 0 when every check passes; prints one summary line per file.
"""

import argparse
import json
import pathlib
import sys

import jsonschema
from mcap.reader import make_reader

ROOT = pathlib.Path(__file__).resolve().parent.parent
OFFICIAL = {
    "/scene": json.loads((ROOT / "foxglove/schemas/SceneUpdate.json").read_text()),
    "/log": json.loads((ROOT / "foxglove/schemas/Log.json").read_text()),
}


def message_time_ns(topic, payload):
    if "t" in payload and isinstance(payload["t"], (int, float)):
        t = payload["t"]
        return 0 if t <= 0 else round(t * 1e9)
    if topic == "/log":
        ts = payload["timestamp"]
        return ts["sec"] * 1_000_000_000 + ts["nsec"]
    if topic == "/scene":
        stamps = {
            e["timestamp"]["sec"] * 1_000_000_000 + e["timestamp"]["nsec"]
            for e in payload["entities"]
        }
        assert len(stamps) == 1, f"entities of one update disagree on the time: {stamps}"
        return stamps.pop()
    raise AssertionError(f"{topic}: message carries no time")


def check(path, expect_topics):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None, "no summary section (file not finished)"
        assert summary.statistics is not None, "no statistics"
        validators = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas[channel.schema_id]
            assert schema.encoding == "jsonschema", f"{channel.topic}: {schema.encoding}"
            assert channel.message_encoding == "json", channel.topic
            own = json.loads(schema.data)
            jsonschema.Draft202012Validator.check_schema(own)
            checks = [jsonschema.Draft202012Validator(own)]
            if channel.topic in OFFICIAL:
                checks.append(jsonschema.Draft202012Validator(OFFICIAL[channel.topic]))
                assert schema.name == OFFICIAL[channel.topic]["title"], schema.name
            validators[cid] = checks
        counts = {}
        last = {}
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            payload = json.loads(message.data)
            for v in validators[channel.id]:
                errors = sorted(v.iter_errors(payload), key=str)
                assert not errors, f"{channel.topic} seq {message.sequence}: {errors[0].message}"
            assert message.log_time == message.publish_time, channel.topic
            assert message.log_time >= last.get(channel.id, 0), f"{channel.topic}: time goes back"
            last[channel.id] = message.log_time
            want = message_time_ns(channel.topic, payload)
            assert message.log_time == want, f"{channel.topic}: log_time {message.log_time} != {want}"
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        total = sum(counts.values())
        assert total == summary.statistics.message_count, (total, summary.statistics.message_count)
        for topic in expect_topics:
            assert counts.get(topic, 0) > 0, f"no messages on {topic}: {sorted(counts)}"
        assert "hoopsim" in metadata, f"no hoopsim metadata record: {sorted(metadata)}"
    print(f"{path}: {total} messages on {len(counts)} topics valid "
          f"({counts.get('/scene', 0)} scene updates; metadata {sorted(metadata)})")


def schema_fields(paths):
    """Topic -> set of top-level schema properties, over all the given files."""
    fields = {}
    for path in paths:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
            for channel in summary.channels.values():
                own = json.loads(summary.schemas[channel.schema_id].data)
                fields.setdefault(channel.topic, set()).update(own.get("properties", {}))
    return fields


def check_layout(layout_path, paths):
    """Every topic and message path the Foxglove layout shows exists in the recordings:
    Plot panels' "/topic.field" values (the field a property of the topic's schema),
    RawMessages panels' topicPath, and the 3D panels' subscribed topics."""
    with open(layout_path) as f:
        layout = json.load(f)
    fields = schema_fields(paths)
    wanted = []
    for panel, cfg in layout["configById"].items():
        kind = panel.split("!")[0]
        if kind == "Plot":
            for p in cfg["paths"]:
                topic, _, field = p["value"].partition(".")
                wanted.append((panel, topic, field))
        elif kind == "RawMessages":
            wanted.append((panel, cfg["topicPath"], ""))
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
    ap.add_argument("--layout", help="Foxglove layout whose topic paths must exist in the files")
    args = ap.parse_args()
    failed = 0
    for path in args.files:
        try:
            check(path, args.expect_topic)
        except AssertionError as e:
            failed += 1
            print(f"{path}: FAILED: {e}", file=sys.stderr)
    print(f"{len(args.files) - failed} recordings passed, {failed} failed")
    if args.layout:
        try:
            check_layout(args.layout, args.files)
        except AssertionError as e:
            failed += 1
            print(f"{args.layout}: FAILED: {e}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
