"""``grp_model.sweep``: the cells of ``grp sweep``, on this machine or as Ray tasks."""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Mapping, Sequence
from types import ModuleType
from typing import Any

from . import _errors
from . import _grp_model as _native
from ._config import RunConfig

__all__ = ["sweep", "RAY_EXTRA_HINT"]

#: What to install for the Ray backend and ``grp_model.tune``.
RAY_EXTRA_HINT = (
    "the Ray backend needs Ray Tune, the wheel's `ray` extra: pip install './py[ray]' from the "
    "grp checkout (or pip install 'ray[tune]')"
)


def _ray() -> ModuleType:
    """The ``ray`` module, or ImportError naming the extra."""
    try:
        return importlib.import_module("ray")
    except ImportError as e:
        raise ImportError(RAY_EXTRA_HINT) from e


def _grid_json(grid: Mapping[str, Sequence[Any]]) -> str:
    if not isinstance(grid, Mapping):
        raise TypeError(
            f"`grid` must map dotted config keys to lists of values, got {type(grid).__name__}"
        )
    out: dict[str, list[Any]] = {}
    for key, values in grid.items():
        if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
            raise TypeError(
                f"grid key {key!r}: {values!r} is not a list; give a list of values, e.g. "
                f"[{values!r}]"
            )
        for v in values:
            # JSON would carry it, but as a float ("floating point" in the error): said here.
            if isinstance(v, int) and not isinstance(v, bool) and not -(2**63) <= v < 2**64:
                raise _errors.ConfigError(
                    f"grid key {key!r}: the integer {v} is too large (it does not fit in 64 "
                    f"bits; seeds go up to 2**64 - 1)"
                )
        out[str(key)] = list(values)
    return json.dumps(out)


def _base_json(base: RunConfig | Mapping[str, Any] | str | os.PathLike[str] | None) -> str | None:
    if base is None:
        return None
    if isinstance(base, RunConfig):
        return base.to_json()
    if isinstance(base, Mapping):
        return RunConfig.from_dict(dict(base)).to_json()
    if isinstance(base, (str, os.PathLike)):
        return RunConfig.load(base).to_json()
    raise TypeError(
        f"`base` must be a RunConfig, a dict, the path of a TOML file or None, "
        f"got {type(base).__name__}"
    )


def _ray_cell(grid_json: str, base_json: str | None, episodes: int | None, index: int) -> str:
    """One cell, in a Ray worker: its results.jsonl line."""
    return _native.sweep_cell(grid_json, base_json, episodes, index, None, 1)


def _ray_row(ray: ModuleType, cell: dict[str, Any], ref: Any) -> dict[str, Any]:
    """A Ray cell's row; when its task failed (its worker died more often than Ray retries,
    or the task raised), an error row naming the cell, as a diverging cell gets, so that the
    other cells' rows are kept."""
    try:
        row: dict[str, Any] = json.loads(ray.get(ref))
        return row
    except ray.exceptions.RayError as e:
        reason = str(e).strip().splitlines()[0] if str(e).strip() else ""
        return {
            "cell": cell["cell"],
            "overrides": cell["overrides"],
            "model_hash": None,
            "validation": None,
            "test": None,
            "fit": None,
            "train_s": 0.0,
            "error": f"the Ray task of cell {cell['cell']} failed ({type(e).__name__}): {reason}",
        }


def sweep(
    grid: Mapping[str, Sequence[Any]],
    *,
    base: RunConfig | Mapping[str, Any] | str | os.PathLike[str] | None = None,
    episodes: int | None = None,
    backend: str = "local",
    threads: int | None = None,
) -> list[dict[str, Any]]:
    """Trains and scores every cell of a grid, as ``grp sweep`` does (same cells, same rows).

    ``grid`` maps the dotted keys of ``config.toml`` (``"knee.mu"``, ``"hip.layers"``,
    ``"scenario.train_swings"``, ``"seed"``; ``"hip.mu+knee.mu"`` sets both) to lists of
    values; the sweep is their Cartesian product, the keys sorted, the last changing fastest.
    ``base`` is the configuration the values are laid over (a :class:`RunConfig`, a dict, a TOML
    path, or None for the defaults) and ``episodes`` sets both learners' episodes of the base.
    Every key and value is checked before anything runs (:class:`~grp_model.ConfigError`
    naming the key).

    Returns the rows of ``grp sweep``'s results.jsonl, in cell order: dicts with ``cell``,
    ``overrides``, ``model_hash``, ``validation`` and ``test`` (``mean_deg``, ``max_deg``,
    ``touchdowns``, ``imitation_gap_deg``), ``fit``, ``train_s`` and ``error`` (None, or why the
    cell failed, e.g. a diverged learner).

    ``backend="local"`` runs the cells on ``threads`` threads of this process (None: all cores;
    the GIL is released; ``threads`` must be at least 1). Ctrl-C starts no new cell, stops the
    running ones at the end of their current episode and raises ``KeyboardInterrupt`` within
    about a second; its ``rows`` attribute holds the rows of the cells that had finished. ``backend="ray"`` runs each cell as a Ray task (one CPU each) on the
    cluster ``ray.init()`` connected to (a local one is started if none is); it needs the
    ``ray`` extra (``pip install './py[ray]'`` from the checkout). A cell whose task fails (its worker dies
    more often than Ray retries it) gets a row with ``error`` naming the cell and the failure;
    the other rows are kept. The rows do not depend on the backend or
    the thread count, except ``train_s``.
    """
    grid_json = _grid_json(grid)
    base_json = _base_json(base)
    if backend == "local":
        rows: list[dict[str, Any]] = _native.sweep_local(grid_json, base_json, episodes, threads)
        return rows
    if backend == "ray":
        ray = _ray()
        cells = _native.sweep_plan(grid_json, base_json, episodes)
        if not ray.is_initialized():
            ray.init()
        task = ray.remote(num_cpus=1)(_ray_cell)
        refs = [task.remote(grid_json, base_json, episodes, i) for i in range(len(cells))]
        return [_ray_row(ray, cell, ref) for cell, ref in zip(cells, refs)]
    raise ValueError(f"backend must be 'local' or 'ray', got {backend!r}")
