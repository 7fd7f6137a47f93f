"""Prediction with temporal state: a model with latched responsibilities treats the rows of one
``predict`` call as one swing in time order from its start, and the learned controller starts
every swing afresh, so one swing predicted at once equals the same swing streamed step by step
through the closed loop."""

from __future__ import annotations

import numpy as np
import pytest

import grp_model

IC = dict(alpha_tgt_deg=70.0, hip_velocity=-2.0, knee_velocity=-4.0)


@pytest.fixture(scope="module")
def latched() -> grp_model.Model:
    demos = grp_model.demonstrations(n=8, seed=3)
    x = [np.ascontiguousarray(s.features) for s in demos]
    # All three layers kept (no merging): the tests below follow the latch through them.
    cfg = grp_model.GrpConfig(layers=3, episodes=60, segment_every=10, merge_tolerance=0.0)
    assert cfg.responsibility == "latched"
    hip, _ = grp_model.Grp.train(x, [s.torque[:, 0].copy() for s in demos], config=cfg, seed=1)
    knee, _ = grp_model.Grp.train(x, [s.torque[:, 1].copy() for s in demos], config=cfg, seed=2)
    return grp_model.Model(hip, knee)


def test_the_latched_layer_advances_and_never_goes_back(latched: grp_model.Model) -> None:
    sw = grp_model.simulate(**IC)
    layer = np.argmax(latched.knee.predict_layers(sw.features)["responsibility"], axis=1)
    assert layer[0] == 0 and np.all(np.diff(layer) >= 0)
    assert layer[-1] > 0, "the knee's latch never advanced along a target swing"


def test_a_swing_predicted_at_once_equals_it_streamed(latched: grp_model.Model) -> None:
    for ic in (IC, dict(alpha_tgt_deg=55.0, hip_velocity=-1.0, knee_velocity=-6.0)):
        # The bare models (no guard): the per-layer values of the unclamped features.
        sw = grp_model.simulate(**ic, controller=latched, guard=False)
        np.testing.assert_array_equal(latched.predict(sw.features, guard=False), sw.torque)
        guarded = grp_model.simulate(**ic, controller=latched)
        np.testing.assert_array_equal(latched.predict(guarded.features), guarded.torque)
        assert sw.policy is not None
        np.testing.assert_array_equal(
            latched.knee.predict_layers(sw.features)["responsibility"],
            sw.policy["knee"]["responsibility"],
        )


def test_each_call_is_a_new_swing(latched: grp_model.Model) -> None:
    sw = grp_model.simulate(**IC)
    layer = np.argmax(latched.knee.predict_layers(sw.features)["responsibility"], axis=1)
    assert layer.max() == 2, "the 3-layer knee's latch should reach its last layer"
    h = int(np.argmax(layer == 2))
    # The rest of the swing predicted on its own starts from the first layer again: it can
    # have advanced by one layer at most at its first step.
    again = latched.knee.predict_layers(sw.features[h:])["responsibility"]
    assert np.argmax(again[0]) <= 1
    # Calls do not leak state into each other.
    whole = latched.knee.predict(sw.features)
    np.testing.assert_array_equal(latched.knee.predict(sw.features), whole)


def test_modularity_agrees_with_scikit_learn(latched: grp_model.Model) -> None:
    from sklearn.metrics import adjusted_rand_score, normalized_mutual_info_score

    swings = [grp_model.simulate(**IC), grp_model.simulate(**dict(IC, alpha_tgt_deg=60.0))]
    labels = [np.argmax(latched.knee.predict_layers(s.features)["responsibility"], 1) for s in swings]
    m = grp_model.modularity(labels, [s.phase for s in swings], layers=3)
    pooled_l, pooled_p = np.concatenate(labels), np.concatenate([s.phase for s in swings])
    assert m["nmi"] == pytest.approx(normalized_mutual_info_score(pooled_p, pooled_l), abs=1e-12)
    assert m["ari"] == pytest.approx(adjusted_rand_score(pooled_p, pooled_l), abs=1e-12)
    assert len(m["contingency"]) == 3 and len(m["contingency"][0]) == 4
    assert m["switches_per_swing"] == [int(np.count_nonzero(np.diff(l))) for l in labels]
    with pytest.raises(grp_model.ShapeError, match="phase"):
        grp_model.modularity(labels, [s.phase * 0 for s in swings])


def test_merging_retires_layers_and_a_retired_layer_is_never_in_charge() -> None:
    # The default merge_tolerance retires layers the segmentation does not need; 0 keeps all.
    demos = grp_model.demonstrations(n=8, seed=3)
    x = [np.ascontiguousarray(s.features) for s in demos]
    y = [s.torque[:, 0].copy() for s in demos]
    assert grp_model.GrpConfig().merge_tolerance == 0.03
    cfg = grp_model.GrpConfig(layers=5, episodes=60, segment_every=10)
    merged, _ = grp_model.Grp.train(x, y, config=cfg, seed=1)
    kept, _ = grp_model.Grp.train(
        x, y, config=grp_model.GrpConfig(layers=5, episodes=60, segment_every=10, merge_tolerance=0.0), seed=1
    )
    assert kept.live_layers == 5
    assert 1 <= merged.live_layers < 5
    for xs in x:
        pi = merged.predict_layers(xs)["responsibility"]
        assert not pi[:, merged.live_layers :].any()
    assert grp_model.Grp.from_json(merged.to_json()).live_layers == merged.live_layers
    # Splitting (off by default) takes retired layers back for segments that hold two laws.
    assert grp_model.GrpConfig().split_tolerance == 0.0
    split_cfg = cfg.replace(split_tolerance=0.01)
    split, _ = grp_model.Grp.train(x, y, config=split_cfg, seed=1)
    assert merged.live_layers <= split.live_layers <= 5
    back = grp_model.Grp.from_json(split.to_json())
    assert back.config.split_tolerance == 0.01
    assert back.live_layers == split.live_layers
    # The split search's refits: 200 episodes by default (at most `episodes`), a setting.
    assert grp_model.GrpConfig().split_refit_episodes == 200
    short, _ = grp_model.Grp.train(x, y, config=split_cfg.replace(split_refit_episodes=5), seed=1)
    assert grp_model.Grp.from_json(short.to_json()).config.split_refit_episodes == 5
    with pytest.raises(grp_model.ConfigError, match="split_refit_episodes"):
        split_cfg.replace(split_refit_episodes=0)


def test_a_hand_written_detector_takes_over_where_its_rule_says(latched: grp_model.Model) -> None:
    """`Grp.with_detector`: layer 1's detector replaced by "α̇ ≥ 0" (diagonal weights on the
    four velocity inputs) hands over at the first step of the swing with α̇ > 0, layer 2's
    silenced; the original model is unchanged and bad arguments are refused."""
    knee = latched.knee
    n, s = knee.inputs, knee.input_scale
    r = np.zeros((n, n))
    # α̇ = Φ̇_h − Φ̇_k / 2 = x3 − x4 − (x6 − x7) / 2, over the normalised inputs x_i / s_i.
    for i, c in ((3, 1.0), (4, -1.0), (6, -0.5), (7, 0.5)):
        r[i, i] = c * s[i] / knee.config.rp_slope
    edited = knee.with_detector(1, r, 0.0).with_detector(2, np.zeros((n, n)), -50.0)
    assert edited.rp_bias(1) == 0.0 and edited.rp_bias(2) == -50.0
    np.testing.assert_array_equal(edited.rp_weights(1), r)
    assert knee.rp_bias(2) != -50.0 and edited.content_hash != knee.content_hash
    sw = grp_model.simulate(alpha_tgt_deg=70.0, hip_velocity=-3.0, knee_velocity=-4.0)
    f = sw.features
    alpha_dot = f[:, 3] - f[:, 4] - 0.5 * (f[:, 6] - f[:, 7])
    layer = np.argmax(edited.predict_layers(f)["responsibility"], axis=1)
    first = int(np.argmax(alpha_dot > 0))
    assert alpha_dot[0] < 0 < alpha_dot[first]
    np.testing.assert_array_equal(layer, np.where(np.arange(len(layer)) < first, 0, 1))
    with pytest.raises(IndexError):
        knee.with_detector(knee.layers, r, 0.0)
    with pytest.raises(grp_model.ShapeError):
        knee.with_detector(1, r[:, :3], 0.0)
    r[0, 0] = np.nan
    with pytest.raises(grp_model.NonFiniteError, match="rp_weights"):
        knee.with_detector(1, r, 0.0)
    with pytest.raises(grp_model.NonFiniteError, match="intercept"):
        knee.with_detector(1, np.zeros((n, n)), float("inf"))
