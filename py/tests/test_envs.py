"""`grp_model.envs`: the Gymnasium environment passes gymnasium's checker, replays the target
controller's swing bit for bit, and its vectorised version steps N legs at once."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest

import grp_model

gym = pytest.importorskip("gymnasium")
envs = pytest.importorskip("grp_model.envs")

IC = dict(alpha_tgt_deg=66.0, hip_velocity=-1.5, knee_velocity=-5.0)


def test_registered_on_import_and_passes_check_env() -> None:
    from gymnasium.utils.env_checker import check_env

    assert envs.ENV_ID in gym.registry
    for include_state in (False, True):
        env = gym.make(envs.ENV_ID, render_mode="rgb_array", include_state=include_state)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        # The only advice not followed, on purpose: the action is the torque in N·m (not
        # rescaled to [-1, 1]) and the unbounded features have infinite bounds.
        for w in caught:
            msg = str(w.message)
            assert (
                "recommend using a symmetric and normalized space" in msg
                or "infinity" in msg
                or "different from the unwrapped" in msg
            ), msg
        assert env.observation_space.shape == ((12,) if include_state else (8,))
        env.close()


def test_target_torques_replay_simulate_bit_for_bit() -> None:
    sw = grp_model.simulate(**IC)
    env = gym.make(envs.ENV_ID, include_state=True)
    obs, info = env.reset(seed=1, options=IC)
    assert info["alpha_tgt_deg"] == IC["alpha_tgt_deg"] and info["t_s"] == 0.0
    done = False
    reward = 0.0
    for i, tau in enumerate(sw.torque):
        assert not done
        np.testing.assert_array_equal(obs[:8], sw.features[i], strict=True)
        np.testing.assert_array_equal(obs[8:], sw.state[i], strict=True)
        obs, r, terminated, truncated, info = env.step(tau)
        assert info["t_s"] == (i + 1) * sw.dt_s
        done = terminated or truncated
        reward += float(r)
    assert done and terminated and not truncated
    assert info["outcome"] == sw.outcome == "touchdown"
    np.testing.assert_array_equal(obs[8:], sw.final_state, strict=True)
    assert info["t_s"] == sw.t_end_s
    assert info["error_deg"] == sw.error_deg
    assert reward == -sw.error_deg
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2))


def test_vector_env_steps_many_legs_like_simulate() -> None:
    n = 5
    ics = grp_model.sample_initial_conditions(n, seed=3)
    swings = [grp_model.simulate(**ic) for ic in ics]
    venv = gym.make_vec(envs.ENV_ID, num_envs=n, include_state=True)
    assert isinstance(venv.unwrapped, envs.SwingLegVectorEnv)
    opts = {k: np.array([ic[k] for ic in ics]) for k in IC}
    obs, _ = venv.reset(seed=0, options=opts)
    assert obs.shape == (n, 12)
    steps = max(len(s) for s in swings)
    finished = np.zeros(n, dtype=bool)
    for i in range(steps):
        act = np.zeros((n, 2))
        for j, s in enumerate(swings):
            if i < len(s):
                np.testing.assert_array_equal(obs[j, 8:], s.state[i], strict=True)
                np.testing.assert_array_equal(obs[j, :8], s.features[i], strict=True)
                act[j] = s.torque[i]
        obs, rew, term, trunc, infos = venv.step(act)
        for j, s in enumerate(swings):
            if i == len(s) - 1:
                assert term[j] and not trunc[j] and infos["outcome"][j] == "touchdown"
                np.testing.assert_array_equal(obs[j, 8:], s.final_state, strict=True)
                assert rew[j] == -s.error_deg and infos["error_deg"][j] == s.error_deg
                finished[j] = True
            elif i < len(s) - 1:
                assert not (term[j] or trunc[j]) and rew[j] == 0.0
    assert finished.all()
    # The step after the end starts the next swing (NEXT_STEP autoreset): t = 0 again.
    last = np.argmax([len(s) for s in swings])
    obs, rew, term, trunc, infos = venv.step(np.zeros((n, 2)))
    assert infos["t_s"][last] == 0.0 and rew[last] == 0.0 and not term[last]
    venv.close()


def test_reset_is_seeded_within_the_scenario_ranges() -> None:
    env = gym.make(envs.ENV_ID)
    a = [env.reset(seed=7)[1] for _ in range(2)]
    assert a[0] == a[1]
    b = env.reset(seed=8)[1]
    assert b["alpha_tgt_deg"] != a[0]["alpha_tgt_deg"]
    cfg = grp_model.ScenarioConfig()
    seen = [env.reset()[1] for _ in range(50)]
    for info in seen:
        lo, hi = cfg.alpha_tgt_range_deg
        assert lo <= info["alpha_tgt_deg"] <= hi
        lo, hi = cfg.hip_velocity_range_rad_s
        assert lo <= info["hip_velocity"] <= hi
        lo, hi = cfg.knee_velocity_range_rad_s
        assert lo <= info["knee_velocity"] <= hi
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"alpha": 60.0})


def test_timeout_is_truncated_with_the_penalty() -> None:
    sc = grp_model.ScenarioConfig(t_max_s=0.02)
    env = envs.SwingLegEnv(scenario=sc, timeout_penalty_deg=45.0)
    env.reset(seed=0, options=IC)
    for i in range(20):
        obs, r, term, trunc, info = env.step(np.zeros(2))
        if i < 19:
            assert (r, term, trunc) == (0.0, False, False)
    assert trunc and not term and r == -45.0 and info["outcome"] == "timeout"
    assert info["error_deg"] is None


def test_actions_are_clipped_and_checked() -> None:
    env = envs.SwingLegEnv(include_state=True)
    env.reset(seed=0, options=IC)
    big = env.action_space.high * 10
    obs_clipped = env.step(big)[0]
    env.reset(seed=0, options=IC)
    obs_bound = env.step(env.action_space.high)[0]
    np.testing.assert_array_equal(obs_clipped, obs_bound)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(grp_model.NonFiniteError, match="not finite"):
        env.step(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="max_torque_nm"):
        envs.SwingLegEnv(max_torque_nm=(0.0, 10.0))


def test_render_draws_the_leg() -> None:
    env = gym.make(envs.ENV_ID, render_mode="rgb_array")
    env.reset(seed=0, options=IC)
    first = env.render()
    assert first.shape == (400, 400, 3) and first.dtype == np.uint8
    assert (first != 255).any(axis=2).sum() > 500  # the leg and ground are drawn
    for _ in range(150):
        env.step(np.zeros(2))
    later = env.render()
    assert (later != first).any()  # the leg moved
    venv = envs.SwingLegVectorEnv(3, render_mode="rgb_array")
    venv.reset(seed=0)
    frames: Any = venv.render()
    assert len(frames) == 3 and all(f.shape == (400, 400, 3) for f in frames)


def test_vector_env_reset_mask_and_bad_actions() -> None:
    venv = envs.SwingLegVectorEnv(4)
    obs0, _ = venv.reset(seed=0)
    venv.step(np.zeros((4, 2)))
    obs1, info = venv.reset(options={"reset_mask": np.array([True, False, False, False])})
    assert info["t_s"][0] == 0.0 and (info["t_s"][1:] > 0).all()
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="one seed"):
        venv.reset(seed=[1, 2, 3, 4])


def test_reset_options_must_be_a_dict_and_velocities_have_the_clis_bound() -> None:
    env = envs.SwingLegEnv()
    venv = envs.SwingLegVectorEnv(2)
    for reset in (env.reset, venv.reset):
        # A string is not a list of option names (its letters were reported as unknown options).
        with pytest.raises(TypeError, match="reset options must be a dict"):
            reset(seed=0, options="notadict")
        with pytest.raises(grp_model.ConfigError, match=r"`hip_velocity` must be within ±100 rad/s"):
            reset(seed=0, options={**IC, "hip_velocity": 200.0})
    env.reset(seed=0, options={**IC, "hip_velocity": -100.0})
    venv.close()


def test_gymnasium_make_needs_no_import_statement_in_a_fresh_interpreter() -> None:
    """Issue 32: after `pip install`, `gym.make` finds the env with no `import grp_model`.
    Gymnasium 1.x has no plugin entry points, so the id names its module; the bare id does need
    the import (the README says so), which this checks too, so that the docs change with it."""
    import subprocess
    import sys

    code = """
import sys
import gymnasium as gym
assert "grp_model" not in sys.modules
try:
    gym.make("grp_model/SwingLeg-v0")
except gym.error.NamespaceNotFound:
    pass
else:
    raise AssertionError("the bare id resolved without the import: update the docs")
env = gym.make("grp_model.envs:grp_model/SwingLeg-v0")
obs, _ = env.reset(seed=0)
assert obs.shape == (8,), obs.shape
venv = gym.make_vec("grp_model.envs:grp_model/SwingLeg-v0", num_envs=3)
assert venv.reset(seed=0)[0].shape == (3, 8)
print("ok")
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr


def test_without_gymnasium_the_import_names_the_extra_to_install(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import importlib
    import sys

    monkeypatch.setitem(sys.modules, "gymnasium", None)
    monkeypatch.delitem(sys.modules, "grp_model.envs")
    with pytest.raises(ImportError, match=r"pip install '\./py\[gym\]' from the grp checkout"):
        importlib.import_module("grp_model.envs")
