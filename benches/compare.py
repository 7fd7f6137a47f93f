"""Runs the Rust kernels (`grp bench --json`) and the numpy reference (benches/numpy_ref.py) on
the same work, checks that they agree, and prints the speed ratios.

Usage:
    python benches/compare.py [--grp PATH] [--quick] [--json OUT.json]

--grp PATH   the `grp` binary (default: build it with `cargo build --release -p grp-cli` and use
             $CARGO_TARGET_DIR/release/grp, or target/release/grp)
--quick      tiny budgets (smoke test; the ratios are meaningless)
--json OUT   also write every number to OUT
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import numpy_ref  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent

# Issue 6's targets: Rust must be at least this many times faster than numpy.
TARGETS = {"rk4_step": 300.0, "update_m7": 20.0, "train_episode": 50.0}


def find_grp(path: str | None) -> str:
    if path:
        return path
    subprocess.run(["cargo", "build", "--release", "-q", "-p", "grp-cli"], cwd=ROOT, check=True)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return str(target / "release" / "grp")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grp")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", dest="json_out")
    args = ap.parse_args()
    grp = find_grp(args.grp)

    with tempfile.TemporaryDirectory() as tmp:
        dump = pathlib.Path(tmp) / "reference.json"
        subprocess.run([grp, "bench", "--dump-reference", str(dump)], check=True)
        d = numpy_ref.load(dump)
    agreement = numpy_ref.check(d)
    print("numpy and Rust agree:", ", ".join(f"{k} {v:.2g}" for k, v in agreement.items()))

    py = numpy_ref.timings(d, quick=args.quick)
    cmd = [grp, "bench", "--json"] + (["--quick"] if args.quick else [])
    rust = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)

    ratios = {
        "rk4_step": py["rk4_step_ns"] / rust["rk4_step_ns"],
        "update_m7": py["update_ns_7"] / rust["update_ns"]["7"],
        "train_episode": rust["train_samples_per_s"] / py["train_samples_per_s"],
    }
    rows = [
        ("RK4 step + target controller", f"{py['rk4_step_ns']:.0f} ns", f"{rust['rk4_step_ns']:.1f} ns", "rk4_step"),
        ("online update, m = 7, n = 8", f"{py['update_ns_7']:.0f} ns", f"{rust['update_ns']['7']:.1f} ns", "update_m7"),
        ("training episode hip-1 + knee-3", f"{py['train_samples_per_s']:.0f} samples/s",
         f"{rust['train_samples_per_s']:.0f} samples/s", "train_episode"),
    ]
    print(f"{'':34} {'numpy':>18} {'Rust':>18} {'ratio':>8} {'target':>8}")
    for name, a, b, key in rows:
        met = "met" if ratios[key] >= TARGETS[key] else "MISSED"
        print(f"{name:34} {a:>18} {b:>18} {ratios[key]:>7.0f}x {TARGETS[key]:>6.0f}x {met}")
    if args.json_out:
        with open(args.json_out, "w") as f:
            json.dump({"agreement": agreement, "numpy": py, "rust": rust, "ratios": ratios}, f, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
