"""Reads an MCAP log written by `grp simulate`, `grp train` or `grp eval` into numpy arrays.

Run: python py/examples/read_log.py swing.mcap
"""

from __future__ import annotations

import sys

import grp_model


def main(path: str) -> None:
    data = grp_model.read_mcap(path)
    state = data["/swingleg/state"]
    outcomes = data["/swingleg/swing"]["outcome"]
    print(
        f"{path}: {len(data)} topics, /swingleg/state {len(state['t_s'])} steps, "
        f"outcome {outcomes[-1]}, max |knee torque| {abs(state['knee_torque_nm']).max():.1f} N·m"
    )


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: read_log.py FILE.mcap")
    main(sys.argv[1])
