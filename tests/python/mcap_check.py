"""Independent checker for the MCAP logs written by ``grp`` (crates/grp-jobs/src/mcaplog).

Uses only the PyPI ``mcap`` reader and ``jsonschema``, none of the Rust code, so that it
catches what the Rust writer and the Rust ``inspect`` could both get wrong.

What it checks, for each file:

* it opens with ``make_reader(f, validate_crcs=True)``, has a summary with statistics, and
  every chunk read through the chunk indexes passes its CRC;
* a second, linear pass (``StreamReader(validate_crcs=True)``) checks the data section CRC and
  sees exactly the same messages, in the same order, as the indexed pass; the message index
  records after each chunk list as many messages per channel as the chunk holds; message
  counts, time range, channel/schema/chunk/metadata counts agree with the statistics;
* every channel has message encoding ``json`` and a schema of encoding ``jsonschema``, which is
  a valid JSON Schema; every message parses with ``json.loads`` and validates against its
  channel's schema (from the file's schema records; each schema is checked against its
  meta-schema with ``jsonschema``, messages are validated with ``jsonschema_rs`` when it is
  installed — 50× faster — else with ``jsonschema``); ``foxglove.*`` schemas equal the
  official copies, so messages validate against those too;
* ``log_time`` never decreases across channels, ``publish_time == log_time``, every Foxglove
  ``timestamp`` (FrameTransform's, and each SceneUpdate entity's) equals the log time;
* the messages of each swing (their ``swing`` field) occupy contiguous, non-overlapping time
  spans, and each swing has at most one ``/swingleg/swing`` message.

Use ``check(path)`` from Python (returns a dict, raises ``CheckError``), or run
``python mcap_check.py FILE.mcap...``: prints one line per good file, exits 1 with the reason
on the first bad one (2 on bad usage).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from pathlib import Path
from typing import Any, Dict, List, Optional

from jsonschema import Draft202012Validator, validators
from jsonschema.exceptions import SchemaError
from mcap.reader import make_reader
from mcap.records import Channel, DataEnd, Message, MessageIndex, Metadata, Chunk
from mcap.stream_reader import StreamReader, breakup_chunk

MAGIC = b"\x89MCAP0\r\n"

#: Where the official Foxglove schemas are kept in this repository.
DEFAULT_FOXGLOVE_DIR = (
    Path(__file__).resolve().parents[2] / "crates" / "grp-jobs" / "schemas" / "foxglove"
)


class CheckError(Exception):
    """A file is damaged or breaks the grp log conventions; the message says how."""


try:  # much faster (a compiled validator); an independent implementation too, not grp's
    import jsonschema_rs
except ImportError:  # pragma: no cover - the pure-Python jsonschema alone is enough, only slower
    jsonschema_rs = None

_CHECKED_SCHEMAS: Dict[str, Any] = {}


class _Error:
    """The first validation error, whichever library found it."""

    def __init__(self, path: List[Any], message: str):
        self.absolute_path = path
        self.message = message


class _RsValidator:
    def __init__(self, doc: Any):
        self._v = jsonschema_rs.validator_for(doc)

    def iter_errors(self, value: Any):
        for e in self._v.iter_errors(value):
            yield _Error(list(e.instance_path), e.message)


def _validator(doc: Any, what: str):
    # The schema itself is checked against its meta-schema by `jsonschema` (once per distinct
    # schema per process: the same few schemas recur in every file).
    key = json.dumps(doc, sort_keys=True)
    if key not in _CHECKED_SCHEMAS:
        cls = validators.validator_for(doc, default=Draft202012Validator)
        try:
            cls.check_schema(doc)
        except SchemaError as e:
            raise CheckError(f"{what} is not a valid JSON Schema: {e.message}") from None
        _CHECKED_SCHEMAS[key] = _RsValidator(doc) if jsonschema_rs is not None else cls(doc)
    return _CHECKED_SCHEMAS[key]


def _official(name: str, foxglove_dir: Optional[Path]) -> Optional[Any]:
    if foxglove_dir is None or not name.startswith("foxglove."):
        return None
    path = foxglove_dir / (name.split(".", 1)[1] + ".json")
    if not path.is_file():
        raise CheckError(f"no official schema for {name} in {foxglove_dir}")
    return json.loads(path.read_text())


def _stamps(value: Any) -> List[Any]:
    out = []
    if isinstance(value, dict):
        if "timestamp" in value:
            out.append(value["timestamp"])
        for e in value.get("entities", []) or []:
            if isinstance(e, dict) and "timestamp" in e:
                out.append(e["timestamp"])
    return out


def check(path: "str | os.PathLike[str]", foxglove_dir: Optional[Path] = DEFAULT_FOXGLOVE_DIR) -> Dict[str, Any]:
    """Checks one grp MCAP log; see the module docstring for what is checked.

    Returns ``{"counts": {topic: messages}, "messages": int, "chunks": int,
    "time_range": (first_ns, last_ns) or None, "swings": {index: (start_ns, end_ns, count)},
    "swing_summaries": [dict], "metadata": {name: dict}}``. Raises ``CheckError``.
    """
    path = Path(path)
    try:
        return _check(path, foxglove_dir)
    except CheckError as e:
        raise CheckError(f"{path}: {e}") from None
    except Exception as e:  # the mcap reader's own errors: CRCs, truncation, bad records
        raise CheckError(f"{path}: {type(e).__name__}: {e}") from None


def _check(path: Path, foxglove_dir: Optional[Path]) -> Dict[str, Any]:
    if path.stat().st_size == 0:
        raise CheckError("empty file")
    with open(path, "rb") as f:
        head = f.read(8)
        f.seek(max(0, path.stat().st_size - 8))
        tail = f.read(8)
    if head != MAGIC:
        raise CheckError(f"not an MCAP file (starts with {head!r})")
    if tail != MAGIC or path.stat().st_size < 8 + 29 + 8:
        raise CheckError("truncated: no footer or end magic (the writer was interrupted)")
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        if summary is None:
            raise CheckError("no summary section")
        stats = summary.statistics
        if stats is None:
            raise CheckError("the summary has no statistics")

        checkers = {}
        for sid, schema in summary.schemas.items():
            if schema.encoding != "jsonschema":
                raise CheckError(f"schema {schema.name} has encoding {schema.encoding!r}, not jsonschema")
            doc = json.loads(schema.data)
            own = _validator(doc, f"schema {schema.name}")
            official = _official(schema.name, foxglove_dir)
            if official is not None and official != doc:
                raise CheckError(f"schema {schema.name} differs from the official Foxglove schema")
            # The official copy equals the file's schema (checked above): validating against
            # `own` is validating against the official schema.
            checkers[sid] = (schema.name, own, None)
        for cid, ch in summary.channels.items():
            if ch.message_encoding != "json":
                raise CheckError(f"channel {ch.topic} has message encoding {ch.message_encoding!r}, not json")
            if ch.schema_id not in checkers:
                raise CheckError(f"channel {ch.topic} has no schema (id {ch.schema_id})")

        # Pass 1: through the chunk indexes, in file order.
        indexed = [
            (channel.id, message.log_time, hashlib.sha1(message.data).digest())
            for _schema, channel, message in reader.iter_messages(log_time_order=False)
        ]

        # Pass 2: linear, with the data section CRC.
        f.seek(0)
        linear: List[Message] = []
        channels: Dict[int, Channel] = {}
        metadata: Dict[str, Dict[str, str]] = {}
        chunks = 0
        saw_data_end = False
        chunk_counts: Optional[Dict[int, int]] = None
        index_counts: Dict[int, int] = {}

        def close_chunk():
            if chunk_counts is not None and chunk_counts != index_counts:
                raise CheckError(
                    f"message indexes after chunk {chunks} list {index_counts} messages per "
                    f"channel, the chunk holds {chunk_counts}"
                )

        for record in StreamReader(f, validate_crcs=True, emit_chunks=True).records:
            if isinstance(record, Chunk):
                close_chunk()
                chunks += 1
                chunk_counts, index_counts = {}, {}
                for inner in breakup_chunk(record, validate_crc=True):
                    if isinstance(inner, Channel):
                        channels[inner.id] = inner
                    elif isinstance(inner, Message):
                        linear.append(inner)
                        chunk_counts[inner.channel_id] = chunk_counts.get(inner.channel_id, 0) + 1
            elif isinstance(record, MessageIndex):
                index_counts[record.channel_id] = len(record.records)
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                linear.append(record)
            elif isinstance(record, Metadata):
                metadata[record.name] = dict(record.metadata)
            elif isinstance(record, DataEnd):
                close_chunk()
                chunk_counts = None
                saw_data_end = True
        if not saw_data_end:
            raise CheckError("no Data End record")

    lin = [(m.channel_id, m.log_time, hashlib.sha1(m.data).digest()) for m in linear]
    if lin != indexed:
        raise CheckError(
            f"the chunk indexes lead to {len(indexed)} messages, a linear read finds {len(lin)} "
            "(or they differ)"
        )
    for what, stated, read in [
        ("messages", stats.message_count, len(linear)),
        ("chunks", stats.chunk_count, chunks),
        ("channels", stats.channel_count, len(summary.channels)),
        ("schemas", stats.schema_count, len(summary.schemas)),
        ("metadata records", stats.metadata_count, len(metadata)),
    ]:
        if stated != read:
            raise CheckError(f"statistics count {stated} {what}, the file holds {read}")

    counts: Dict[str, int] = {}
    spans: Dict[int, List[int]] = {}
    swing_summaries = []
    last = None
    for m in linear:
        ch = summary.channels.get(m.channel_id)
        if ch is None or channels.get(m.channel_id) is None:
            raise CheckError(f"message on unknown channel {m.channel_id}")
        where = f"message {m.sequence} on {ch.topic} at log time {m.log_time} ns"
        if last is not None and m.log_time < last:
            raise CheckError(f"{where}: log time goes back (previous {last} ns)")
        last = m.log_time
        if m.publish_time != m.log_time:
            raise CheckError(f"{where}: publish time {m.publish_time} differs from log time")
        try:
            value = json.loads(m.data)
        except ValueError as e:
            raise CheckError(f"{where}: not JSON: {e}") from None
        name, own, official = checkers[ch.schema_id]
        for v in (own, official):
            if v is None:
                continue
            err = next(iter(v.iter_errors(value)), None)
            if err is not None:
                at = "/".join(str(p) for p in err.absolute_path) or "(top level)"
                raise CheckError(f"{where}: does not match schema {name} at {at}: {err.message}")
        if name.startswith("foxglove."):
            for ts in _stamps(value):
                if ts["sec"] * 1_000_000_000 + ts["nsec"] != m.log_time:
                    raise CheckError(f"{where}: timestamp {ts} is not the log time")
        if isinstance(value, dict) and isinstance(value.get("swing"), int):
            s = spans.setdefault(value["swing"], [m.log_time, m.log_time, 0])
            s[0] = min(s[0], m.log_time)
            s[1] = max(s[1], m.log_time)
            s[2] += 1
        if ch.topic == "/swingleg/swing":
            swing_summaries.append(value)
        counts[ch.topic] = counts.get(ch.topic, 0) + 1

    for cid, n in stats.channel_message_counts.items():
        topic = summary.channels[cid].topic
        if counts.get(topic, 0) != n:
            raise CheckError(f"statistics count {n} messages on {topic}, the file holds {counts.get(topic, 0)}")
    if linear and (stats.message_start_time, stats.message_end_time) != (
        min(m.log_time for m in linear),
        max(m.log_time for m in linear),
    ):
        raise CheckError("statistics time range differs from the messages'")

    ordered = sorted(spans.items(), key=lambda kv: kv[1][0])
    for (a, sa), (b, sb) in zip(ordered, ordered[1:]):
        if sb[0] <= sa[1]:
            raise CheckError(f"swings {a} and {b} overlap in log time")
    indices = [s["swing"] for s in swing_summaries]
    if len(set(indices)) != len(indices):
        raise CheckError("a swing has more than one /swingleg/swing message")

    return {
        "counts": counts,
        "messages": len(linear),
        "chunks": chunks,
        "time_range": (linear[0].log_time, linear[-1].log_time) if linear else None,
        "swings": {k: tuple(v) for k, v in spans.items()},
        "swing_summaries": swing_summaries,
        "metadata": metadata,
    }


def main(argv: Optional[List[str]] = None) -> int:
    p = argparse.ArgumentParser(description="Check grp MCAP logs with the Python mcap reader.")
    p.add_argument("files", nargs="+", type=Path)
    p.add_argument(
        "--foxglove-schemas",
        type=Path,
        default=DEFAULT_FOXGLOVE_DIR,
        help="directory of the official foxglove JSON schemas (default: %(default)s)",
    )
    args = p.parse_args(argv)
    for path in args.files:
        try:
            r = check(path, args.foxglove_schemas)
        except CheckError as e:
            print(f"mcap_check: {e}", file=sys.stderr)
            return 1
        except OSError as e:
            print(f"mcap_check: {path}: {e}", file=sys.stderr)
            return 1
        topics = ", ".join(f"{t} {n}" for t, n in sorted(r["counts"].items()))
        print(f"{path}: ok: {r['messages']} messages in {r['chunks']} chunks, "
              f"{len(r['swings'])} swings ({topics})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
