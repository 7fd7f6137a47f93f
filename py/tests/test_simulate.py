"""`simulate`: the same numbers as `grp simulate`, any controller, and its error handling."""

from __future__ import annotations

import csv
import pickle
import threading
from pathlib import Path

import numpy as np
import pytest

import grp_model
from conftest import run_grp

IC = dict(alpha_tgt_deg=70.0, hip_velocity=-2.0, knee_velocity=-4.0)


def read_csv(path: Path) -> dict[str, np.ndarray]:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    cols = {h: np.array([float(r[i]) for r in body]) for i, h in enumerate(header)}
    return cols


def assert_same_as_csv(sw: grp_model.Swing, cols: dict[str, np.ndarray]) -> None:
    # Rust prints floats in their shortest round-trip form: the comparison is exact.
    np.testing.assert_array_equal(sw.t, cols["t_s"])
    names = ["hip_angle_rad", "knee_angle_rad", "hip_velocity_rad_s", "knee_velocity_rad_s"]
    for j, name in enumerate(names):
        np.testing.assert_array_equal(sw.state[:, j], cols[name])
    np.testing.assert_array_equal(sw.torque[:, 0], cols["hip_torque_nm"])
    np.testing.assert_array_equal(sw.torque[:, 1], cols["knee_torque_nm"])
    # The target's phase; a learned pair's layers in charge instead (its phase is 0).
    if "phase" in cols:
        np.testing.assert_array_equal(sw.phase, cols["phase"])
    else:
        assert np.all(sw.phase == 0)
        for joint in ("hip_layer", "knee_layer"):
            layers = cols[joint]
            assert np.all(np.diff(layers) >= 0)  # the latch only advances
    # ASCII headers: the features under FEATURE_NAMES.
    assert all(h.isascii() for h in cols)
    for j, name in enumerate(grp_model.FEATURE_NAMES):
        np.testing.assert_array_equal(sw.features[:, j], cols[name])


@pytest.mark.cli
@pytest.mark.parametrize("dt_s", [None, 0.002])
def test_target_swing_equals_grp_simulate(grp_bin: Path, tmp_path: Path, dt_s: float | None) -> None:
    args = [
        "simulate", "--alpha-tgt-deg", 70, "--hip-velocity", -2, "--knee-velocity", -4,
        "--out", tmp_path / "s.mcap", "--csv", tmp_path / "s.csv",
    ]
    if dt_s is not None:
        args += ["--dt-s", dt_s]
    out = run_grp(grp_bin, *args)
    sw = grp_model.simulate(**IC, dt_s=dt_s)
    assert_same_as_csv(sw, read_csv(tmp_path / "s.csv"))
    assert sw.outcome == "touchdown"
    assert f"error {sw.error_deg:.2f}°" in out.stdout


@pytest.mark.cli
def test_learned_swing_equals_grp_simulate(
    grp_bin: Path, tmp_path: Path, model: grp_model.Model
) -> None:
    model.save(tmp_path / "model.json")
    run_grp(
        grp_bin, "simulate", "--alpha-tgt-deg", 62.5, "--hip-velocity", -1, "--knee-velocity",
        -3, "--controller", tmp_path / "model.json", "--out", tmp_path / "l.mcap",
        "--csv", tmp_path / "l.csv",
    )
    sw = grp_model.simulate(
        alpha_tgt_deg=62.5, hip_velocity=-1, knee_velocity=-3, controller=model
    )
    assert_same_as_csv(sw, read_csv(tmp_path / "l.csv"))
    by_path = grp_model.simulate(
        alpha_tgt_deg=62.5, hip_velocity=-1, knee_velocity=-3, controller=tmp_path / "model.json"
    )
    np.testing.assert_array_equal(by_path.state, sw.state)


def test_swing_record_layout() -> None:
    sw = grp_model.simulate(**IC)
    n = len(sw)
    assert n > 100
    assert sw.t.shape == (n,) and sw.state.shape == (n, 4) and sw.torque.shape == (n, 2)
    assert sw.phase.shape == (n,) and sw.phase.dtype == np.uint8
    assert sw.features.shape == (n, 8)
    np.testing.assert_allclose(sw.t, np.arange(n) * 1e-3, rtol=0, atol=1e-12)
    np.testing.assert_allclose(sw.state[0], [np.radians(220), np.radians(175), -2.0, -4.0])
    assert set(np.unique(sw.phase)) <= {1, 2, 3, 4} and sw.phase[0] == 1
    assert np.all(np.diff(sw.phase.astype(int)) >= 0)  # latched
    assert sw.error_deg == pytest.approx(abs(sw.alpha_end_deg - 70.0))
    assert sw.t_end_s == pytest.approx(n * 1e-3)
    assert sw.controller == "target" and sw.policy is None
    assert np.all(sw.features >= 0)
    assert "touchdown" in repr(sw)


def test_learned_swing_records_layers(model: grp_model.Model) -> None:
    sw = grp_model.simulate(**IC, controller=model)
    assert sw.controller == f"learned:{model.content_hash}"
    assert sw.policy is not None
    n = len(sw)
    knee = sw.policy["knee"]
    assert knee["generator"].shape == (n, 3) and knee["responsibility"].shape == (n, 3)
    np.testing.assert_array_equal(knee["total"], sw.torque[:, 1])
    np.testing.assert_array_equal(sw.policy["hip"]["total"], sw.torque[:, 0])
    np.testing.assert_allclose(
        (knee["generator"] * knee["responsibility"]).sum(axis=1), knee["total"], rtol=1e-12
    )
    np.testing.assert_array_equal(model.predict(sw.features), sw.torque)


@pytest.mark.parametrize(
    "zero", [lambda s, x: (0.0, 0.0), lambda s, x: [0, 0], lambda s, x: np.zeros(2)]
)
def test_zero_torque_callable_is_the_passive_swing(zero: object) -> None:
    """With zero torque nothing does work on the leg: RK4 conserves its energy closely."""
    sw = grp_model.simulate(**IC, controller=zero)
    assert sw.controller == "python"
    assert np.all(sw.torque == 0.0) and np.all(sw.phase == 0)
    e = grp_model.mechanical_energy(sw.state)
    assert e.shape == (len(sw),)
    assert np.max(np.abs(e - e[0])) < 1e-6 * max(1.0, abs(e[0]))
    # the same passive swing whatever form the zero takes
    ref = grp_model.simulate(**IC, controller=lambda s, x: (0.0, 0.0))
    np.testing.assert_array_equal(sw.state, ref.state)


def test_callable_sees_the_recorded_state_and_features() -> None:
    seen: list[tuple[np.ndarray, np.ndarray]] = []

    def pd(state: np.ndarray, features: np.ndarray) -> tuple[float, float]:
        assert state.shape == (4,) and features.shape == (8,)
        seen.append((state.copy(), features.copy()))
        return (-5.0 * state[2], -2.0 * state[3])

    sw = grp_model.simulate(**IC, controller=pd)
    assert len(seen) == len(sw)
    np.testing.assert_array_equal(np.array([s for s, _ in seen]), sw.state)
    np.testing.assert_array_equal(np.array([x for _, x in seen]), sw.features)
    np.testing.assert_array_equal(sw.torque[:, 0], -5.0 * sw.state[:, 2])


def test_target_swing_is_what_the_target_controller_returns_as_a_callable() -> None:
    """A callable replaying the target controller's torques reproduces its swing exactly."""
    ref = grp_model.simulate(**IC)
    it = iter(ref.torque)
    sw = grp_model.simulate(**IC, controller=lambda s, x: next(it))
    np.testing.assert_array_equal(sw.state, ref.state)
    assert sw.alpha_end_deg == ref.alpha_end_deg


@pytest.mark.parametrize(
    "ret, expected",
    [
        ((1.0, 2.0, 3.0), "got shape (3,)"),
        (np.zeros((2, 1)), "got shape (2, 1)"),
        (1.0, "got shape ()"),
        (None, "got shape ()"),
        ([], "got shape (0,)"),
    ],
)
def test_callable_wrong_shape_raises(ret: object, expected: str) -> None:
    with pytest.raises(grp_model.ShapeError, match="expected shape \\(2,\\)") as e:
        grp_model.simulate(**IC, controller=lambda s, x: ret)
    assert expected in str(e.value)
    assert isinstance(e.value, ValueError) and isinstance(e.value, grp_model.GrpError)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
def test_callable_non_finite_raises(bad: float) -> None:
    calls = []

    def f(s: np.ndarray, x: np.ndarray) -> tuple[float, float]:
        calls.append(1)
        return (0.0, bad) if len(calls) > 10 else (0.0, 0.0)

    with pytest.raises(grp_model.NonFiniteError, match="step 10"):
        grp_model.simulate(**IC, controller=f)


def test_callable_non_numeric_raises_type_error() -> None:
    with pytest.raises(TypeError, match="tau_h, tau_k"):
        grp_model.simulate(**IC, controller=lambda s, x: ("a", "b"))


def test_callable_exception_propagates_as_itself() -> None:
    class Boom(Exception):
        pass

    err = Boom("stop")

    def f(s: np.ndarray, x: np.ndarray) -> tuple[float, float]:
        raise err

    with pytest.raises(Boom) as e:
        grp_model.simulate(**IC, controller=f)
    assert e.value is err


@pytest.mark.parametrize(
    "kwargs, exc",
    [
        (dict(alpha_tgt_deg=float("nan")), grp_model.NonFiniteError),
        (dict(alpha_tgt_deg=200.0), grp_model.ConfigError),
        (dict(alpha_tgt_deg=0.0), grp_model.ConfigError),
        (dict(hip_velocity=float("inf")), grp_model.NonFiniteError),
        (dict(knee_velocity="fast"), TypeError),
        (dict(knee_velocity=None), TypeError),
        (dict(dt_s=-0.001), grp_model.ConfigError),
        (dict(dt_s=0.0), grp_model.ConfigError),
        (dict(dt_s=5.0), grp_model.ConfigError),
        # Issue 14: these aborted the interpreter on a 32 GB allocation.
        (dict(dt_s=1e-9), grp_model.ConfigError),
        (dict(scenario={"t_max_s": 1e6}), grp_model.ConfigError),
        (dict(dt_s=float("nan")), grp_model.NonFiniteError),
        (dict(controller=42), TypeError),
        (dict(scenario={"dt_s": -1}), grp_model.ConfigError),
        (dict(scenario={"no_such_field": 1}), grp_model.ConfigError),
        (dict(scenario=3), TypeError),
    ],
)
def test_bad_inputs_raise(kwargs: dict[str, object], exc: type[Exception]) -> None:
    args: dict[str, object] = {**IC, **kwargs}
    with pytest.raises(exc):
        grp_model.simulate(**args)  # type: ignore[arg-type]


def test_arguments_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        grp_model.simulate(70.0, -2.0, -4.0)  # type: ignore[misc]


def test_missing_model_file_raises_os_error(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError):
        grp_model.simulate(**IC, controller=tmp_path / "none.json")


def test_deterministic_and_thread_safe() -> None:
    ref = grp_model.simulate(**IC)
    out: list[grp_model.Swing] = []
    threads = [
        threading.Thread(target=lambda: out.append(grp_model.simulate(**IC))) for _ in range(4)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(out) == 4
    for sw in out:
        np.testing.assert_array_equal(sw.state, ref.state)


def test_swing_pickles() -> None:
    sw = grp_model.simulate(**IC)
    back = pickle.loads(pickle.dumps(sw))
    np.testing.assert_array_equal(back.state, sw.state)
    assert back.error_deg == sw.error_deg


def test_scenario_changes_the_swing() -> None:
    heavy = grp_model.ScenarioConfig(plant=grp_model.PlantParams(shank_mass_kg=6.0))
    a = grp_model.simulate(**IC)
    b = grp_model.simulate(**IC, scenario=heavy)
    c = grp_model.simulate(**IC, scenario={"plant": {"shank_mass_kg": 6.0}})
    assert not np.array_equal(a.state[-1], b.state[-1])
    np.testing.assert_array_equal(b.state, c.state)


def test_initial_conditions() -> None:
    ics = grp_model.sample_initial_conditions(20, seed=7)
    assert len(ics) == 20
    assert ics[:5] == grp_model.sample_initial_conditions(5, seed=7)
    assert ics != grp_model.sample_initial_conditions(20, seed=8)
    for ic in ics:
        assert 50 <= ic["alpha_tgt_deg"] <= 85
        assert -4 <= ic["hip_velocity"] <= 0 and -7 <= ic["knee_velocity"] <= -1
    assert grp_model.sample_initial_conditions(0, seed=1) == []
    sw = grp_model.simulate(**ics[0])
    assert sw.alpha_tgt_deg == pytest.approx(ics[0]["alpha_tgt_deg"])


@pytest.mark.parametrize("n, seed", [(-1, 1), (1.5, 1), (True, 1), ("3", 1), (3, -1), (3, 2**64), (3, 0.5)])
def test_initial_conditions_bad_counts_and_seeds(n: object, seed: object) -> None:
    with pytest.raises(grp_model.ConfigError):
        grp_model.sample_initial_conditions(n, seed=seed)  # type: ignore[arg-type]


def test_demonstrations_are_target_swings(demos: list[grp_model.Swing]) -> None:
    ics = grp_model.sample_initial_conditions(6, seed=11)
    assert len(demos) == 6
    for sw, ic in zip(demos, ics):
        assert sw.outcome == "touchdown" and sw.controller == "target"
        assert sw.alpha_tgt_deg == ic["alpha_tgt_deg"]
        again = grp_model.simulate(**ic)
        np.testing.assert_allclose(again.state, sw.state, rtol=1e-9, atol=1e-9)
    default = grp_model.demonstrations()
    assert len(default) == 40


def test_kinematics_and_energy() -> None:
    s = np.array([np.pi, np.pi, 0.0, 0.0])  # hanging straight down, at rest
    k = grp_model.kinematics(s)
    assert k["leg_angle_rad"] == pytest.approx(np.pi / 2)
    assert k["leg_length_m"] == pytest.approx(1.0)
    assert k["foot_y_m"] == pytest.approx(-1.0) and k["foot_x_m"] == pytest.approx(0.0, abs=1e-12)
    # V = -g (m_t l_t/2 + m_s (l_t + l_s/2))
    assert grp_model.mechanical_energy(s) == pytest.approx(-9.81 * (7.3 * 0.25 + 4.3 * 0.75))
    sw = grp_model.simulate(**IC)
    kb = grp_model.kinematics(sw.state)
    np.testing.assert_allclose(kb["leg_angle_rad"], sw.state[:, 0] - sw.state[:, 1] / 2)
    with pytest.raises(grp_model.ShapeError, match="\\(4,\\) or \\(N, 4\\)"):
        grp_model.kinematics(np.zeros(3))
    with pytest.raises(grp_model.NonFiniteError):
        grp_model.mechanical_energy([np.nan, 0, 0, 0])
    with pytest.raises(grp_model.ConfigError):
        grp_model.mechanical_energy(s, plant={"thigh_mass_kg": -1})
