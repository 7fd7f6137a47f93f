"""Ray Tune for the GRP learners: :func:`trainable` is a Tune function trainable.

It needs the ``ray`` extra (``pip install './py[ray]'`` from the checkout)::

    from ray import tune
    from ray.tune.schedulers import ASHAScheduler
    import grp_model.tune

    tuner = tune.Tuner(
        grp_model.tune.trainable,
        param_space={"knee.mu": tune.loguniform(1e-3, 3e-2), "seed": 1, "episodes": 200},
        tune_config=tune.TuneConfig(
            scheduler=ASHAScheduler(time_attr="episode", max_t=200, grace_period=20),
            metric="knee_online_rmse_nm", mode="min", num_samples=16,
        ),
    )
    results = tuner.fit()
"""

from __future__ import annotations

import json
import queue
import threading
from collections.abc import Mapping
from typing import Any

from . import _grp_model as _native
from ._sweep import _base_json, _ray

__all__ = ["trainable", "TRAIN_THREADS"]

#: Threads of a trial: the hip and the knee learner train side by side, so that every episode
#: of both is reported as it ends (the result does not depend on it).
TRAIN_THREADS = 2


def trainable(config: Mapping[str, Any]) -> None:
    """Trains and scores one configuration as a cell of ``grp sweep``, reporting to Ray Tune.

    ``config`` maps the dotted keys of ``config.toml`` (``"knee.mu"``, ``"seed"``, …) to
    values, plus ``"episodes"`` (both learners' episodes) and ``"base"`` (the base
    configuration: a RunConfig, dict or TOML path; default the built-in one), both optional.

    After every episode that both learners have finished, it calls ``ray.tune.report`` with
    ``episode`` (1-based), ``hip_online_rmse_nm`` and ``knee_online_rmse_nm`` (each learner's
    online torque RMSE over that episode, N·m), so that a scheduler such as ASHA
    (``time_attr="episode"``) can stop a bad trial early. At the end it reports once more with
    the same keys and every key of a ``grp sweep`` results.jsonl row (``cell``,
    ``overrides``, ``model_hash``, ``validation``, ``test``, ``fit``, ``train_s``, ``error``).
    A learner that diverges ends the trial normally with ``error`` set to the reason.
    """
    ray = _ray()
    tune = ray.tune
    cfg = dict(config)
    episodes = cfg.pop("episodes", None)
    base_json = _base_json(cfg.pop("base", None))
    grid_json = json.dumps({str(k): [v] for k, v in cfg.items()})
    # Validates the keys (ConfigError naming the key) before a thread is started.
    _native.sweep_plan(grid_json, base_json, episodes)

    events: queue.Queue[tuple[str, float] | None] = queue.Queue()
    stop = threading.Event()
    outcome: dict[str, Any] = {}

    def progress(joint: str, metrics: dict[str, Any]) -> bool:
        events.put((joint, float(metrics["rmse"])))
        return not stop.is_set()

    def work() -> None:
        try:
            outcome["row"] = _native.sweep_cell(
                grid_json, base_json, episodes, 0, progress, TRAIN_THREADS
            )
        except BaseException as e:  # re-raised in the trial's thread
            outcome["error"] = e
        finally:
            events.put(None)

    worker = threading.Thread(target=work, name="grp-trainable", daemon=True)
    worker.start()
    hip: list[float] = []
    knee: list[float] = []
    reported = 0
    try:
        while (event := events.get()) is not None:
            joint, rmse = event
            (hip if joint == "hip" else knee).append(rmse)
            while reported < min(len(hip), len(knee)):
                tune.report(
                    {
                        "episode": reported + 1,
                        "hip_online_rmse_nm": hip[reported],
                        "knee_online_rmse_nm": knee[reported],
                    }
                )
                reported += 1
    finally:
        # Tune stopping the trial (or any error) stops the learners at their next episode.
        stop.set()
        worker.join()
    if "error" in outcome:
        raise outcome["error"]
    row: dict[str, Any] = json.loads(outcome["row"])
    final: dict[str, Any] = {
        "episode": max(len(hip), len(knee)),
        "hip_online_rmse_nm": hip[-1] if hip else None,
        "knee_online_rmse_nm": knee[-1] if knee else None,
    }
    final.update(row)
    tune.report(final)
