"""Gymnasium environments of the swing leg (the ``gym`` extra: ``pip install './py[gym]'``
from the checkout).

Importing this module registers ``grp_model/SwingLeg-v0``; without the import, Gymnasium's
``"module:id"`` form imports it on the way (Gymnasium 1.x loads no plugin entry points)::

    import gymnasium as gym

    env = gym.make("grp_model.envs:grp_model/SwingLeg-v0")  # imports grp_model.envs
    import grp_model.envs  # noqa: F401  (or register it by importing the module)
    env = gym.make("grp_model/SwingLeg-v0")
    obs, info = env.reset(seed=0)
    envs = gym.make_vec("grp_model/SwingLeg-v0", num_envs=64)  # N legs stepped in Rust

One episode is one swing of the scenario (:class:`~grp_model.ScenarioConfig`): it starts from
the scenario's initial angles with an initial condition drawn uniformly from its ranges
(α_tgt in ``alpha_tgt_range_deg``, Φ̇_h0 in ``hip_velocity_range_rad_s``, Φ̇_k0 in
``knee_velocity_range_rad_s``) by the generator seeded with ``reset(seed=...)``; ``options``
may fix any of ``alpha_tgt_deg``, ``hip_velocity``, ``knee_velocity``. Each step holds the
action's torques over one integration step (``dt_s``, 1 ms) and advances the leg by one RK4
step, exactly the step of :func:`grp_model.simulate`: driven with a controller's torques the
environment goes through that controller's swing bit for bit.

- **Observation**: the eight features of :data:`grp_model.FEATURE_NAMES` of the current state
  (radians, rad/s, unnormalised), float64 of shape (8,); with ``include_state=True`` followed
  by the raw state [Φ_h, Φ_k, Φ̇_h, Φ̇_k], shape (12,).
- **Action**: [τ_h, τ_k] in N·m, float64, bounded by ``max_torque_nm`` (default
  ±:data:`HIP_TORQUE_LIMIT_NM` = 500 for the hip, ±:data:`KNEE_TORQUE_LIMIT_NM` = 250 for the
  knee: about twice the largest torques of the target controller, 260 and 112 N·m over 2000
  swings sampled from the default scenario); actions outside are clipped to the bounds; a
  non-finite action raises ``NonFiniteError``.
- **Reward**: 0 at every step before the end; at touchdown minus the landing error
  |α_end − α_tgt| in degrees (``terminated``); at the scenario's timeout ``t_max_s`` minus
  ``timeout_penalty_deg`` (default 90, ``truncated``); when the state diverges (a joint speed
  above 10⁶ rad/s) minus ``timeout_penalty_deg`` (``terminated``).
- **Info**: ``t_s`` (time of the observed state), ``outcome`` (``None``, ``"touchdown"``,
  ``"timeout"`` or ``"diverged"``), ``error_deg`` (``None`` unless touchdown), ``alpha_tgt_deg``,
  ``hip_velocity`` and ``knee_velocity`` (the initial condition).
- **Render**: ``render_mode="rgb_array"`` draws the leg (thigh, shank, joints, ground line and
  target foot point) into a (400, 400, 3) uint8 image with numpy only.

:class:`SwingLegVectorEnv` (``gym.make_vec(..., num_envs=N)``, or directly) steps N legs per
call in Rust without a Python loop, with the ``NEXT_STEP`` autoreset of
:class:`gymnasium.vector.VectorEnv`: the step after a leg's episode ends starts its next swing
(that leg's action is ignored and it returns the new initial observation, reward 0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, SupportsFloat

import numpy as np
from numpy.typing import NDArray

try:
    import gymnasium as gym
    from gymnasium import spaces
    from gymnasium.error import ResetNeeded
    from gymnasium.vector import AutoresetMode, VectorEnv
    from gymnasium.vector.utils import batch_space
except ImportError:  # pragma: no cover - exercised only without gymnasium
    raise ImportError(
        "grp_model.envs needs gymnasium, the wheel's `gym` extra: pip install './py[gym]' from "
        "the grp checkout (or pip install gymnasium)"
    ) from None

from . import _grp_model as _native

__all__ = [
    "ENV_ID",
    "HIP_TORQUE_LIMIT_NM",
    "KNEE_TORQUE_LIMIT_NM",
    "SwingLegEnv",
    "SwingLegVectorEnv",
    "render_leg",
]

#: The registered id.
ENV_ID = "grp_model/SwingLeg-v0"
#: Default hip torque bound (N·m): the action's τ_h is clipped to ±this.
HIP_TORQUE_LIMIT_NM = 500.0
#: Default knee torque bound (N·m): the action's τ_k is clipped to ±this.
KNEE_TORQUE_LIMIT_NM = 250.0
#: Default penalty (deg) of a swing that times out or diverges.
TIMEOUT_PENALTY_DEG = 90.0
#: Joint speed (rad/s) beyond which a state counts as diverged (the simulator's rule).
_DIVERGENCE_RAD_S = 1e6

_OUTCOMES = {1: "touchdown", 2: "timeout", 3: "diverged"}
_OUTCOME_NAMES = np.array(["", "touchdown", "timeout", "diverged"])
_Obs = NDArray[np.float64]


def _spaces(include_state: bool, limits: tuple[float, float]) -> tuple[spaces.Box, spaces.Box]:
    tau = 2.0 * math.pi
    v = _DIVERGENCE_RAD_S
    # Features: (α−α_tgt)⁺, (α−α_tgt)⁻ (unbounded), Φ_h, Φ̇_h⁺, Φ̇_h⁻, Φ_k, Φ̇_k⁺, Φ̇_k⁻
    # (angles reduced to [0, 2π], speeds at most the divergence speed).
    low = [0.0] * 8
    high = [np.inf, np.inf, tau, v, v, tau, v, v]
    if include_state:
        low += [-np.inf, -np.inf, -v, -v]
        high += [np.inf, np.inf, v, v]
    obs = spaces.Box(np.array(low), np.array(high), dtype=np.float64)
    h, k = limits
    act = spaces.Box(np.array([-h, -k]), np.array([h, k]), dtype=np.float64)
    return obs, act


def _limits(max_torque_nm: tuple[float, float] | None) -> tuple[float, float]:
    if max_torque_nm is None:
        return (HIP_TORQUE_LIMIT_NM, KNEE_TORQUE_LIMIT_NM)
    h, k = (float(x) for x in max_torque_nm)
    if not (math.isfinite(h) and math.isfinite(k) and h > 0 and k > 0):
        raise ValueError(
            f"`max_torque_nm` must be two finite positive bounds (hip, knee) in N·m, got {max_torque_nm!r}"
        )
    return (h, k)


def _options(options: Any) -> dict[str, Any]:
    """``reset``'s ``options`` as a dict: None is no option; anything but a mapping is a
    TypeError (a string's letters are not option names)."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(
            f"reset options must be a dict such as {{'alpha_tgt_deg': 60.0}} or None, "
            f"got {type(options).__name__} {options!r}"
        )
    return dict(options)


def _sample(
    rng: np.random.Generator,
    info: dict[str, Any],
    k: int,
    fixed: dict[str, Any] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """k initial conditions uniform over the scenario's ranges (α_tgt in degrees), drawn in
    the order α_tgt, Φ̇_h0, Φ̇_k0; ``fixed`` overrides any of them (the draws still happen)."""
    fixed = _options(fixed)
    unknown = set(fixed) - {"alpha_tgt_deg", "hip_velocity", "knee_velocity"}
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {sorted(unknown)}: use alpha_tgt_deg, hip_velocity, knee_velocity"
        )
    out = []
    for name, key in (
        ("alpha_tgt_deg", "alpha_tgt_range_deg"),
        ("hip_velocity", "hip_velocity_range_rad_s"),
        ("knee_velocity", "knee_velocity_range_rad_s"),
    ):
        lo, hi = info[key]
        draw = rng.uniform(lo, hi, size=k)
        if name in fixed:
            draw = np.broadcast_to(np.asarray(fixed[name], dtype=np.float64), (k,)).copy()
        out.append(draw)
    return out[0], out[1], out[2]


def _reward(status: NDArray[np.uint8], error_deg: NDArray[np.float64], penalty: float) -> NDArray[np.float64]:
    return np.where(status == 1, -error_deg, np.where(status >= 2, -penalty, 0.0))


def _disk(img: NDArray[np.uint8], cx: float, cy: float, r: float, color: tuple[int, int, int]) -> None:
    h, w, _ = img.shape
    x0, x1 = max(int(cx - r - 1), 0), min(int(cx + r + 2), w)
    y0, y1 = max(int(cy - r - 1), 0), min(int(cy + r + 2), h)
    if x0 >= x1 or y0 >= y1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    inside = (xx + 0.5 - cx) ** 2 + (yy + 0.5 - cy) ** 2 <= r * r
    img[y0:y1, x0:x1][inside] = color


def _segment(
    img: NDArray[np.uint8],
    a: tuple[float, float],
    b: tuple[float, float],
    r: float,
    color: tuple[int, int, int],
) -> None:
    h, w, _ = img.shape
    x0 = max(int(min(a[0], b[0]) - r - 1), 0)
    x1 = min(int(max(a[0], b[0]) + r + 2), w)
    y0 = max(int(min(a[1], b[1]) - r - 1), 0)
    y1 = min(int(max(a[1], b[1]) + r + 2), h)
    if x0 >= x1 or y0 >= y1:
        return
    yy, xx = np.mgrid[y0:y1, x0:x1]
    px, py = xx + 0.5 - a[0], yy + 0.5 - a[1]
    dx, dy = b[0] - a[0], b[1] - a[1]
    ll = dx * dx + dy * dy
    t = np.clip((px * dx + py * dy) / ll, 0.0, 1.0) if ll > 0 else np.zeros_like(px)
    d2 = (px - t * dx) ** 2 + (py - t * dy) ** 2
    img[y0:y1, x0:x1][d2 <= r * r] = color


def render_leg(
    knee: tuple[float, float],
    foot: tuple[float, float],
    *,
    ground_y_m: float,
    alpha_tgt_deg: float,
    touchdown_length_m: float,
    size: int = 400,
    extent_m: float = 1.1,
) -> NDArray[np.uint8]:
    """The leg as an RGB image (size × size × 3, uint8), hip at the centre, x forward (to the
    right), y up, ``extent_m`` metres from the centre to each edge: the ground line (grey), the
    target foot point at leg angle α_tgt on it (green), the thigh (blue), the shank (orange),
    hip, knee and foot (dark)."""
    img = np.full((size, size, 3), 255, dtype=np.uint8)
    s = size / (2.0 * extent_m)

    def px(x: float, y: float) -> tuple[float, float]:
        return (size / 2.0 + x * s, size / 2.0 - y * s)

    gy = px(0.0, ground_y_m)[1]
    _segment(img, (0.0, gy), (float(size), gy), 1.5, (150, 150, 150))
    a = math.radians(alpha_tgt_deg)
    target = px(touchdown_length_m * math.cos(a), -touchdown_length_m * math.sin(a))
    hip = px(0.0, 0.0)
    _segment(img, hip, target, 1.0, (170, 220, 170))
    _disk(img, target[0], target[1], 6.0, (40, 160, 60))
    k, f = px(*knee), px(*foot)
    _segment(img, hip, k, 5.0, (40, 90, 200))
    _segment(img, k, f, 4.0, (230, 120, 30))
    for p in (hip, k, f):
        _disk(img, p[0], p[1], 6.0, (30, 30, 30))
    return img


class SwingLegEnv(gym.Env[NDArray[Any], NDArray[Any]]):
    """``grp_model/SwingLeg-v0``: one swing of the leg per episode (module docstring).

    ``scenario`` is a :class:`~grp_model.ScenarioConfig` (or a dict of its fields; default the
    paper's scenario); ``include_state`` appends the raw state to the observation;
    ``max_torque_nm`` = (hip, knee) bounds of the action in N·m; ``timeout_penalty_deg`` is the
    reward lost at a timeout or divergence.
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        scenario: Any = None,
        include_state: bool = False,
        max_torque_nm: tuple[float, float] | None = None,
        timeout_penalty_deg: float = TIMEOUT_PENALTY_DEG,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self._batch = _native.LegBatch(1, scenario=scenario)
        self._info = self._batch.scenario_info()
        self.include_state = bool(include_state)
        self.observation_space, self._act = _spaces(self.include_state, _limits(max_torque_nm))
        self.action_space = self._act
        self.timeout_penalty_deg = float(timeout_penalty_deg)
        self._ic = (math.nan, math.nan, math.nan)
        self._started = False
        self._ended = False

    def _obs(self) -> _Obs:
        rows = (
            self._batch.features_and_state() if self.include_state else self._batch.features()
        )
        obs: _Obs = rows[0]
        return obs

    def _step_info(self, status: int) -> dict[str, Any]:
        return {
            "t_s": float(self._batch.t_s()[0]),
            "outcome": _OUTCOMES.get(status),
            "error_deg": float(self._batch.error_deg()[0]) if status == 1 else None,
            "alpha_tgt_deg": float(self._batch.alpha_tgt_deg()[0]),
            "hip_velocity": self._ic[1],
            "knee_velocity": self._ic[2],
        }

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[_Obs, dict[str, Any]]:
        super().reset(seed=seed)
        a, h, k = _sample(self.np_random, self._info, 1, options)
        self._batch.reset(a, h, k)
        self._ic = (float(a[0]), float(h[0]), float(k[0]))
        self._started, self._ended = True, False
        return self._obs(), self._step_info(0)

    def step(self, action: Any) -> tuple[_Obs, SupportsFloat, bool, bool, dict[str, Any]]:
        if not self._started:
            raise ResetNeeded("call reset() before step()")
        if self._ended:
            raise ResetNeeded("the swing has ended: call reset() to start the next one")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(
                f"the action must be [tau_h, tau_k] in N·m, shape (2,); got shape {a.shape}"
            )
        tau = np.clip(a, self._act.low, self._act.high)
        status = int(self._batch.step(tau.reshape(1, 2))[0])
        reward = float(_reward(np.array([status]), self._batch.error_deg(), self.timeout_penalty_deg)[0])
        terminated = status in (1, 3)
        truncated = status == 2
        self._ended = terminated or truncated
        return self._obs(), reward, terminated, truncated, self._step_info(status)

    def render(self) -> NDArray[np.uint8] | None:
        if self.render_mode is None:
            gym.logger.warn("render() was called with render_mode=None: nothing is drawn")
            return None
        return _render_rows(self._batch, self._info, 0)


def _render_rows(batch: Any, info: dict[str, Any], i: int) -> NDArray[np.uint8]:
    j = batch.joints()[i]
    if not np.all(np.isfinite(j)):
        j = np.array([0.0, -0.5, 0.0, -1.0])
    return render_leg(
        (float(j[0]), float(j[1])),
        (float(j[2]), float(j[3])),
        ground_y_m=float(batch.ground_y_m()[i]) if np.isfinite(batch.ground_y_m()[i]) else -0.9,
        alpha_tgt_deg=float(batch.alpha_tgt_deg()[i]) if np.isfinite(batch.alpha_tgt_deg()[i]) else 67.5,
        touchdown_length_m=float(info["touchdown_length_m"]),
    )


class SwingLegVectorEnv(VectorEnv[NDArray[Any], NDArray[Any], NDArray[Any]]):
    """N swing legs stepped together in Rust (one call per step, no Python loop over legs),
    with ``NEXT_STEP`` autoreset. Same arguments as :class:`SwingLegEnv` plus ``num_envs``.

    ``reset(seed=s)`` seeds one generator for all legs' initial conditions (drawn as arrays:
    all α_tgt, then all Φ̇_h0, then all Φ̇_k0); ``options`` may fix ``alpha_tgt_deg``,
    ``hip_velocity``, ``knee_velocity`` (scalars or arrays of ``num_envs``) and give
    ``reset_mask`` (reset only those legs). Infos are dicts of arrays with gymnasium's ``_key``
    masks: ``t_s``, ``outcome`` (``""`` while running), ``error_deg``.
    """

    metadata: dict[str, Any] = {
        "render_modes": ["rgb_array"],
        "render_fps": 50,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        render_mode: str | None = None,
        *,
        scenario: Any = None,
        include_state: bool = False,
        max_torque_nm: tuple[float, float] | None = None,
        timeout_penalty_deg: float = TIMEOUT_PENALTY_DEG,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.num_envs = int(num_envs)
        self._batch = _native.LegBatch(self.num_envs, scenario=scenario)
        self._info = self._batch.scenario_info()
        self.include_state = bool(include_state)
        self.single_observation_space, self._act = _spaces(
            self.include_state, _limits(max_torque_nm)
        )
        self.single_action_space = self._act
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.timeout_penalty_deg = float(timeout_penalty_deg)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._started = False

    def _obs(self) -> _Obs:
        obs: _Obs = (
            self._batch.features_and_state() if self.include_state else self._batch.features()
        )
        return obs

    def _reset_legs(self, idx: NDArray[np.intp], fixed: dict[str, Any] | None) -> None:
        if idx.size == 0:
            return
        if fixed:
            fixed = {
                k: (np.asarray(v, dtype=np.float64)[idx] if np.ndim(v) == 1 else v)
                for k, v in fixed.items()
            }
        a, h, k = _sample(self.np_random, self._info, int(idx.size), fixed)
        self._batch.reset(a, h, k, idx)

    def reset(
        self,
        *,
        seed: int | list[int] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[_Obs, dict[str, Any]]:
        if isinstance(seed, list):
            raise ValueError(
                "SwingLegVectorEnv takes one seed for all legs (an int), not a list"
            )
        super().reset(seed=seed)
        options = _options(options)
        mask = options.pop("reset_mask", None)
        if mask is None:
            idx = np.arange(self.num_envs)
        else:
            mask = np.asarray(mask, dtype=bool)
            if mask.shape != (self.num_envs,):
                raise ValueError(f"reset_mask must have shape ({self.num_envs},), got {mask.shape}")
            if not self._started and not mask.all():
                raise ValueError("the first reset must reset every leg (no reset_mask)")
            idx = np.flatnonzero(mask)
        self._reset_legs(idx, options)
        self._autoreset[idx] = False
        self._started = True
        t = self._batch.t_s()
        return self._obs(), {"t_s": t, "_t_s": np.ones(self.num_envs, dtype=bool)}

    def step(
        self, actions: Any
    ) -> tuple[_Obs, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        if not self._started:
            raise ResetNeeded("call reset() before step()")
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 2):
            raise ValueError(
                f"the actions must be [tau_h, tau_k] in N·m per leg, shape ({self.num_envs}, 2); got shape {a.shape}"
            )
        tau = np.clip(a, self._act.low, self._act.high)
        restart = self._autoreset.copy()
        self._reset_legs(np.flatnonzero(restart), None)
        status = self._batch.step(tau, ~restart)
        error = self._batch.error_deg()
        reward = _reward(status, error, self.timeout_penalty_deg)
        terminated = (status == 1) | (status == 3)
        truncated = status == 2
        self._autoreset = terminated | truncated
        ended = self._autoreset
        outcome = _OUTCOME_NAMES[np.minimum(status, 3)]
        infos = {
            "t_s": self._batch.t_s(),
            "_t_s": np.ones(self.num_envs, dtype=bool),
            "outcome": outcome,
            "_outcome": ended.copy(),
            "error_deg": error,
            "_error_deg": status == 1,
        }
        return self._obs(), reward, terminated, truncated, infos

    def render(self) -> tuple[NDArray[np.uint8], ...] | None:
        if self.render_mode is None:
            gym.logger.warn("render() was called with render_mode=None: nothing is drawn")
            return None
        return tuple(_render_rows(self._batch, self._info, i) for i in range(self.num_envs))


gym.register(
    id=ENV_ID,
    entry_point="grp_model.envs:SwingLegEnv",
    vector_entry_point="grp_model.envs:SwingLegVectorEnv",
)
