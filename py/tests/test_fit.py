"""`fit`, `FitModel` and `Policy`: anyone's demonstrations, a known answer, Minari, the
swing-leg pair stepped one observation at a time, and bad input."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

import grp_model as gm

QUICK = gm.FitConfig(episodes=300, refit_episodes=100)


def two_regimes(episodes: int = 8):
    """A point moving from p < 0 to p > 0 (raw, signed); the actions follow one law before 0
    and another after. Returns (demos, labels)."""
    demos, labels = [], []
    for e in range(episodes):
        p = -1 - 0.05 * e + (0.8 + 0.03 * e) * 0.05 * np.arange(60)
        v = np.full_like(p, 0.8 + 0.03 * e)
        a0 = np.where(p < 0, -2 * p + 0.5 * v, -0.5 - p)
        a1 = np.where(p < 0, 1 - p, 0.3 * v)
        demos.append((np.stack([p, v], 1), np.stack([a0, a1], 1)))
        labels.append((p >= 0).astype(int))
    return demos, labels


def test_two_regimes_are_two_layers_that_follow_the_labels() -> None:
    demos, labels = two_regimes()
    seen = []
    res = gm.fit(demos, labels=labels, config=QUICK, seed=1,
                 progress=lambda done, total: seen.append((done, total)))
    r = res.report
    assert r["live_layers"] == 2 and r["inputs"] == 4  # p±, v⁺ and the constant
    assert r["modularity"]["nmi"] > 0.9 and r["modularity"]["ari"] > 0.9
    assert all(o["relative_rmse"] < 0.1 for o in r["outputs"])
    assert seen[-1] == (300, 300) and len(seen) == 300
    # The policy, stepped along a demonstration, gives the report's layers and predict's
    # actions, bit for bit.
    obs = demos[0][0]
    actions, layers = res.model.predict(obs)
    np.testing.assert_array_equal(layers, r["episodes"][0]["layers"])
    policy = res.policy()
    stepped = np.array([policy(o) for o in obs])
    np.testing.assert_array_equal(stepped, actions)
    assert policy.layer == 1 and policy.responsibility.shape == (res.model.layers,)
    policy.reset()
    assert policy.layer == 0
    # Same seed, same model; another seed, another.
    again = gm.fit(demos, config=QUICK, seed=1)
    assert again.model == res.model
    assert gm.fit(demos, config=QUICK.replace(episodes=20), seed=2).model != res.model


def test_a_stop_from_progress_and_a_one_dimensional_action(tmp_path: Path) -> None:
    demos, _ = two_regimes(3)
    one = [(o, a[:, 0]) for o, a in demos]  # (T,) actions: one column
    res = gm.fit(one, config=QUICK, progress=lambda done, total: done < 5,
                 observation_names=["p", "v"], action_names=["force"])
    assert res.report["stopped_early"] and res.report["episodes_trained"] == 5
    assert res.model.action_names == ["force"] and res.policy()(one[0][0][0]).shape == (1,)
    path = tmp_path / "fit.json"
    res.model.save(path)
    back = gm.FitModel.load(path)
    assert back == res.model and back.content_hash == res.model.content_hash
    assert pickle.loads(pickle.dumps(res.model)) == res.model


def test_bad_input_is_named() -> None:
    demos, _ = two_regimes(2)
    (o, a), rest = demos[0], demos[1:]
    bad = o.copy()
    bad[3, 1] = np.nan
    with pytest.raises(gm.NonFiniteError, match=r"episode 0 observations`\[3, 1\]"):
        gm.fit([(bad, a), *rest])
    with pytest.raises(gm.ShapeError, match="58 observation rows and 60 action rows"):
        gm.fit([(o[1:-1], a), *rest])
    with pytest.raises(gm.InputError, match="1 row"):
        gm.fit([(o[:1], a[:1]), *rest])
    with pytest.raises(gm.InputError, match="Dict observation space"):
        gm.fit([({"x": o}, a)])
    with pytest.raises(gm.InputError, match="no episode"):
        gm.fit([])
    with pytest.raises(gm.ConfigError, match="layers"):
        gm.fit(demos, config={"layers": 0})
    with pytest.raises(gm.ConfigError, match="no_such_setting"):
        gm.FitConfig.from_dict({"no_such_setting": 1})
    policy = gm.fit(demos, config=QUICK.replace(episodes=5)).policy()
    with pytest.raises(gm.ShapeError, match=r"\(2,\)"):
        policy([0.0, 1.0, 2.0])
    with pytest.raises(gm.NonFiniteError):
        policy([np.inf, 0.0])


def test_model_files_of_the_other_kind_are_refused(tmp_path: Path, model: gm.Model) -> None:
    path = tmp_path / "model.json"
    model.save(path)
    with pytest.raises(gm.ModelFileError, match="not a `grp fit` model file"):
        gm.FitModel.load(path)
    with pytest.raises(FileNotFoundError):
        gm.FitModel.load(tmp_path / "missing.json")


def test_the_pair_policy_commands_what_simulate_does(model: gm.Model) -> None:
    sw = gm.simulate(alpha_tgt_deg=70, hip_velocity=-2.0, knee_velocity=-4.0, controller=model)
    policy = model.policy()
    torques = np.array([policy(x) for x in sw.features])
    np.testing.assert_array_equal(torques, sw.torque)
    assert policy.observation_dim == gm.N_FEATURES and policy.action_dim == 2


# Minari warns of every metadata field left out (permalink, evaluation env, …).
@pytest.mark.filterwarnings("ignore::UserWarning")
def test_minari_episodes_and_datasets_are_accepted(tmp_path: Path, monkeypatch) -> None:
    gym = pytest.importorskip("gymnasium")
    minari = pytest.importorskip("minari")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    env = minari.DataCollector(gym.make("Pendulum-v1"), data_format="arrow")
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for _ in range(30):
            # A two-phase expert: push one way while the pendulum is left of the bottom, then
            # brake.
            u = 1.5 if obs[1] < 0 else float(np.clip(-0.5 * obs[2], -2, 2))
            obs, *_ = env.step(np.array([u], dtype=np.float32))
    dataset = env.create_dataset(dataset_id="local/pendulum-v0", algorithm_name="two-phase",
                                 description="Pendulum-v1 under a two-phase policy")
    episodes = list(dataset.iterate_episodes())
    assert episodes[0].observations.shape[0] == episodes[0].actions.shape[0] + 1
    cfg = QUICK.replace(episodes=20)
    from_episodes = gm.fit(episodes, config=cfg)
    from_dataset = gm.fit(dataset, config=cfg)
    assert from_episodes.model == from_dataset.model
    # T + 1 observation rows trimmed to the T actions.
    assert len(from_dataset.report["episodes"][0]["layers"]) == episodes[0].actions.shape[0]


def test_the_switch_choice_on_an_env_never_scores_worse() -> None:
    gym = pytest.importorskip("gymnasium")
    demos, labels = two_regimes(4)
    res = gm.fit(demos, config=QUICK.replace(episodes=60), labels=labels)

    class Line(gym.Env):
        """The demonstrations' world: p moves at v; reward −(action − law)²."""

        observation_space = gym.spaces.Box(-5, 5, (2,))
        action_space = gym.spaces.Box(-5, 5, (2,))

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self.p, self.v, self.t = -1.0 - 0.1 * (seed or 0), 0.9, 0
            return np.array([self.p, self.v]), {}

        def step(self, action):
            law = (-2 * self.p + 0.5 * self.v, 1 - self.p) if self.p < 0 else (-0.5 - self.p, 0.3 * self.v)
            reward = -float(np.sum((np.asarray(action) - law) ** 2))
            self.p += self.v * 0.05
            self.t += 1
            return np.array([self.p, self.v]), reward, False, self.t >= 60, {}

    chosen = gm.fit(demos, config=QUICK.replace(episodes=60), labels=labels, env=Line())
    choice = chosen.report["switch_choice"]
    assert choice["score_after"] >= choice["score_before"]
    assert [s["layer"] for s in choice["switches"]] == list(range(1, res.model.live_layers))
    assert chosen.report["modularity"] is not None
