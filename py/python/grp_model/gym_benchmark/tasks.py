"""The benchmark's tasks: a Gymnasium environment, its expert and its success criterion.

gymnasium (and, for Reacher, mujoco) is imported only when an environment is made.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .experts import Expert, MountainCarExpert, PendulumExpert, ReacherExpert

__all__ = ["Task", "TASKS", "get_task"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Task:
    """One benchmark task."""

    #: Short name used on the command line (``--tasks``).
    name: str
    #: The Gymnasium id.
    env_id: str
    #: Builds a fresh expert.
    expert: Callable[[], Expert]
    #: ``success(observations, terminated)``: observations are the episode's T + 1 rows (the
    #: reset's and every step's), terminated whether the environment ended the episode itself.
    success: Callable[[FloatArray, bool], bool]
    #: The success criterion in words (for the report).
    success_text: str

    def make_env(self) -> Any:
        """A fresh environment (imports gymnasium here)."""
        import gymnasium as gym

        return gym.make(self.env_id)

    @property
    def phases(self) -> tuple[str, ...]:
        return self.expert().PHASES


def _pendulum_success(obs: FloatArray, terminated: bool) -> bool:
    theta = np.arctan2(obs[-20:, 1], obs[-20:, 0])
    return bool(np.all(np.abs(theta) < 0.1))


def _mountaincar_success(obs: FloatArray, terminated: bool) -> bool:
    return bool(terminated and obs[-1, 0] >= 0.45)


def _reacher_success(obs: FloatArray, terminated: bool) -> bool:
    return bool(np.hypot(obs[-1, 8], obs[-1, 9]) < 0.02)


TASKS: dict[str, Task] = {
    t.name: t
    for t in (
        Task(
            "pendulum",
            "Pendulum-v1",
            PendulumExpert,
            _pendulum_success,
            "|θ| < 0.1 rad at each of the last 20 observations (1 s) of the 200-step episode",
        ),
        Task(
            "mountaincar",
            "MountainCarContinuous-v0",
            MountainCarExpert,
            _mountaincar_success,
            "the car reaches the flag (x ≥ 0.45) within the 999-step limit",
        ),
        Task(
            "reacher",
            "Reacher-v5",
            ReacherExpert,
            _reacher_success,
            "the fingertip is within 0.02 m of the target at the end of the 50-step episode",
        ),
    )
}


def get_task(name: str) -> Task:
    try:
        return TASKS[name]
    except KeyError:
        raise ValueError(f"unknown task {name!r}: choose from {', '.join(TASKS)}") from None
