"""``python -m grp_model.gym_benchmark --out DIR``: runs the benchmark, writes its table."""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Optional, Sequence


def main(argv: Optional[Sequence[str]] = None) -> int:
    from .harness import MLP_MAX_ITER, run_benchmark
    from .tasks import TASKS

    p = argparse.ArgumentParser(
        prog="python -m grp_model.gym_benchmark",
        description="GRP vs the expert vs an MLP behaviour clone on Gymnasium tasks.",
    )
    p.add_argument("--out", required=True, help="directory for benchmark.json and benchmark.md")
    p.add_argument("--demos", type=int, default=40, help="expert demonstrations per task")
    p.add_argument("--resets", type=int, default=100, help="test resets per task")
    p.add_argument("--val-resets", type=int, default=30, help="validation resets per task")
    p.add_argument("--tasks", default=",".join(TASKS), help="comma-separated: " + ",".join(TASKS))
    p.add_argument("--seed", type=int, default=0, help="the learners' seed")
    p.add_argument(
        "--grp-episodes", type=int, default=None,
        help="training episodes of every GRP recipe (default: the fit's default)",
    )
    p.add_argument("--mlp-iter", type=int, default=None,
                   help="Adam epochs of the MLP baseline (default 300)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--grp", dest="grp", action="store_true", default=None,
                   help="run the GRP column (default: when grp_model.fit exists)")
    g.add_argument("--no-grp", dest="grp", action="store_false", help="skip the GRP column")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    a = p.parse_args(argv)
    args = list(sys.argv[1:] if argv is None else argv)
    command = shlex.join(["python", "-m", "grp_model.gym_benchmark", *args])

    def log(msg: str) -> None:
        if not a.quiet:
            print(msg, file=sys.stderr, flush=True)

    tasks = [t for t in a.tasks.split(",") if t]
    run_benchmark(
        a.out, demos=a.demos, resets=a.resets, val_resets=a.val_resets, tasks=tasks,
        grp=a.grp, grp_episodes=a.grp_episodes,
        mlp_max_iter=MLP_MAX_ITER if a.mlp_iter is None else a.mlp_iter, seed=a.seed, log=log,
        command=command,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
