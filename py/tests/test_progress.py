"""``train``'s progress lines (issue 32, items 7 and 10): on by default in a terminal or a
notebook, one line when each stage starts and ends, never a change of the result."""

from __future__ import annotations

import io
import sys

import pytest

import grp_model
from grp_model import _progress

# Every stage in seconds: segmentation rounds, the merge, the split, the calibration and the
# closed-loop switch choice (as tests/tests/terminal.rs's STAGED_CONFIG).
STAGED = {
    "seed": 5,
    "scenario": {"train_swings": 6, "test_swings": 4},
    # A dict replaces the whole learner config (the GrpConfig defaults: no split), so the
    # run's split_tolerance is given.
    "hip": {"layers": 4, "episodes": 120, "segment_every": 20, "segment_rounds": 3,
            "split_tolerance": 0.03, "split_refit_episodes": 50},
    "knee": {"layers": 4, "episodes": 120, "segment_every": 20, "segment_rounds": 3,
             "split_tolerance": 0.03, "split_refit_episodes": 50},
}


def test_every_stage_gets_a_line_and_the_model_is_the_same(
    capsys: pytest.CaptureFixture[str],
) -> None:
    shown = grp_model.train(STAGED, progress=True)
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.startswith("grp_model.train: ")]
    for stage in ("merge", "split", "calibration", "switch choice"):
        assert sum(f": {stage} started" in line for line in lines) == 1, err
        assert sum(f": {stage} done: " in line for line in lines) == 1, err
    assert sum("episode 120/120, segment RMSE hip " in line for line in lines) == 1, err
    # The order the stages run in.
    at = [next(i for i, line in enumerate(lines) if f": {s} started" in line)
          for s in ("merge", "split", "calibration", "switch choice")]
    assert at == sorted(at), err
    quiet = grp_model.train(STAGED, progress=False)
    assert capsys.readouterr().err == ""
    assert shown.model.content_hash == quiet.model.content_hash


def test_the_default_follows_the_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    monkeypatch.delitem(sys.modules, "ipykernel", raising=False)
    monkeypatch.setattr(sys, "stderr", Tty())
    assert _progress.default_progress()
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not _progress.default_progress()
    # In a notebook stderr is no terminal, but progress is shown.
    monkeypatch.setitem(sys.modules, "ipykernel", sys)
    assert _progress.default_progress()


def test_a_callback_replaces_the_lines(capsys: pytest.CaptureFixture[str]) -> None:
    seen: list[str] = []
    grp_model.train(episodes=2, progress=lambda joint, m: seen.append(joint))
    assert sorted(seen) == ["hip", "hip", "knee", "knee"]
    assert "grp_model.train:" not in capsys.readouterr().err
