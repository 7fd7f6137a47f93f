"""What the torques say about the target controller's phases (docs/reproduction.md,
"Splitting segments" and "Five layers for four phases").

Uses the phases, which the learner never sees, to score four questions about the
demonstrations (``grp_model.demonstrations()``):

1. With one GRP generator refitted per part (``Grp.train``, one layer, the default learners'
   rates), what does joining two neighbouring parts cost each joint, and what NMI against the
   phases do the four parts left score? The parts are the target's phases, phase 2 cut where
   τ_hold's braking branch switches on (the first step with Φ̇_k > 0 and Φ̇_k > −α̇), as the
   learned segmentation cuts it: 1, 2a, 2b, 3, 4. In 2a, τ_hold is −k2 Φ̇_k or 0, which is k2
   times the knee's negative-velocity input, one term of the unit; in 2b, the braking
   min(0, −k2 Φ̇_k (α − α_tgt)(Φ̇_k + α̇)). Joining 2a and 2b leaves the phases (NMI 1).
2. Cut every swing's phase 3 + 4 run at its half, then re-decide the cut between two refitted
   generators (the left-to-right segmentation of both joints' squared errors, each weighted by
   its own error, as ``split_tolerance`` does): on how many of those steps do the two labels
   agree with phases 3 and 4?
3. Within the phase 3 + 4 runs, what do two refitted generators save each joint, against one,
   with the cut at the phase change and with the cut where τ_hold changes case in phase 3
   (the first step with Φ̇_k ≤ 0)? The split search judges cuts so, with refits of
   ``split_refit_episodes``: which cut a joint prefers depends on how long they are.
4. What NMI against the phases does a segmentation into the target's torque laws score? A
   learner that finds every law exactly, with a layer each, scores this, not 1: the parts above
   (phase 2 cut where braking starts), and every phase cut at its first case change of τ_flex
   (α̇ < 0, phase 1) or τ_hold (Φ̇_k ≤ 0, Φ̇_k > −α̇, phases 2–4). No training; the
   demonstrations' phases only.

Run: python py/examples/phase_cuts.py [--episodes 1000] [--demos 40] [--rounds 2] [--seed 1]
(The pytest runs a small size. Same seed, same line.)
"""

from __future__ import annotations

import argparse

import numpy as np
from numpy.typing import ArrayLike, NDArray

import grp_model as gm

#: The default learners' generator rates (hip, knee).
MU = (3e-3, 1e-2)
#: The default switch penalty (0.01 in the learner's scaled units, (N·m / 100)²), in N·m².
PENALTY = 0.01 * 100.0**2


def parts(s: gm.Swing) -> NDArray[np.int64]:
    """The part of each step: 2 (phase 1), 4 and 5 (phase 2 before and after braking starts),
    6 (phase 3) and 8 (phase 4)."""
    p = s.phase.astype(np.int64)
    lab = p * 2  # 2, 4, 6, 8
    in2 = np.flatnonzero(p == 2)
    knee_v = s.state[in2, 3]
    braking = np.flatnonzero((knee_v > 0) & (knee_v > knee_v / 2 - s.state[in2, 2]))
    if len(braking):
        lab[in2[braking[0]] : in2[-1] + 1] = 5
    return lab


#: The joins of question 1: every two neighbouring parts of ``parts``.
JOINS = {"1+2a": (2, 4), "2a+2b": (4, 5), "2b+3": (5, 6), "3+4": (6, 8)}


def run_cuts(demos: list[gm.Swing], episodes: int, seed: int) -> dict[str, list[float]]:
    """Per cut of the phase 3 + 4 runs ("3 | 4", "hold"), per joint: the share of one
    refitted generator's squared error that two, one either side of the cut, save."""
    runs = [(s.features[s.phase >= 3], s.torque[s.phase >= 3]) for s in demos]
    phase = [s.phase[s.phase >= 3] for s in demos]
    knee_v = [s.state[s.phase >= 3, 3] for s in demos]
    hold = []
    for p, v in zip(phase, knee_v):
        first = np.flatnonzero((p == 3) & (v <= 0))
        hold.append(np.arange(len(p)) >= (first[0] if len(first) else len(p)))
    cuts = {"3 | 4": [p == 4 for p in phase], "hold": hold}
    one = [np.ones(len(p), dtype=bool) for p in phase]
    out: dict[str, list[float]] = {}
    for joint in (0, 1):
        xs, ys = pieces(runs, one, joint)
        joined = sse(fit(xs, ys, joint, seed, episodes), xs, ys)
        for name, side in cuts.items():
            e = 0.0
            for mask in (side, [~m for m in side]):
                xs, ys = pieces(runs, mask, joint)
                e += sse(fit(xs, ys, joint, seed, episodes), xs, ys)
            out.setdefault(name, []).append(1.0 - e / joined)
    return out


def every_law(s: gm.Swing) -> NDArray[np.int64]:
    """The part of each step, 0..7: 2 (p − 1) for the steps of phase p before its first change
    of term case (τ_flex's α̇ < 0 in phase 1, τ_hold's Φ̇_k ≤ 0 and Φ̇_k > −α̇ after it),
    2 (p − 1) + 1 from it on."""
    p = s.phase.astype(np.int64)
    knee_v = s.state[:, 3]
    alpha_v = s.state[:, 2] - knee_v / 2
    flex = (p == 1) & (alpha_v < 0)
    hold = (p > 1) * ((knee_v <= 0) * 2 + (knee_v > -alpha_v))
    case = flex * 4 + hold
    lab = 2 * (p - 1)
    for q in range(1, 5):
        steps = np.flatnonzero(p == q)
        if len(steps):
            changed = np.flatnonzero(case[steps] != case[steps[0]])
            if len(changed):
                lab[steps[changed[0] :]] += 1
    return lab


def joined_nmi(demos: list[gm.Swing]) -> dict[str, float]:
    """Per join of ``JOINS``: the NMI against the phases of the four parts left."""
    phases: list[ArrayLike] = [s.phase for s in demos]
    labs = [parts(s) for s in demos]
    out = {}
    for name, (a, b) in JOINS.items():
        left = [k for k in (2, 4, 5, 6, 8) if k != b]
        four: list[ArrayLike] = [np.searchsorted(left, np.where(lab == b, a, lab)) for lab in labs]
        out[name] = float(gm.modularity(four, phases, layers=4)["nmi"])
    return out


def law_nmi(demos: list[gm.Swing]) -> tuple[float, float]:
    """NMI against the phases of the parts of question 1 and of ``every_law``: what a learner
    with one layer per law, switching exactly where the laws change, would score."""
    phases: list[ArrayLike] = [s.phase for s in demos]
    five: list[ArrayLike] = [np.searchsorted([2, 4, 5, 6, 8], parts(s)) for s in demos]
    every: list[ArrayLike] = [every_law(s) for s in demos]
    return (
        float(gm.modularity(five, phases, layers=5)["nmi"]),
        float(gm.modularity(every, phases, layers=8)["nmi"]),
    )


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


def joined_cost(demos: list[gm.Swing], episodes: int, seed: int) -> dict[str, list[float]]:
    """Per join of ``JOINS``, per joint: the squared error one generator refitted on both parts
    adds to the two parts' own, as a share of all parts' error (the merge's measure)."""
    swings = [(s.features, s.torque) for s in demos]
    labs = [parts(s) for s in demos]
    out: dict[str, list[float]] = {}
    for joint in (0, 1):

        def refit(keep: tuple[int, ...]) -> float:
            xs, ys = pieces(swings, [np.isin(lab, keep) for lab in labs], joint)
            return sse(fit(xs, ys, joint, seed, episodes), xs, ys)

        own = {k: refit((k,)) for k in sorted(set(np.concatenate(labs).tolist()))}
        total = sum(own.values())
        for name, (a, b) in JOINS.items():
            out.setdefault(name, []).append((refit((a, b)) - own[a] - own[b]) / total)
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
    joined = joined_cost(demos, a.episodes, a.seed)
    nmi4 = joined_nmi(demos)
    agree = halves_agreement(demos, a.episodes, a.seed, a.rounds)
    cuts = run_cuts(demos, a.episodes, a.seed)
    five, every = law_nmi(demos)
    joins = "; ".join(
        f"{name} {100 * hip:.2f} % / {100 * knee:.2f} %, NMI {nmi4[name]:.3f}"
        for name, (hip, knee) in joined.items()
    )
    print(
        f"phase cuts on {len(demos)} demonstrations, {a.episodes} episodes: joining two "
        "neighbouring parts costs the hip / the knee (% of their squared error) and leaves four "
        f"parts scoring NMI: {joins}; the 3 + 4 runs cut at their halves and refined {a.rounds} "
        f"times label {100 * agree:.1f} % of their steps as the phases; within those runs two "
        f"generators instead of one save the hip {100 * cuts['3 | 4'][0]:.1f} % and the knee "
        f"{100 * cuts['3 | 4'][1]:.1f} % cut at 3 | 4, {100 * cuts['hold'][0]:.1f} % and "
        f"{100 * cuts['hold'][1]:.1f} % cut where τ_hold changes case; the laws as layers score NMI "
        f"{five:.3f} (phase 2 cut) and {every:.3f} (every phase cut at its first case change)"
    )


if __name__ == "__main__":
    main()
