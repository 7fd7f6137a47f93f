"""Behaviour-cloning baselines beside the GRP: scikit-learn regressors trained on the same
demonstrations, driven in closed loop through ``simulate(controller=callable)``.

Every controller learns features → (hip torque, knee torque) from the target controller's
training swings (``grp_model.demonstrations()``: 40 swings of the default scenario):

- ``GRP``: the default pair of ``grp train`` (``grp_model.train``; 6-layer hip and knee with
  segment references and latched responsibilities);
- ``linear LSQ``: least squares with a constant term (``numpy.linalg.lstsq``, an SVD solve);
- ``MLP``: ``MLPRegressor`` (ReLU, Adam) on standardised inputs and outputs, both joints at once;
- ``HistGB``: one ``HistGradientBoostingRegressor`` per joint.

Each runs in closed loop from the test swings' initial conditions (and, with
``--extra-swings N``, from N more drawn from ``--extra-seed``), beside the target controller
from the same conditions. The table gives, per set of swings and controller: touchdowns, the
landing error |α_end − α_tgt| (mean, max over touchdowns), the imitation gap
|α_end(learned) − α_end(target)| (mean, max over the swings where both touched down) and the
open-loop torque RMSE of hip and knee along the target's swings of that set (the controller
reads the recorded features) — the measures of ``grp eval`` (``imitation.mean_gap_deg``,
``fit.hip_rmse_nm``, ...).

The regressors' hyper-parameters are fixed in advance (below), not tuned on any test swing; the
only data-driven choice, when to stop, is made on a random 10 % of the training samples
(``early_stopping``). Same seed, same table.

Run: python py/examples/behaviour_cloning.py [--episodes 1000] [--max-iter 200] [--demos 40]
         [--swings 20] [--extra-swings 200] [--extra-seed 20240003] [--seed 1]
(The defaults are the full size, except --extra-swings 0; the pytest runs a small size. Progress
goes to stderr.)
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Union

import numpy as np
from numpy.typing import NDArray

import grp_model

try:
    from sklearn.compose import TransformedTargetRegressor
    from sklearn.ensemble import HistGradientBoostingRegressor
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover - depends on the environment
    sys.exit("behaviour_cloning.py needs scikit-learn: pip install scikit-learn")

#: The extra swings' default seed: `grp reproduce`'s `--extra-test-seed` default.
EXTRA_SEED = 20240003
#: Hidden layers of the MLP.
HIDDEN = (128, 128)

#: Predicts (N, 2) torques (hip, knee) in N·m from (N, 8) features.
Predict = Callable[[NDArray[np.float64]], NDArray[np.float64]]
#: What drives the leg in closed loop: a trained GRP pair, or a Python callable.
Controller = Union[grp_model.Model, Callable[[NDArray[np.float64], NDArray[np.float64]], tuple[float, float]]]


@dataclass
class Row:
    swings: str
    controller: str
    n: int
    touchdowns: int
    mean_err: float | None
    max_err: float | None
    mean_gap: float | None
    max_gap: float | None
    hip_rmse: float | None
    knee_rmse: float | None


def stats(values: Sequence[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    return float(np.mean(values)), float(np.max(values))


def fit_linear(x: NDArray[np.float64], y: NDArray[np.float64]) -> Predict:
    a = np.hstack([x, np.ones((len(x), 1))])
    w, *_ = np.linalg.lstsq(a, y, rcond=None)

    def predict(f: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(np.hstack([f, np.ones((len(f), 1))]) @ w)

    return predict


def fit_mlp(x: NDArray[np.float64], y: NDArray[np.float64], max_iter: int, seed: int) -> Predict:
    mlp = TransformedTargetRegressor(
        regressor=make_pipeline(
            StandardScaler(),
            MLPRegressor(
                hidden_layer_sizes=HIDDEN,
                max_iter=max_iter,
                early_stopping=True,
                random_state=seed,
            ),
        ),
        transformer=StandardScaler(),
    ).fit(x, y)

    def predict(f: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(mlp.predict(f), dtype=np.float64).reshape(len(f), 2)

    return predict


def fit_hgb(x: NDArray[np.float64], y: NDArray[np.float64], max_iter: int, seed: int) -> Predict:
    joints = [
        HistGradientBoostingRegressor(max_iter=max_iter, early_stopping=True, random_state=seed)
        .fit(x, y[:, j])
        for j in range(2)
    ]

    def predict(f: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.column_stack([np.asarray(m.predict(f), dtype=np.float64) for m in joints])

    return predict


def as_controller(predict: Predict) -> Controller:
    """The closed-loop policy of a regressor: one sample per step."""

    def controller(state: NDArray[np.float64], features: NDArray[np.float64]) -> tuple[float, float]:
        tau = predict(features.reshape(1, -1))[0]
        return (float(tau[0]), float(tau[1]))

    return controller


def landing(swings: str, name: str, runs: list[grp_model.Swing]) -> Row:
    """The target controller's row: landing only (its gap and fit are zero by definition)."""
    errors = [r.error_deg for r in runs if r.error_deg is not None]
    touchdowns = sum(r.outcome == "touchdown" for r in runs)
    return Row(swings, name, len(runs), touchdowns, *stats(errors), None, None, None, None)


def score(
    swings: str,
    name: str,
    targets: list[grp_model.Swing],
    runs: list[grp_model.Swing],
    predict: Predict,
) -> Row:
    """A learned controller's row: landing, imitation gap and open-loop fit."""
    row = landing(swings, name, runs)
    gaps = [
        abs(r.alpha_end_deg - t.alpha_end_deg)
        for r, t in zip(runs, targets)
        if r.alpha_end_deg is not None and t.alpha_end_deg is not None
    ]
    row.mean_gap, row.max_gap = stats(gaps)
    # Open loop: the controller reads the target's recorded features, one swing per call (a
    # model with temporal state, as the default GRP, sees each swing in time order from its start).
    residual = np.concatenate([predict(t.features) - t.torque for t in targets])
    row.hip_rmse, row.knee_rmse = (float(v) for v in np.sqrt(np.mean(residual**2, axis=0)))
    return row


def cell(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"


def main(argv: Sequence[str] | None = None) -> None:
    # scikit-learn's BLAS and OpenMP pools on one thread: the closed loop predicts one sample
    # per step, where they cost more than they give, and the table does not depend on the
    # machine's thread count. (The GRP trains on Rust threads, deterministic for any count.)
    with threadpool_limits(1):
        run(argv)


def run(argv: Sequence[str] | None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add = ap.add_argument
    add("--episodes", type=int, default=1000, help="GRP episodes (default 1000, as grp train)")
    add("--max-iter", type=int, default=200, help="MLP epochs, HistGB iterations (default 200)")
    add("--demos", type=int, default=None, help="training swings (default: the scenario's 40)")
    add("--swings", type=int, default=None, help="test swings (default: the scenario's 20)")
    add("--extra-swings", type=int, default=0, help="N more swings from --extra-seed (default 0)")
    add("--extra-seed", type=int, default=EXTRA_SEED, help=f"default {EXTRA_SEED}")
    add("--seed", type=int, default=1, help="seed of every learner (default 1, as grp train)")
    args = ap.parse_args(argv)
    for flag, least in [("episodes", 1), ("max_iter", 1), ("demos", 1), ("swings", 1), ("extra_swings", 0)]:
        v = getattr(args, flag)
        if v is not None and v < least:
            ap.error(f"--{flag.replace('_', '-')} must be at least {least}, got {v}")

    scenario = grp_model.ScenarioConfig()
    if args.extra_swings and args.extra_seed in (scenario.train_seed, scenario.test_seed):
        ap.error(f"--extra-seed {args.extra_seed} is the training or test seed; choose another")
    demos = grp_model.demonstrations(n=args.demos)
    x = np.concatenate([d.features for d in demos])
    y = np.concatenate([d.torque for d in demos])

    started = time.perf_counter()

    def log(what: str) -> None:  # progress on stderr; stdout is the table
        print(f"[{time.perf_counter() - started:7.1f} s] {what}", file=sys.stderr, flush=True)

    grp = grp_model.train(episodes=args.episodes, seed=args.seed).model
    log(f"trained the GRP ({args.episodes} episodes)")
    with warnings.catch_warnings():
        # A small --max-iter stops before convergence on purpose.
        warnings.simplefilter("ignore", ConvergenceWarning)
        regressors = [("linear LSQ", fit_linear(x, y))]
        regressors.append((f"MLP {HIDDEN}", fit_mlp(x, y, args.max_iter, args.seed)))
        log("trained the MLP")
        regressors.append(("HistGB per joint", fit_hgb(x, y, args.max_iter, args.seed)))
        log("trained the HistGB regressors")
    learners: list[tuple[str, Controller, Predict]] = [
        (f"GRP hip-{grp.hip.layers} + knee-{grp.knee.layers}", grp, grp.predict),
        *((name, as_controller(p), p) for name, p in regressors),
    ]

    n_test = scenario.test_swings if args.swings is None else args.swings
    sets = [("test", grp_model.demonstrations(n=n_test, seed=scenario.test_seed))]
    if args.extra_swings:
        sets.append(
            (f"extra ({args.extra_seed})", grp_model.demonstrations(n=args.extra_swings, seed=args.extra_seed))
        )
    rows: list[Row] = []
    for set_name, targets in sets:
        rows.append(landing(set_name, "target", targets))
        for name, controller, predict in learners:
            runs = [
                grp_model.simulate(
                    alpha_tgt_deg=t.alpha_tgt_deg,
                    hip_velocity=t.hip_velocity,
                    knee_velocity=t.knee_velocity,
                    controller=controller,
                )
                for t in targets
            ]
            rows.append(score(set_name, name, targets, runs, predict))
            log(f"closed loop: {name} on {len(targets)} {set_name} swings")

    print(
        f"behaviour cloning on {len(demos)} demonstrations ({len(x)} samples); GRP {args.episodes} "
        f"episodes, MLP/HistGB max_iter {args.max_iter}, seed {args.seed}"
    )
    print(
        "| swings | controller | touchdowns | mean err° | max err° | mean gap° | max gap° "
        "| hip RMSE N·m | knee RMSE N·m |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r.swings} | {r.controller} | {r.touchdowns}/{r.n} | {cell(r.mean_err)} "
            f"| {cell(r.max_err)} | {cell(r.mean_gap)} | {cell(r.max_gap)} | {cell(r.hip_rmse)} "
            f"| {cell(r.knee_rmse)} |"
        )


if __name__ == "__main__":
    main()
