"""A numpy implementation of the swing-leg simulator step and of the GRP online update.

Written the way a researcher would write it: numpy arrays, the 2x2 mass-matrix system solved
with ``np.linalg.solve``, the learner vectorised over layers (weights as (m, n, n) arrays),
exact gradients, no numba or C. It is the reference that ``benches/compare.py`` times against
the Rust crates, and it checks itself against Rust results on the same inputs: a JSON file
written by ``grp bench --dump-reference FILE.json`` (see ``grp_jobs::bench::reference_dump``).

Conventions follow ``crates/swingleg-sim`` (docs/spec.md#plant to docs/spec.md#features): state q =
[Φ_h, Φ_k, Φ̇_h, Φ̇_k] in rad and rad/s, Φ_h = π thigh straight down, Φ_k = π straight knee; torques
[τ_h, τ_k] in N·m, held over a step. The learner follows ``crates/grp-core`` (docs/spec.md#learner).

Usage:  python benches/numpy_ref.py DUMP.json    (checks agreement, prints numpy timings)
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

# --------------------------------------------------------------------------------------------
# Plant
# --------------------------------------------------------------------------------------------


class Plant:
    """Planar double pendulum, point masses at the rod midpoints, hip fixed (paper values)."""

    def __init__(self, p: dict):
        self.m1 = p["thigh_mass_kg"]  # kg
        self.m2 = p["shank_mass_kg"]  # kg
        self.l1 = p["thigh_length_m"]  # m
        self.l2 = p["shank_length_m"]  # m
        self.g = p["gravity_m_s2"]  # m/s^2

    def derivative(self, q: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """dq/dt from M(q) q̈ + h(q, q̇) = τ."""
        m1, m2, l1, l2, g = self.m1, self.m2, self.l1, self.l2, self.g
        ph, pk, dh, dk = q
        ck, sk = np.cos(pk), np.sin(pk)
        M = np.array(
            [
                [0.25 * m1 * l1**2 + m2 * (l1**2 + 0.25 * l2**2 - l1 * l2 * ck),
                 m2 * (0.5 * l1 * l2 * ck - 0.25 * l2**2)],
                [m2 * (0.5 * l1 * l2 * ck - 0.25 * l2**2), m2 * 0.25 * l2**2],
            ]
        )
        c = m2 * l1 * l2 * sk
        grav2 = g * m2 * 0.5 * l2 * np.sin(ph - pk)
        h = np.array(
            [
                -g * (0.5 * m1 * l1 + m2 * l1) * np.sin(ph) + grav2 + c * dh * dk - 0.5 * c * dk**2,
                -grav2 - 0.5 * c * dh**2,
            ]
        )
        qdd = np.linalg.solve(M, tau - h)
        return np.array([dh, dk, qdd[0], qdd[1]])

    def rk4_step(self, q: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
        """Classic RK4 with the torque held over the step."""
        k1 = self.derivative(q, tau)
        k2 = self.derivative(q + 0.5 * dt * k1, tau)
        k3 = self.derivative(q + 0.5 * dt * k2, tau)
        k4 = self.derivative(q + dt * k3, tau)
        return q + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)

    def kinematics(self, q: np.ndarray) -> dict:
        """Leg angle α and its rate, leg length, knee and foot positions (equal segments)."""
        ph, pk, dh, dk = q
        knee = self.l1 * np.array([np.sin(ph), np.cos(ph)])
        foot = knee - self.l2 * np.array([np.sin(ph - pk), np.cos(ph - pk)])
        return {
            "alpha": ph - 0.5 * pk,
            "alpha_rate": dh - 0.5 * dk,
            "length": np.sqrt(max(self.l1**2 + self.l2**2 - 2 * self.l1 * self.l2 * np.cos(pk), 0.0)),
            "foot": foot,
        }


def features(q: np.ndarray, alpha_tgt: float, kin: dict) -> np.ndarray:
    """The features (docs/spec.md#features).

    [(α−α_tgt)⁺, (α−α_tgt)⁻, Φ_h, Φ̇_h⁺, Φ̇_h⁻, Φ_k, Φ̇_k⁺, Φ̇_k⁻].
    """
    da = kin["alpha"] - alpha_tgt
    ph, pk, dh, dk = q
    two_pi = 2 * np.pi
    return np.array(
        [max(da, 0.0), max(-da, 0.0), ph % two_pi, max(dh, 0.0), max(-dh, 0.0),
         pk % two_pi, max(dk, 0.0), max(-dk, 0.0)]
    )


# --------------------------------------------------------------------------------------------
# Target controller
# --------------------------------------------------------------------------------------------


class TargetController:
    """The latched four-phase controller of docs/spec.md#target-controller (Table I gains)."""

    def __init__(self, gains: dict, full_length_m: float):
        self.k = gains
        self.l0 = full_length_m
        self.phase = 1

    def reset(self):
        self.phase = 1

    def torque(self, q: np.ndarray, alpha_tgt: float, kin: dict) -> np.ndarray:
        k = self.k
        alpha, rate, length = kin["alpha"], kin["alpha_rate"], kin["length"]
        alpha_thr = alpha_tgt + np.radians(k["delta_alpha_thr_deg"])
        if self.phase == 1 and length < self.l0 - k["clearance_m"]:
            self.phase = 2
        if self.phase == 2 and alpha < alpha_thr:
            self.phase = 3
        if self.phase == 3 and rate >= 0.0:
            self.phase = 4
        dk = q[3]
        flex = k["k1"] * min(rate, 0.0) if self.phase == 1 else 0.0
        hold = 0.0
        if self.phase >= 2:
            if dk <= 0.0:
                hold = -k["k2"] * dk
            elif dk > -rate:
                hold = min(-k["k2"] * dk * (alpha - alpha_tgt) * (dk + rate), 0.0)
        stop = 0.0
        if self.phase >= 3 and alpha < alpha_thr and rate < k["alpha_rate_max_rad_s"]:
            stop = -k["k_stp"] * (alpha_thr - alpha) * (1.0 - rate / k["alpha_rate_max_rad_s"])
        ext = k["k_ext"] * (self.l0 - length) if self.phase == 4 else 0.0
        hip = k["kp"] * (alpha_tgt - alpha) - k["kd"] * rate - 2.0 * (stop + ext)
        return np.array([hip, flex + hold + stop + ext])


def rollout(plant, ctrl, q0, alpha_tgt, dt, max_steps, touchdown_length_m):
    """One swing: per step kinematics, features, controller, RK4, touchdown check."""
    q = np.array(q0, dtype=float)
    ctrl.reset()
    states, torques, phases, feats = [], [], [], []
    armed = False
    ground = -touchdown_length_m * np.sin(alpha_tgt)
    kin = plant.kinematics(q)
    for _ in range(max_steps):
        x = features(q, alpha_tgt, kin)
        tau = ctrl.torque(q, alpha_tgt, kin)
        states.append(q)
        torques.append(tau)
        phases.append(ctrl.phase)
        feats.append(x)
        q = plant.rk4_step(q, tau, dt)
        if not np.all(np.isfinite(q)):
            break
        kin = plant.kinematics(q)
        if not armed and kin["foot"][0] > 0.0 and kin["alpha_rate"] >= 0.0:
            armed = True
        if armed and kin["foot"][1] <= ground:
            break
    return np.array(states), np.array(torques), np.array(phases), np.array(feats), q


# --------------------------------------------------------------------------------------------
# GRP learner, vectorised over layers
# --------------------------------------------------------------------------------------------


def sigmoid(z):
    return 1.0 / (1.0 + np.exp(-z))


class GRP:
    """m layers of generator + RP multiplicative units on n inputs, exact gradients.

    A unit is U(x) = Σ_i W_ii x_i exp(Σ_{j≠i} W_ij x_j). Generators W and RPs R are (m, n, n).
    Inputs are divided by the model's input scales (``maxabs`` normalisation, fitted by Rust and
    given here) and targets by ``target_scale``. Responsibility rules: ``softmax`` (default,
    π = softmax(w b), RP loss the cross-entropy) and ``sigmoid`` (the paper's, π = σ(w b)).
    """

    def __init__(self, config: dict, weights: dict):
        n = config["inputs"]
        self.W = np.array(weights["generator"], dtype=float).reshape(-1, n, n)
        self.R = np.array(weights["rp"], dtype=float).reshape(-1, n, n)
        self.gamma = weights["gamma"]
        self.inv_scale = 1.0 / np.array(weights["input_scale"], dtype=float)
        self.c = config
        assert config["gradient"] == "exact"
        assert config["responsibility"] in ("softmax", "sigmoid")

    @staticmethod
    def unit(W, x):
        """Values (m,), exp(s) (m, n) and diagonals (m, n) of m units at input x (n,)."""
        diag = np.diagonal(W, axis1=1, axis2=2)
        s = W @ x - diag * x  # s_i = Σ_{j≠i} W_ij x_j
        e = np.exp(s)
        return (diag * x * e).sum(axis=1), e, diag

    @staticmethod
    def gradient(x, e, diag):
        """∂U/∂W (m, n, n): T_i x_j off the diagonal, x_i exp(s_i) on it."""
        d = x * e  # (m, n)
        grad = (diag * d)[:, :, None] * x[None, None, :]
        idx = np.arange(x.size)
        grad[:, idx, idx] = d
        return grad

    def update(self, x, target):
        """One online update on a physical sample; returns the prediction (physical units)."""
        c = self.c
        x = x * self.inv_scale
        t = target / c["target_scale"]
        G, ge, gd = self.unit(self.W, x)
        b, re, rd = self.unit(self.R, x)
        w = c["rp_slope"]
        if c["responsibility"] == "softmax":
            z = np.exp(w * b - np.max(w * b))
            pi = z / z.sum()
        else:
            pi = sigmoid(w * b)
        y = G @ pi
        err = t - G
        a = np.abs(err)
        rref = np.exp(-self.gamma * (a - a.min()))
        rref /= rref.sum()
        if c["responsibility"] == "softmax":
            delta = w * (rref - pi)
        else:
            delta = (rref - pi) * w * pi * (1.0 - pi)
        lam = c["lambda"]
        rate = c["mu"] * rref  # per-layer generator rate
        gen_step = (rate * err)[:, None, None] * self.gradient(x, ge, gd)
        W = (1.0 - rate * lam)[:, None, None] * self.W + gen_step
        R = (1.0 - c["mu_rp"] * lam) * self.R + c["mu_rp"] * delta[:, None, None] * self.gradient(x, re, rd)
        if not (np.all(np.isfinite(W)) and np.all(np.isfinite(R))):
            raise FloatingPointError("non-finite weights")
        self.W, self.R = W, R
        return y * c["target_scale"]

    def episode(self, inputs, targets):
        """One pass over the sequences in the given order, then γ ← β γ."""
        for xs, ts in zip(inputs, targets):
            for x, t in zip(xs, ts):
                self.update(x, t)
        self.gamma *= self.c["beta"]


# --------------------------------------------------------------------------------------------
# Agreement with Rust and timings
# --------------------------------------------------------------------------------------------


def relerr(a, b):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300 + np.abs(b).max())))


def state_vec(s):
    return [s["hip_angle_rad"], s["knee_angle_rad"], s["hip_velocity_rad_s"], s["knee_velocity_rad_s"]]


def load(path):
    with open(path) as f:
        d = json.load(f)
    d["_plant"] = Plant(d["plant"])
    sw = d["swing"]
    d["_states"] = np.array([state_vec(s) for s in sw["states"]])
    d["_torques"] = np.array([[t["hip_nm"], t["knee_nm"]] for t in sw["torques"]])
    n = d["episode"]["config"]["inputs"]
    d["_inputs"] = [np.array(x, dtype=float).reshape(-1, n) for x in d["episode"]["inputs"]]
    return d


def check(d) -> dict:
    """Compares the numpy implementation with the Rust results in the dump; raises on mismatch."""
    plant, dt = d["_plant"], d["dt_s"]
    S, U = d["_states"], d["_torques"]
    sw = d["swing"]
    out = {}
    # One RK4 step from every recorded state with the recorded torque.
    nxt = np.array([plant.rk4_step(S[i], U[i], dt) for i in range(len(S) - 1)])
    out["rk4_step_max_rel"] = relerr(nxt, S[1:])
    # The controller's torque and phase on every recorded state.
    ctrl = TargetController(d["gains"], d["full_length_m"])
    alpha_tgt = sw["initial"]["alpha_tgt_rad"]
    tau, ph = [], []
    for q in S:
        tau.append(ctrl.torque(q, alpha_tgt, plant.kinematics(q)))
        ph.append(ctrl.phase)
    out["controller_max_rel"] = relerr(tau, U)
    assert ph == sw["phases"], "phases differ"
    # The whole closed-loop swing, integrated independently.
    states, torques, phases, feats, q_end = rollout(
        plant, ctrl, S[0], alpha_tgt, dt, 10 * len(S), d["touchdown_length_m"])
    assert len(states) == len(S), f"swing length {len(states)} vs Rust {len(S)}"
    out["swing_max_abs"] = float(np.max(np.abs(states - S)))
    out["features_max_abs"] = float(np.max(np.abs(feats - np.array(sw["features"]))))
    # One m = 7 update.
    up = d["update"]
    model = GRP(up["config"], up["before"])
    pred = model.update(np.array(up["x"]), up["target"])
    out["update_prediction_rel"] = relerr(pred, up["prediction"])
    out["update_weights_max_rel"] = max(
        relerr(model.W.ravel(), np.ravel(up["after"]["generator"])),
        relerr(model.R.ravel(), np.ravel(up["after"]["rp"])))
    # One knee episode (m = 3, data order).
    ep = d["episode"]
    model = GRP(ep["config"], ep["before"])
    model.episode(d["_inputs"], ep["targets_knee"])
    out["episode_weights_max_rel"] = max(
        relerr(model.W.ravel(), np.ravel(ep["after"]["generator"])),
        relerr(model.R.ravel(), np.ravel(ep["after"]["rp"])))
    bounds = {"rk4_step_max_rel": 1e-12, "controller_max_rel": 1e-12, "swing_max_abs": 1e-9,
              "features_max_abs": 1e-9, "update_prediction_rel": 1e-12,
              "update_weights_max_rel": 1e-12, "episode_weights_max_rel": 1e-8}
    for k, bound in bounds.items():
        assert out[k] <= bound, f"{k} = {out[k]:.3g} > {bound:g}"
    return out


def best_of(f, repeat=5):
    """Median wall time of f() over `repeat` calls, s."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def timings(d, quick=False) -> dict:
    """numpy's time for the work `grp bench` measures: per step, per update, per episode."""
    plant, dt = d["_plant"], d["dt_s"]
    S = d["_states"]
    sw = d["swing"]
    ctrl = TargetController(d["gains"], d["full_length_m"])
    alpha_tgt = sw["initial"]["alpha_tgt_rad"]
    rep = 3 if quick else 7
    t_swing = best_of(lambda: rollout(plant, ctrl, S[0], alpha_tgt, dt, 10 * len(S),
                                      d["touchdown_length_m"]), rep)
    up = d["update"]
    x, target = np.array(up["x"]), up["target"]
    model7 = GRP(up["config"], up["before"])
    k = 200 if quick else 2000
    t_update = best_of(lambda: [model7.update(x, target) for _ in range(k)], rep) / k
    # One training episode of hip (m = 1) and knee (m = 3) over the 40 swings.
    ep = d["episode"]
    inputs = d["_inputs"]
    if quick:
        inputs = inputs[:2]
    samples = sum(len(x) for x in inputs)
    hip = GRP(ep["hip_config"], ep["hip_before"])
    knee = GRP(ep["config"], ep["before"])

    def one_episode():
        hip.episode(inputs, ep["targets_hip"])
        knee.episode(inputs, ep["targets_knee"])

    t_episode = best_of(one_episode, 1)
    return {
        "rk4_step_ns": 1e9 * t_swing / len(S),
        "update_ns_7": 1e9 * t_update,
        "train_samples_per_s": samples / t_episode,
        "train_episode_s": t_episode * sum(len(x) for x in d["_inputs"]) / samples,
    }


def main(argv):
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    d = load(argv[1])
    agreement = check(d)
    print("agreement with Rust:", json.dumps(agreement))
    print("numpy timings:", json.dumps(timings(d)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
