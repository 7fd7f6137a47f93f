"""`py/examples/*.py` run as smoke tests; each prints one summary line checked here."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import grp_model

from conftest import EXAMPLES, run_grp

EXPECTED = {
    "simulate_swing.py": r"^target: touchdown, error \d+\.\d+°; python PD: \w+",
    "custom_controller.py": r"^passive swing: energy drift \S+ J over \d+ steps; replayed target: identical$",
    "train_and_plot.py": r"^trained hip \d+ / knee \d+ layers for \d+ episodes: learned mean error (\d+\.\d+°|-), touchdowns \d+/\d+",
    "read_log.py": r"^\S+\.mcap: \d+ topics, /swingleg/state \d+ steps, outcome \w+",
    # A caption line, then a markdown table (checked row by row in test_behaviour_cloning).
    "phase_cuts.py": r"^phase cuts on \d+ demonstrations, \d+ episodes: joining two neighbouring parts costs the hip / the knee \(% of their squared error\) and leaves four parts scoring NMI: 1\+2a -?\d+\.\d+ % / -?\d+\.\d+ %, NMI (\d\.\d+); 2a\+2b -?\d+\.\d+ % / (-?\d+\.\d+) %, NMI (\d\.\d+); 2b\+3 -?\d+\.\d+ % / -?\d+\.\d+ %, NMI (\d\.\d+); 3\+4 -?\d+\.\d+ % / -?\d+\.\d+ %, NMI (\d\.\d+); the 3 \+ 4 runs cut at their halves and refined \d+ times label \d+\.\d+ % of their steps as the phases; within those runs two generators instead of one save the hip -?\d+\.\d+ % and the knee -?\d+\.\d+ % cut at 3 \| 4, -?\d+\.\d+ % and -?\d+\.\d+ % cut where τ_hold changes case; the laws as layers score NMI (\d\.\d+) \(phase 2 cut\) and (\d\.\d+) \(every phase cut at its first case change\)$",
    "phase_switch.py": r"^phase 4's switch on \d+ swings \(seed \d+\), .*: calibrated NMI (\d\.\d+), gap \d+\.\d+° \(\d+ touchdowns\); α̇ ≥ 0 by hand NMI (\d\.\d+), gap \d+\.\d+° \(\d+ touchdowns\)$",
    "closed_loop_switch.py": r"^switches chosen by closed loop on \d+ training swings, .*, \d+ angles, torque fit within \+(\d+|inf) % \(.*\): training gap (\d+\.\d+°|none) -> (\d+\.\d+)°; on \d+ swings \(seed \d+\): calibrated NMI (\d\.\d+), gap \d+\.\d+° \(\d+ touchdowns\), knee RMSE \d+\.\d+ N·m; chosen NMI (\d\.\d+), gap (\d+\.\d+)° \(\d+ touchdowns\), knee RMSE \d+\.\d+ N·m$",
    "behaviour_cloning.py": r"^behaviour cloning on \d+ demonstrations \(\d+ samples\); GRP \d+ episodes",
}


def test_every_example_is_checked() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(EXPECTED)


def run_example(
    name: str, *args: str, env: dict[str, str] | None = None, lines: int | None = 1
) -> str:
    """Runs an example; checks its exit code, its number of stdout lines (None: any) and that
    the first matches EXPECTED. Returns stdout (stripped)."""
    p = subprocess.run(
        [sys.executable, str(EXAMPLES / name), *args],
        capture_output=True,
        text=True,
        env={**os.environ, **(env or {})},
        timeout=600,
    )
    assert p.returncode == 0, p.stderr
    out = p.stdout.strip()
    if lines is not None:
        assert len(out.splitlines()) == lines, p.stdout
    assert re.search(EXPECTED[name], out.splitlines()[0]), out
    return out


@pytest.mark.parametrize("name", ["simulate_swing.py", "custom_controller.py"])
def test_example(name: str) -> None:
    run_example(name)


def test_phase_switch() -> None:
    line = run_example("phase_switch.py", "--episodes", "60", "--swings", "4")
    nmi = re.search(EXPECTED["phase_switch.py"], line)
    assert nmi is not None and all(0.0 <= float(v) <= 1.0 for v in nmi.groups()), line


def test_closed_loop_switch(tmp_path: Path) -> None:
    sys.path.insert(0, str(EXAMPLES))
    from phase_switch import split_pair

    trained, out = tmp_path / "trained.json", tmp_path / "chosen.json"
    split_pair(60, 1, 0.03, 60).save(trained)
    line = run_example(
        "closed_loop_switch.py", "--model", str(trained), "--angles", "8", "--swings", "4",
        "--fit-tolerance", "0.5", "--out", str(out),
    )
    found = re.search(EXPECTED["closed_loop_switch.py"], line)
    assert found is not None, line
    before = float(found.group(2).rstrip("°")) if found.group(2) != "none" else float("inf")
    after, nmi0, nmi1 = (float(v) for v in found.group(3, 4, 5))
    assert 0.0 <= nmi0 <= 1.0 and 0.0 <= nmi1 <= 1.0, line
    # --out wrote the chosen pair: it lands the training swings as the line says, at least as
    # close as the calibrated pair, and neither joint's torque fit is more than 50 % worse.
    e0, e1 = (
        grp_model.evaluate(m, swings=m.scenario.train_swings, seed=m.scenario.train_seed)
        for m in map(grp_model.Model.load, (trained, out))
    )
    assert f"{e1['imitation']['mean_gap_deg']:.3f}" == f"{after:.3f}" and after <= before, line
    for joint in ("hip_rmse_nm", "knee_rmse_nm"):
        assert e1["fit"][joint] <= 1.5 * e0["fit"][joint], (joint, line)


def test_phase_cuts() -> None:
    line = run_example("phase_cuts.py", "--episodes", "20", "--demos", "6", "--rounds", "1")
    agree = float(re.search(r"label (\d+\.\d+) %", line).group(1))  # type: ignore[union-attr]
    assert 50.0 <= agree <= 100.0, line
    m = re.search(EXPECTED["phase_cuts.py"], line)
    assert m, line
    nmi_1_2a, knee_2, nmi_2, nmi_2b_3, nmi_3_4, five, every = (float(v) for v in m.groups())
    # The laws split phases 2 and 3 (and phase 1 in some swings), so neither segmentation is
    # the phases (NMI 1) and both stay close to them.
    assert 0.8 < five < 1.0 and 0.8 < every < 1.0 and five != every, line
    # Phase 2's damping and braking laws are two for the knee: one generator cannot fit both
    # (it adds about as much as all the parts' error at this size, several times it at full
    # size). Joined, the parts are the phases; any other join leaves parts further from them.
    assert knee_2 > 50.0 and nmi_2 == 1.0, line
    assert max(nmi_1_2a, nmi_2b_3, nmi_3_4) < five, line


def test_train_and_plot(tmp_path: Path) -> None:
    png = tmp_path / "responsibility.png"
    line = run_example(
        "train_and_plot.py", env={"GRP_EXAMPLE_EPISODES": "3", "GRP_EXAMPLE_PLOT": str(png)}
    )
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert "no plot" in line
    else:
        assert png.is_file() and png.stat().st_size > 1000


@pytest.mark.cli
def test_read_log(grp_bin: Path, tmp_path: Path) -> None:
    log = tmp_path / "swing.mcap"
    run_grp(grp_bin, "simulate", "--alpha-tgt-deg", 70, "--hip-velocity", -2, "--knee-velocity", -4, "--out", log)
    run_example("read_log.py", str(log))


BC_CONTROLLERS = ["target", "GRP hip-6 + knee-6", "linear LSQ", "MLP (128, 128)", "HistGB per joint"]


def test_behaviour_cloning() -> None:
    """The baselines' table at a small size: every controller on both sets of swings, every
    number finite, the learned controllers' fit always given, max ≥ mean."""
    swings, extra = 4, 3
    out = run_example(
        "behaviour_cloning.py",
        *("--episodes", "3", "--max-iter", "5", "--demos", "6"),
        *("--swings", str(swings), "--extra-swings", str(extra)),
        lines=None,
    )
    header, *rows = [line for line in out.splitlines()[1:] if line.startswith("|")]
    assert header.split("|")[1:-1] == [
        " swings ", " controller ", " touchdowns ", " mean err° ", " max err° ",
        " mean gap° ", " max gap° ", " hip RMSE N·m ", " knee RMSE N·m ",
    ]
    table = [[c.strip() for c in r.split("|")[1:-1]] for r in rows[1:]]  # rows[0]: | --- |
    assert [(r[0], r[1]) for r in table] == [
        (s, c) for s in ("test", "extra (20240003)") for c in BC_CONTROLLERS
    ]
    for set_name, controller, touchdowns, *numbers in table:
        k, n = map(int, touchdowns.split("/"))
        assert n == (swings if set_name == "test" else extra) and 0 <= k <= n
        values = [None if v == "-" else float(v) for v in numbers]
        assert all(v is None or (math.isfinite(v) and v >= 0) for v in values), numbers
        mean_err, max_err, mean_gap, max_gap, hip, knee = values
        assert (mean_err is None) == (k == 0) and (mean_err is None or max_err >= mean_err)
        if controller == "target":
            assert values[2:] == [None] * 4, "the target's gap and fit are not reported"
        else:
            assert hip is not None and knee is not None and hip > 0 and knee > 0
            assert mean_gap is None or max_gap >= mean_gap
    # A fixed seed gives the same table (the regressors are seeded; one thread each).
    assert run_example(
        "behaviour_cloning.py",
        *("--episodes", "3", "--max-iter", "5", "--demos", "6"),
        *("--swings", str(swings), "--extra-swings", str(extra)),
        lines=None,
    ) == out
