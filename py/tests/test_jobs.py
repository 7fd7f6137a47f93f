"""`train` and `evaluate` run the CLI's jobs: the same files as `grp train` / `grp eval`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import grp_model
from conftest import EPISODES, SMALL_APART, run_grp


@pytest.mark.cli
def test_train_equals_grp_train(
    grp_bin: Path, tmp_path: Path, trained: grp_model.TrainResult
) -> None:
    out = tmp_path / "run"
    cfg = tmp_path / "layers.toml"
    # The fixture's small pair, each joint segmented on its own.
    cfg.write_text("shared_segments = false\n[hip]\nlayers = 1\n[knee]\nlayers = 3\n")
    run_grp(
        grp_bin, "train", "--config", cfg, "--out", out, "--episodes", EPISODES, "--seed", 5,
        "--quiet",
    )
    assert (out / "model.json").read_text() == trained.model.to_json()
    assert json.loads((out / "train.json").read_text()) == trained.report
    assert grp_model.RunConfig.load(out / "config.toml") == trained.config
    # `grp train` evaluates on the test set: eval.json is evaluate(model)
    assert json.loads((out / "eval.json").read_text()) == grp_model.evaluate(trained.model)
    assert grp_model.Model.load(out / "model.json") == trained.model


@pytest.mark.cli
def test_evaluate_equals_grp_eval(grp_bin: Path, tmp_path: Path, model: grp_model.Model) -> None:
    model.save(tmp_path / "model.json")
    run_grp(
        grp_bin, "eval", "--model", tmp_path / "model.json", "--swings", 3, "--seed", 7,
        "--out", tmp_path / "e", "--quiet",
    )
    expected = json.loads((tmp_path / "e" / "eval.json").read_text())
    assert grp_model.evaluate(model, swings=3, seed=7) == expected
    assert grp_model.evaluate(tmp_path / "model.json", swings=3, seed=7) == expected


def test_train_result(trained: grp_model.TrainResult) -> None:
    assert trained.config.seed == 5
    assert trained.config.hip.episodes == EPISODES and trained.config.knee.layers == 3
    assert [len(v) for v in trained.history.values()] == [EPISODES, EPISODES]
    assert not trained.stopped_early
    assert trained.report["model_hash"] == trained.model.content_hash
    m = trained.history["knee"][0]
    assert set(m) >= {"episode", "rmse", "gamma", "mean_responsibility"}
    assert len(m["mean_responsibility"]) == 3


def test_evaluation_report(model: grp_model.Model) -> None:
    r = grp_model.evaluate(model, swings=4, seed=1)
    assert len(r["swings"]) == 4
    assert r["target"]["touchdowns"] == 4
    learned = r["learned"]
    assert learned["touchdowns"] + learned["timeouts"] + learned["diverged"] == 4
    # a swing of the report is the swing simulate() gives for its initial condition
    s0 = r["swings"][0]
    sw = grp_model.simulate(
        alpha_tgt_deg=s0["alpha_tgt_deg"],
        hip_velocity=s0["hip_velocity"],
        knee_velocity=s0["knee_velocity"],
    )
    assert sw.outcome == s0["target"]["outcome"]
    assert sw.error_deg == pytest.approx(s0["target"]["error_deg"], abs=1e-6)


def test_evaluate_reports_imitation_and_fit(model: grp_model.Model) -> None:
    r = grp_model.evaluate(model, swings=4, seed=1)
    assert set(r["imitation"]) == {"mean_gap_deg", "max_gap_deg", "swings"}
    assert set(r["fit"]) == {"hip_rmse_nm", "knee_rmse_nm"}
    assert r["fit"]["hip_rmse_nm"] > 0 and r["fit"]["knee_rmse_nm"] > 0
    gaps = []
    for s in r["swings"]:
        assert "gap_deg" in s
        t, lrn = s["target"], s["learned"]
        if t["outcome"] == "touchdown" and lrn["outcome"] == "touchdown":
            assert s["gap_deg"] == pytest.approx(abs(lrn["alpha_end_deg"] - t["alpha_end_deg"]))
            gaps.append(s["gap_deg"])
        else:
            assert s["gap_deg"] is None
    im = r["imitation"]
    assert im["swings"] == len(gaps)
    if gaps:
        assert im["mean_gap_deg"] == pytest.approx(sum(gaps) / len(gaps))
        assert im["max_gap_deg"] == pytest.approx(max(gaps))
    else:
        assert im["mean_gap_deg"] is None and im["max_gap_deg"] is None


def test_training_is_deterministic(trained: grp_model.TrainResult) -> None:
    again = grp_model.train(SMALL_APART, episodes=EPISODES, seed=5, hip_layers=1, knee_layers=3)
    assert again.model.to_json() == trained.model.to_json()
    assert again.report == trained.report
    other = grp_model.train(episodes=1, seed=6, hip_layers=2, knee_layers=2)
    assert other.model.knee.layers == 2 and other.model != trained.model


def test_train_from_config_objects_and_files(tmp_path: Path) -> None:
    cfg = grp_model.RunConfig(
        seed=2, hip={"episodes": 1, "layers": 2}, knee=grp_model.GrpConfig(layers=2, episodes=1)
    )
    a = grp_model.train(cfg)
    path = tmp_path / "config.toml"
    path.write_text(cfg.to_toml())
    b = grp_model.train(path)
    c = grp_model.train(cfg.to_dict())
    assert a.model == b.model == c.model
    assert a.config == cfg


def test_progress_callback_and_early_stop() -> None:
    seen: list[tuple[str, int]] = []

    def progress(joint: str, m: dict[str, object]) -> None:
        seen.append((joint, int(m["episode"])))  # type: ignore[call-overload]

    r = grp_model.train(episodes=2, progress=progress)
    assert sorted(seen) == [("hip", 0), ("hip", 1), ("knee", 0), ("knee", 1)]
    assert not r.stopped_early
    r = grp_model.train(episodes=3, progress=lambda j, m: False)
    assert r.stopped_early and r.report["interrupted"]
    assert min(len(v) for v in r.history.values()) < 3

    def boom(j: str, m: object) -> None:
        raise RuntimeError("callback failed")

    with pytest.raises(RuntimeError, match="callback failed"):
        grp_model.train(episodes=2, progress=boom)


def test_divergence_is_a_training_error() -> None:
    with pytest.raises(grp_model.TrainingError, match="knee"):
        grp_model.train(
            grp_model.RunConfig(
                hip={"layers": 3, "episodes": 1},
                knee={"init_std": 30.0, "layers": 3, "episodes": 1},
            )
        )


def test_joints_segmented_together_need_the_same_layers_unless_told_apart() -> None:
    # A config that gives unequal layers to joints segmented together names both keys.
    unequal = {"knee": {"layers": 3, "episodes": 1}, "hip": {"layers": 2, "episodes": 1}}
    with pytest.raises(grp_model.ConfigError, match=r"`hip.layers` = 2 and `knee.layers` = 3"):
        grp_model.train(unequal)
    apart = grp_model.train({"shared_segments": False}, episodes=1, hip_layers=1, knee_layers=3)
    assert (apart.model.hip.layers, apart.model.knee.layers) == (1, 3)
    assert not apart.config.shared_segments and grp_model.RunConfig().shared_segments


def test_a_lone_knee_layers_segments_each_joint_on_its_own_and_says_so() -> None:
    small = {"scenario": {"train_swings": 3, "test_swings": 2}}
    with pytest.warns(UserWarning, match=r"knee_layers=3 gives the hip 6 and the knee 3 layers"):
        lone = grp_model.train(small, episodes=1, knee_layers=3)
    assert (lone.model.hip.layers, lone.model.knee.layers) == (6, 3)
    assert not lone.config.shared_segments
    both = grp_model.train(small, episodes=1, layers=2)
    assert (both.model.hip.layers, both.model.knee.layers) == (2, 2)
    assert both.config.shared_segments
    with pytest.raises(TypeError, match="not both"):
        grp_model.train(small, episodes=1, layers=2, knee_layers=3)
    with pytest.raises(grp_model.ConfigError, match="`layers`"):
        grp_model.train(small, episodes=1, layers=0)


@pytest.mark.parametrize(
    "kwargs, exc",
    [
        (dict(episodes=-1), grp_model.ConfigError),
        (dict(episodes=1.5), grp_model.ConfigError),
        (dict(hip_layers=0), grp_model.ConfigError),
        (dict(knee_layers="3"), grp_model.ConfigError),
        (dict(seed=-1), grp_model.ConfigError),
        (dict(config=42), TypeError),
        (dict(config={"sede": 1}), grp_model.ConfigError),
        (dict(config={"scenario": {"dt_s": float("nan")}}), grp_model.ConfigError),
    ],
)
def test_train_bad_inputs(kwargs: dict[str, object], exc: type[Exception]) -> None:
    with pytest.raises(exc):
        grp_model.train(**kwargs)  # type: ignore[arg-type]


def test_missing_config_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        grp_model.train(tmp_path / "none.toml")


@pytest.mark.parametrize("kwargs", [dict(swings=0), dict(swings=-2), dict(seed=-1), dict(swings=2.5)])
def test_evaluate_bad_inputs(model: grp_model.Model, kwargs: dict[str, object]) -> None:
    with pytest.raises(grp_model.ConfigError):
        grp_model.evaluate(model, **kwargs)  # type: ignore[arg-type]
