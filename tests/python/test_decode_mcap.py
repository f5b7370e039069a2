"""An independent reader of powder logs: PyPI `mcap` plus the standard library only.

It decodes /particles frames purely from the layout document stored in the log's schema
record (field list, types, offsets, shuffle rule all come from the file, nothing about the
layout is hard-coded here), which is the promise of DESIGN.md section 4: a reader in another
language can decode a run from the file alone.

The log comes from $POWDER_TEST_LOG if set; otherwise the powder binary ($POWDER_BIN,
default target/release/powder) simulates examples/hydrostatic.toml into a temporary file.

    pip install -r tests/python/requirements.txt
    python -m pytest tests/python
"""

import json
import math
import os
import struct
import subprocess
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def log_path(tmp_path_factory):
    given = os.environ.get("POWDER_TEST_LOG")
    if given:
        return Path(given)
    binary = Path(os.environ.get("POWDER_BIN", REPO / "target" / "release" / "powder"))
    out = tmp_path_factory.mktemp("powder") / "h.mcap"
    cmd = [str(binary), "simulate", str(REPO / "examples" / "hydrostatic.toml"),
           "-o", str(out), "--until", "0.02", "--quiet"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr}"
    return out


@pytest.fixture(scope="session")
def log(log_path):
    """Everything the tests need, read once: summary, messages by topic, metadata."""
    with open(log_path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None, "log has no summary section"
        by_topic = {}
        for schema, channel, message in reader.iter_messages():
            by_topic.setdefault(channel.topic, []).append((schema, channel, message))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        attachments = {a.name: a for a in reader.iter_attachments()}
    return {"summary": summary, "messages": by_topic, "metadata": metadata,
            "attachments": attachments}


def channel_schema(summary, topic):
    for ch in summary.channels.values():
        if ch.topic == topic:
            return ch, summary.schemas.get(ch.schema_id)
    return None, None


class Layout:
    """A frame decoder built only from the layout JSON of the schema record."""

    def __init__(self, doc):
        self.doc = doc
        assert doc["byte_order"] == "little-endian"
        self.types = doc["types"]
        self.header = doc["header"]
        self.arrays = doc["arrays"]
        self.shuffles = set(doc["shuffle"])

    def size(self, type_name):
        return self.types[type_name]["size"]

    def decode(self, buf):
        head = {}
        for field in self.header["fields"]:
            fmt = "<" + self.types[field["type"]]["struct"]
            (value,) = struct.unpack_from(fmt, buf, field["offset"])
            if isinstance(value, bytes):
                value = value.decode("ascii")
            if "value" in field and field["name"] != "reserved":
                assert value == field["value"], f"header {field['name']} = {value!r}"
            head[field["name"]] = value
        n = head[self.arrays["length_field"]]
        expected = self.header["size"] + n * sum(self.size(f["type"])
                                                  for f in self.arrays["fields"])
        assert len(buf) == expected, f"frame of {n} particles has {len(buf)} bytes, not {expected}"
        off = self.arrays["offset"]
        arrays = {}
        for field in self.arrays["fields"]:
            k = self.size(field["type"])
            raw = buf[off:off + k * n]
            assert field["shuffle"] in self.shuffles
            if field["shuffle"] == "byte_plane" and k > 1:
                # stored[j*n + i] = byte j of element i: gather the planes back.
                out = bytearray(k * n)
                for j in range(k):
                    out[j::k] = raw[j * n:(j + 1) * n]
                raw = bytes(out)
            arrays[field["name"]] = struct.unpack(
                "<%d%s" % (n, self.types[field["type"]]["struct"]), raw)
            off += k * n
        assert off == len(buf)
        return head, arrays


def frame_layout(summary, topic):
    ch, schema = channel_schema(summary, topic)
    assert ch is not None, f"no {topic} channel"
    assert schema is not None, f"{topic} has no schema record"
    assert schema.encoding.endswith("+json"), schema.encoding
    return ch, Layout(json.loads(schema.data))


def check_frame(layout, message, expect_ids=True):
    head, arrays = layout.decode(message.data)
    n = head["count"]
    assert math.isclose(head["t"], message.log_time / 1e9, rel_tol=0, abs_tol=1e-9)
    for field in layout.arrays["fields"]:
        values = arrays[field["name"]]
        assert len(values) == n
        if field["type"].startswith("f"):
            assert all(math.isfinite(v) for v in values), f"non-finite {field['name']}"
    if expect_ids:
        assert sorted(arrays["id"]) == list(range(n)), "ids are not 0..n-1"
    return head, arrays


def test_whole_file_passes_crc_validation(log_path):
    with open(log_path, "rb") as f:
        records = list(StreamReader(f, validate_crcs=True).records)
    assert type(records[-1]).__name__ == "Footer"


def test_summary_has_the_contract_channels(log):
    summary = log["summary"]
    topics = {ch.topic for ch in summary.channels.values()}
    assert {"/diagnostics", "/particles", "/boundary"} <= topics
    stats = summary.statistics
    assert stats.message_count == sum(len(v) for v in log["messages"].values())
    assert summary.chunk_indexes, "no chunk indexes"


def test_particles_decode_from_the_schema_record_alone(log):
    ch, layout = frame_layout(log["summary"], "/particles")
    frames = log["messages"].get("/particles", [])
    assert frames, "no /particles messages"
    last_time = -1
    counts = set()
    for _, _, message in frames:
        assert message.log_time >= last_time, "frames out of time order"
        last_time = message.log_time
        head, _ = check_frame(layout, message)
        counts.add(head["count"])
        assert head["count"] > 0
    assert len(counts) == 1, f"particle count changed between frames: {counts}"
    run = log["metadata"].get("powder.run", {})
    if "fluid_particles" in run:
        assert counts == {int(run["fluid_particles"])}
    sequences = [m.sequence for _, _, m in frames]
    assert sequences == sorted(sequences)


def test_boundary_uses_the_same_layout(log):
    _, layout = frame_layout(log["summary"], "/boundary")
    msgs = log["messages"].get("/boundary", [])
    assert len(msgs) <= 1
    for _, _, message in msgs:
        head, _ = check_frame(layout, message, expect_ids=False)
        run = log["metadata"].get("powder.run", {})
        if "boundary_particles" in run:
            assert head["count"] == int(run["boundary_particles"])


def test_diagnostics_are_json_matching_the_schema(log):
    ch, schema = channel_schema(log["summary"], "/diagnostics")
    assert ch is not None and schema is not None
    assert ch.message_encoding == "json"
    assert schema.encoding == "jsonschema"
    js = json.loads(schema.data)
    required = js["required"]
    props = js["properties"]
    msgs = log["messages"].get("/diagnostics", [])
    assert msgs, "no /diagnostics messages"
    for _, _, message in msgs:
        d = json.loads(message.data)
        missing = [k for k in required if k not in d]
        assert not missing, f"missing {missing}"
        if js.get("additionalProperties") is False:
            extra = [k for k in d if k not in props]
            assert not extra, f"additional {extra}"
        for k, v in d.items():
            kind = props[k]["type"]
            if kind == "integer":
                assert isinstance(v, int) and not isinstance(v, bool), k
            elif kind == "number":
                assert isinstance(v, (int, float)) and math.isfinite(v), k
            if "minimum" in props[k]:
                assert v >= props[k]["minimum"], f"{k} = {v}"
        if "t" in d:
            assert math.isclose(d["t"], message.log_time / 1e9, rel_tol=0, abs_tol=1e-9)


def test_metadata_and_attachments(log):
    assert "powder.run" in log["metadata"]
    atts = log["attachments"]
    assert "resolved_scene.json" in atts
    json.loads(atts["resolved_scene.json"].data)
    assert atts["resolved_scene.json"].media_type == "application/json"
    scenes = [a for a in atts.values() if a.media_type == "application/toml"]
    assert len(scenes) == 1
