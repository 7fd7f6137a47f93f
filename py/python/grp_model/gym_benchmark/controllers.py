"""The controllers compared: the expert, GRP (``grp_model.fit``) and an MLP behaviour clone.

Every controller has ``reset()`` (a new episode) and ``controller(obs) -> action``; a controller
with a segmentation also has ``layer`` (the layer in charge after the last call). sklearn and
grp_model's learner are imported only when a controller is fitted.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from typing import Any, Optional, Protocol

import numpy as np
from numpy.typing import NDArray

from .experts import Expert

__all__ = [
    "Controller",
    "ExpertController",
    "MlpController",
    "fit_mlp",
    "GrpController",
    "fit_grp",
    "grp_available",
]

FloatArray = NDArray[np.float64]


class Controller(Protocol):
    def reset(self) -> None: ...
    def __call__(self, obs: FloatArray) -> FloatArray: ...


class ExpertController:
    """The expert as a controller (its phase is the expert's own)."""

    def __init__(self, expert: Expert) -> None:
        self.expert = expert

    def reset(self) -> None:
        self.expert.reset()

    def __call__(self, obs: FloatArray) -> FloatArray:
        return self.expert(obs)[0]


@dataclass
class MlpController:
    """An MLP on standardised observations, its output clipped to the action box.

    The forward pass is done with numpy from the fitted weights (the same arithmetic as
    ``MLPRegressor.predict`` with ReLU hidden layers and an identity output), which is ten times
    faster than ``predict`` on one row.
    """

    mean: FloatArray
    scale: FloatArray
    weights: list[FloatArray]
    biases: list[FloatArray]
    low: FloatArray
    high: FloatArray
    iterations: int = 0

    def reset(self) -> None:
        pass

    def __call__(self, obs: FloatArray) -> FloatArray:
        h = (np.asarray(obs, dtype=np.float64) - self.mean) / self.scale
        last = len(self.weights) - 1
        for k, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ w + b
            if k < last:
                h = np.maximum(h, 0.0)
        return np.clip(h, self.low, self.high)


def fit_mlp(
    observations: FloatArray,
    actions: FloatArray,
    low: FloatArray,
    high: FloatArray,
    *,
    alpha: float,
    max_iter: int,
    seed: int,
    hidden: tuple[int, ...] = (128, 128),
) -> MlpController:
    """Fits ``MLPRegressor(hidden)`` (Adam, ReLU) from standardised observations to actions."""
    from sklearn.exceptions import ConvergenceWarning  # type: ignore[import-untyped]
    from sklearn.neural_network import MLPRegressor  # type: ignore[import-untyped]
    from sklearn.preprocessing import StandardScaler  # type: ignore[import-untyped]

    scaler = StandardScaler().fit(observations)
    mlp = MLPRegressor(hidden_layer_sizes=hidden, alpha=alpha, max_iter=max_iter, random_state=seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        mlp.fit(scaler.transform(observations), actions[:, 0] if actions.shape[1] == 1 else actions)
    scale = np.asarray(scaler.scale_, dtype=np.float64)
    return MlpController(
        mean=np.asarray(scaler.mean_, dtype=np.float64),
        scale=np.where(scale > 0, scale, 1.0),
        weights=[np.asarray(w, dtype=np.float64) for w in mlp.coefs_],
        biases=[np.asarray(b, dtype=np.float64).reshape(-1) for b in mlp.intercepts_],
        low=low,
        high=high,
        iterations=int(mlp.n_iter_),
    )


def grp_available() -> bool:
    """Whether this grp_model has the learner on anyone's demonstrations (``grp_model.fit``)."""
    import grp_model

    return hasattr(grp_model, "fit")


@dataclass
class GrpController:
    """A fitted GRP policy, its output clipped to the action box; ``layer`` is in charge."""

    result: Any
    low: FloatArray
    high: FloatArray
    policy: Any = field(default=None)

    def __post_init__(self) -> None:
        self.policy = self.result.policy()

    def reset(self) -> None:
        self.policy.reset()

    def __call__(self, obs: FloatArray) -> FloatArray:
        a = np.asarray(self.policy(np.asarray(obs, dtype=np.float64)), dtype=np.float64)
        a = np.where(np.isfinite(a), a, 0.0)
        return np.clip(a.reshape(-1), self.low, self.high)

    @property
    def layer(self) -> int:
        return int(self.policy.layer)

    @property
    def report(self) -> dict[str, Any]:
        rep = self.result.report
        return dict(rep) if rep is not None else {}


def fit_grp(
    demos: list[tuple[FloatArray, FloatArray]],
    labels: Optional[list[NDArray[np.int64]]],
    low: FloatArray,
    high: FloatArray,
    *,
    config: dict[str, Any],
    seed: int,
    env_id: Optional[str] = None,
) -> GrpController:
    """Fits GRP with ``grp_model.fit`` (labels only score the segmentation). ``config`` is
    FitConfig's keywords, plus ``env_switch_choice: True`` to re-choose the switch detectors in
    closed loop on ``env_id`` (fit's ``env=``: mean return over its resets 0–9, none of which is
    a demonstration, validation or test reset here)."""
    import grp_model

    # getattr: the benchmark is also importable (and its GRP column skipped) without the learner.
    fit: Any = getattr(grp_model, "fit")
    fit_config: Any = getattr(grp_model, "FitConfig")
    kw = dict(config)
    env = env_id if kw.pop("env_switch_choice", False) else None
    cfg = fit_config(**kw) if kw else None
    res = fit(demos, config=cfg, seed=seed, labels=labels, env=env)
    return GrpController(result=res, low=low, high=high)
