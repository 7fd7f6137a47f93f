"""The functions of grp_model: thin, documented wrappers over the native module."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, TypedDict, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _grp_model as _native
from ._config import DisturbanceConfig, PlantParams, RunConfig, ScenarioConfig
from ._errors import ConfigError
from ._grp_model import Grp, Model
from ._progress import TrainLines, default_progress

__all__ = [
    "InitialCondition",
    "Swing",
    "TrainResult",
    "simulate",
    "demonstrations",
    "sample_initial_conditions",
    "train",
    "evaluate",
    "gradient_check",
    "mechanical_energy",
    "kinematics",
]

#: A Python controller: ``f(state, features) -> (tau_h, tau_k)``; ``state`` is [Φ_h, Φ_k, Φ̇_h,
#: Φ̇_k] (rad, rad/s, shape (4,)), ``features`` the 8 features (docs/spec.md#features, shape (8,));
#: it returns the hip and knee torques in N·m, held over the step.
ControllerFn = Callable[[NDArray[np.float64], NDArray[np.float64]], Any]
Controller = Union[None, str, "os.PathLike[str]", Model, ControllerFn]


class InitialCondition(TypedDict):
    """What varies between swings: ``simulate(**ic)`` runs one."""

    #: Target leg angle α_tgt, degrees.
    alpha_tgt_deg: float
    #: Initial hip velocity Φ̇_h0, rad/s.
    hip_velocity: float
    #: Initial knee velocity Φ̇_k0, rad/s.
    knee_velocity: float


@dataclass(frozen=True, eq=False)
class Swing:
    """The record of one swing (swingleg-sim ``Swing``), N steps of ``dt_s`` seconds.

    Row i is step i: ``state[i]`` is the state at the start of the step (at ``t[i] = i·dt``),
    ``torque[i]`` the torque held during it, ``phase[i]`` the controller's phase (1–4 for the
    target controller, 0 otherwise) and ``features[i]`` the features of ``state[i]``.
    """

    #: Start time of each step, s; shape (N,).
    t: NDArray[np.float64]
    #: [Φ_h, Φ_k, Φ̇_h, Φ̇_k] at the start of each step (rad, rad/s); shape (N, 4).
    state: NDArray[np.float64]
    #: [τ_h, τ_k] held during each step, N·m; shape (N, 2).
    torque: NDArray[np.float64]
    #: Controller phase of each step; shape (N,), uint8.
    phase: NDArray[np.uint8]
    #: The 8 features of each step's state (``FEATURE_NAMES``; rad, rad/s); shape (N, 8).
    features: NDArray[np.float64]
    #: ``"touchdown"``, ``"timeout"`` or ``"diverged"``.
    outcome: str
    #: Leg angle α at touchdown, degrees (None without touchdown).
    alpha_end_deg: float | None
    #: Landing error |α_end − α_tgt|, degrees (None without touchdown).
    error_deg: float | None
    #: Target leg angle α_tgt, degrees.
    alpha_tgt_deg: float
    #: Initial hip velocity Φ̇_h0, rad/s.
    hip_velocity: float
    #: Initial knee velocity Φ̇_k0, rad/s.
    knee_velocity: float
    #: State after the last step (the touchdown state), shape (4,).
    final_state: NDArray[np.float64]
    #: Time of ``final_state``, s.
    t_end_s: float
    #: Integration step, s.
    dt_s: float
    #: ``"target"``, ``"python"`` or ``"learned:<model hash>"``.
    controller: str
    #: For a learned controller: ``{"hip": {...}, "knee": {...}}``, each with ``generator``
    #: (G^k, N·m), ``rp_activation`` (b^k), ``responsibility`` (π^k), all (N, m), and
    #: ``total`` (N,); None for other controllers.
    policy: dict[str, dict[str, NDArray[np.float64]]] | None = field(default=None)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    def __repr__(self) -> str:
        err = "" if self.error_deg is None else f", error_deg={self.error_deg:.3f}"
        return (
            f"Swing(controller={self.controller!r}, steps={len(self)}, "
            f"outcome={self.outcome!r}{err})"
        )


def _model_arg(model: Model | str | os.PathLike[str]) -> Model:
    if isinstance(model, (str, os.PathLike)):
        return Model.load(model)
    return model


def simulate(
    *,
    alpha_tgt_deg: float,
    hip_velocity: float,
    knee_velocity: float,
    controller: Controller = None,
    dt_s: float | None = None,
    scenario: ScenarioConfig | dict[str, Any] | None = None,
    disturbance: DisturbanceConfig | dict[str, Any] | None = None,
    guard: bool | dict[str, float] | None = None,
    mcap: str | os.PathLike[str] | None = None,
) -> Swing:
    """Simulates one swing, as ``grp simulate`` does (same numbers).

    The leg starts at the scenario's initial angles (Φ_h0 = 220°, Φ_k0 = 175°) with velocities
    ``hip_velocity`` Φ̇_h0 and ``knee_velocity`` Φ̇_k0 (rad/s), aiming at the target leg angle
    ``alpha_tgt_deg`` (degrees, in (0, 180)).

    ``controller``: None or ``"target"`` (the brain's controller), a trained :class:`Model` (or
    the path of a model.json), or a Python callable ``f(state, features) -> (tau_h, tau_k)``
    (state shape (4,), features shape (8,), torques in N·m). A callable's own exceptions
    propagate unchanged; a return value of the wrong shape raises
    :class:`~grp_model.ShapeError`, a non-finite one :class:`~grp_model.NonFiniteError`.

    ``dt_s``: integration step in s (None: the scenario's, 0.001 by default). ``scenario``: the
    :class:`ScenarioConfig` (None: the model's scenario for a Model, else the benchmark's).
    ``disturbance``: a :class:`DisturbanceConfig` (or a dict of its fields) in place of the
    scenario's: a push, sensor noise, a changed plant; the swing is swing 0 of its draws, as in
    ``grp simulate``. ``guard``: the learned controller's input clamp and torque limits (None or
    True: the defaults; False: the bare models; a dict of ``input_margin``,
    ``hip_torque_limit_nm``, ``knee_torque_limit_nm``).
    ``mcap``: a path to write the swing's log to, the file ``grp simulate --out`` writes (the
    same topics and metadata; a learned pair's layers along the swing), for :func:`read_mcap`
    or Foxglove; an existing file is replaced.
    The GIL is released except while a Python controller runs.
    """
    if isinstance(controller, (str, os.PathLike)):
        controller = None if os.fspath(controller) == "target" else Model.load(controller)
    d = _native.simulate(
        alpha_tgt_deg=alpha_tgt_deg,
        hip_velocity=hip_velocity,
        knee_velocity=knee_velocity,
        controller=controller,
        dt_s=dt_s,
        scenario=scenario,
        disturbance=disturbance,
        guard=guard,
        mcap=None if mcap is None else os.fspath(mcap),
    )
    return Swing(**d)


def demonstrations(
    scenario: ScenarioConfig | dict[str, Any] | None = None,
    *,
    n: int | None = None,
    seed: int | None = None,
) -> list[Swing]:
    """The target controller's swings that ``grp train`` learns from.

    By default the scenario's training set (40 swings from seed 20240001); ``n`` and ``seed``
    choose other initial conditions. Runs in parallel with the GIL released.
    """
    return [Swing(**d) for d in _native.demonstrations(scenario, n=n, seed=seed)]


def sample_initial_conditions(
    n: int,
    *,
    seed: int,
    scenario: ScenarioConfig | dict[str, Any] | None = None,
) -> list[InitialCondition]:
    """``n`` initial conditions drawn from ``seed`` by the scenario's sampler.

    Each is a dict with ``alpha_tgt_deg`` (degrees), ``hip_velocity`` and ``knee_velocity``
    (rad/s), so that ``simulate(**ic)`` runs it. The first k do not depend on n.
    """
    ics: list[InitialCondition] = _native.sample_initial_conditions(
        n, seed=seed, scenario=scenario
    )
    return ics


@dataclass(frozen=True, eq=False)
class TrainResult:
    """What :func:`train` returns."""

    #: The trained hip + knee pair (what ``grp train`` writes to model.json).
    model: Model
    #: The content of ``grp train``'s train.json: ``interrupted``, ``model_hash`` and, for
    #: ``hip`` and ``knee``, ``episodes`` (per-episode metrics) and ``fit`` (the fit report).
    report: dict[str, Any]
    #: The resolved run configuration (what ``grp train`` writes to config.toml).
    config: RunConfig

    @property
    def history(self) -> dict[str, list[dict[str, Any]]]:
        """Per-episode metrics of each joint: ``{"hip": [...], "knee": [...]}``."""
        return {j: self.report[j]["episodes"] for j in ("hip", "knee")}

    @property
    def stopped_early(self) -> bool:
        """True when the progress callback stopped training before the configured episodes."""
        return bool(self.report["interrupted"])


def _run_config(config: RunConfig | dict[str, Any] | str | os.PathLike[str] | None) -> RunConfig:
    if config is None:
        return RunConfig()
    if isinstance(config, RunConfig):
        return config
    if isinstance(config, dict):
        return RunConfig.from_dict(config)
    if isinstance(config, (str, os.PathLike)):
        return RunConfig.load(config)
    raise TypeError(
        f"`config` must be a RunConfig, a dict, the path of a TOML file or None, "
        f"got {type(config).__name__}"
    )


def train(
    config: RunConfig | dict[str, Any] | str | os.PathLike[str] | None = None,
    *,
    seed: int | None = None,
    layers: int | None = None,
    hip_layers: int | None = None,
    knee_layers: int | None = None,
    episodes: int | None = None,
    progress: Callable[[str, dict[str, Any]], Any] | bool | None = None,
) -> TrainResult:
    """Trains a hip and a knee model as ``grp train`` does (same code, same results).

    ``config``: a :class:`RunConfig`, a dict of its fields, the path of a TOML run config, or
    None for the defaults; ``seed``, ``layers``, ``hip_layers``, ``knee_layers`` and
    ``episodes`` override it like the CLI flags: ``layers`` gives both joints that many layers,
    and when ``hip_layers`` / ``knee_layers`` make the joints of a run segmented together differ
    in layers, each joint is segmented on its own (``shared_segments=False``, with a
    ``UserWarning`` saying so). The target controller's swings of the training set are the
    demonstrations; both learners run in parallel with the GIL released.

    ``progress``: ``None`` (the default) prints progress lines on stderr when it is a
    terminal or the code runs in a notebook, and nothing otherwise; ``True`` always prints them,
    ``False`` never. The lines name each stage as it starts and ends (the merge, the split, the
    calibration, the closed-loop switch choice) and the episodes at most every 10 s, with each
    joint's segment RMSE (the error of each sample's own segment generator). A callable
    ``progress(joint, metrics)`` instead is called after every episode of each joint (``joint``
    is ``"hip"`` or ``"knee"``, ``metrics`` the episode's metrics dict); returning ``False``
    stops training early (``TrainResult.stopped_early``). Progress never changes the result.
    Ctrl-C raises ``KeyboardInterrupt``. A diverging learner raises
    :class:`~grp_model.TrainingError` naming episode and layer.
    """
    cfg = _run_config(config)
    if seed is not None:
        cfg = cfg.replace(seed=seed)
    if layers is not None:
        if hip_layers is not None or knee_layers is not None:
            raise TypeError("give `layers` (both joints) or `hip_layers` / `knee_layers`, not both")
        hip_layers = knee_layers = layers
    for name, value in (("layers", layers), ("hip_layers", hip_layers), ("knee_layers", knee_layers)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
            raise ConfigError(f"`{name}` must be an integer of at least 1, got {value!r}")
    if episodes is not None:
        hip, knee = cfg.hip.replace(episodes=episodes), cfg.knee.replace(episodes=episodes)
        cfg = cfg.replace(hip=hip, knee=knee)
    given = " ".join(
        f"{name}={value}"
        for name, value in (("hip_layers", hip_layers), ("knee_layers", knee_layers))
        if value is not None and layers is None
    )
    show = default_progress() if progress is None else progress
    episode: Any = None if show is False else show
    stage: Any = None
    if show is True:
        lines = TrainLines(episodes=cfg.hip.episodes, segments=cfg.hip.reference == "segments")
        episode, stage = lines.episode, lines.stage
    out = _native.train_run(
        cfg.to_json(),
        episode,
        stage,
        hip_layers=hip_layers,
        knee_layers=knee_layers,
        layers_given=given,
    )
    return TrainResult(
        model=out["model"], report=out["report"], config=RunConfig.from_json(out["config"])
    )


def evaluate(
    model: Model | str | os.PathLike[str],
    *,
    swings: int | None = None,
    seed: int | None = None,
    disturbance: DisturbanceConfig | dict[str, Any] | None = None,
    guard: bool | dict[str, float] | None = None,
) -> dict[str, Any]:
    """The closed-loop evaluation of ``grp eval``: returns the content of its eval.json.

    The learned controller and the target controller run from the same ``swings`` initial
    conditions drawn from ``seed`` (defaults: the model scenario's test set, 20 swings from
    seed 20240002). The result has ``target`` and ``learned`` summaries (``mean_deg``,
    ``max_deg`` over touchdowns; counts of ``touchdowns``, ``timeouts``, ``diverged``), the
    per-swing ``swings`` (each with ``gap_deg`` = |α_end(learned) − α_end(target)|, None unless
    both touched down), ``imitation`` (``mean_gap_deg``, ``max_gap_deg``, ``swings`` with both
    touchdowns) and ``fit`` (``hip_rmse_nm``, ``knee_rmse_nm``: the models' open-loop torque
    RMSE along the target controller's swings, each swing fed in time order from its start).
    ``disturbance`` (a :class:`DisturbanceConfig` or a dict) replaces the scenario's: swing i of
    the target and of the model meet draw i of it, and the gap is measured against the target
    under the same disturbance. ``guard`` as in :func:`simulate`.
    Runs in parallel with the GIL released, 16 swings at a time as ``grp eval`` does: memory
    holds each swing's summary, not its record, and Ctrl-C raises ``KeyboardInterrupt`` within
    a chunk of swings.
    """
    result: dict[str, Any] = _native.evaluate(
        _model_arg(model), swings=swings, seed=seed, disturbance=disturbance, guard=guard
    )
    return result


def choose_switches(
    model: Model | str | os.PathLike[str], *, angles: int = 64, fit_tolerance: float = 0.2
) -> tuple[Model, dict[str, Any]]:
    """Re-chooses a trained latched pair's switch detectors by closed loop, as ``grp train``
    does with ``[switch_choice] enabled = true`` (same code; ``RunConfig.switch_choice``).

    For each detector k = 1 … live − 1 in turn, the same in both joints, the candidates are the
    calibrated detector and the zero crossings of ``cos φ Φ̇_h / a + sin φ Φ̇_k / b`` for
    ``angles`` angles φ (a, b the velocities' input scales); the one whose pair lands the
    model scenario's training swings closest to the target controller (mean imitation gap,
    every swing a touchdown) is kept, among those whose torque RMSE along the training swings
    is in each joint at most ``fit_tolerance`` worse than the trained pair's. Returns the pair
    with the chosen switches and the report train.json keeps under ``switch_choice``
    (``detectors``: ``layer`` and ``angle_deg``, None where the calibrated one stayed;
    ``training_gap_before_deg``, ``training_gap_after_deg``, ``fit_before``, ``fit_after``,
    ``candidates``). Raises :class:`ConfigError` for a pair that is not latched or whose joints
    differ in layers, or for ``angles`` outside 1..=3600 or a negative or non-finite
    ``fit_tolerance``. Runs in parallel with the GIL released.
    """
    chosen, report = _native.choose_switches(
        _model_arg(model), angles=angles, fit_tolerance=fit_tolerance
    )
    return chosen, report


def modularity(
    labels: list[ArrayLike],
    phases: list[ArrayLike],
    *,
    layers: int | None = None,
    min_steps: int = 10,
) -> dict[str, Any]:
    """How per-swing labels agree with the target controller's phases, as ``grp reproduce``'s
    ``configurations[*].modularity``.

    ``labels``: per swing, the 0-based label of each step (e.g. a model's arg-max layer along
    the target's swing, ``np.argmax(grp.predict_layers(s.features)["responsibility"], 1)``);
    ``phases``: per swing, the target's phase 1–4 of each step (``Swing.phase``); ``layers``:
    the number of labels (default: the largest label + 1); ``min_steps``: steps a label must
    hold to be active on a swing (10 = 10 ms at the default time step). Returns ``nmi``
    (arithmetic-mean normalisation, as scikit-learn's default), ``ari``, ``contingency``
    (fraction of all steps, label × phase), ``switches_per_swing``, ``active_layers_per_swing``
    and their means. Raises :class:`~grp_model.ShapeError` on a label or phase out of range or
    lengths that differ.
    """

    def as_lists(v: Sequence[ArrayLike]) -> list[list[int]]:
        return [np.asarray(a, dtype=np.int64).ravel().tolist() for a in v]

    result: dict[str, Any] = _native.modularity(
        as_lists(labels), as_lists(phases), layers=layers, min_steps=min_steps
    )
    return result


def gradient_check(
    model: Grp,
    x: ArrayLike,
    target: float,
    *,
    rule: str = "exact",
    h: float = 1e-3,
) -> dict[str, Any]:
    """Checks the learner's analytic gradients against finite differences (grp-core gradcheck).

    For one sample (``x`` of shape (n,), physical units; ``target`` in the target's unit), the
    gradients of J_G^k and J_RP with respect to every weight, by the formulas of ``rule``
    (``"exact"`` or ``"paper"``), are compared with 4th-order central differences of step
    ``h``. Returns ``max_rel_error`` (and per unit, ``max_abs_error``, ``checked``) and the
    ``analytic`` and ``numeric`` gradients (``generator``, ``rp``: shape (m, n, n)). The exact
    rule passes with ``max_rel_error`` around 1e-8.
    """
    result: dict[str, Any] = _native.gradient_check(model, x, target, rule=rule, h=h)
    return result


def mechanical_energy(
    state: ArrayLike, *, plant: PlantParams | dict[str, Any] | None = None
) -> Any:
    """Mechanical energy T + V in J of states [Φ_h, Φ_k, Φ̇_h, Φ̇_k] (rad, rad/s).

    ``state`` of shape (4,) gives a float, (N, 4) an array of shape (N,). Potential energy is
    zero at the hip's height.
    """
    return _native.mechanical_energy(state, plant=plant)


def kinematics(
    state: ArrayLike, *, plant: PlantParams | dict[str, Any] | None = None
) -> dict[str, Any]:
    """Leg geometry of states [Φ_h, Φ_k, Φ̇_h, Φ̇_k] (shape (4,) or (N, 4)).

    Returns ``leg_angle_rad`` (α), ``leg_angle_rate_rad_s`` (α̇), ``leg_length_m`` (l),
    ``knee_x_m``, ``knee_y_m``, ``foot_x_m``, ``foot_y_m`` (hip at the origin, x forward,
    y up), each a float or an (N,) array.
    """
    result: dict[str, Any] = _native.kinematics(state, plant=plant)
    return result
