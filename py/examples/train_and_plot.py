"""Trains the default hip (1 layer) + knee (3 layers) pair as `grp train` does, evaluates it on
the test swings, and plots each knee layer's responsibility π^k along one test swing (when
matplotlib is installed).

Run: python py/examples/train_and_plot.py
Environment: GRP_EXAMPLE_EPISODES (default 1000, the default run), GRP_EXAMPLE_PLOT (the PNG
to write, default knee_responsibility.png).
"""

from __future__ import annotations

import os

import grp_model


def main() -> None:
    episodes = int(os.environ.get("GRP_EXAMPLE_EPISODES", "1000"))
    png = os.environ.get("GRP_EXAMPLE_PLOT", "knee_responsibility.png")
    result = grp_model.train(episodes=episodes)
    model = result.model
    report = grp_model.evaluate(model)
    learned = report["learned"]

    ic = grp_model.sample_initial_conditions(1, seed=model.scenario.test_seed)[0]
    swing = grp_model.simulate(**ic, controller=model)
    target = grp_model.simulate(**ic)
    assert swing.policy is not None
    pi = swing.policy["knee"]["responsibility"]  # (N, m)

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        plotted = "no plot (matplotlib not installed)"
    else:
        fig, (ax_t, ax_pi) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
        ax_t.plot(target.t, target.torque[:, 1], "k--", label="target controller")
        ax_t.plot(swing.t, swing.torque[:, 1], label="learned (closed loop)")
        ax_t.set_ylabel("knee torque (N·m)")
        ax_t.legend()
        for k in range(pi.shape[1]):
            ax_pi.plot(swing.t, pi[:, k], label=f"$\\pi^{k + 1}$")
        ax_pi.set_xlabel("t (s)")
        ax_pi.set_ylabel("knee responsibility")
        ax_pi.legend()
        fig.tight_layout()
        fig.savefig(png, dpi=100)
        plt.close(fig)
        plotted = f"plot {png}"

    mean = learned["mean_deg"]
    mean_s = "-" if mean is None else f"{mean:.2f}°"
    print(
        f"trained hip {model.hip.layers} / knee {model.knee.layers} layers for {episodes} "
        f"episodes: learned mean error {mean_s}, touchdowns {learned['touchdowns']}/"
        f"{len(report['swings'])} (target {report['target']['mean_deg']:.2f}°); {plotted}"
    )


if __name__ == "__main__":
    main()
