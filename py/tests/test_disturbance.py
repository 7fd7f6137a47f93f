"""Disturbances from Python: the same numbers as ``grp eval``, zero noise is the undisturbed
swing bit for bit, the guard, and the Gymnasium legs drawing the scenario's disturbance."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import grp_model
from conftest import run_grp

IC = dict(alpha_tgt_deg=70.0, hip_velocity=-2.0, knee_velocity=-4.0)


def test_evaluate_under_a_push_matches_grp_eval(
    model: grp_model.Model, grp_bin: Path, tmp_path: Path
) -> None:
    path = tmp_path / "model.json"
    model.save(path)
    d = grp_model.DisturbanceConfig(push=grp_model.PushConfig(hip_nm=120.0, knee_nm=30.0))
    r = grp_model.evaluate(model, swings=6, seed=3, disturbance=d)
    p = run_grp(
        grp_bin, "eval", "--model", path, "--swings", 6, "--seed", 3, "--out", tmp_path / "e",
        "--log", "none", "--json", "--quiet", "--push-hip-nm", 120, "--push-knee-nm", 30,
    )
    cli = json.loads(p.stdout)
    assert cli["learned"] == r["learned"] and cli["target"] == r["target"]
    assert cli["imitation"] == r["imitation"]
    # The push changes the evaluation.
    assert grp_model.evaluate(model, swings=6, seed=3)["swings"] != r["swings"]


def test_zero_noise_is_the_undisturbed_swing_bit_for_bit(model: grp_model.Model) -> None:
    free = grp_model.simulate(**IC, controller=model)
    quiet = grp_model.simulate(
        **IC, controller=model, disturbance={"noise": {"hip_angle_rad": 0.0}, "seed": 5}
    )
    np.testing.assert_array_equal(free.state, quiet.state)
    np.testing.assert_array_equal(free.torque, quiet.torque)
    noisy = grp_model.simulate(
        **IC, controller=model, disturbance={"noise": {"knee_velocity_rad_s": 0.2}}
    )
    assert not np.array_equal(free.features, noisy.features)


def test_the_guard_is_on_by_default_and_can_be_turned_off(model: grp_model.Model) -> None:
    d = {"push": {"hip_nm": 400.0}}
    on = grp_model.evaluate(model, swings=4, seed=2, disturbance=d)
    assert on == grp_model.evaluate(model, swings=4, seed=2, disturbance=d, guard=True)
    tight = grp_model.evaluate(
        model, swings=4, seed=2, disturbance=d, guard={"hip_torque_limit_nm": 1.0}
    )
    assert tight != on
    grp_model.evaluate(model, swings=4, seed=2, disturbance=d, guard=False)
    with pytest.raises(grp_model.ConfigError, match="input_margin"):
        grp_model.evaluate(model, swings=1, guard={"input_margin": -1.0})
    with pytest.raises(grp_model.ConfigError, match="hip_nm"):
        grp_model.evaluate(model, swings=1, disturbance={"push": {"hip_nm": -3.0}})


def test_the_gymnasium_legs_meet_the_scenarios_disturbance() -> None:
    from grp_model import _grp_model as native

    push = grp_model.ScenarioConfig(
        disturbance=grp_model.DisturbanceConfig(
            push=grp_model.PushConfig(hip_nm=300.0, start_window=(0.0, 0.0), sign="positive")
        )
    )
    runs: list[Any] = []
    for sc in (None, push):
        b = native.LegBatch(1, scenario=sc)
        b.reset(np.array([70.0]), np.array([-2.0]), np.array([-4.0]))
        states = [b.state().copy()]
        for _ in range(30):
            b.step(np.zeros((1, 2)))
            states.append(b.state().copy())
        runs.append(np.array(states))
    free, pushed = runs
    # The push starts at the first step (window [0, 0]) and lasts 20 ms: from the first step on,
    # the hip is pushed towards larger angles.
    np.testing.assert_array_equal(free[0], pushed[0])
    assert (pushed[1:, 0, 2] > free[1:, 0, 2]).all()
