"""Shared fixtures: the `grp` binary (for CLI parity tests) and a small trained model."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any

import pytest

import grp_model

PY_DIR = Path(__file__).resolve().parent.parent
WORKSPACE = PY_DIR.parent
EXAMPLES = PY_DIR / "examples"

#: Episodes of the session's small model: enough to exercise every path, fast to train.
EPISODES = 3


@pytest.fixture(scope="session")
def grp_bin() -> Path:
    """The `grp` binary: $GRP_BIN, else built once with `cargo build -p grp-cli --bin grp`."""
    env = os.environ.get("GRP_BIN")
    if env:
        path = Path(env)
        if not path.is_file():
            pytest.fail(f"GRP_BIN={env} is not a file")
        return path
    try:
        subprocess.run(
            ["cargo", "build", "-q", "-p", "grp-cli", "--bin", "grp"],
            cwd=WORKSPACE,
            check=True,
        )
        meta = subprocess.run(
            ["cargo", "metadata", "--format-version", "1", "--no-deps"],
            cwd=WORKSPACE,
            check=True,
            capture_output=True,
            text=True,
        )
    except (OSError, subprocess.CalledProcessError) as e:
        pytest.skip(f"cannot build the grp binary (set GRP_BIN): {e}")
    target = Path(json.loads(meta.stdout)["target_directory"])
    return target / "debug" / "grp"


def run_grp(grp_bin: Path, *args: Any) -> subprocess.CompletedProcess[str]:
    """Runs `grp` with the arguments (stringified); fails the test on a non-zero exit."""
    p = subprocess.run(
        [str(grp_bin), *map(str, args)], capture_output=True, text=True, cwd=PY_DIR
    )
    assert p.returncode == 0, f"grp {' '.join(map(str, args))} failed:\n{p.stderr}"
    return p


#: The defaults with each joint segmented on its own, so that the joints may differ in layers.
SMALL_APART = {"shared_segments": False}


@pytest.fixture(scope="session")
def trained() -> grp_model.TrainResult:
    """A hip (1 layer) + knee (3 layers) pair of the default recipe trained for a few episodes,
    seed 5, each joint segmented on its own (small on purpose: the defaults have 6 layers each,
    segmented together)."""
    return grp_model.train(SMALL_APART, episodes=EPISODES, seed=5, hip_layers=1, knee_layers=3)


@pytest.fixture(scope="session")
def model(trained: grp_model.TrainResult) -> grp_model.Model:
    return trained.model


@pytest.fixture(scope="session")
def demos() -> list[grp_model.Swing]:
    """Six target-controller swings (demonstrations)."""
    return grp_model.demonstrations(n=6, seed=11)
