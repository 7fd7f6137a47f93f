"""Runs the benchmark: demonstrations, recipe choice on validation resets, test on test resets.

Seed ranges (``env.reset(seed=...)``), disjoint so that nothing is chosen on a test reset:
demonstrations ``DEMO_SEED + i``, validation ``VALIDATION_SEED + i``, test ``TEST_SEED + i``.
"""

from __future__ import annotations

import json
import math
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
from numpy.typing import NDArray

from .controllers import (
    Controller,
    ExpertController,
    fit_grp,
    fit_mlp,
    grp_available,
)
from .tasks import Task, get_task

__all__ = [
    "DEMO_SEED",
    "VALIDATION_SEED",
    "TEST_SEED",
    "Episode",
    "rollout",
    "expert_episodes",
    "run_task",
    "run_benchmark",
    "write_report",
    "MLP_RECIPES",
    "grp_recipes",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

DEMO_SEED = 100_000
VALIDATION_SEED = 200_000
TEST_SEED = 300_000

#: The MLP baseline's candidate recipes (chosen on validation resets).
MLP_RECIPES: list[dict[str, Any]] = [{"alpha": 1e-4}, {"alpha": 1e-2}]
#: The MLP's Adam epochs (``max_iter``), unless ``mlp_max_iter`` says otherwise.
MLP_MAX_ITER = 300


def grp_recipes(task: Task, episodes: Optional[int]) -> list[dict[str, Any]]:
    """GRP's candidate recipes (chosen on validation resets): the fit defaults (6 layers,
    merged down to what the data needs), at most as many layers as the expert has phases or
    one more, and the defaults and the phase count with the switch detectors re-chosen in
    closed loop (``env_switch_choice``)."""
    base: dict[str, Any] = {} if episodes is None else {"episodes": episodes}
    n_phases = len(task.phases)
    return [
        dict(base),
        {**base, "layers": n_phases},
        {**base, "layers": n_phases + 1},
        {**base, "env_switch_choice": True},
        {**base, "layers": n_phases, "env_switch_choice": True},
    ]


@dataclass
class Episode:
    """One closed-loop episode."""

    #: T + 1 observation rows (the reset's and each step's).
    observations: FloatArray
    #: T action rows, row t taken on observation row t.
    actions: FloatArray
    #: T expert phases: the expert's own, or a shadow expert's on this trajectory.
    phases: IntArray
    #: T layers in charge (GRP only), else None.
    layers: Optional[IntArray]
    ret: float
    terminated: bool
    success: bool


def rollout(task: Task, env: Any, controller: Controller, seed: int) -> Episode:
    """One episode of ``controller`` from ``env.reset(seed=seed)``, with a shadow expert
    reporting, at each step, the phase the expert would be in on this trajectory."""
    shadow = task.expert()
    shadow.reset()
    controller.reset()
    obs, _ = env.reset(seed=seed)
    obs_rows = [np.asarray(obs, dtype=np.float64)]
    actions: list[FloatArray] = []
    phases: list[int] = []
    layers: list[int] = []
    has_layer = hasattr(controller, "layer")
    ret = 0.0
    terminated = truncated = False
    while not (terminated or truncated):
        o = obs_rows[-1]
        phases.append(shadow(o)[1])
        a = np.asarray(controller(o), dtype=np.float64).reshape(-1)
        if has_layer:
            layers.append(int(getattr(controller, "layer")))
        actions.append(a)
        obs, r, terminated, truncated, _ = env.step(a.astype(env.action_space.dtype))
        ret += float(r)
        obs_rows.append(np.asarray(obs, dtype=np.float64))
    o_arr = np.array(obs_rows)
    return Episode(
        observations=o_arr,
        actions=np.array(actions),
        phases=np.array(phases, dtype=np.int64),
        layers=np.array(layers, dtype=np.int64) if has_layer else None,
        ret=ret,
        terminated=bool(terminated),
        success=task.success(o_arr, bool(terminated)),
    )


def expert_episodes(task: Task, env: Any, seeds: Sequence[int]) -> list[Episode]:
    ctrl = ExpertController(task.expert())
    return [rollout(task, env, ctrl, s) for s in seeds]


def summary(episodes: Sequence[Episode]) -> dict[str, Any]:
    rets = np.array([e.ret for e in episodes])
    return {
        "episodes": len(episodes),
        "success_rate": float(np.mean([e.success for e in episodes])),
        "mean_return": float(np.mean(rets)),
        "std_return": float(np.std(rets)),
        "mean_steps": float(np.mean([len(e.actions) for e in episodes])),
    }


def segmentation_scores(phases: NDArray[np.int64], layers: NDArray[np.int64]) -> dict[str, Any]:
    """NMI (arithmetic normalisation) and ARI of the layers against the phases, pooled rows."""
    from sklearn.metrics import (  # type: ignore[import-untyped]
        adjusted_rand_score,
        normalized_mutual_info_score,
    )

    return {
        "nmi": float(normalized_mutual_info_score(phases, layers)),
        "ari": float(adjusted_rand_score(phases, layers)),
        "rows": int(len(phases)),
        "layers_used": sorted({int(v) for v in np.unique(layers)}),
    }


def replay_layers(ctrl: Any, observations: Sequence[FloatArray]) -> list[IntArray]:
    """The layer in charge of a GRP policy run over recorded observation rows, episode by
    episode (its actions are discarded)."""
    out = []
    for obs in observations:
        ctrl.reset()
        lay = []
        for o in obs:
            ctrl(o)
            lay.append(ctrl.layer)
        out.append(np.array(lay, dtype=np.int64))
    return out


def _score(episodes: Sequence[Episode]) -> tuple[float, float]:
    s = summary(episodes)
    return (s["success_rate"], s["mean_return"])


@dataclass
class TaskResult:
    task: str
    data: dict[str, Any] = field(default_factory=dict)


def run_task(
    task: Task,
    *,
    demos: int,
    resets: int,
    val_resets: int,
    grp: bool,
    grp_episodes: Optional[int],
    mlp_max_iter: int,
    seed: int,
    log: Callable[[str], None],
) -> dict[str, Any]:
    """The benchmark on one task: every controller's test summary and the recipe choices."""
    env = task.make_env()
    low = np.asarray(env.action_space.low, dtype=np.float64)
    high = np.asarray(env.action_space.high, dtype=np.float64)
    demo_seeds = [DEMO_SEED + i for i in range(demos)]
    val_seeds = [VALIDATION_SEED + i for i in range(val_resets)]
    test_seeds = [TEST_SEED + i for i in range(resets)]
    out: dict[str, Any] = {
        "env_id": task.env_id,
        "phases": list(task.phases),
        "success": task.success_text,
        "seeds": {
            "demonstrations": [demo_seeds[0], demo_seeds[-1]] if demo_seeds else [],
            "validation": [val_seeds[0], val_seeds[-1]] if val_seeds else [],
            "test": [test_seeds[0], test_seeds[-1]] if test_seeds else [],
        },
        "controllers": {},
        "recipes": {},
        "timing_s": {},
    }
    t0 = time.perf_counter()
    demo_eps = expert_episodes(task, env, demo_seeds)
    train_obs = [e.observations[:-1] for e in demo_eps]
    train_act = [e.actions for e in demo_eps]
    train_lab = [e.phases for e in demo_eps]
    out["demonstrations"] = {**summary(demo_eps), "rows": int(sum(len(a) for a in train_act))}
    test_exp = expert_episodes(task, env, test_seeds)
    out["controllers"]["expert"] = summary(test_exp)
    out["timing_s"]["expert"] = time.perf_counter() - t0
    log(f"{task.name}: expert {out['controllers']['expert']}")

    # MLP behaviour clone.
    t0 = time.perf_counter()
    x = np.concatenate(train_obs)
    y = np.concatenate(train_act)
    cands = []
    best: Any = None
    best_key: tuple[float, float] = (-math.inf, -math.inf)
    for recipe in MLP_RECIPES:
        ctrl = fit_mlp(x, y, low, high, seed=seed, max_iter=mlp_max_iter, **recipe)
        key = _score([rollout(task, env, ctrl, s) for s in val_seeds])
        cands.append({"recipe": recipe, "iterations": ctrl.iterations,
                      "val_success_rate": key[0], "val_mean_return": key[1]})
        if key > best_key:
            best, best_key = (recipe, ctrl), key
    recipe, mlp = best
    out["recipes"]["mlp"] = {"candidates": cands, "chosen": recipe}
    out["controllers"]["mlp"] = summary([rollout(task, env, mlp, s) for s in test_seeds])
    out["timing_s"]["mlp"] = time.perf_counter() - t0
    log(f"{task.name}: mlp {out['controllers']['mlp']}")

    # GRP.
    if not grp:
        out["controllers"]["grp"] = None
        out["recipes"]["grp"] = "skipped: this grp_model has no fit (or --no-grp)"
        return out
    t0 = time.perf_counter()
    demos_xy = list(zip(train_obs, train_act))
    cands = []
    best = None
    best_key = (-math.inf, -math.inf)
    for recipe in grp_recipes(task, grp_episodes):
        t1 = time.perf_counter()
        try:
            gctrl = fit_grp(
                demos_xy, train_lab, low, high, config=recipe, seed=seed, env_id=task.env_id
            )
        except Exception as e:  # a recipe that fails to fit is reported, not fatal
            cands.append({"recipe": recipe, "error": f"{type(e).__name__}: {e}"})
            log(f"{task.name}: grp recipe {recipe} failed: {e}")
            continue
        key = _score([rollout(task, env, gctrl, s) for s in val_seeds])
        cands.append({"recipe": recipe, "live_layers": _live_layers(gctrl),
                      "val_success_rate": key[0], "val_mean_return": key[1],
                      "fit_s": time.perf_counter() - t1})
        log(f"{task.name}: grp recipe {recipe}: val {key}")
        if key > best_key:
            best, best_key = (recipe, gctrl), key
    out["recipes"]["grp"] = {"candidates": cands, "chosen": best[0] if best else None}
    if best is None:
        out["controllers"]["grp"] = None
        return out
    recipe, g = best
    test_grp = [rollout(task, env, g, s) for s in test_seeds]
    res = summary(test_grp)
    res["live_layers"] = _live_layers(g)
    closed = segmentation_scores(
        np.concatenate([e.phases for e in test_grp]),
        np.concatenate([e.layers for e in test_grp if e.layers is not None]),
    )
    demo_layers = replay_layers(g, train_obs)
    along_demos = segmentation_scores(np.concatenate(train_lab), np.concatenate(demo_layers))
    rep = g.report
    res["segmentation"] = {
        "closed_loop_test": closed,
        "demonstrations_replayed": along_demos,
        "fit_report_modularity": rep.get("modularity"),
    }
    res["fit_report"] = {k: rep[k] for k in ("live_layers", "outputs") if k in rep}
    out["controllers"]["grp"] = res
    out["timing_s"]["grp"] = time.perf_counter() - t0
    log(f"{task.name}: grp {res}")
    return out


def _live_layers(ctrl: Any) -> Optional[int]:
    try:
        return int(ctrl.result.model.live_layers)
    except (AttributeError, TypeError, ValueError):
        return None


def run_benchmark(
    out_dir: str | Path,
    *,
    demos: int = 40,
    resets: int = 100,
    val_resets: int = 30,
    tasks: Sequence[str] = ("pendulum", "mountaincar", "reacher"),
    grp: Optional[bool] = None,
    grp_episodes: Optional[int] = None,
    mlp_max_iter: int = MLP_MAX_ITER,
    seed: int = 0,
    log: Callable[[str], None] = print,
    command: str = "",
) -> dict[str, Any]:
    """Runs the benchmark and writes ``benchmark.json`` and ``benchmark.md`` into ``out_dir``.

    ``grp=None`` runs the GRP column when ``grp_model.fit`` exists; ``grp_episodes`` overrides
    the fit's training episodes (None: the fit default) in every GRP recipe; ``mlp_max_iter``
    is the MLP's epochs in every MLP recipe.
    """
    import grp_model

    use_grp = grp_available() if grp is None else grp
    if use_grp and not grp_available():
        raise RuntimeError("grp=True but this grp_model has no fit()")
    t0 = time.perf_counter()
    result: dict[str, Any] = {
        "date": time.strftime("%Y-%m-%d"),
        "machine": f"{platform.machine()}, {_cpus()} CPU(s), Python {platform.python_version()}",
        "grp_model": getattr(grp_model, "__version__", "?"),
        "command": command,
        "demos": demos,
        "resets": resets,
        "val_resets": val_resets,
        "seed": seed,
        "grp": use_grp,
        "grp_episodes": grp_episodes,
        "mlp_max_iter": mlp_max_iter,
        "tasks": {},
    }
    # One BLAS thread: the MLP's matrices are small, and on a shared 2-core machine BLAS's
    # threads made its training seven times slower.
    from threadpoolctl import threadpool_limits  # type: ignore[import-untyped]

    with threadpool_limits(limits=1, user_api="blas"):
        for name in tasks:
            task = get_task(name)
            t1 = time.perf_counter()
            result["tasks"][name] = run_task(
                task, demos=demos, resets=resets, val_resets=val_resets, grp=use_grp,
                grp_episodes=grp_episodes, mlp_max_iter=mlp_max_iter, seed=seed, log=log,
            )
            result["tasks"][name]["timing_s"]["total"] = time.perf_counter() - t1
    result["wall_s"] = time.perf_counter() - t0
    write_report(result, out_dir)
    return result


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def _fmt(v: Any, spec: str = ".2f") -> str:
    return "–" if v is None else format(v, spec)


def markdown(result: dict[str, Any]) -> str:
    lines = [
        "# Gym benchmark",
        "",
        f"{result['date']}, {result['machine']}, grp_model {result['grp_model']}; "
        f"{result['demos']} demonstrations, {result['val_resets']} validation and "
        f"{result['resets']} test resets per task; wall {result['wall_s']:.0f} s.",
        "",
        f"Command: `{result['command']}`" if result["command"] else "",
        "",
        "| task | controller | success (test) | mean return ± sd | NMI / ARI closed loop "
        "| NMI / ARI demos | recipe (validation) |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, t in result["tasks"].items():
        for c in ("expert", "grp", "mlp"):
            s = t["controllers"].get(c)
            if s is None:
                lines.append(f"| {name} | {c} | – | – | – | – | {t['recipes'].get(c, '')} |")
                continue
            seg = s.get("segmentation")
            cl = dm = "–"
            if seg:
                a, b = seg["closed_loop_test"], seg["demonstrations_replayed"]
                cl = f"{a['nmi']:.2f} / {a['ari']:.2f}"
                dm = f"{b['nmi']:.2f} / {b['ari']:.2f}"
            rec = t["recipes"].get(c)
            rec_s = json.dumps(rec["chosen"]) if isinstance(rec, dict) else ""
            lines.append(
                f"| {name} | {c} | {s['success_rate'] * 100:.0f} % | "
                f"{s['mean_return']:.1f} ± {s['std_return']:.1f} | {cl} | {dm} | {rec_s} |"
            )
    lines += ["", "Success criteria:", ""]
    for name, t in result["tasks"].items():
        lines.append(f"- {name} ({t['env_id']}, phases {' → '.join(t['phases'])}): "
                     f"{t['success']}.")
    lines.append("")
    return "\n".join(lines)


def write_report(result: dict[str, Any], out_dir: str | Path) -> None:
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    (d / "benchmark.json").write_text(json.dumps(result, indent=2, default=_jsonable) + "\n")
    (d / "benchmark.md").write_text(markdown(result))


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)
