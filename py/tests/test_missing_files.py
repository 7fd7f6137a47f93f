"""Every loader raises ``FileNotFoundError`` for a missing file as ``open`` does: with
``errno``, ``strerror`` and ``filename`` set (issue 32, item 16)."""

from __future__ import annotations

import errno
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

import grp_model

IC = dict(alpha_tgt_deg=70.0, hip_velocity=-2.0, knee_velocity=-4.0)

LOADERS: dict[str, Callable[[str], Any]] = {
    "read_mcap": grp_model.read_mcap,
    "Model.load": grp_model.Model.load,
    "Grp.load": grp_model.Grp.load,
    "FitModel.load": grp_model.FitModel.load,
    "simulate(controller=...)": lambda p: grp_model.simulate(**IC, controller=p),
    "evaluate": lambda p: grp_model.evaluate(p, swings=1),
    "train(config=...)": grp_model.train,
    "RunConfig.load": grp_model.RunConfig.load,
}


@pytest.mark.parametrize("name", sorted(LOADERS))
def test_a_missing_file_is_named(tmp_path: Path, name: str) -> None:
    missing = tmp_path / "missing.file"
    with pytest.raises(FileNotFoundError) as caught:
        LOADERS[name](str(missing))
    e = caught.value
    assert e.filename is not None and os.fspath(e.filename) == str(missing), (name, e)
    assert e.errno == errno.ENOENT, (name, e)
    assert e.strerror, (name, e)
    assert str(missing) in str(e), (name, e)


def test_a_directory_is_not_a_file(tmp_path: Path) -> None:
    # No errno: an OSError that says what is wrong, with the file name.
    with pytest.raises(OSError, match="directory") as caught:
        grp_model.Model.load(str(tmp_path))
    assert os.fspath(caught.value.filename) == str(tmp_path)
