"""`py/examples/*.py` run as smoke tests; each prints one summary line checked here."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import EXAMPLES, run_grp

EXPECTED = {
    "simulate_swing.py": r"^target: touchdown, error \d+\.\d+°; python PD: \w+",
    "custom_controller.py": r"^passive swing: energy drift \S+ J over \d+ steps; replayed target: identical$",
    "train_and_plot.py": r"^trained hip 1 / knee 3 layers for \d+ episodes: learned mean error (\d+\.\d+°|-), touchdowns \d+/\d+",
    "read_log.py": r"^\S+\.mcap: \d+ topics, /swingleg/state \d+ steps, outcome \w+",
}


def test_every_example_is_checked() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


def run_example(name: str, *args: str, env: dict[str, str] | None = None) -> str:
    p = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    lines = p.stdout.strip().splitlines()
    assert len(lines) == 1, p.stdout
    assert re.search(EXPECTED[name], lines[0]), lines[0]
    return lines[0]


@pytest.mark.parametrize("name", ["simulate_swing.py", "custom_controller.py"])
def test_example(name: str) -> None:
    run_example(name)


def test_train_and_plot(tmp_path: Path) -> None:
    png = tmp_path / "responsibility.png"
    line = run_example(
        "train_and_plot.py", env={"GRP_EXAMPLE_EPISODES": "3", "GRP_EXAMPLE_PLOT": str(png)}
    )
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "no plot" in line
    else:
        assert png.is_file() and png.stat().st_size > 1000


@pytest.mark.cli
def test_read_log(grp_bin: Path, tmp_path: Path) -> None:
    log = tmp_path / "swing.mcap"
    run_grp(grp_bin, "simulate", "--alpha-tgt-deg", 70, "--hip-velocity", -2, "--knee-velocity", -4, "--out", log)
    run_example("read_log.py", str(log))
