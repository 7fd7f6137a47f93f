"""``fit``: GRP on anyone's demonstrations (the grp-fit crate), and its closed-loop switch choice."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Union

import numpy as np
from numpy.typing import ArrayLike

from . import _grp_model as _native
from ._config import FitConfig
from ._config_base import _as_json
from ._errors import InputError, ShapeError
from ._grp_model import FitModel, Policy

__all__ = ["FitResult", "fit", "episode_return"]

#: ``score(policy, env) -> float``: a closed-loop score of a policy on an env (higher is better).
ScoreFn = Callable[[Policy, Any], float]


@dataclass(frozen=True)
class FitResult:
    """What :func:`fit` gives."""

    #: The fitted model (``save``/``load``, ``predict``, ``policy``).
    model: FitModel
    #: ``live_layers``, ``inputs``, ``outputs`` (``name``, ``rmse``, ``relative_rmse`` per action
    #: dimension), ``episodes`` (per demonstration, ``layers``: the layer in charge per row),
    #: ``modularity`` (``nmi``, ``ari``, ``labels``; ``None`` without ``labels``),
    #: ``episodes_trained``, ``stopped_early``, and with ``env=`` ``switch_choice``.
    report: dict[str, Any]

    def policy(self) -> Policy:
        """A fresh stateful :class:`Policy` of the model."""
        return self.model.policy()


def _rows(a: Any, name: str) -> np.ndarray:
    if isinstance(a, dict):
        raise InputError(
            f"{name} is a dict (a Dict observation space): flatten it first, e.g. with "
            "gymnasium.spaces.flatten"
        )
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ShapeError(f"{name}: expected shape (T, n) or (T,), got {arr.shape}")
    return arr


def _episodes(demos: Any) -> list[tuple[np.ndarray, np.ndarray]]:
    """Episodes as (observations (T, n), actions (T, J)) from any accepted form."""
    if hasattr(demos, "iterate_episodes"):  # a minari.MinariDataset
        demos = list(demos.iterate_episodes())
    if isinstance(demos, (str, bytes)) or not isinstance(demos, Iterable):
        raise InputError(
            "demos: give a list of (observations, actions) pairs, of objects with "
            "`.observations` and `.actions` (Minari episodes), or a minari dataset"
        )
    out = []
    for e, d in enumerate(demos):
        if hasattr(d, "observations") and hasattr(d, "actions"):
            obs, act = d.observations, d.actions
        elif isinstance(d, Sequence) and len(d) == 2:
            obs, act = d
        else:
            raise InputError(
                f"demos[{e}] is a {type(d).__name__}: give an (observations, actions) pair or "
                "an object with `.observations` and `.actions`"
            )
        o, a = _rows(obs, f"demos[{e}] observations"), _rows(act, f"demos[{e}] actions")
        if len(o) == len(a) + 1:  # Minari: the final observation has no action
            o = o[:-1]
        if len(o) != len(a):
            raise ShapeError(
                f"demos[{e}]: {len(o)} observation rows and {len(a)} action rows; give one "
                "action per observation (or one observation more, as Minari does)"
            )
        out.append((o, a))
    if not out:
        raise InputError("demos: no episode given")
    return out


def episode_return(policy: Policy, env: Any, *, resets: int = 10, seed: int = 0) -> float:
    """Mean return of ``policy`` on ``env`` over ``resets`` episodes from ``env.reset(seed=seed
    + i)``: the default score of the switch choice."""
    total = 0.0
    for i in range(resets):
        obs, _ = env.reset(seed=seed + i)
        policy.reset()
        done = False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(np.ravel(obs)))
            total += float(reward)
            done = terminated or truncated
    return total / resets


def _relative_rmse(report: dict[str, Any]) -> list[float]:
    return [o["relative_rmse"] for o in report["outputs"]]


#: The switch choice's candidate shifts of a detector's logit (0: as calibrated).
SHIFTS = (-4.0, -2.0, -1.0, -0.5, 0.5, 1.0, 2.0, 4.0)


def _choose_switches(
    model: FitModel,
    report: dict[str, Any],
    data: tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray] | None],
    env: Any,
    score: ScoreFn,
    fit_tolerance: float,
) -> tuple[FitModel, dict[str, Any], dict[str, Any]]:
    """Each switch detector in turn, moved along its own logit where that scores strictly
    better in closed loop while every output's open-loop fit stays within ``1 +
    fit_tolerance`` of the trained model's."""
    bound = [(1 + fit_tolerance) * r for r in _relative_rmse(report)]
    before = best = score(model.policy(), env)
    chosen, shifts = model, []
    for k in range(1, model.live_layers):
        pick = None
        for s in SHIFTS:
            cand = chosen.with_switch_shift(k, s)
            r = _native._fit_report(cand, *data)
            if any(a > b for a, b in zip(_relative_rmse(r), bound)):
                continue
            value = score(cand.policy(), env)
            if value > best:
                best, pick = value, (s, cand, r)
        shifts.append({"layer": k, "shift": None if pick is None else pick[0]})
        if pick is not None:
            chosen, report = pick[1], pick[2]
    return chosen, report, {"score_before": before, "score_after": best, "switches": shifts}


def _progress_bar(done: int, episodes: int) -> bool:
    width = 30
    filled = width * done // max(episodes, 1)
    end = "\n" if done >= episodes else ""
    print(f"\rfit [{'#' * filled}{'.' * (width - filled)}] {done}/{episodes}", end=end,
          file=sys.stderr, flush=True)
    return True


def fit(
    demos: Any,
    *,
    config: Union[FitConfig, dict[str, Any], None] = None,
    seed: int = 0,
    env: Any = None,
    score: ScoreFn | None = None,
    labels: Sequence[ArrayLike] | None = None,
    progress: Union[bool, Callable[[int, int], Any], None] = None,
    observation_names: Sequence[str] | None = None,
    action_names: Sequence[str] | None = None,
    fit_tolerance: float = 0.2,
) -> FitResult:
    """Fits a GRP model to demonstrations of any system (``docs/fit.md``).

    ``demos``: a list of ``(observations (T, n), actions (T, J))`` pairs (1-D arrays are one
    column), objects with ``.observations`` and ``.actions`` (Minari's ``EpisodeData``, whose
    T + 1 observation rows are trimmed to T), or a ``minari.MinariDataset``. Raw observations:
    the model splits signed columns into their positive and negative parts, adds a constant
    input, normalises, scales each action by its largest magnitude, and stores all of it in
    the model file. All J action dimensions share one segmentation (one layer in charge at a
    time), with merging, splitting and switch calibration.

    ``labels``: per episode, an integer per row (e.g. the expert's phase) to score the layers
    against (``report["modularity"]``); never used to train. ``env``: a Gymnasium env (or its
    id) on which each switch detector is then re-chosen in closed loop, scored by ``score(policy,
    env)`` (default :func:`episode_return`: mean return of 10 resets, seeds 0–9), each
    candidate's open-loop fit within ``1 + fit_tolerance`` of the trained model's.
    ``progress``: ``True`` for a bar on stderr, or ``progress(done, episodes)`` after every
    episode (return ``False`` to stop). Deterministic for a seed, whatever the thread count.
    """
    eps = _episodes(demos)
    n, j = eps[0][0].shape[1], eps[0][1].shape[1]
    obs = [o for o, _ in eps]
    act = [a for _, a in eps]
    lab = None
    if labels is not None:
        lab = [np.asarray(l, dtype=np.float64).ravel() for l in labels]
    names = lambda given, p, k: list(given) if given is not None else [f"{p}{i}" for i in range(k)]
    cb: Any = _progress_bar if progress is True else (progress or None)
    cfg = None if config is None else _as_json(config, "fit")
    model, report = _native._fit(
        obs, act, lab, names(observation_names, "obs", n), names(action_names, "act", j),
        cfg, int(seed), cb,
    )
    if env is not None:
        if isinstance(env, str):
            import gymnasium

            env = gymnasium.make(env)
        model, rep, choice = _choose_switches(
            model, report, (obs, act, lab), env, score or episode_return, fit_tolerance
        )
        rep.update(stopped_early=report["stopped_early"], switch_choice=choice)
        report = rep
    return FitResult(model=model, report=report)
