"""Configuration types mirroring the crates' serde structs.

Each class holds the complete JSON object of its Rust struct: build it from keyword arguments
(missing fields take the crates' documented defaults), from a dict (:meth:`from_dict`) or JSON
(:meth:`from_json`); unknown keys, wrong types and out-of-range values raise
:class:`~grp_model.ConfigError` naming the field. Objects are immutable: derive a changed copy
with :meth:`replace`. They compare by value, print as their constructor call and pickle through
their JSON. Defaults, types and validation all live in the Rust crates.
"""

from __future__ import annotations

import json
import math
import numbers
import os
from typing import Any, ClassVar, TypeVar

from . import _grp_model as _native
from ._errors import ConfigError

__all__ = ["PlantParams", "ControllerGains", "ScenarioConfig", "GrpConfig", "RunConfig"]

_C = TypeVar("_C", bound="_Config")


class _Default:
    """The marker of an argument left out: the field takes the crate's default."""

    __slots__ = ()

    def __repr__(self) -> str:
        return "DEFAULT"

    def __reduce__(self) -> str:
        return "DEFAULT"


#: Default value of every config argument: "use the Rust crate's default" (documented per
#: field). Defaults are defined once, in the crates.
DEFAULT: Any = _Default()


def _encode(owner: str, name: str, value: Any) -> Any:
    """A JSON-compatible copy of `value`, refusing NaN and objects JSON cannot hold."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, _Config):
        return value.to_dict()
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        v = float(value)
        if not math.isfinite(v):
            raise ConfigError(f"{owner}: field `{name}` = {v} must be a finite number")
        return v
    if isinstance(value, (list, tuple)):
        return [_encode(owner, name, v) for v in value]
    if hasattr(value, "tolist") and hasattr(value, "dtype"):  # numpy arrays and scalars
        return _encode(owner, name, value.tolist())
    if isinstance(value, dict):
        return {str(k): _encode(owner, f"{name}.{k}", v) for k, v in value.items()}
    raise ConfigError(
        f"{owner}: field `{name}` cannot be a {type(value).__name__} ({value!r})"
    )


class _Config:
    """Base of the config classes: an immutable, validated JSON object."""

    _kind: ClassVar[str] = ""
    _nested: ClassVar[dict[str, type[_Config]]] = {}
    __slots__ = ("_data",)
    _data: dict[str, Any]

    def __init__(self, **fields: Any) -> None:
        owner = type(self).__name__
        encoded: dict[str, Any] = {}
        for name, value in fields.items():
            if value is DEFAULT:
                continue
            sub = self._nested.get(name)
            if sub is not None and isinstance(value, dict):
                value = sub.from_dict(value)
            elif sub is not None and value is not None and not isinstance(value, sub):
                raise ConfigError(
                    f"{owner}: field `{name}` must be a {sub.__name__} or a dict, "
                    f"got {type(value).__name__}"
                )
            encoded[name] = _encode(owner, name, value)
        text = _native.config_resolve(self._kind, json.dumps(encoded, allow_nan=False))
        object.__setattr__(self, "_data", json.loads(text))

    def _get(self, name: str) -> Any:
        value = self._data[name]
        sub = self._nested.get(name)
        if sub is not None:
            return sub.from_dict(value)
        if isinstance(value, list):
            return tuple(value)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(
            f"{type(self).__name__} is immutable; use .replace({name}=...) for a changed copy"
        )

    @classmethod
    def from_dict(cls: type[_C], data: dict[str, Any]) -> _C:
        """The config from a (possibly partial) dict of its fields."""
        if not isinstance(data, dict):
            raise ConfigError(f"{cls.__name__}: expected a dict, got {type(data).__name__}")
        obj = cls.__new__(cls)
        _Config.__init__(obj, **{str(k): v for k, v in data.items()})
        return obj

    @classmethod
    def from_json(cls: type[_C], text: str) -> _C:
        """The config from a JSON object (as :meth:`to_json` writes it)."""
        try:
            data = json.loads(text)
        except (TypeError, ValueError) as e:
            raise ConfigError(f"{cls.__name__}: not JSON: {e}") from None
        return cls.from_dict(data)

    def to_dict(self) -> dict[str, Any]:
        """Every field as plain Python data (a deep copy), nested configs as dicts."""
        copy: dict[str, Any] = json.loads(json.dumps(self._data))
        return copy

    def to_json(self) -> str:
        """The config as a JSON object, every field written out (the Rust struct's serde form)."""
        return json.dumps(self._data)

    def replace(self: _C, **changes: Any) -> _C:
        """A copy with some fields changed (a nested config is replaced as a whole)."""
        data = dict(self._data)
        data.update(changes)
        return type(self).from_dict(data)

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        assert isinstance(other, _Config)
        return self._data == other._data

    def __hash__(self) -> int:
        return hash((type(self).__name__, self.to_json()))

    def __repr__(self) -> str:
        parts = ", ".join(
            f"{'lambda_' if k == 'lambda' else k}={self._get(k)!r}" for k in self._data
        )
        return f"{type(self).__name__}({parts})"

    def __reduce__(self) -> tuple[Any, tuple[str]]:
        return (type(self).from_json, (self.to_json(),))

    def __copy__(self: _C) -> _C:
        return self

    def __deepcopy__(self: _C, memo: dict[int, Any]) -> _C:
        return self


class PlantParams(_Config):
    """Physical parameters of the leg (swingleg-sim ``PlantParams``; paper values by default).

    Both rods are massless; each segment's mass is a point at the rod's midpoint.
    """

    _kind = "plant"
    __slots__ = ()

    def __init__(
        self,
        *,
        thigh_mass_kg: float = DEFAULT,
        shank_mass_kg: float = DEFAULT,
        thigh_length_m: float = DEFAULT,
        shank_length_m: float = DEFAULT,
        gravity_m_s2: float = DEFAULT,
    ) -> None:
        super().__init__(
            thigh_mass_kg=thigh_mass_kg,
            shank_mass_kg=shank_mass_kg,
            thigh_length_m=thigh_length_m,
            shank_length_m=shank_length_m,
            gravity_m_s2=gravity_m_s2,
        )

    @property
    def thigh_mass_kg(self) -> float:
        """Thigh point mass m_t, kg (at the thigh's midpoint). Default 7.3."""
        return float(self._get("thigh_mass_kg"))

    @property
    def shank_mass_kg(self) -> float:
        """Shank point mass m_s, kg (at the shank's midpoint). Default 4.3."""
        return float(self._get("shank_mass_kg"))

    @property
    def thigh_length_m(self) -> float:
        """Thigh length l_t (hip to knee), m. Default 0.5."""
        return float(self._get("thigh_length_m"))

    @property
    def shank_length_m(self) -> float:
        """Shank length l_s (knee to foot), m. Default 0.5."""
        return float(self._get("shank_length_m"))

    @property
    def gravity_m_s2(self) -> float:
        """Gravitational acceleration g along −y, m/s². Default 9.81."""
        return float(self._get("gravity_m_s2"))


class ControllerGains(_Config):
    """Gains of the target controller (swingleg-sim ``ControllerGains``; paper Table I)."""

    _kind = "gains"
    __slots__ = ()

    def __init__(
        self,
        *,
        kp: float = DEFAULT,
        kd: float = DEFAULT,
        k1: float = DEFAULT,
        k2: float = DEFAULT,
        k_stp: float = DEFAULT,
        alpha_rate_max_rad_s: float = DEFAULT,
        k_ext: float = DEFAULT,
        delta_alpha_thr_deg: float = DEFAULT,
        clearance_m: float = DEFAULT,
    ) -> None:
        super().__init__(
            kp=kp,
            kd=kd,
            k1=k1,
            k2=k2,
            k_stp=k_stp,
            alpha_rate_max_rad_s=alpha_rate_max_rad_s,
            k_ext=k_ext,
            delta_alpha_thr_deg=delta_alpha_thr_deg,
            clearance_m=clearance_m,
        )

    @property
    def kp(self) -> float:
        """Hip proportional gain on α_tgt − α, N·m/rad. Default 110."""
        return float(self._get("kp"))

    @property
    def kd(self) -> float:
        """Hip derivative gain on α̇, N·m·s/rad. Default 8.5."""
        return float(self._get("kd"))

    @property
    def k1(self) -> float:
        """Knee flexion gain on min(α̇, 0) (Phase 1), N·m·s/rad. Default 23."""
        return float(self._get("k1"))

    @property
    def k2(self) -> float:
        """Knee hold gain, N·m·s/rad (damping branch). Default 4."""
        return float(self._get("k2"))

    @property
    def k_stp(self) -> float:
        """Knee stop gain on α_thr − α, N·m/rad. Default 250."""
        return float(self._get("k_stp"))

    @property
    def alpha_rate_max_rad_s(self) -> float:
        """α̇_max in the stop term's factor (1 − α̇/α̇_max), rad/s; > 0. Default 10."""
        return float(self._get("alpha_rate_max_rad_s"))

    @property
    def k_ext(self) -> float:
        """Knee extension gain on l0 − l (Phase 4), N·m/m. Default 200."""
        return float(self._get("k_ext"))

    @property
    def delta_alpha_thr_deg(self) -> float:
        """Δα_thr, degrees: α_thr = α_tgt + Δα_thr ends Phase 2. Default 8."""
        return float(self._get("delta_alpha_thr_deg"))

    @property
    def clearance_m(self) -> float:
        """l_clr, m: Phase 1 ends when l < l0 − l_clr. Default 0.05."""
        return float(self._get("clearance_m"))


class ScenarioConfig(_Config):
    """The benchmark (swingleg-sim ``ScenarioConfig``; defaults: docs/spec.md#scenario).

    Degrees appear only in fields whose names end in ``_deg``.
    """

    _kind = "scenario"
    _nested: ClassVar[dict[str, type[_Config]]] = {
        "plant": PlantParams,
        "gains": ControllerGains,
    }
    __slots__ = ()

    def __init__(
        self,
        *,
        plant: PlantParams | dict[str, Any] = DEFAULT,
        gains: ControllerGains | dict[str, Any] = DEFAULT,
        dt_s: float = DEFAULT,
        t_max_s: float = DEFAULT,
        touchdown_length_m: float = DEFAULT,
        initial_hip_angle_deg: float = DEFAULT,
        initial_knee_angle_deg: float = DEFAULT,
        hip_velocity_range_rad_s: tuple[float, float] = DEFAULT,
        knee_velocity_range_rad_s: tuple[float, float] = DEFAULT,
        alpha_tgt_range_deg: tuple[float, float] = DEFAULT,
        train_swings: int = DEFAULT,
        test_swings: int = DEFAULT,
        train_seed: int = DEFAULT,
        test_seed: int = DEFAULT,
        validation_swings: int = DEFAULT,
        validation_seed: int = DEFAULT,
    ) -> None:
        fields: dict[str, Any] = dict(
            dt_s=dt_s,
            t_max_s=t_max_s,
            touchdown_length_m=touchdown_length_m,
            initial_hip_angle_deg=initial_hip_angle_deg,
            initial_knee_angle_deg=initial_knee_angle_deg,
            hip_velocity_range_rad_s=hip_velocity_range_rad_s,
            knee_velocity_range_rad_s=knee_velocity_range_rad_s,
            alpha_tgt_range_deg=alpha_tgt_range_deg,
            train_swings=train_swings,
            test_swings=test_swings,
            train_seed=train_seed,
            test_seed=test_seed,
            validation_swings=validation_swings,
            validation_seed=validation_seed,
        )
        fields["plant"] = plant
        fields["gains"] = gains
        super().__init__(**fields)

    @property
    def plant(self) -> PlantParams:
        """Plant parameters (paper values by default)."""
        return self._get("plant")  # type: ignore[no-any-return]

    @property
    def gains(self) -> ControllerGains:
        """Target-controller gains (Table I by default)."""
        return self._get("gains")  # type: ignore[no-any-return]

    @property
    def dt_s(self) -> float:
        """Integration step, s; > 0 and ≤ ``t_max_s``. Default 0.001."""
        return float(self._get("dt_s"))

    @property
    def t_max_s(self) -> float:
        """Longest swing, s; a swing without touchdown by then ends as ``timeout``. Default 1."""
        return float(self._get("t_max_s"))

    @property
    def touchdown_length_m(self) -> float:
        """l_td, m: once armed, touchdown is when y_foot ≤ −l_td sin α_tgt. Default 0.97."""
        return float(self._get("touchdown_length_m"))

    @property
    def initial_hip_angle_deg(self) -> float:
        """Initial hip angle Φ_h0, degrees. Default 220."""
        return float(self._get("initial_hip_angle_deg"))

    @property
    def initial_knee_angle_deg(self) -> float:
        """Initial knee angle Φ_k0, degrees. Default 175."""
        return float(self._get("initial_knee_angle_deg"))

    @property
    def hip_velocity_range_rad_s(self) -> tuple[float, float]:
        """Range of the initial hip velocity Φ̇_h0 (uniform), rad/s. Default (−4, 0)."""
        return self._get("hip_velocity_range_rad_s")  # type: ignore[no-any-return]

    @property
    def knee_velocity_range_rad_s(self) -> tuple[float, float]:
        """Range of the initial knee velocity Φ̇_k0 (uniform), rad/s. Default (−7, −1)."""
        return self._get("knee_velocity_range_rad_s")  # type: ignore[no-any-return]

    @property
    def alpha_tgt_range_deg(self) -> tuple[float, float]:
        """Range of the target leg angle α_tgt (uniform), degrees, in (0, 180). Default (50, 85)."""
        return self._get("alpha_tgt_range_deg")  # type: ignore[no-any-return]

    @property
    def train_swings(self) -> int:
        """Number of training swings. Default 40."""
        return int(self._get("train_swings"))

    @property
    def test_swings(self) -> int:
        """Number of test swings. Default 20."""
        return int(self._get("test_swings"))

    @property
    def train_seed(self) -> int:
        """Seed of the training set. Default 20240001."""
        return int(self._get("train_seed"))

    @property
    def test_seed(self) -> int:
        """Seed of the test set. Default 20240002."""
        return int(self._get("test_seed"))

    @property
    def validation_swings(self) -> int:
        """Number of validation swings (hyper-parameters are chosen on them). Default 20."""
        return int(self._get("validation_swings"))

    @property
    def validation_seed(self) -> int:
        """Seed of the validation set; differs from the training and test seeds. Default 20240004."""
        return int(self._get("validation_seed"))


class GrpConfig(_Config):
    """Hyper-parameters of one GRP model and its training (grp-core ``GrpConfig``).

    Defaults (``GrpConfig()``) are the project's recipe: segment references
    (``reference="segments"``) with latched responsibilities (``responsibility="latched"``).
    ``GrpConfig.per_step()`` is the previous recipe (per-step references, a softmax over the RP
    outputs), ``GrpConfig.paper()`` the paper's. ``gradient`` is ``"exact"`` (default) or
    ``"paper"``; ``responsibility`` is ``"latched"`` (default), ``"sigmoid"`` (the paper's),
    ``"normalisedsigmoid"`` or ``"softmax"``; ``input_normalisation`` is ``"maxabs"`` (default)
    or ``"none"`` (the paper's); ``reference`` is ``"segments"`` (default) or ``"per_step"``
    (the paper's).
    """

    _kind = "grp"
    __slots__ = ()

    def __init__(
        self,
        *,
        layers: int = DEFAULT,
        inputs: int = DEFAULT,
        mu: float = DEFAULT,
        mu_rp: float = DEFAULT,
        lambda_: float = DEFAULT,
        gamma0: float = DEFAULT,
        beta: float = DEFAULT,
        gamma_max: float | None = DEFAULT,
        rp_slope: float = DEFAULT,
        init_std: float = DEFAULT,
        episodes: int = DEFAULT,
        target_scale: float = DEFAULT,
        input_normalisation: str = DEFAULT,
        gradient: str = DEFAULT,
        responsibility: str = DEFAULT,
        shuffle: bool = DEFAULT,
        reference: str = DEFAULT,
        switch_penalty: float = DEFAULT,
        segment_every: int = DEFAULT,
        segment_rounds: int = DEFAULT,
        calibrate_switches: bool = DEFAULT,
        merge_tolerance: float = DEFAULT,
        **extra: Any,
    ) -> None:
        fields: dict[str, Any] = dict(
            layers=layers,
            inputs=inputs,
            mu=mu,
            mu_rp=mu_rp,
            gamma0=gamma0,
            beta=beta,
            gamma_max=gamma_max,
            rp_slope=rp_slope,
            init_std=init_std,
            episodes=episodes,
            target_scale=target_scale,
            input_normalisation=input_normalisation,
            gradient=gradient,
            responsibility=responsibility,
            shuffle=shuffle,
            reference=reference,
            switch_penalty=switch_penalty,
            segment_every=segment_every,
            segment_rounds=segment_rounds,
            calibrate_switches=calibrate_switches,
            merge_tolerance=merge_tolerance,
        )
        # `lambda` is a Python keyword: accept `lambda_=` (or `**{"lambda": ...}`).
        fields["lambda"] = lambda_
        fields.update(extra)
        super().__init__(**fields)

    @property
    def layers(self) -> int:
        """Number of layers m (generator + RP pairs), ≥ 1. Default 1."""
        return int(self._get("layers"))

    @property
    def inputs(self) -> int:
        """Input width n, ≥ 1. Default 8 (the swing-leg features)."""
        return int(self._get("inputs"))

    @property
    def mu(self) -> float:
        """Generator learning rate μ per sample (layer k steps with r_RP^k μ). Default 3e-3."""
        return float(self._get("mu"))

    @property
    def mu_rp(self) -> float:
        """RP learning rate μ_RP per sample. Default 1e-2."""
        return float(self._get("mu_rp"))

    @property
    def lambda_(self) -> float:
        """L2 regularisation λ on generator and RP weights (field ``lambda``). Default 1e-7."""
        return float(self._get("lambda"))

    @property
    def gamma0(self) -> float:
        """Initial sharpness γ_0 of softmax(−γ|e_G|), per ``target_scale`` N·m. Default 1."""
        return float(self._get("gamma0"))

    @property
    def beta(self) -> float:
        """Growth factor β ≥ 1: γ ← β γ after each episode. Default 1.01."""
        return float(self._get("beta"))

    @property
    def gamma_max(self) -> float | None:
        """Optional cap on γ; None (default) = uncapped, as in the paper."""
        v = self._get("gamma_max")
        return None if v is None else float(v)

    @property
    def rp_slope(self) -> float:
        """Sigmoid slope w in π = σ(w b), > 0. Default 1."""
        return float(self._get("rp_slope"))

    @property
    def init_std(self) -> float:
        """Standard deviation of the initial weights N(0, init_std²). Default 0.1."""
        return float(self._get("init_std"))

    @property
    def episodes(self) -> int:
        """Number of training episodes (passes over the data). Default 1000."""
        return int(self._get("episodes"))

    @property
    def target_scale(self) -> float:
        """Target scale, physical units (N·m): targets are divided by it. Default 100."""
        return float(self._get("target_scale"))

    @property
    def input_normalisation(self) -> str:
        """Input normalisation: ``"maxabs"`` (default) or ``"none"`` (the paper's)."""
        return str(self._get("input_normalisation"))

    @property
    def gradient(self) -> str:
        """Gradient formulas: ``"exact"`` (default) or ``"paper"`` (for comparison only)."""
        return str(self._get("gradient"))

    @property
    def responsibility(self) -> str:
        """Responsibility rule: ``"latched"`` (default), ``"sigmoid"``, ``"normalisedsigmoid"``
        or ``"softmax"``."""
        return str(self._get("responsibility"))

    @property
    def shuffle(self) -> bool:
        """Shuffle the order of the sequences each episode (seeded). Default True."""
        return bool(self._get("shuffle"))

    @property
    def reference(self) -> str:
        """Reference responsibilities: ``"segments"`` (default; left-to-right segments of each
        training swing, re-decided by dynamic programming) or ``"per_step"`` (the paper's
        softmax(−γ|e|) at every step)."""
        return str(self._get("reference"))

    @property
    def switch_penalty(self) -> float:
        """Cost of one segment switch, in (N·m / target_scale)² (segments only). Default 0.01."""
        return float(self._get("switch_penalty"))

    @property
    def segment_every(self) -> int:
        """Episodes between two segmentations (segments only), ≥ 1. Default 50."""
        return int(self._get("segment_every"))

    @property
    def segment_rounds(self) -> int:
        """How many times the segments are re-decided (segments only). Default 8."""
        return int(self._get("segment_rounds"))

    @property
    def calibrate_switches(self) -> bool:
        """After training, put each switch detector's boundary where the latched controller's
        torque error on the training swings is least (latched only). Default True."""
        return bool(self._get("calibrate_switches"))

    @property
    def merge_tolerance(self) -> float:
        """Retire layers the segmentation does not need: after the last segmentation,
        neighbouring segments are merged while one refitted generator adds at most this fraction
        of the training squared error (segments only; 0 = off). Default 0.03."""
        return float(self._get("merge_tolerance"))

    @classmethod
    def per_step(cls, **overrides: Any) -> GrpConfig:
        """The recipe before segment references (grp 0.1, ``GrpConfig::per_step`` in Rust):
        per-step references, a softmax over the RP outputs, μ = 3e-4, μ_RP = 1e-3, the rest as
        the defaults."""
        fields: dict[str, Any] = dict(
            reference="per_step", responsibility="softmax", mu=3e-4, mu_rp=1e-3
        )
        fields.update(overrides)
        return cls(**fields)


class RunConfig(_Config):
    """Everything a training run depends on (grp-jobs ``RunConfig``, the TOML of ``grp train``).

    Defaults: seed 1, the benchmark scenario, 6-layer hip and knee learners (segment references,
    latched responsibilities; μ 3e-3 for the hip, 1e-2 for the knee).
    A ``hip``/``knee`` given as a dict fills its missing fields from ``GrpConfig``'s defaults,
    as the TOML file does.
    """

    _kind = "run"
    _nested: ClassVar[dict[str, type[_Config]]] = {
        "scenario": ScenarioConfig,
        "hip": GrpConfig,
        "knee": GrpConfig,
    }
    __slots__ = ()

    def __init__(
        self,
        *,
        seed: int = DEFAULT,
        scenario: ScenarioConfig | dict[str, Any] = DEFAULT,
        hip: GrpConfig | dict[str, Any] = DEFAULT,
        knee: GrpConfig | dict[str, Any] = DEFAULT,
    ) -> None:
        super().__init__(seed=seed, scenario=scenario, hip=hip, knee=knee)

    @classmethod
    def from_toml(cls, text: str) -> RunConfig:
        """The run config of a TOML document (as ``grp train --config`` reads it)."""
        return cls.from_json(_native.run_config_from_toml(text))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> RunConfig:
        """Reads a TOML run config file (e.g. the config.toml that ``grp train`` writes)."""
        with open(path, encoding="utf-8") as f:
            return cls.from_toml(f.read())

    def to_toml(self) -> str:
        """The config as TOML, every field written out (as ``grp train`` writes config.toml)."""
        return _native.run_config_to_toml(self.to_json())

    @property
    def seed(self) -> int:
        """Master seed of the learners (initial weights, episode order). Default 1."""
        return int(self._get("seed"))

    @property
    def scenario(self) -> ScenarioConfig:
        """The swing-leg world: plant, target controller, training and test sets."""
        return self._get("scenario")  # type: ignore[no-any-return]

    @property
    def hip(self) -> GrpConfig:
        """The hip learner (default: 1 layer)."""
        return self._get("hip")  # type: ignore[no-any-return]

    @property
    def knee(self) -> GrpConfig:
        """The knee learner (default: 3 layers)."""
        return self._get("knee")  # type: ignore[no-any-return]


_KINDS: dict[str, type[_Config]] = {
    "plant": PlantParams,
    "gains": ControllerGains,
    "scenario": ScenarioConfig,
    "grp": GrpConfig,
    "run": RunConfig,
}


def _as_json(obj: Any, kind: str) -> str:
    """The JSON of a config argument: a config object of the kind, or a dict of its fields."""
    cls = _KINDS[kind]
    if isinstance(obj, cls):
        return obj.to_json()
    if isinstance(obj, dict):
        return cls.from_dict(obj).to_json()
    raise TypeError(f"expected a {cls.__name__} or a dict, got {type(obj).__name__}")
