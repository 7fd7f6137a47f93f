"""grp_model.sweep (local and Ray backends) and grp_model.tune.trainable: the same cells as
`grp sweep`, the same model hashes, on a 2 × 2 grid with 20 episodes and a small scenario."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

import pytest

import grp_model
import grp_model.tune as grp_tune
from conftest import run_grp

#: A small scenario: a cell takes about a second.
BASE: dict[str, Any] = {
    "scenario": {"train_swings": 6, "validation_swings": 4, "test_swings": 4}
}
GRID: dict[str, list[Any]] = {"seed": [1, 2], "knee.mu": [3e-3, 1e-2]}
EPISODES = 20
ROW_KEYS = {"cell", "overrides", "model_hash", "validation", "test", "fit", "train_s", "error"}


@pytest.fixture(scope="module")
def local_rows() -> list[dict[str, Any]]:
    return grp_model.sweep(GRID, base=BASE, episodes=EPISODES, threads=2)


@pytest.fixture(scope="session")
def ray_cluster() -> Any:
    """One local Ray cluster (2 CPUs) for the session."""
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def hashes(rows: list[dict[str, Any]]) -> dict[str, str]:
    return {r["cell"]: r["model_hash"] for r in rows}


def test_local_rows_are_the_cells_in_order(local_rows: list[dict[str, Any]]) -> None:
    assert [r["cell"] for r in local_rows] == ["c000", "c001", "c002", "c003"]
    for r in local_rows:
        assert set(r) == ROW_KEYS
        assert r["error"] is None
        assert set(r["validation"]) == {"mean_deg", "max_deg", "touchdowns", "imitation_gap_deg"}
        assert len(r["model_hash"]) == 64
    # Keys sorted, the last changing fastest.
    assert [r["overrides"] for r in local_rows][:2] == [
        {"knee.mu": 3e-3, "seed": 1},
        {"knee.mu": 3e-3, "seed": 2},
    ]
    # The thread count does not change a row (apart from the time).
    again = grp_model.sweep(GRID, base=BASE, episodes=EPISODES, threads=1)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "train_s"} for r in rows]  # noqa: E731
    assert strip(again) == strip(local_rows)


@pytest.mark.cli
def test_local_backend_matches_grp_sweep(
    local_rows: list[dict[str, Any]], grp_bin: Path, tmp_path: Path
) -> None:
    base = tmp_path / "base.toml"
    base.write_text(grp_model.RunConfig.from_dict(BASE).to_toml())
    out = tmp_path / "sweep"
    run_grp(
        grp_bin, "sweep", "--set", "knee.mu=3e-3,1e-2", "--set", "seed=1,2",
        "--config", base, "--episodes", EPISODES, "--out", out, "--quiet",
    )
    cli = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert hashes(cli) == hashes(local_rows)
    strip = lambda rows: [{k: v for k, v in r.items() if k != "train_s"} for r in rows]  # noqa: E731
    assert strip(cli) == strip(local_rows)


def test_ray_backend_gives_the_same_hashes(
    ray_cluster: Any, local_rows: list[dict[str, Any]]
) -> None:
    rows = grp_model.sweep(GRID, base=BASE, episodes=EPISODES, backend="ray")
    assert hashes(rows) == hashes(local_rows)
    assert [r["validation"] for r in rows] == [r["validation"] for r in local_rows]


def test_a_crashed_ray_worker_gives_an_error_row_and_keeps_the_others(
    ray_cluster: Any, local_rows: list[dict[str, Any]], monkeypatch: pytest.MonkeyPatch
) -> None:
    from grp_model import _sweep

    # Nested, so that Ray ships it by value: cell 1's worker dies on every try.
    def crash_cell_one(grid_json: str, base_json: Any, episodes: Any, index: int) -> str:
        if index == 1:
            os._exit(1)
        from grp_model import _grp_model

        return str(_grp_model.sweep_cell(grid_json, base_json, episodes, index, None, 1))

    monkeypatch.setattr(_sweep, "_ray_cell", crash_cell_one)
    rows = grp_model.sweep(GRID, base=BASE, episodes=EPISODES, backend="ray")
    assert [r["cell"] for r in rows] == ["c000", "c001", "c002", "c003"]
    assert all(set(r) == ROW_KEYS for r in rows)
    crashed = rows[1]
    assert crashed["model_hash"] is None and "c001" in crashed["error"], crashed
    assert "WorkerCrashedError" in crashed["error"] or "Ray" in crashed["error"]
    for i in (0, 2, 3):
        assert rows[i]["error"] is None
        assert rows[i]["model_hash"] == local_rows[i]["model_hash"]


def test_bad_keys_are_refused_before_anything_runs() -> None:
    with pytest.raises(grp_model.ConfigError, match="knee.muu"):
        grp_model.sweep({"knee.muu": [1.0]}, base=BASE, episodes=EPISODES)
    with pytest.raises(grp_model.ConfigError, match="knee.mu"):
        grp_model.sweep({"knee.mu": ["fast"]}, base=BASE, episodes=EPISODES)
    with pytest.raises(TypeError, match="not a list"):
        grp_model.sweep({"seed": 3}, base=BASE)  # type: ignore[dict-item]
    with pytest.raises(ValueError, match="backend"):
        grp_model.sweep(GRID, base=BASE, backend="dask")


def test_without_ray_the_ray_backend_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    # A None entry in sys.modules makes `import ray` fail, as if Ray were not installed.
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ImportError, match=r"pip install '\./py\[ray\]'"):
        grp_model.sweep(GRID, base=BASE, episodes=EPISODES, backend="ray")
    with pytest.raises(ImportError, match=r"pip install '\./py\[ray\]'"):
        grp_tune.trainable({"seed": 1})


def test_tune_trainable_reports_every_episode_and_the_row(
    ray_cluster: Any, local_rows: list[dict[str, Any]], tmp_path: Path
) -> None:
    from ray import tune

    # The default knee RP rate, and one at which the knee overflows in its first episode.
    mu_rp = grp_model.RunConfig().knee.mu_rp
    space = {
        "knee.mu_rp": tune.grid_search([mu_rp, 1e2]),
        "knee.mu": 3e-3,
        "seed": 1,
        "episodes": EPISODES,
        "base": BASE,
    }
    tuner = tune.Tuner(
        grp_tune.trainable,
        param_space=space,
        run_config=tune.RunConfig(storage_path=str(tmp_path), verbose=0),
    )
    results = tuner.fit()
    assert not results.errors, results.errors
    by_rate = {r.config["knee.mu_rp"]: r for r in results}
    good = by_rate[mu_rp]
    hist = good.metrics_dataframe
    per_episode = hist[hist["episode"].notna() & hist["model_hash"].isna()]
    assert list(per_episode["episode"]) == list(range(1, EPISODES + 1))
    assert (per_episode["knee_online_rmse_nm"] > 0).all()
    final = good.metrics
    assert final["error"] is None
    # The cell of the local sweep with the same overrides, the same model.
    [same] = [r for r in local_rows if r["overrides"] == {"knee.mu": 3e-3, "seed": 1}]
    assert final["model_hash"] == same["model_hash"]
    assert final["validation"] == same["validation"]
    # A diverging knee ends its trial with the reason, not an exception.
    bad = by_rate[1e2].metrics
    assert bad["model_hash"] is None
    assert "knee" in bad["error"], bad["error"]
