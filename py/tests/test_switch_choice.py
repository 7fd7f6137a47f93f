"""The switch choice after training (``RunConfig.switch_choice``, ``choose_switches``): the
training step and the function give the same pair, and both choose what an independent
implementation here chooses from the same candidates."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import grp_model as gm

#: The velocity inputs: Φ̇_h⁺, Φ̇_h⁻, Φ̇_k⁺, Φ̇_k⁻.
HIP_V, KNEE_V = (3, 4), (6, 7)
ANGLES, TOLERANCE = 8, 0.5


def small_run(**switch_choice: Any) -> gm.RunConfig:
    cfg = gm.RunConfig(switch_choice=gm.SwitchChoice(angles=ANGLES, fit_tolerance=TOLERANCE, **switch_choice))
    sc = cfg.scenario.replace(train_swings=10)
    learner = dict(episodes=150)
    return cfg.replace(scenario=sc, hip=cfg.hip.replace(**learner), knee=cfg.knee.replace(**learner))


@pytest.fixture(scope="module")
def calibrated() -> gm.Model:
    trained = gm.train(small_run(enabled=False))
    assert "switch_choice" not in trained.report
    return trained.model


def zero_crossing(g: gm.Grp, k: int, phi: float) -> gm.Grp:
    """``g`` with layer k taking over where ``cos φ Φ̇_h / a + sin φ Φ̇_k / b`` turns positive."""
    s = g.input_scale
    a, b = max(s[i] for i in HIP_V), max(s[i] for i in KNEE_V)
    ch, ck = math.cos(phi) / a, math.sin(phi) / b
    r = np.zeros((g.inputs, g.inputs))
    for i, c in ((HIP_V[0], ch), (HIP_V[1], -ch), (KNEE_V[0], ck), (KNEE_V[1], -ck)):
        r[i, i] = c * s[i] / g.config.rp_slope
    return g.with_detector(k, r, 0.0)


def on_training_swings(model: gm.Model) -> tuple[float, float, float]:
    sc = model.scenario
    e = gm.evaluate(model, swings=sc.train_swings, seed=sc.train_seed)
    done = e["learned"]["touchdowns"] == sc.train_swings
    gap = float(e["imitation"]["mean_gap_deg"]) if done else math.inf
    return gap, float(e["fit"]["hip_rmse_nm"]), float(e["fit"]["knee_rmse_nm"])


def reference_choice(model: gm.Model) -> tuple[list[float | None], float]:
    """The choice written out here with ``evaluate``: the angle kept for each detector (None:
    calibrated) and the training gap after."""
    best, *fit = on_training_swings(model)
    bound = [(1 + TOLERANCE) * f for f in fit]
    picks: list[float | None] = []
    for k in range(1, model.knee.live_layers):
        keep, pick = model, None
        for q in range(ANGLES):
            deg = 360 * q / ANGLES
            phi = math.radians(deg)
            m = gm.Model(zero_crossing(keep.hip, k, phi), zero_crossing(keep.knee, k, phi), scenario=model.scenario)
            gap, *rmse = on_training_swings(m)
            if gap < best and all(r <= b for r, b in zip(rmse, bound)):
                best, model, pick = gap, m, deg
        picks.append(pick)
    return picks, best


def test_the_training_step_is_choose_switches_and_chooses_what_the_reference_does(
    calibrated: gm.Model,
) -> None:
    chosen, report = gm.choose_switches(calibrated, angles=ANGLES, fit_tolerance=TOLERANCE)
    trained = gm.train(small_run())  # on by default
    assert trained.report["switch_choice"] == report
    assert trained.model.content_hash == chosen.content_hash
    picks, gap = reference_choice(calibrated)
    assert [d["angle_deg"] for d in report["detectors"]] == picks
    assert any(p is not None for p in picks), report
    assert report["training_gap_after_deg"] == pytest.approx(gap, rel=1e-9)


def test_what_the_choice_cannot_take_is_refused(calibrated: gm.Model) -> None:
    for angles in (0, -1, 3601, 2.5):
        with pytest.raises(gm.ConfigError, match="switch_choice.angles"):
            gm.choose_switches(calibrated, angles=angles)  # type: ignore[arg-type]
    with pytest.raises(gm.ConfigError, match="switch_choice.fit_tolerance"):
        gm.choose_switches(calibrated, fit_tolerance=math.nan)
    softmax = gm.Grp(gm.GrpConfig(responsibility="softmax", reference="per_step"), seed=1)
    with pytest.raises(gm.ConfigError, match="latched"):
        gm.choose_switches(gm.Model(calibrated.hip, softmax, scenario=calibrated.scenario))
