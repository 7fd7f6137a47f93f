"""A benchmark of GRP against an expert and an MLP behaviour clone on Gymnasium tasks.

Three controllers are cloned from the same N demonstrations of a hand-written, deterministic,
multi-phase expert (:mod:`.experts`) on each task (:mod:`.tasks`: ``Pendulum-v1`` swing-up,
``MountainCarContinuous-v0``, MuJoCo ``Reacher-v5``): the expert itself, GRP
(``grp_model.fit``) and an sklearn ``MLPRegressor((128, 128))`` on standardised observations.
Recipes are chosen on validation resets and reported on disjoint test resets::

    python -m grp_model.gym_benchmark --out DIR [--demos 40] [--resets 100] \\
        [--tasks pendulum,mountaincar,reacher]

writes ``DIR/benchmark.json`` and ``DIR/benchmark.md`` (see ``docs/gym-benchmark.md``).
Needs gymnasium, mujoco and scikit-learn (the ``bench`` extra); importing :mod:`grp_model`
does not.
"""

from __future__ import annotations

from .experts import Expert, MountainCarExpert, PendulumExpert, ReacherExpert
from .harness import (
    DEMO_SEED,
    TEST_SEED,
    VALIDATION_SEED,
    expert_episodes,
    rollout,
    run_benchmark,
)
from .tasks import TASKS, Task, get_task

__all__ = [
    "DEMO_SEED",
    "TEST_SEED",
    "VALIDATION_SEED",
    "TASKS",
    "Expert",
    "MountainCarExpert",
    "PendulumExpert",
    "ReacherExpert",
    "Task",
    "expert_episodes",
    "get_task",
    "rollout",
    "run_benchmark",
]
