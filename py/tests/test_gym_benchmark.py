"""The Gymnasium benchmark (grp_model.gym_benchmark): its experts succeed on their own, and the
command runs end to end at a small size and writes its table."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("gymnasium")
pytest.importorskip("sklearn")
pytest.importorskip("mujoco")

from grp_model.gym_benchmark import TASKS, TEST_SEED, expert_episodes  # noqa: E402


@pytest.mark.parametrize("name", sorted(TASKS))
def test_expert_succeeds_with_left_to_right_phases(name: str) -> None:
    """On 10 test resets the expert succeeds (at least 9 times: the pendulum's energy pump
    misses about one reset in a hundred) and its phases never go back."""
    task = TASKS[name]
    env = task.make_env()
    eps = expert_episodes(task, env, [TEST_SEED + i for i in range(10)])
    assert sum(e.success for e in eps) >= 9, [e.success for e in eps]
    for e in eps:
        assert np.all(np.diff(e.phases) >= 0), e.phases
        assert e.phases.max() < len(task.phases)
        assert len(e.observations) == len(e.actions) + 1
    # Every phase is reached on some reset (the last one at least on most).
    assert {int(p) for e in eps for p in np.unique(e.phases)} == set(range(len(task.phases)))


def test_benchmark_command_small(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    p = subprocess.run(
        [
            sys.executable, "-m", "grp_model.gym_benchmark", "--out", str(out),
            "--demos", "4", "--resets", "3", "--val-resets", "3", "--mlp-iter", "30",
            "--grp-episodes", "2", "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    result = json.loads((out / "benchmark.json").read_text())
    md = (out / "benchmark.md").read_text()
    assert set(result["tasks"]) == set(TASKS)
    for name, t in result["tasks"].items():
        assert t["demonstrations"]["episodes"] == 4
        exp = t["controllers"]["expert"]
        assert exp["episodes"] == 3
        # The expert succeeds on its own test resets.
        assert exp["success_rate"] == 1.0, (name, exp)
        mlp = t["controllers"]["mlp"]
        assert mlp["episodes"] == 3 and 0.0 <= mlp["success_rate"] <= 1.0
        assert t["recipes"]["mlp"]["chosen"] in [c["recipe"] for c in t["recipes"]["mlp"]["candidates"]]
        grp = t["controllers"]["grp"]
        if result["grp"]:
            assert grp is not None, t["recipes"]["grp"]
            seg = grp["segmentation"]
            for where in ("closed_loop_test", "demonstrations_replayed"):
                assert 0.0 <= seg[where]["nmi"] <= 1.0 + 1e-9
                assert -1.0 <= seg[where]["ari"] <= 1.0 + 1e-9
        else:
            assert grp is None
        assert f"| {name} | expert | 100 % |" in md
