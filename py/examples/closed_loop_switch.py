"""Switch detectors chosen by closed loop on the training swings (docs/reproduction.md,
"Switches chosen by closed loop").

Takes a trained pair with its switches as calibrated (``--model``, e.g. ``grp train --config
calibrated.toml`` with ``[switch_choice] enabled = false``; without it, trains that pair
itself) and re-chooses its switch detectors with
``grp_model.choose_switches``, the step ``grp train`` runs after training with
``[switch_choice] enabled = true``: one detector after the other, k = 1 … live − 1, the same in
both joints, the candidates being the calibrated one and the zero crossings of
``cos φ Φ̇_h / a + sin φ Φ̇_k / b`` for ``--angles`` angles φ (a, b the two velocities' input
scales). Each candidate pair is run in closed loop from the training swings' initial
conditions (the learner's own data: no phase is used), and the one that lands closest to where
the target lands (mean gap, every swing a touchdown) is kept, among those whose torque fit
along the training swings (each joint's RMSE) is at most ``--fit-tolerance`` worse than the
calibrated pair's. Then both pairs are scored on validation swings: the knee's NMI against the
phases (the phases only score), the mean gap and the knee's torque RMSE along the swings.

Run: python py/examples/closed_loop_switch.py [--model model.json] [--angles 64]
[--fit-tolerance 0.2] [--swings 60] [--swings-seed 31337] [--out chosen.json] (without ``--model``: [--episodes 1000] [--seed 1]
[--split 0.03] [--refit 1000]). ``--out`` writes the pair with the chosen switches, for
``grp eval``. (The pytest runs a small size. Same seed, same line.)
"""

from __future__ import annotations

import argparse

import grp_model as gm
from phase_switch import add_pair_arguments, pair_from, scores


def gap(g: float | None) -> str:
    """A training gap, or "none" when not every swing touched down."""
    return "none" if g is None else f"{g:.3f}°"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_pair_arguments(ap, refit=1000)
    ap.add_argument("--angles", type=int, default=64)
    ap.add_argument(
        "--fit-tolerance",
        type=float,
        default=0.2,
        help="how much worse (a fraction) each joint's training torque RMSE may get",
    )
    ap.add_argument("--out", help="write the pair with the chosen switches here (a model.json)")
    a = ap.parse_args()
    model, trained = pair_from(a)
    picked, report = gm.choose_switches(model, angles=a.angles, fit_tolerance=a.fit_tolerance)
    if a.out:
        picked.save(a.out)
    chosen = "; ".join(
        f"{d['layer']}: " + ("calibrated" if d["angle_deg"] is None else f"{d['angle_deg']:.0f}°")
        for d in report["detectors"]
    )
    swings = [gm.simulate(**ic) for ic in gm.sample_initial_conditions(a.swings, seed=a.swings_seed)]
    (n0, g0, t0, r0), (n1, g1, t1, r1) = (scores(m, swings, a.swings_seed) for m in (model, picked))
    sc = model.scenario
    print(
        f"switches chosen by closed loop on {sc.train_swings} training swings, {trained}, "
        f"{a.angles} angles, torque fit within +{100 * a.fit_tolerance:.0f} % ({chosen}): "
        f"training gap {gap(report['training_gap_before_deg'])} -> "
        f"{gap(report['training_gap_after_deg'])}; on {len(swings)} swings (seed {a.swings_seed}): "
        f"calibrated NMI {n0:.3f}, gap {g0:.3f}° ({t0} touchdowns), knee RMSE {r0:.2f} N·m; "
        f"chosen NMI {n1:.3f}, gap {g1:.3f}° ({t1} touchdowns), knee RMSE {r1:.2f} N·m"
    )


if __name__ == "__main__":
    main()
