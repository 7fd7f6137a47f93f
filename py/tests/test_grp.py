"""`Grp` and `Model`: training, prediction, model files, pickling, gradient check."""

from __future__ import annotations

import copy
import json
import pickle
from pathlib import Path

import numpy as np
import pytest

import grp_model


def knee_data(demos: list[grp_model.Swing]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    return [s.features for s in demos], [s.torque[:, 1] for s in demos]


CFG = grp_model.GrpConfig(layers=3, episodes=3)


@pytest.fixture(scope="module")
def knee(demos: list[grp_model.Swing]) -> grp_model.Grp:
    xs, ts = knee_data(demos)
    model, history = grp_model.Grp.train(xs, ts, config=CFG, seed=3)
    assert len(history) == 3
    return model


def test_train_save_load_predict_is_bit_identical(
    knee: grp_model.Grp, demos: list[grp_model.Swing], tmp_path: Path
) -> None:
    x = np.concatenate([s.features for s in demos])
    y = knee.predict(x)
    knee.save(tmp_path / "knee.json")
    back = grp_model.Grp.load(tmp_path / "knee.json")
    assert back == knee
    assert back.to_json() == knee.to_json()
    np.testing.assert_array_equal(back.predict(x), y)
    assert (tmp_path / "knee.json").read_text() == knee.to_json()
    assert grp_model.Grp.from_json(knee.to_json()) == knee


def test_training_is_deterministic(knee: grp_model.Grp, demos: list[grp_model.Swing]) -> None:
    xs, ts = knee_data(demos)
    again, _ = grp_model.Grp.train(xs, ts, config=CFG, seed=3)
    assert again.to_json() == knee.to_json()
    other, _ = grp_model.Grp.train(xs, ts, config=CFG, seed=4)
    assert other != knee


def test_properties(knee: grp_model.Grp) -> None:
    assert knee.layers == 3 and knee.inputs == 8 and knee.episodes_trained == 3
    assert knee.config == CFG
    assert knee.target_scale == 100.0
    assert knee.gamma == pytest.approx(1.01**3)
    assert knee.input_scale.shape == (8,) and np.all(knee.input_scale > 0)
    assert knee.generator_weights(2).shape == (8, 8) and knee.rp_weights(0).shape == (8, 8)
    with pytest.raises(IndexError):
        knee.generator_weights(3)
    assert len(knee.content_hash) == 64 and "layers=3" in repr(knee)


def test_predict_single_and_batch(knee: grp_model.Grp, demos: list[grp_model.Swing]) -> None:
    x = demos[0].features
    y = knee.predict(x)
    assert y.shape == (len(x),)
    assert isinstance(knee.predict(x[5]), float)
    assert knee.predict(x[5]) == y[5]
    assert knee.predict(x[5].tolist()) == y[5]
    layers = knee.predict_layers(x)
    assert layers["generator"].shape == (len(x), 3)
    assert layers["responsibility"].shape == (len(x), 3)
    assert layers["rp_activation"].shape == (len(x), 3)
    np.testing.assert_array_equal(layers["total"], y)
    np.testing.assert_allclose(
        (layers["generator"] * layers["responsibility"]).sum(axis=1), y, rtol=1e-12, atol=1e-12
    )
    one = knee.predict_layers(x[5])
    assert one["generator"].shape == (3,) and one["total"] == y[5]
    assert knee.predict(np.zeros((0, 8))).shape == (0,)


@pytest.mark.parametrize(
    "x, expected",
    [(np.zeros(7), "(7,)"), (np.zeros((3, 9)), "(3, 9)"), (np.zeros((2, 2, 8)), "(2, 2, 8)"), (1.0, "()")],
)
def test_predict_wrong_shape(knee: grp_model.Grp, x: object, expected: str) -> None:
    with pytest.raises(grp_model.ShapeError, match="expected shape \\(8,\\) or \\(N, 8\\)") as e:
        knee.predict(x)
    assert f"got shape {expected}" in str(e.value)
    with pytest.raises(ValueError):
        knee.predict_layers(x)


def test_predict_non_finite_and_bad_types(knee: grp_model.Grp) -> None:
    x = np.ones((4, 8))
    x[2, 3] = np.nan
    with pytest.raises(grp_model.NonFiniteError, match="\\[2, 3\\]"):
        knee.predict(x)
    with pytest.raises(TypeError):
        knee.predict("eight numbers")
    with pytest.raises(TypeError):
        knee.predict([object()] * 8)


def test_far_outside_the_domain_is_an_error_not_inf(knee: grp_model.Grp) -> None:
    with pytest.raises(grp_model.NonFiniteError, match="overflow"):
        knee.predict(np.full(8, 1e6))


def test_fit_report(knee: grp_model.Grp, demos: list[grp_model.Swing]) -> None:
    xs, ts = knee_data(demos)
    r = knee.fit_report(xs, ts)
    assert r["samples"] == sum(len(s) for s in demos)
    assert len(r["rmse_generator"]) == 3 and r["rmse"] > 0


@pytest.mark.parametrize("layers", [1, 3])
def test_gradient_check_passes(layers: int, demos: list[grp_model.Swing]) -> None:
    g = grp_model.Grp(grp_model.GrpConfig(layers=layers), seed=9)
    x = demos[0].features[100]
    r = grp_model.gradient_check(g, x, target=12.0)
    assert r["checked"] == 2 * layers * 64
    assert r["max_rel_error"] < 1e-6, r["max_rel_error"]
    assert r["analytic"]["generator"].shape == (layers, 8, 8)
    np.testing.assert_allclose(r["analytic"]["rp"], r["numeric"]["rp"], rtol=1e-5, atol=1e-9)
    paper = grp_model.gradient_check(g, x, target=12.0, rule="paper")
    assert paper["max_rel_error"] > 1e-3  # the printed formulas are not the derivatives


def test_gradient_check_bad_inputs(knee: grp_model.Grp) -> None:
    with pytest.raises(grp_model.ConfigError, match="exact"):
        grp_model.gradient_check(knee, np.ones(8), 1.0, rule="approximate")
    with pytest.raises(grp_model.ShapeError):
        grp_model.gradient_check(knee, np.ones((2, 8)), 1.0)
    with pytest.raises(grp_model.NonFiniteError):
        grp_model.gradient_check(knee, np.ones(8), float("nan"))
    with pytest.raises(grp_model.InputError):
        grp_model.gradient_check(knee, np.ones(8), 1.0, h=-1.0)


def test_train_bad_inputs(demos: list[grp_model.Swing]) -> None:
    xs, ts = knee_data(demos)
    with pytest.raises(grp_model.ShapeError, match="targets\\[1\\]"):
        grp_model.Grp.train(xs, [ts[0], ts[1][:-1]] + ts[2:], config=CFG)
    with pytest.raises(grp_model.ShapeError, match="sequences"):
        grp_model.Grp.train(xs, ts[:-1], config=CFG)
    with pytest.raises(grp_model.ShapeError, match="\\(T, 8\\)"):
        grp_model.Grp.train([x[:, :7] for x in xs], ts, config=CFG)
    bad = [x.copy() for x in xs]
    bad[2][10, 1] = np.inf
    with pytest.raises(grp_model.NonFiniteError, match="inputs\\[2\\]"):
        grp_model.Grp.train(bad, ts, config=CFG)
    with pytest.raises(grp_model.InputError):
        grp_model.Grp.train([], [], config=CFG)
    with pytest.raises(grp_model.ConfigError):
        grp_model.Grp.train(xs, ts, config=CFG, seed=-1)
    with pytest.raises(grp_model.ConfigError, match="layers"):
        grp_model.Grp.train(xs, ts, config={"layers": 0})
    with pytest.raises(TypeError):
        grp_model.Grp.train(xs, ts, config=42)
    with pytest.raises(TypeError):
        grp_model.Grp.train(5, ts, config=CFG)


def test_single_sequence_arrays(demos: list[grp_model.Swing]) -> None:
    a, _ = grp_model.Grp.train(demos[0].features, demos[0].torque[:, 0], config={"episodes": 1})
    b, _ = grp_model.Grp.train([demos[0].features], [demos[0].torque[:, 0]], config={"episodes": 1})
    assert a == b


def test_divergence_raises_training_error(demos: list[grp_model.Swing]) -> None:
    xs, ts = knee_data(demos)
    with pytest.raises(grp_model.TrainingError, match="episode 0"):
        grp_model.Grp.train(xs, ts, config=grp_model.GrpConfig(init_std=30.0, episodes=2))


def test_progress_callback(demos: list[grp_model.Swing]) -> None:
    xs, ts = knee_data(demos)
    seen: list[dict[str, object]] = []
    _, history = grp_model.Grp.train(xs, ts, config=CFG, progress=seen.append)
    assert seen == history and [m["episode"] for m in seen] == [0, 1, 2]
    _, history = grp_model.Grp.train(xs, ts, config=CFG, progress=lambda m: False)
    assert len(history) == 1

    def boom(m: object) -> None:
        raise KeyError("from the callback")

    with pytest.raises(KeyError, match="from the callback"):
        grp_model.Grp.train(xs, ts, config=CFG, progress=boom)


def test_model_file_damage_raises_model_file_error(knee: grp_model.Grp, tmp_path: Path) -> None:
    text = knee.to_json()
    with pytest.raises(grp_model.ModelFileError):
        grp_model.Grp.from_json("not json")
    with pytest.raises(grp_model.ModelFileError):
        grp_model.Grp.from_json(text[: len(text) // 2])
    doc = json.loads(text)
    doc["content_hash"] = "0" * 64
    with pytest.raises(grp_model.ModelFileError, match="hash"):
        grp_model.Grp.from_json(json.dumps(doc))
    with pytest.raises(FileNotFoundError):
        grp_model.Grp.load(tmp_path / "missing.json")
    with pytest.raises(grp_model.ModelFileError):
        grp_model.Model.from_json(text)  # a single model is not a pair


def test_pickle_and_copy(knee: grp_model.Grp, model: grp_model.Model) -> None:
    for obj in (knee, model):
        back = pickle.loads(pickle.dumps(obj))
        assert back == obj and back.to_json() == obj.to_json()
        assert copy.deepcopy(obj) == obj


def test_model_pair(model: grp_model.Model, tmp_path: Path) -> None:
    assert model.hip.layers == 1 and model.knee.layers == 3
    assert model.scenario == grp_model.ScenarioConfig()
    rebuilt = grp_model.Model(model.hip, model.knee, scenario=model.scenario)
    assert rebuilt == model and rebuilt.content_hash == model.content_hash
    model.save(tmp_path / "model.json")
    assert grp_model.Model.load(tmp_path / "model.json") == model
    x = np.ones((3, 8))
    # The bare pair is its two models; the guarded one sees the inputs clamped at their scales.
    np.testing.assert_array_equal(model.predict(x, guard=False)[:, 1], model.knee.predict(x))
    clamped = np.minimum(x, np.asarray(model.knee.input_scale))
    np.testing.assert_array_equal(model.predict(x)[:, 1], model.knee.predict(clamped))
    assert model.predict(np.ones(8)).shape == (2,)
    three = grp_model.Grp(grp_model.GrpConfig(inputs=3))
    with pytest.raises(grp_model.ShapeError, match="8 features"):
        grp_model.Model(three, model.knee)
    with pytest.raises(TypeError):
        grp_model.Model("hip", model.knee)  # type: ignore[arg-type]


def test_fresh_models_are_seeded() -> None:
    cfg = grp_model.GrpConfig(layers=2)
    assert grp_model.Grp(cfg, seed=1) == grp_model.Grp(cfg, seed=1)
    assert grp_model.Grp(cfg, seed=1) != grp_model.Grp(cfg, seed=2)
    g = grp_model.Grp(cfg, seed=1)
    assert not np.array_equal(g.generator_weights(0), g.generator_weights(1))
    with pytest.raises(grp_model.ConfigError):
        grp_model.Grp(cfg, seed=-5)
