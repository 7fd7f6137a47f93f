"""What the torques say about the target controller's phases 3 and 4 (docs/reproduction.md,
"Splitting segments").

Uses the phases, which the learner never sees, to score two questions about the
demonstrations (``grp_model.demonstrations()``):

1. With one GRP generator refitted per part (``Grp.train``, one layer, the default learners'
   rates), what does joining phases 3 and 4 cost each joint? The parts are the target's phases,
   phase 2 cut where its hold term changes case (the first step with Φ̇_k > 0), as the learned
   segmentation cuts it.
2. Cut every swing's phase 3 + 4 run at its half, then re-decide the cut between two refitted
   generators (the left-to-right segmentation of both joints' squared errors, each weighted by
   its own error, as ``split_tolerance`` does): on how many of those steps do the two labels
   agree with phases 3 and 4?

Run: python py/examples/phase_cuts.py [--episodes 1000] [--demos 40] [--rounds 2] [--seed 1]
(The pytest runs a small size. Same seed, same line.)
"""

from __future__ import annotations

import argparse

import numpy as np
from numpy.typing import NDArray

import grp_model as gm

#: The default learners' generator rates (hip, knee).
MU = (3e-3, 1e-2)
#: The default switch penalty (0.01 in the learner's scaled units, (N·m / 100)²), in N·m².
PENALTY = 0.01 * 100.0**2


def parts(s: gm.Swing, join_34: bool) -> NDArray[np.int64]:
    """The part of each step: 2 (phase 1), 4 and 5 (phase 2 before and after its case change),
    6 (phase 3) and 8 (phase 4; 6 when ``join_34``)."""
    p = s.phase.astype(np.int64)
    lab = p * 2  # 2, 4, 6, 8
    in2 = np.flatnonzero(p == 2)
    flexing = np.flatnonzero(s.state[in2, 3] > 0)
    if len(flexing):
        lab[in2[flexing[0]] : in2[-1] + 1] = 5
    if join_34:
        lab[lab == 8] = 6
    return lab


Arrays = list[NDArray[np.float64]]


def fit(xs: Arrays, ys: Arrays, joint: int, seed: int, episodes: int) -> gm.Grp:
    """One GRP generator (one layer) trained on the given pieces of swings."""
    cfg = gm.GrpConfig(
        layers=1, mu=MU[joint], reference="per_step", responsibility="softmax", episodes=episodes
    )
    model, _ = gm.Grp.train(xs, ys, config=cfg, seed=seed)
    return model


def pieces(
    swings: list[tuple[NDArray[np.float64], NDArray[np.float64]]],
    masks: list[NDArray[np.bool_]],
    joint: int,
) -> tuple[Arrays, Arrays]:
    """The masked steps of each (features, torques) swing that has any, and that joint's torque."""
    kept = [(x[m], y[m, joint]) for (x, y), m in zip(swings, masks) if m.any()]
    return [np.ascontiguousarray(x) for x, _ in kept], [np.ascontiguousarray(y) for _, y in kept]


def sse(model: gm.Grp, xs: Arrays, ys: Arrays) -> float:
    return float(sum(((np.asarray(model.predict(x)).ravel() - y) ** 2).sum() for x, y in zip(xs, ys)))


def joined_cost(demos: list[gm.Swing], episodes: int, seed: int) -> list[float]:
    """Per joint: the squared error added by joining phases 3 and 4, as a share of the error."""
    swings = [(s.features, s.torque) for s in demos]
    out = []
    for joint in (0, 1):
        total = {}
        for join in (False, True):
            labs = [parts(s, join) for s in demos]
            e = 0.0
            for k in sorted(set(np.concatenate(labs).tolist())):
                xs, ys = pieces(swings, [lab == k for lab in labs], joint)
                e += sse(fit(xs, ys, joint, seed, episodes), xs, ys)
            total[join] = e
        out.append(total[True] / total[False] - 1.0)
    return out


def left_to_right(cost: NDArray[np.float64], penalty: float) -> NDArray[np.int64]:
    """Labels 0 then 1 (one switch at most) minimising Σ cost + penalty · switches."""
    before = np.concatenate([[0.0], np.cumsum(cost[:, 0])])  # label 0 on steps < t
    after = np.concatenate([np.cumsum(cost[::-1, 1])[::-1], [0.0]])  # label 1 on steps ≥ t
    total = before + after + penalty * (np.arange(len(cost) + 1) < len(cost))
    return (np.arange(len(cost)) >= int(np.argmin(total))).astype(np.int64)


def halves_agreement(demos: list[gm.Swing], episodes: int, seed: int, rounds: int) -> float:
    """Share of the phase 3 + 4 steps whose refined half is their phase."""
    runs = [(s.features[s.phase >= 3], s.torque[s.phase >= 3]) for s in demos]
    phase4 = [s.phase[s.phase >= 3] == 4 for s in demos]
    side = [(2 * np.arange(len(x)) >= len(x)).astype(np.int64) for x, _ in runs]
    for _ in range(rounds):
        units = [
            [fit(*pieces(runs, [sd == h for sd in side], j), j, seed + h, episodes) for h in (0, 1)]
            for j in (0, 1)
        ]
        # pred[q][j][h]: generator h of joint j along swing q's run.
        pred = [
            [[np.asarray(units[j][h].predict(np.ascontiguousarray(x))).ravel() for h in (0, 1)] for j in (0, 1)]
            for x, _ in runs
        ]
        # Each joint's squared error under the current cut, and the weights E / (2 E_j).
        own = np.array(
            [
                sum(
                    ((np.where(sd == 0, p[j][0], p[j][1]) - y[:, j]) ** 2).sum()
                    for p, (_, y), sd in zip(pred, runs, side)
                )
                for j in (0, 1)
            ]
        )
        w = own.sum() / (2 * own)
        side = [
            left_to_right(
                np.stack([sum(w[j] * (p[j][h] - y[:, j]) ** 2 for j in (0, 1)) for h in (0, 1)], 1),
                PENALTY * w.sum(),
            )
            for p, (_, y) in zip(pred, runs)
        ]
    return float(np.concatenate([sd == p4 for sd, p4 in zip(side, phase4)]).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--demos", type=int, default=40)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--seed", type=int, default=1)
    a = ap.parse_args()
    demos = gm.demonstrations(n=a.demos)
    hip, knee = joined_cost(demos, a.episodes, a.seed)
    agree = halves_agreement(demos, a.episodes, a.seed, a.rounds)
    print(
        f"phase cuts on {len(demos)} demonstrations, {a.episodes} episodes: joining phases 3 and 4 "
        f"costs the hip {100 * hip:.2f} % and the knee {100 * knee:.2f} % of their squared error; "
        f"the 3 + 4 runs cut at their halves and refined {a.rounds} times label "
        f"{100 * agree:.1f} % of their steps as the phases"
    )


if __name__ == "__main__":
    main()
