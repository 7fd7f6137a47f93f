"""Hand-written, deterministic multi-phase experts for the benchmark's Gymnasium tasks.

Each expert is called on the observation the environment returned and answers the action and
the phase it is in: ``action, phase = expert(obs)``. The phase is *latched*: within an episode
it only ever moves right (0 → 1 → 2, possibly skipping one), never back, so that it is the kind
of segmentation GRP's latched layers can reproduce. ``expert.reset()`` starts a new episode.

Every phase's law is smooth in the observations (a saturated linear or polynomial feedback),
never a bang-bang switch on a sign: GRP's unit ``U(x) = Σ_i W_ii x_i exp(Σ_{j≠i} W_ij x_j)`` has
no term that jumps with the sign of an input, so a bang-bang phase would measure the unit's form
rather than the segmentation (see ``docs/gym-benchmark.md``). Only numpy is needed here.
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

__all__ = ["Expert", "PendulumExpert", "MountainCarExpert", "ReacherExpert"]

FloatArray = NDArray[np.float64]


class Expert:
    """Base class: a latched phase, reset per episode, and the phase names."""

    #: One name per phase, in the order the phases are entered.
    PHASES: ClassVar[tuple[str, ...]] = ()

    def __init__(self) -> None:
        self.phase = 0

    def reset(self) -> None:
        """Starts a new episode in phase 0 (phase 0 may be left on the first observation)."""
        self.phase = 0

    def __call__(self, obs: FloatArray) -> tuple[FloatArray, int]:
        raise NotImplementedError

    def _advance(self, phase: int) -> None:
        self.phase = max(self.phase, phase)


class PendulumExpert(Expert):
    """``Pendulum-v1`` swing-up: pump energy → capture → balance.

    Observation ``[cos θ, sin θ, θ̇]`` (θ = 0 upright), torque ``u ∈ [-2, 2]``. The plant is
    ``θ̈ = 15 sin θ + 3 u`` (g = 10, m = l = 1), so ``E = θ̇²/2 + 15 cos θ`` is its energy per
    unit inertia, ``E* = 15`` upright at rest, and ``dE/dt = 3 u θ̇``.

    - **pump** (0): ``u = sat(k_E θ̇ (E_t − E))``, the smooth energy-shaping law: it pushes along
      the motion while the energy is short of the target ``E_t = E* + 1`` (the margin makes
      the swing arrive with some speed rather than stall just short of the top) and brakes when
      it overshoots. (The
      time-optimal bang-bang ``u = ±2 sign(θ̇ (E* − E))`` is not used: see the module doc.)
    - **capture** (1), latched once ``cos θ > cos 0.3`` (within 0.3 rad of upright):
      ``u = sat(−(K_c sin θ + D_c θ̇))``, a stiff PD that stops the arrival swing.
    - **balance** (2), latched once ``|sin θ| < 0.05`` and ``|θ̇| < 0.5``:
      ``u = sat(−(K_b sin θ + D_b θ̇))``, a softer PD that holds the pendulum upright.
    """

    PHASES = ("pump", "capture", "balance")
    MAX_TORQUE = 2.0
    E_TARGET = 16.0
    K_E = 0.3
    CAPTURE_COS = math.cos(0.3)
    K_C, D_C = 12.0, 2.5
    K_B, D_B = 8.0, 1.5

    def __call__(self, obs: FloatArray) -> tuple[FloatArray, int]:
        c, s, w = float(obs[0]), float(obs[1]), float(obs[2])
        if self.phase == 0 and c > self.CAPTURE_COS:
            self._advance(1)
        if self.phase == 1 and abs(s) < 0.05 and abs(w) < 0.5:
            self._advance(2)
        if self.phase == 0:
            energy = 0.5 * w * w + 15.0 * c
            u = self.K_E * w * (self.E_TARGET - energy)
        elif self.phase == 1:
            u = -(self.K_C * s + self.D_C * w)
        else:
            u = -(self.K_B * s + self.D_B * w)
        u = min(max(u, -self.MAX_TORQUE), self.MAX_TORQUE)
        return np.array([u]), self.phase


class MountainCarExpert(Expert):
    """``MountainCarContinuous-v0``: back-swing → push forward → climb.

    Observation ``[x, v]``, force ``a ∈ [-1, 1]``; ``v ← v + 0.0015 a − 0.0025 cos 3x``, so
    ``E = v²/2 + (0.0025/3) sin 3x`` is the car's energy, ``E_goal = (0.0025/3) sin(3 · 0.45)``
    at the flag at rest. Each step costs ``0.1 a²``.

    - **back-swing** (0): ``a = sat(−1 + 40 v)`` ≈ −1: drive left up the rear slope; latched
      out once the car turns round (``v > 0``).
    - **push forward** (1): ``a = sat(0.2 + 40 v)`` ≈ +1: drive right with the swing; latched
      out once the energy exceeds ``E_goal`` by the margin.
    - **climb** (2): ``a = sat(k (E_goal + margin − E) / E_scale)``, a proportional top-up of
      the energy deficit that coasts (a ≈ 0) once the car can reach the flag on its momentum,
      which saves the action cost.
    """

    PHASES = ("back-swing", "push forward", "climb")
    G = 0.0025
    E_GOAL = 0.0025 / 3.0 * math.sin(3.0 * 0.45)
    E_MARGIN = 2.0e-4
    E_SCALE = 1.0e-4
    K_CLIMB = 0.5

    def __call__(self, obs: FloatArray) -> tuple[FloatArray, int]:
        x, v = float(obs[0]), float(obs[1])
        energy = 0.5 * v * v + self.G / 3.0 * math.sin(3.0 * x)
        if self.phase == 0 and v > 1e-4:
            self._advance(1)
        if self.phase == 1 and energy > self.E_GOAL + self.E_MARGIN:
            self._advance(2)
        if self.phase == 0:
            a = -1.0 + 40.0 * v
        elif self.phase == 1:
            a = 0.2 + 40.0 * v
        else:
            a = self.K_CLIMB * (self.E_GOAL + self.E_MARGIN - energy) / self.E_SCALE
        a = min(max(a, -1.0), 1.0)
        return np.array([a]), self.phase


class ReacherExpert(Expert):
    """MuJoCo ``Reacher-v5``: reach → hold.

    Observation ``[cos q1, cos q2, sin q1, sin q2, target_x, target_y, q̇1, q̇2, e_x, e_y]`` with
    ``e`` the fingertip minus the target; torques ``τ ∈ [-1, 1]²``. The fingertip is at
    ``l1 (c1, s1) + l2 (c12, s12)`` (l1 = 0.1, l2 = 0.11). The expert solves the arm's inverse
    kinematics for the target, ``q*``, keeping the elbow on the side it starts on (the sign of
    q2 at the episode's first observation), and servos the joints to it:

    - **reach** (0): ``τ = sat(K_r wrap(q* − q) − D_r q̇)``; latched out once the fingertip is
      within 0.01 m of the target.
    - **hold** (1): ``τ = sat(K_h wrap(q* − q) − D_h q̇)``, half the stiffness and more damping:
      it holds the fingertip on the target at a lower action cost.

    (A Jacobian-transpose law ``−K Jᵀ e`` was tried first and dropped: it stalls where ``e`` is
    along a straightened arm, about one reset in eight.)
    """

    PHASES = ("reach", "hold")
    L1, L2 = 0.1, 0.11
    K_R, D_R = 1.0, 0.2
    K_H, D_H = 0.5, 0.3
    HOLD_DIST = 0.01

    def __init__(self) -> None:
        super().__init__()
        self._elbow = 0.0

    def reset(self) -> None:
        super().reset()
        self._elbow = 0.0

    def __call__(self, obs: FloatArray) -> tuple[FloatArray, int]:
        q = np.array([math.atan2(obs[2], obs[0]), math.atan2(obs[3], obs[1])])
        tx, ty = float(obs[4]), float(obs[5])
        qd = np.asarray(obs[6:8], dtype=np.float64)
        dist = math.hypot(float(obs[8]), float(obs[9]))
        if self._elbow == 0.0:
            self._elbow = 1.0 if q[1] >= 0.0 else -1.0
        if self.phase == 0 and dist < self.HOLD_DIST:
            self._advance(1)
        l1, l2 = self.L1, self.L2
        c2 = min(max((tx * tx + ty * ty - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0), 1.0)
        q2 = self._elbow * math.acos(c2)
        q1 = math.atan2(ty, tx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
        err = np.array([q1, q2]) - q
        err = (err + math.pi) % (2.0 * math.pi) - math.pi
        k, d = (self.K_R, self.D_R) if self.phase == 0 else (self.K_H, self.D_H)
        tau = k * err - d * qd
        return np.clip(tau, -1.0, 1.0), self.phase
