"""`read_mcap`: the CLI's logs as arrays; damaged files raise `McapError`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import grp_model
from conftest import run_grp

IC = dict(alpha_tgt_deg=66.0, hip_velocity=-1.5, knee_velocity=-5.0)


@pytest.fixture(scope="module")
def logs(grp_bin: Path, tmp_path_factory: pytest.TempPathFactory, model: grp_model.Model) -> Path:
    d = tmp_path_factory.mktemp("logs")
    model.save(d / "model.json")
    common = ["--alpha-tgt-deg", 66, "--hip-velocity", -1.5, "--knee-velocity", -5]
    run_grp(grp_bin, "simulate", *common, "--out", d / "target.mcap")
    run_grp(
        grp_bin, "simulate", *common, "--controller", d / "model.json", "--out", d / "learned.mcap"
    )
    return d


pytestmark = pytest.mark.cli


def test_state_topic_matches_simulate(logs: Path) -> None:
    data = grp_model.read_mcap(logs / "target.mcap")
    sw = grp_model.simulate(**IC)
    st = data["/swingleg/state"]
    assert st["log_time_ns"].dtype == np.uint64 and np.all(np.diff(st["log_time_ns"]) > 0)
    np.testing.assert_array_equal(st["hip_angle_rad"], sw.state[:, 0])
    np.testing.assert_array_equal(st["knee_velocity_rad_s"], sw.state[:, 3])
    np.testing.assert_array_equal(st["knee_torque_nm"], sw.torque[:, 1])
    np.testing.assert_array_equal(st["t_s"], sw.t)
    assert st["swing"].dtype == np.int64
    swing = data["/swingleg/swing"]
    assert swing["outcome"].tolist() == ["touchdown"]
    assert swing["error_deg"][0] == pytest.approx(sw.error_deg)
    assert "/tf" in data and "translation.x" in data["/tf"]


def test_layer_fields_are_two_dimensional(logs: Path) -> None:
    data = grp_model.read_mcap(logs / "learned.mcap")
    sw = grp_model.simulate(**IC, controller=logs / "model.json")
    assert sw.policy is not None
    knee = data["/grp/knee"]
    assert knee["generator_nm"].shape == (len(sw), 3)
    np.testing.assert_array_equal(knee["generator_nm"], sw.policy["knee"]["generator"])
    np.testing.assert_array_equal(knee["responsibility"], sw.policy["knee"]["responsibility"])
    np.testing.assert_array_equal(knee["total_nm"], sw.torque[:, 1])
    assert data["/grp/hip"]["generator_nm"].shape == (len(sw), 1)


def test_topic_filter(logs: Path) -> None:
    data = grp_model.read_mcap(logs / "target.mcap", topics=["/swingleg/swing"])
    assert list(data) == ["/swingleg/swing"]


def test_python_mcap_reader_agrees(logs: Path) -> None:
    mcap_reader = pytest.importorskip("mcap.reader")
    with open(logs / "target.mcap", "rb") as f:
        reader = mcap_reader.make_reader(f, validate_crcs=True)
        counts: dict[str, int] = {}
        for _, channel, _ in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    data = grp_model.read_mcap(logs / "target.mcap")
    assert {t: len(v["log_time_ns"]) for t, v in data.items()} == counts


@pytest.mark.parametrize(
    "damage, kind",
    [
        (lambda b: b[: len(b) // 2], "truncated"),
        (lambda b: b"", "empty"),
        (lambda b: b"hello, not an mcap file" * 10, "not_mcap"),
        (lambda b: b[:-40] + bytes(40), None),
        (lambda b: b[:200] + bytes([b[200] ^ 0xFF]) + b[201:], None),
    ],
)
def test_damaged_files_raise_mcap_error(
    logs: Path, tmp_path: Path, damage: object, kind: str | None
) -> None:
    good = (logs / "target.mcap").read_bytes()
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(damage(good))  # type: ignore[operator]
    with pytest.raises(grp_model.McapError) as e:
        grp_model.read_mcap(bad)
    assert str(bad) in str(e.value)
    if kind is not None:
        assert e.value.kind == kind
    assert isinstance(e.value, grp_model.GrpError)


def test_random_damage_never_crashes(logs: Path, tmp_path: Path) -> None:
    good = (logs / "target.mcap").read_bytes()
    rng = np.random.default_rng(0)
    for i in range(30):
        b = bytearray(good)
        for j in rng.integers(0, len(b), size=5):
            b[int(j)] = int(rng.integers(0, 256))
        p = tmp_path / f"f{i}.mcap"
        p.write_bytes(bytes(b))
        try:
            grp_model.read_mcap(p)
        except grp_model.McapError:
            pass


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        grp_model.read_mcap(tmp_path / "none.mcap")


# ---- The columns against an independent decode: the Python `mcap` reader + json + the
# flattening rules of `read_mcap`'s docstring written out in Python (the reader of 0.1.0). ----

_Scalar = (int, float, str, bool, type(None))


def _walk(obj: dict[str, Any], prefix: str, out: dict[str, Any], top: set[str]) -> None:
    for key, value in obj.items():
        name = prefix + key
        if isinstance(value, dict):
            _walk(value, name + ".", out, top)
        elif (
            isinstance(value, list)
            and value
            and all(isinstance(e, dict) and all(isinstance(v, _Scalar) for v in e.values()) for e in value)
        ):
            keys: dict[str, None] = {}
            for e in value:
                keys.update(dict.fromkeys(e))
            for k in keys:
                col = k if (prefix == "" and k not in top) else f"{name}.{k}"
                out[col] = [e.get(k) for e in value]
        else:
            out[name] = value


def _column(values: list[Any]) -> np.ndarray[Any, Any]:
    present = [v for v in values if v is not None]
    if all(isinstance(v, bool) for v in present) and len(present) == len(values) and present:
        return np.array(values, dtype=bool)
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        if len(present) == len(values) and all(isinstance(v, int) for v in present):
            return np.array(values, dtype=np.int64)
        return np.array([np.nan if v is None else v for v in values], dtype=np.float64)
    if all(isinstance(v, str) for v in present) and len(present) == len(values):
        return np.array(values, dtype=str)
    if all(
        isinstance(v, list)
        and all(isinstance(e, (int, float, type(None))) and not isinstance(e, bool) for e in v)
        for v in present
    ):
        width = max((len(v) for v in present), default=0)
        out = np.full((len(values), width), np.nan)
        for i, v in enumerate(values):
            if v:
                out[i, : len(v)] = [np.nan if e is None else e for e in v]
        return out
    col = np.empty(len(values), dtype=object)
    for i, v in enumerate(values):
        col[i] = v
    return col


def _reference_decode(path: Path) -> dict[str, dict[str, np.ndarray[Any, Any]]]:
    from mcap.reader import make_reader

    msgs: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f, validate_crcs=True).iter_messages(
            log_time_order=False
        ):
            msgs.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
    out: dict[str, dict[str, np.ndarray[Any, Any]]] = {}
    for topic, items in msgs.items():
        n = len(items)
        top: set[str] = set()
        for _, m in items:
            top.update(m)
        cols: dict[str, list[Any]] = {}
        for i, (_, m) in enumerate(items):
            flat: dict[str, Any] = {}
            _walk(m, "", flat, top)
            for k, v in flat.items():
                cols.setdefault(k, [None] * n)[i] = v
        res = {"log_time_ns": np.array([t for t, _ in items], dtype=np.uint64)}
        res.update({k: _column(v) for k, v in cols.items()})
        out[topic] = res
    return out


@pytest.mark.parametrize("name", ["target.mcap", "learned.mcap"])
def test_columns_equal_the_python_mcap_readers_decode(logs: Path, name: str) -> None:
    pytest.importorskip("mcap.reader")
    got = grp_model.read_mcap(logs / name)
    want = _reference_decode(logs / name)
    assert sorted(got) == sorted(want)
    for topic, cols in want.items():
        assert sorted(got[topic]) == sorted(cols), topic
        for field, w in cols.items():
            g = got[topic][field]
            assert g.dtype == w.dtype and g.shape == w.shape, (topic, field, g.dtype, w.dtype)
            if w.dtype == object:
                # Nested values are kept as their JSON text; decoded they are the same.
                assert all(isinstance(x, str) or x is None for x in g), (topic, field)
                assert got[topic].objects(field).tolist() == w.tolist(), (topic, field)
            else:
                # Bit for bit, NaN where absent.
                np.testing.assert_array_equal(g, w, err_msg=f"{topic} {field}", strict=True)
    # The scene's entities are JSON text; a layer field is 2-D; strings are str.
    assert got["/swingleg/scene"]["entities"].dtype == object
    ents = got["/swingleg/scene"].objects("entities")
    assert ents[0][0]["id"] == "leg" and isinstance(ents[0][0]["lines"], list)
    with pytest.raises(TypeError, match="not a column of JSON text"):
        got["/swingleg/state"].objects("t_s")
    assert got["/tf"]["child_frame_id"].dtype.kind == "U"
    if name == "learned.mcap":
        assert got["/grp/knee"]["reference_responsibility"].ndim == 2


def test_topics_are_data_frames(logs: Path) -> None:
    pd = pytest.importorskip("pandas")
    log = grp_model.read_mcap(logs / "learned.mcap")
    assert isinstance(log, grp_model.McapLog) and isinstance(log, dict)
    st = log["/swingleg/state"].to_pandas()
    assert isinstance(st, pd.DataFrame) and len(st) == len(log["/swingleg/state"]["t_s"])
    np.testing.assert_array_equal(st["hip_angle_rad"].to_numpy(), log["/swingleg/state"]["hip_angle_rad"])
    knee = log.to_pandas("/grp/knee")
    g = log["/grp/knee"]["generator_nm"]
    for k in range(g.shape[1]):
        np.testing.assert_array_equal(knee[f"generator_nm[{k}]"].to_numpy(), g[:, k])
    frames = log.frame()
    assert set(frames) == set(log) and all(isinstance(f, pd.DataFrame) for f in frames.values())
    with pytest.raises(KeyError, match="no topic"):
        log.to_pandas("/nope")


def test_topics_as_polars(logs: Path) -> None:
    pl = pytest.importorskip("polars")
    log = grp_model.read_mcap(logs / "learned.mcap")
    df = log["/grp/hip"].to_polars()
    assert isinstance(df, pl.DataFrame) and df.height == len(log["/grp/hip"]["t_s"])
    np.testing.assert_array_equal(df["total_nm"].to_numpy(), log["/grp/hip"]["total_nm"])
    scene = log["/swingleg/scene"].to_polars()
    assert scene.height == len(log["/swingleg/scene"]["log_time_ns"])


def _foreign(path: Path, encoding: str, schema: bytes, data: bytes) -> None:
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="someone else")
        sid = w.register_schema(name="other.Thing", encoding=encoding, data=schema)
        enc = "json" if encoding == "jsonschema" else encoding
        cid = w.register_channel(topic="/other", message_encoding=enc, schema_id=sid)
        w.add_message(channel_id=cid, log_time=1, publish_time=1, data=data)
        w.finish()


def test_foreign_mcap_files(tmp_path: Path) -> None:
    pytest.importorskip("mcap.writer")
    p = tmp_path / "foreign.mcap"
    # Another encoding than JSON: refused, saying which.
    _foreign(p, "protobuf", b"\x0a\x00", b"\x08\x96\x01")
    with pytest.raises(grp_model.McapError, match="protobuf") as e:
        grp_model.read_mcap(p)
    assert e.value.kind == "content" and str(p) in str(e.value)
    # A message that is not JSON, or not a JSON object: refused, naming the message. (A schema
    # grp does not write is not checked further: grp reads its own messages into their types.)
    _foreign(p, "jsonschema", b'{"type": "object"}', b"[1, 2")
    with pytest.raises(grp_model.McapError, match="message 0 on /other .*not valid JSON"):
        grp_model.read_mcap(p)
    _foreign(p, "jsonschema", b'{"type": "object"}', b"[1, 2]")
    with pytest.raises(grp_model.McapError, match="/other: message 1: a message is not a JSON object"):
        grp_model.read_mcap(p)
    # A sound JSON log of another program is read like a grp log.
    _foreign(p, "jsonschema", b'{"type": "object"}', b'{"a": 1, "b": {"c": "x"}}')
    log = grp_model.read_mcap(p)
    assert log["/other"]["a"].tolist() == [1] and log["/other"]["b.c"].tolist() == ["x"]
