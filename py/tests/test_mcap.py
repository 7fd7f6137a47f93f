"""`read_mcap`: the CLI's logs as arrays; damaged files raise `McapError`."""

from __future__ import annotations

from pathlib import Path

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
