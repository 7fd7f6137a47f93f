"""Progress of ``train`` as lines on stderr: one when a stage starts, one when it ends, and one
at most every 10 s while the episodes run (no dependency; the same stages as ``grp train``'s
bars). On by default in a terminal or a notebook (:func:`default_progress`)."""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

#: The longest the episodes stay silent.
EVERY_S = 10.0


def default_progress() -> bool:
    """True when stderr is a terminal or the code runs in a Jupyter/IPython kernel."""
    if "ipykernel" in sys.modules:
        return True
    isatty = getattr(sys.stderr, "isatty", None)
    try:
        return bool(isatty and isatty())
    except ValueError:  # a closed stream
        return False


class TrainLines:
    """The ``progress`` and ``stages`` callbacks of the native ``train_run`` that print lines
    such as ``grp_model.train: episode 400/1000, segment RMSE hip 0.56, knee 1.36 N·m (6.2 s)``.
    Under the ``segments`` reference the RMSE is that of each sample's own segment generator
    (``rmse_reference``), the number that means something after the last segmentation; under
    ``per_step`` the online RMSE."""

    def __init__(self, episodes: int, segments: bool, out: TextIO | None = None) -> None:
        self.episodes = episodes
        self.segments = segments
        self.out = out
        self.started = time.monotonic()
        self.last = self.started
        self.rmse: dict[str, float] = {}
        self.printed = 0
        self.stage_started: dict[tuple[str | None, str], float] = {}
        self.work: dict[tuple[str | None, str], tuple[int | None, int]] = {}
        self.line(f"{episodes} episodes of the hip and the knee")

    def line(self, text: str) -> None:
        out = self.out if self.out is not None else sys.stderr
        print(f"grp_model.train: {text}", file=out, flush=True)

    def since(self, t0: float) -> str:
        return f"{time.monotonic() - t0:.1f} s"

    def episode(self, joint: str, metrics: dict[str, Any]) -> None:
        key = "rmse_reference" if self.segments else "rmse"
        self.rmse[joint] = float(metrics[key])
        done = int(metrics["episode"]) + 1
        now = time.monotonic()
        last = done == self.episodes and self.printed != done
        if len(self.rmse) == 2 and (now - self.last >= EVERY_S or last):
            self.last, self.printed = now, done
            what = "segment RMSE" if self.segments else "online RMSE"
            fits = ", ".join(f"{j} {v:.2f}" for j, v in sorted(self.rmse.items()))
            self.line(f"episode {done}/{self.episodes}, {what} {fits} N·m ({self.since(self.started)})")

    def stage(self, joint: str | None, stage: str, event: str, value: int | None) -> None:
        key = (joint, stage)
        name = stage if joint is None else f"{joint} {stage}"
        if event == "started":
            self.stage_started[key] = time.monotonic()
            self.work[key] = (value, 0)
            ahead = f" ({value} units of work)" if value is not None else ""
            self.line(f"{name} started{ahead}")
        elif event == "advanced":
            work, done = self.work.get(key, (None, 0))
            self.work[key] = (work, done + int(value or 0))
        elif event == "finished":
            t0 = self.stage_started.get(key, time.monotonic())
            what = {
                "merge": "retired {} layer(s)",
                "split": "made {} split(s)",
                "calibration": "changed {} detector(s)",
                "switch choice": "re-chose {} detector(s)",
            }.get(stage, "{} changed")
            self.line(f"{name} done: {what.format(value)} ({self.since(t0)})")
            # The episodes' time limit starts again after a stage.
            self.last = time.monotonic()
