"""What a switch at the target's own phase change would give (docs/reproduction.md, "The switch
between phases 3 and 4").

Trains the pair as ``grp train`` does with its switches as calibrated (``[switch_choice]
enabled = false``; ``split_tolerance`` on both joints),
takes the layer in charge of phase 4 (of the layers after the first, the one in charge of the
most phase-4 steps along the demonstrations: the phases only score, the learner never sees
them) and replaces its switch detector, in both joints, with the target controller's own rule
α̇ ≥ 0 (``Grp.with_detector``: diagonal weights on the four velocity inputs, since
α̇ = Φ̇_h⁺ − Φ̇_h⁻ − (Φ̇_k⁺ − Φ̇_k⁻)/2). Then it compares the two pairs on validation swings
(``--swings 20 --swings-seed 20240002`` for the test swings): the knee's NMI against the
phases and the closed-loop imitation gap.

Run: python py/examples/phase_switch.py [--episodes 1000] [--seed 1] [--swings 60]
[--swings-seed 31337] [--split 0.03] [--refit 200], or ``--model model.json`` to take a trained
pair instead (e.g. ``grp train --config split.toml``, the toml setting ``split_tolerance = 0.03``
and ``split_refit_episodes`` under ``[hip]`` and ``[knee]``).
(The pytest runs a small size. Same seed, same line.)
"""

from __future__ import annotations

import argparse

import numpy as np

import grp_model as gm

#: The velocity inputs of α̇ and their coefficients.
ALPHA_DOT = ((3, 1.0), (4, -1.0), (6, -0.5), (7, 0.5))


def phase4_layer(g: gm.Grp, swings: list[gm.Swing]) -> int:
    """The layer after the first that is in charge of the most phase-4 steps."""
    counts = np.zeros(g.layers)
    for s in swings:
        layer = np.argmax(g.predict_layers(s.features)["responsibility"], axis=1)
        counts += np.bincount(layer[s.phase == 4], minlength=g.layers)
    return 1 + int(np.argmax(counts[1:]))


def alpha_dot_rule(g: gm.Grp, k: int) -> gm.Grp:
    """``g`` with layer k taking over at the first step with α̇ > 0 (the target's α̇ ≥ 0; α̇ = 0
    exactly has measure zero): diagonal detector weights ``c_i s_i / w`` on the velocity inputs,
    so that ``w b^k`` is α̇ on the raw inputs, intercept 0."""
    r = np.zeros((g.inputs, g.inputs))
    for i, c in ALPHA_DOT:
        r[i, i] = c * g.input_scale[i] / g.config.rp_slope
    return g.with_detector(k, r, 0.0)


def scores(model: gm.Model, swings: list[gm.Swing], seed: int) -> tuple[float, float, int, float]:
    """The knee's NMI along the swings, the mean closed-loop gap (°), the touchdowns and the
    knee's torque RMSE along the swings (N·m, open loop)."""
    g = model.knee
    labels = [np.argmax(g.predict_layers(s.features)["responsibility"], axis=1) for s in swings]
    nmi = gm.modularity(labels, [s.phase for s in swings], layers=g.layers)["nmi"]
    e = gm.evaluate(model, swings=len(swings), seed=seed)
    return (
        float(nmi),
        float(e["imitation"]["mean_gap_deg"]),
        int(e["learned"]["touchdowns"]),
        float(e["fit"]["knee_rmse_nm"]),
    )


def split_pair(episodes: int, seed: int, split: float, refit: int) -> gm.Model:
    """The pair ``grp train`` trains with its switch detectors as calibrated (``[switch_choice]
    enabled = false``), with ``split_tolerance`` and ``split_refit_episodes`` set in both
    joints."""
    cfg = gm.RunConfig(switch_choice=gm.SwitchChoice(enabled=False))
    both = dict(split_tolerance=split, split_refit_episodes=refit)
    cfg = cfg.replace(hip=cfg.hip.replace(**both), knee=cfg.knee.replace(**both))
    return gm.train(cfg, seed=seed, episodes=episodes).model


def add_pair_arguments(ap: argparse.ArgumentParser, refit: int) -> None:
    """The arguments of a pair to take (``--model``) or train (``--episodes``, ``--seed``,
    ``--split``, ``--refit`` with default ``refit``) and of the swings that score it."""
    ap.add_argument("--model", help="a trained model.json instead of training one")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--split", type=float, default=0.03)
    ap.add_argument("--refit", type=int, default=refit, help="split_refit_episodes")
    ap.add_argument("--swings", type=int, default=60)
    ap.add_argument("--swings-seed", type=int, default=31337)


def pair_from(a: argparse.Namespace) -> tuple[gm.Model, str]:
    """The pair ``add_pair_arguments`` describes, and how it was had (for the summary line)."""
    if a.model:
        return gm.Model.load(a.model), f"model {a.model}"
    return split_pair(a.episodes, a.seed, a.split, a.refit), f"{a.episodes} episodes"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_pair_arguments(ap, refit=200)
    a = ap.parse_args()
    model, trained = pair_from(a)
    k = phase4_layer(model.knee, gm.demonstrations())
    by_hand = gm.Model(
        alpha_dot_rule(model.hip, k), alpha_dot_rule(model.knee, k), scenario=model.scenario
    )
    swings = [gm.simulate(**ic) for ic in gm.sample_initial_conditions(a.swings, seed=a.swings_seed)]
    (n0, g0, t0, _), (n1, g1, t1, _) = (scores(m, swings, a.swings_seed) for m in (model, by_hand))
    print(
        f"phase 4's switch on {len(swings)} swings (seed {a.swings_seed}), "
        f"{trained}, layer {k} of {model.knee.live_layers} live: "
        f"calibrated NMI {n0:.3f}, gap {g0:.3f}° ({t0} touchdowns); "
        f"α̇ ≥ 0 by hand NMI {n1:.3f}, gap {g1:.3f}° ({t1} touchdowns)"
    )


if __name__ == "__main__":
    main()
