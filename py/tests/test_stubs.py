"""The shipped type stubs match the runtime (mypy.stubtest), and the package is typed."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import grp_model

PY_DIR = Path(__file__).resolve().parent.parent


def test_py_typed_and_stubs_are_installed() -> None:
    pkg = Path(grp_model.__file__).parent
    assert (pkg / "py.typed").is_file()
    assert (pkg / "_grp_model.pyi").is_file()


def test_stubtest() -> None:
    pytest.importorskip("mypy")
    p = subprocess.run(
        [
            sys.executable, "-m", "mypy.stubtest", "grp_model",
            "--allowlist", str(PY_DIR / "tests" / "stubtest-allowlist.txt"),
        ],
        capture_output=True,
        text=True,
        cwd=PY_DIR / "tests",
    )
    assert p.returncode == 0, p.stdout + p.stderr


def test_examples_type_check() -> None:
    pytest.importorskip("mypy")
    p = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "--ignore-missing-imports", str(PY_DIR / "examples")],
        capture_output=True,
        text=True,
        cwd=PY_DIR / "tests",
    )
    assert p.returncode == 0, p.stdout + p.stderr
