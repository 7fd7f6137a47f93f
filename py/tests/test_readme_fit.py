"""The `fit` and `Policy` examples of README.md and py/README.md run as written."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest

import grp_model as gm

ROOT = Path(__file__).resolve().parents[2]


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), re.S)


def block_with(path: Path, text: str) -> str:
    found = [b for b in python_blocks(path) if text in b]
    assert len(found) == 1, f"{path.name}: {len(found)} python blocks contain {text!r}"
    return found[0]


def test_the_readme_fit_example_runs() -> None:
    ns: dict[str, Any] = {}
    exec(block_with(ROOT / "README.md", "gm.fit(demos"), ns)
    assert ns["res"].report["live_layers"] >= 1
    assert ns["policy"](ns["demos"][0][0][0]).shape == (1,)


def test_the_py_readme_fit_example_runs() -> None:
    ns: dict[str, Any] = {"gm": gm}
    exec(block_with(ROOT / "py" / "README.md", "gm.fit(demos"), ns)
    assert ns["res"].report["live_layers"] >= 1


def test_the_py_readme_policy_loop_drives_the_swing_leg_env(model: gm.Model) -> None:
    gym = pytest.importorskip("gymnasium")
    import grp_model.envs  # noqa: F401

    block = block_with(ROOT / "py" / "README.md", "run.model.policy()")
    loop = block[block.index("policy = run.model.policy()"):]
    run = type("Run", (), {"model": model})()
    ns: dict[str, Any] = {"run": run, "env": gym.make("grp_model/SwingLeg-v0")}
    exec(loop, ns)
    assert ns["done"] and (ns["terminated"] or ns["truncated"])
