"""Switch detectors chosen by the closed loop on the training swings (docs/reproduction.md,
"Switches chosen by closed loop").

Takes a trained pair (``--model``, e.g. ``grp train --config split.toml`` with
``split_tolerance = 0.03`` and ``split_refit_episodes = 1000`` under ``[hip]`` and ``[knee]``;
without it, trains that pair itself) and re-chooses its switch detectors one after the other,
k = 1 … live − 1, the same in both joints. The candidates for detector k are the calibrated one
and the zero crossings of ``cos φ Φ̇_h / a + sin φ Φ̇_k / b`` for ``--angles`` angles φ (a, b the
two velocities' input scales, so that both count alike): layer k takes over at the first step
where that sum turns positive. Each candidate pair is run in closed loop from the training
swings' initial conditions (the learner's own data: no phase is used), and the one that lands
closest to where the target lands (mean gap, every swing a touchdown) is kept, among those
whose torque fit along the training swings (each joint's RMSE) is at most ``--fit-tolerance``
worse than the calibrated pair's; the calibrated detector stays unless a candidate is strictly
better. Then both pairs are scored on validation swings: the knee's NMI against the phases (the
phases only score), the mean gap and the knee's torque RMSE along the swings. The landing
alone is a weak judge (``--fit-tolerance inf``): the switches it picks land closer but fit the
torques several times worse (docs/reproduction.md).

Run: python py/examples/closed_loop_switch.py [--model model.json] [--angles 64]
[--fit-tolerance 0.2] [--swings 60] [--swings-seed 31337] [--out chosen.json] (without ``--model``: [--episodes 1000] [--seed 1]
[--split 0.03] [--refit 1000]). ``--out`` writes the pair with the chosen switches, for
``grp eval``. (The pytest runs a small size. Same seed, same line.)
"""

from __future__ import annotations

import argparse

import numpy as np

import grp_model as gm
from phase_switch import add_pair_arguments, linear_detector, pair_from, scores

#: The velocity inputs: Φ̇_h⁺, Φ̇_h⁻, Φ̇_k⁺, Φ̇_k⁻.
HIP_V, KNEE_V = (3, 4), (6, 7)


def zero_crossing(g: gm.Grp, k: int, phi: float) -> gm.Grp:
    """``g`` with layer k taking over where ``cos φ Φ̇_h / a + sin φ Φ̇_k / b`` turns positive."""
    s = g.input_scale
    a, b = max(s[i] for i in HIP_V), max(s[i] for i in KNEE_V)
    ch, ck = np.cos(phi) / a, np.sin(phi) / b
    (hp, hm), (kp, km) = HIP_V, KNEE_V
    return linear_detector(g, k, [(hp, ch), (hm, -ch), (kp, ck), (km, -ck)])


def on_training_swings(model: gm.Model) -> tuple[float, float, float]:
    """The mean closed-loop gap (°, infinite unless every swing touches down) and the hip's and
    knee's torque RMSE along the target's swings (N·m), on the training swings."""
    sc = model.scenario
    e = gm.evaluate(model, swings=sc.train_swings, seed=sc.train_seed)
    done = e["learned"]["touchdowns"] == sc.train_swings
    gap = float(e["imitation"]["mean_gap_deg"]) if done else float("inf")
    return gap, float(e["fit"]["hip_rmse_nm"]), float(e["fit"]["knee_rmse_nm"])


def choose(model: gm.Model, angles: int, fit_tolerance: float) -> tuple[gm.Model, list[str], float, float]:
    """The pair with each detector re-chosen in turn, what was chosen for each, and the training
    gap before and after. A candidate is admitted only while both joints' torque RMSE on the
    training swings stays within ``1 + fit_tolerance`` times the calibrated pair's."""
    chosen = []
    before, *fit = on_training_swings(model)
    bound = [(1 + fit_tolerance) * f for f in fit]
    best = before
    for k in range(1, model.knee.live_layers):
        keep = model
        for q in range(angles):
            phi = 2 * np.pi * q / angles
            hip, knee = zero_crossing(keep.hip, k, phi), zero_crossing(keep.knee, k, phi)
            m = gm.Model(hip, knee, scenario=model.scenario)
            gap, *rmse = on_training_swings(m)
            if gap < best and all(r <= b for r, b in zip(rmse, bound)):
                best, model, pick = gap, m, f"{np.degrees(phi):.0f}°"
        chosen.append(f"{k}: {pick if model is not keep else 'calibrated'}")
    return model, chosen, before, best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_pair_arguments(ap, refit=1000)
    ap.add_argument("--angles", type=int, default=64)
    ap.add_argument(
        "--fit-tolerance",
        type=float,
        default=0.2,
        help="how much worse (a fraction) each joint's training torque RMSE may get; inf: any",
    )
    ap.add_argument("--out", help="write the pair with the chosen switches here (a model.json)")
    a = ap.parse_args()
    model, trained = pair_from(a)
    picked, chosen, before, after = choose(model, a.angles, a.fit_tolerance)
    if a.out:
        picked.save(a.out)
    swings = [gm.simulate(**ic) for ic in gm.sample_initial_conditions(a.swings, seed=a.swings_seed)]
    (n0, g0, t0, r0), (n1, g1, t1, r1) = (scores(m, swings, a.swings_seed) for m in (model, picked))
    sc = model.scenario
    print(
        f"switches chosen by closed loop on {sc.train_swings} training swings, {trained}, "
        f"{a.angles} angles, torque fit within +{100 * a.fit_tolerance:.0f} % "
        f"({'; '.join(chosen)}): training gap {before:.3f}° -> {after:.3f}°; "
        f"on {len(swings)} swings (seed {a.swings_seed}): "
        f"calibrated NMI {n0:.3f}, gap {g0:.3f}° ({t0} touchdowns), knee RMSE {r0:.2f} N·m; "
        f"chosen NMI {n1:.3f}, gap {g1:.3f}° ({t1} touchdowns), knee RMSE {r1:.2f} N·m"
    )


if __name__ == "__main__":
    main()
