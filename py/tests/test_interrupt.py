"""Ctrl-C (a real SIGINT to a Python subprocess) stops ``evaluate`` and ``sweep`` within a
second or two, as it stops ``train``; ``evaluate``'s memory does not grow with the swings."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import grp_model


def _start(script: str, *args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(script), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _interrupt_after_start(p: subprocess.Popen[str], wait_s: float) -> tuple[str, str, float]:
    """Waits for the child's `started` line, then `wait_s`, sends SIGINT and returns its output
    and how long it took to end after the signal."""
    assert p.stdout is not None
    line = p.stdout.readline()
    assert line.strip() == "started", (line, p.stderr.read() if p.stderr else "")
    time.sleep(wait_s)
    assert p.poll() is None, "the work ended before the signal: make it longer"
    sent = time.monotonic()
    os.kill(p.pid, signal.SIGINT)
    try:
        out, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        pytest.fail("still running 30 s after SIGINT")
    return line + out, err, time.monotonic() - sent


def test_ctrl_c_stops_evaluate_within_seconds(model: grp_model.Model, tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    model.save(path)
    p = _start(
        """
        import sys, grp_model
        m = grp_model.Model.load(sys.argv[1])
        print("started", flush=True)
        try:
            grp_model.evaluate(m, swings=100_000)
            print("finished")
        except KeyboardInterrupt:
            print("interrupted")
        """,
        str(path),
    )
    out, err, took = _interrupt_after_start(p, 1.0)
    assert "interrupted" in out, (out, err)
    assert "PanicException" not in err, err
    assert took < 10, f"{took:.1f} s after SIGINT"


def test_ctrl_c_stops_a_local_sweep_and_keeps_the_finished_rows() -> None:
    # c000 trains 3 episodes (well under a second), c001 100000 (minutes): the signal comes
    # while c001 runs. No merge or split search: a signal that lands in one waits for it (its
    # refits are not interruptible yet; docs/reliability.md), which would make the time depend
    # on where the signal lands.
    p = _start(
        """
        import grp_model
        base = {
            "scenario": {"train_swings": 6, "validation_swings": 4, "test_swings": 4},
            "hip": {"merge_tolerance": 0.0, "split_tolerance": 0.0},
            "knee": {"merge_tolerance": 0.0, "split_tolerance": 0.0},
        }
        print("started", flush=True)
        try:
            grp_model.sweep({"hip.episodes+knee.episodes": [3, 100000]}, base=base, threads=1)
            print("finished")
        except KeyboardInterrupt as e:
            print("interrupted", [r["cell"] for r in e.rows])
        """
    )
    out, err, took = _interrupt_after_start(p, 6.0)
    assert "interrupted ['c000']" in out, (out, err)
    assert took < 10, f"{took:.1f} s after SIGINT"


def test_evaluate_memory_does_not_grow_with_the_swings(model: grp_model.Model, tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    model.save(path)
    # Peak RSS growth of 300 swings (it was about 0.37 MB a swing: all the swings were kept).
    p = subprocess.run(
        [
            sys.executable,
            "-c",
            textwrap.dedent(
                """
                import resource, sys, grp_model
                m = grp_model.Model.load(sys.argv[1])
                grp_model.evaluate(m, swings=16)
                before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                r = grp_model.evaluate(m, swings=300)
                after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                assert len(r["swings"]) == 300
                print((after - before) / 1024)
                """
            ),
            str(path),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    grew_mb = float(p.stdout.strip())
    assert grew_mb < 40, f"peak RSS grew by {grew_mb:.0f} MB for 300 swings"


def test_an_interrupted_numpy_api_load_is_a_keyboard_interrupt_not_a_panic() -> None:
    # What a Ctrl-C does while numpy's C API is loaded: the Python code of that loading (numpy's
    # version check) raises KeyboardInterrupt. Injected there, once, so that it is
    # deterministic. It was a PanicException at the first array-returning call.
    p = subprocess.run(
        [
            sys.executable,
            "-c",
            textwrap.dedent(
                """
                import numpy.lib as nl
                real = nl.NumpyVersion
                def interrupted(v):
                    nl.NumpyVersion = real
                    raise KeyboardInterrupt
                nl.NumpyVersion = interrupted
                try:
                    import grp_model
                    grp_model.simulate(alpha_tgt_deg=70.0, hip_velocity=-2.0, knee_velocity=-4.0)
                    print("no error")
                except KeyboardInterrupt:
                    print("KeyboardInterrupt")
                except BaseException as e:
                    print(type(e).__name__)
                """
            ),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.stdout.strip() == "KeyboardInterrupt", (p.stdout, p.stderr)


def test_a_sweep_cells_memory_does_not_grow_with_its_swings() -> None:
    # Peak RSS growth of one cell scored on 300 validation + 300 test swings, after one on 16 + 16
    # (it held every swing with its record: 2.7 GB at 2000 + 2000).
    p = subprocess.run(
        [
            sys.executable,
            "-c",
            textwrap.dedent(
                """
                import json, resource
                from grp_model import _grp_model as native
                def cell(n):
                    base = {"scenario": {"train_swings": 4, "validation_swings": n, "test_swings": n}}
                    line = native.sweep_cell('{"seed": [1]}', json.dumps(base), 2, 0, None, 1)
                    row = json.loads(line)
                    assert row["error"] is None and row["test"]["touchdowns"] >= 0, row
                cell(16)
                before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                cell(300)
                after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
                print((after - before) / 1024)
                """
            ),
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    grew_mb = float(p.stdout.strip())
    assert grew_mb < 60, f"peak RSS grew by {grew_mb:.0f} MB for 300 + 300 swings"
