"""Every command example of README.md, py/README.md and the `grp … --help` texts runs.

The rule (README.md, "Examples that run", states it too):

- **What runs.** Each fenced ``sh`` block of README.md and py/README.md (one bash script per
  block, ``set -euo pipefail``), each fenced ``python`` block (the blocks of one document in one
  namespace, in order, as in one session), and every line of the ``Example(s)`` section of
  ``grp --help`` and of each subcommand's ``--help`` (one bash script per help text).
- **Where.** The two READMEs run in one fresh temporary directory holding a copy of the
  checkout's ``configs/`` (the README runs from the checkout's root), README.md first, so that an
  example may read what an earlier one wrote, as a reader following them in order would. The help
  texts run in a second fresh directory, ``grp --help`` first and then each subcommand in the
  order ``grp --help`` lists them; the one file of the user's own they name, ``demos.csv``
  (``grp fit``), is the one README.md's ``grp fit`` example wrote. ``HOME`` is a directory of the
  temporary directory (completion scripts land there); ``MANPAGER`` is ``cat``.
- **Which binary.** ``$GRP_BIN`` (else the one the conftest builds), as ``grp`` on ``PATH``;
  ``cargo run --release --bin grp --`` and ``target/release/grp`` are read as ``grp``.
- **Exempt.** What builds or installs what is under test, or is this test suite: lines that start
  with ``scripts/test``, ``cargo build``, ``cargo install``, ``pip install`` or
  ``python -m pytest`` become no-ops.
- **Small sizes.** Every ``grp train``, ``grp sweep`` and ``grp reproduce`` runs with
  ``--episodes 2`` (in place of any ``--episodes N``) and, unless it names a ``--config``, with
  ``--config small.toml`` (:data:`SMALL_CONFIG`: 6 training, 4 validation and 4 test swings, 8
  switch-choice angles); ``grp eval``'s ``--swings N`` becomes ``--swings 3``, and
  ``--suite robustness`` gets ``--swings 2``. In Python, ``grp_model.train(...)`` /
  ``gm.train(...)`` gets ``"small.toml"`` as its config and ``episodes=2``. Nothing else is
  changed.

The test fails when a command exits non-zero or a Python block raises (warnings are errors, as
in the whole suite); it names the document and the block, and shows the script as run.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", ROOT / "py" / "README.md"]

#: The run configuration of the small sizes: the defaults but for fewer swings and angles.
SMALL_CONFIG = """\
[scenario]
train_swings = 6
validation_swings = 4
test_swings = 4

[switch_choice]
angles = 8
"""

EXEMPT = ("scripts/test", "cargo build", "cargo install", "pip install", "python -m pytest")
TRAINING = re.compile(r"\bgrp (train|sweep|reproduce)\b([^|;&#>]*)")
EVAL = re.compile(r"\bgrp eval\b([^|;&#>]*)")
PY_TRAIN = re.compile(r"\b((?:grp_model|gm)\.train\()([^()]*)\)")


def fenced(path: Path, lang: str) -> list[str]:
    """The fenced blocks of `lang` in `path`, in order."""
    return re.findall(rf"^```{lang}\n(.*?)^```", path.read_text(encoding="utf-8"), re.S | re.M)


def _small_flags(args: str) -> str:
    tail = args[len(args.rstrip()):]
    args = args.rstrip()
    if re.search(r"--episodes \d+", args):
        args = re.sub(r"--episodes \d+", "--episodes 2", args)
    else:
        args += " --episodes 2"
    if "--config" not in args:
        args += " --config small.toml"
    return args + (tail or " ")


def _small_eval(args: str) -> str:
    tail = args[len(args.rstrip()):]
    args = re.sub(r"--swings \d+", "--swings 3", args.rstrip())
    if "--suite robustness" in args and "--swings" not in args:
        args += " --swings 2"
    return args + (tail or " ")


def shell_script(block: str) -> str:
    """A block as the bash script the rule runs."""
    block = re.sub(r"\\\n\s*", " ", block)  # continuation lines, joined
    block = block.replace("cargo run --release --bin grp --", "grp")
    block = re.sub(r"(?<![\w/])target/release/grp\b", "grp", block)
    lines = []
    for line in block.splitlines():
        if line.strip().startswith(EXEMPT):
            lines.append(f": exempt: {line.strip()!r}")
            continue
        line = TRAINING.sub(lambda m: f"grp {m[1]}{_small_flags(m[2])}", line)
        line = EVAL.sub(lambda m: f"grp eval{_small_eval(m[1])}", line)
        lines.append(line)
    return "set -euo pipefail\n" + "\n".join(lines) + "\n"


def python_source(block: str) -> str:
    """A Python block at the small sizes of the rule."""

    def small(m: re.Match[str]) -> str:
        args = re.sub(r"\bepisodes=\d+", "episodes=2", m[2])
        if "episodes=" not in args:
            args = ", ".join(a for a in (args, "episodes=2") if a.strip())
        return f'{m[1]}"small.toml", {args})'

    return PY_TRAIN.sub(small, block)


def help_examples(grp: Path, *sub: str) -> list[str]:
    """The lines of the `Example(s)` section of `grp [sub] --help`."""
    text = subprocess.run(
        [str(grp), *sub, "--help"], capture_output=True, text=True, check=True
    ).stdout
    out: list[str] = []
    inside = False
    for line in text.splitlines():
        if re.match(r"^Examples?\b.*:$", line):
            inside = True
        elif inside and not line.strip():
            inside = False
        elif inside:
            out.append(line.strip())
    return out


def subcommands(grp: Path) -> list[str]:
    text = subprocess.run([str(grp), "--help"], capture_output=True, text=True, check=True).stdout
    section = text.split("Commands:\n", 1)[1].split("\n\n", 1)[0]
    names = [line.split()[0] for line in section.splitlines() if line.strip()]
    return [n for n in names if n != "help"]


def workdir(base: Path, grp: Path, name: str) -> tuple[Path, dict[str, str]]:
    """A fresh directory with `grp` on PATH, the small config, configs/ and a HOME of its own."""
    d = base / name
    (d / "home").mkdir(parents=True)
    bin_dir = base / f"{name}-bin"
    bin_dir.mkdir()
    (bin_dir / "grp").symlink_to(grp)
    (d / "small.toml").write_text(SMALL_CONFIG)
    shutil.copytree(ROOT / "configs", d / "configs")
    env = dict(
        os.environ,
        PATH=f"{bin_dir}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
        HOME=str(d / "home"),
        MANPAGER="cat",
        PAGER="cat",
        GRP_BIN=str(grp),
    )
    return d, env


def run_shell(where: str, script: str, cwd: Path, env: dict[str, str]) -> None:
    p = subprocess.run(
        ["bash", "-c", script], cwd=cwd, env=env, capture_output=True, text=True, timeout=600
    )
    if p.returncode != 0:
        pytest.fail(
            f"{where} failed (exit {p.returncode}); the script as run:\n{script}\n"
            f"--- stdout (end) ---\n{p.stdout[-3000:]}\n--- stderr (end) ---\n{p.stderr[-3000:]}"
        )


def run_python(where: str, source: str, ns: dict[str, Any]) -> None:
    try:
        exec(compile(source, where, "exec"), ns)
    except Exception as e:  # the block and its error, not this frame
        pytest.fail(f"{where} raised {type(e).__name__}: {e}\nthe block as run:\n{source}")


def test_every_readme_and_help_example_runs(
    grp_bin: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    grp = grp_bin.resolve()
    docs_dir, env = workdir(tmp_path, grp, "docs")
    monkeypatch.chdir(docs_dir)
    for key in ("PATH", "HOME", "MANPAGER", "PAGER", "GRP_BIN"):
        monkeypatch.setenv(key, env[key])
    ran = 0
    namespaces: dict[str, dict[str, Any]] = {}
    for doc in DOCS:
        name = doc.relative_to(ROOT).as_posix()
        for i, block in enumerate(fenced(doc, "sh"), 1):
            run_shell(f"{name}, sh block {i}", shell_script(block), docs_dir, env)
            ran += 1
        ns: dict[str, Any] = {"__name__": "__doc_example__"}
        for i, block in enumerate(fenced(doc, "python"), 1):
            run_python(f"{name}, python block {i}", python_source(block), ns)
            ran += 1
        namespaces[name] = ns
    assert ran >= 12, f"only {ran} blocks found: is the fence syntax still ```sh / ```python?"

    # What the fit and Policy examples promise in their comments (test_readme_fit.py before).
    readme = namespaces["README.md"]
    assert readme["res"].report["live_layers"] >= 1
    assert readme["policy"](readme["demos"][0][0][0]).shape == (1,)
    assert (docs_dir / "swing.mcap").is_file() and readme["logs"]["/swingleg/state"]
    py_readme = namespaces["py/README.md"]
    assert py_readme["done"] and (py_readme["terminated"] or py_readme["truncated"])
    assert py_readme["res"].report["live_layers"] >= 1

    help_dir, env = workdir(tmp_path, grp, "help")
    shutil.copy(docs_dir / "demos.csv", help_dir / "demos.csv")
    monkeypatch.chdir(help_dir)
    examples = 0
    for sub in [[], *([s] for s in subcommands(grp))]:
        lines = help_examples(grp, *sub)
        if not lines:
            continue
        examples += len(lines)
        where = f"`grp {' '.join(sub + ['--help'])}`'s examples"
        run_shell(where, shell_script("\n".join(lines)), help_dir, env)
    assert examples >= 20, f"only {examples} help examples found"


def test_the_rule_shrinks_what_trains_and_leaves_the_rest() -> None:
    s = shell_script(
        "cargo run --release --bin grp -- train --out grp-out --force\n"
        "target/release/grp sweep --set seed=1,2 --episodes 200 --out runs/s   # a grid\n"
        "target/release/grp eval --model m.json --swings 10000 --log summary --out e\n"
        "grp eval --model m.json --suite robustness --out r\n"
        "grp reproduce --config c.toml --out r | tail -1\n"
        "scripts/test\n"
        "grp inspect x.mcap\n"
    )
    assert s.splitlines()[1:] == [
        "grp train --out grp-out --force --episodes 2 --config small.toml ",
        "grp sweep --set seed=1,2 --episodes 2 --out runs/s --config small.toml   # a grid",
        "grp eval --model m.json --swings 3 --log summary --out e ",
        "grp eval --model m.json --suite robustness --out r --swings 2 ",
        "grp reproduce --config c.toml --out r --episodes 2 | tail -1",
        ": exempt: 'scripts/test'",
        "grp inspect x.mcap",
    ]
    assert python_source("r = gm.train(episodes=200, seed=1)\nf = gm.FitConfig(episodes=100)") == (
        'r = gm.train("small.toml", episodes=2, seed=1)\nf = gm.FitConfig(episodes=100)'
    )
    assert python_source("grp_model.train()") == 'grp_model.train("small.toml", episodes=2)'


def test_a_failing_example_fails_the_test(tmp_path: Path) -> None:
    env = dict(os.environ)
    with pytest.raises(pytest.fail.Exception, match=r"README.md, sh block 9 failed \(exit 3\)"):
        run_shell("README.md, sh block 9", shell_script("true\nexit 3\necho never"), tmp_path, env)
    # A pipeline fails with its first command, as the README's `grp eval --json | python3` would.
    with pytest.raises(pytest.fail.Exception, match=r"exit 4"):
        run_shell("x", shell_script("(exit 4) | cat"), tmp_path, env)
    with pytest.raises(pytest.fail.Exception, match="ZeroDivisionError"):
        run_python("py/README.md, python block 1", "1 / 0", {})
