"""No input ends in a crash: every public function raises an ordinary exception on garbage.

pyo3 turns a Rust panic into ``PanicException``, a ``BaseException``: catching only
``Exception`` below makes any panic fail the test.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import grp_model

GARBAGE: list[Any] = [
    None, True, -1, 0, 2**70, -(2**70), 1.5, float("nan"), float("inf"), "x", b"\x00", [],
    [[]], {}, {"a": 1}, object(), np.zeros((2, 3, 4)), np.array([np.nan] * 8), np.ones(8) * 1e300,
]

EXPECTED = (grp_model.GrpError, ValueError, TypeError, OSError, IndexError, OverflowError, KeyError)


def call(f: Callable[..., Any], *args: Any, **kwargs: Any) -> None:
    try:
        f(*args, **kwargs)
    except EXPECTED:
        pass


@pytest.mark.parametrize("value", GARBAGE, ids=lambda v: type(v).__name__)
def test_no_crash_on_garbage(value: Any, model: grp_model.Model) -> None:
    g = model.knee
    ic = dict(alpha_tgt_deg=70.0, hip_velocity=-2.0, knee_velocity=-4.0)
    for key in ic:
        call(grp_model.simulate, **{**ic, key: value})
    call(grp_model.simulate, **ic, dt_s=value)
    call(grp_model.simulate, **ic, scenario=value)
    call(grp_model.simulate, **ic, controller=lambda s, x: value)
    call(grp_model.sample_initial_conditions, value, seed=1)
    call(grp_model.sample_initial_conditions, 2, seed=value)
    call(grp_model.demonstrations, n=value, seed=1)
    call(g.predict, value)
    call(g.predict_layers, value)
    call(g.generator_weights, value)
    call(model.predict, value)
    call(grp_model.Grp, value)
    call(grp_model.Grp, seed=value)
    call(grp_model.Grp.from_json, value)
    call(grp_model.Model.from_json, value)
    call(grp_model.gradient_check, g, value, 1.0)
    call(grp_model.gradient_check, g, np.ones(8), value)
    call(grp_model.gradient_check, g, np.ones(8), 1.0, h=value)
    call(grp_model.evaluate, model, swings=value)
    call(grp_model.mechanical_energy, value)
    call(grp_model.kinematics, value)
    call(grp_model.read_mcap, value)
    call(grp_model.Grp.train, value, value)
    call(grp_model.Grp.train, [np.ones((3, 8))], [value])
    for cls in (grp_model.ScenarioConfig, grp_model.PlantParams, grp_model.GrpConfig, grp_model.RunConfig):
        call(cls.from_dict, value)
        call(cls.from_json, value)


def test_no_crash_on_config_garbage() -> None:
    fields = ["dt_s", "t_max_s", "train_swings", "alpha_tgt_range_deg", "plant", "gains", "test_seed"]
    for field, value in itertools.product(fields, GARBAGE):
        call(grp_model.ScenarioConfig.from_dict, {field: value})
    for field, value in itertools.product(["layers", "mu", "gamma_max", "gradient", "episodes"], GARBAGE):
        call(grp_model.GrpConfig.from_dict, {field: value})


def test_exception_hierarchy() -> None:
    for cls in (grp_model.ConfigError, grp_model.ShapeError, grp_model.NonFiniteError):
        assert issubclass(cls, grp_model.InputError) and issubclass(cls, ValueError)
    for cls in (
        grp_model.InputError, grp_model.ModelFileError, grp_model.SimulationError,
        grp_model.TrainingError, grp_model.McapError,
    ):
        assert issubclass(cls, grp_model.GrpError)


def test_oversized_files_are_refused_naming_the_cap(tmp_path: Any) -> None:
    """Issue 14: a huge junk file is refused from its size (sparse here: no disk, no memory)."""
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(32 * 1024 * 1024 + 1)
    for load in (grp_model.Model.load, grp_model.Grp.load):
        with pytest.raises(grp_model.ModelFileError, match="MAX_MODEL_FILE_BYTES"):
            load(str(big))
    with pytest.raises(FileNotFoundError):
        grp_model.Model.load(str(tmp_path / "missing.json"))


def test_seeds_past_2_63_are_accepted_everywhere_and_written_back() -> None:
    for seed in (2**63, 2**64 - 1):
        cfg = grp_model.RunConfig(seed=seed)
        assert cfg.seed == seed
        # TOML has no integer past 2**63 - 1: written as a string, read back as the seed.
        text = cfg.to_toml()
        assert f'seed = "{seed}"' in text
        assert grp_model.RunConfig.from_toml(text) == cfg
        # The plan of a sweep serialises the base to TOML (it panicked).
        cells = grp_model._grp_model.sweep_plan('{"knee.mu": [0.001]}', cfg.to_json(), None)
        assert len(cells) == 1
    cells = grp_model._grp_model.sweep_plan(f'{{"seed": [1, {2**63}]}}', None, None)
    assert len(cells) == 2


def test_an_integer_past_64_bits_is_called_too_large_not_floating_point() -> None:
    for make in (lambda: grp_model.RunConfig(seed=2**64), lambda: grp_model.GrpConfig(layers=10**30)):
        with pytest.raises(grp_model.ConfigError) as e:
            make()
        assert "too large" in str(e.value) and "floating point" not in str(e.value), e.value


def test_initial_velocities_have_the_clis_bound() -> None:
    ic = dict(alpha_tgt_deg=70.0, hip_velocity=-2.0, knee_velocity=-4.0)
    for key, value in (("hip_velocity", 200.0), ("hip_velocity", 1e9), ("knee_velocity", -100.5)):
        with pytest.raises(grp_model.ConfigError, match=rf"`{key}` must be within ±100 rad/s"):
            grp_model.simulate(**{**ic, key: value})
    grp_model.simulate(**{**ic, "hip_velocity": -100.0})


def test_sweep_threads_are_checked_like_the_cli() -> None:
    for bad in (-1, 0, True, 2**70):
        with pytest.raises(grp_model.ConfigError, match="`threads` must be an integer in"):
            grp_model.sweep({"knee.mu": [1e-3]}, threads=bad)


def test_a_grid_integer_past_64_bits_is_called_too_large() -> None:
    with pytest.raises(grp_model.ConfigError, match="too large") as e:
        grp_model.sweep({"seed": [1, 2**64]})
    assert "floating point" not in str(e.value)
