"""What the project ships besides code (issue 32): licence files for the licence it declares, a
CITATION.cff that agrees with the manifests, no made-up repository URL, one Python version."""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]


def manifests() -> list[Path]:
    return [ROOT / "Cargo.toml", ROOT / "py" / "pyproject.toml", *ROOT.glob("*/Cargo.toml"),
            *ROOT.glob("crates/*/Cargo.toml")]


def test_the_licence_files_are_those_the_manifests_declare() -> None:
    workspace = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]
    assert workspace["license"] == "MIT OR Apache-2.0"
    pyproject = tomllib.loads((ROOT / "py" / "pyproject.toml").read_text())["project"]
    assert pyproject["license"] == {"text": workspace["license"]}
    mit = (ROOT / "LICENSE-MIT").read_text()
    assert mit.startswith("MIT License\n\nCopyright (c) ") and "the grp authors" in mit
    assert "WITHOUT WARRANTY OF ANY KIND" in mit
    apache = (ROOT / "LICENSE-APACHE").read_text()
    assert "Apache License" in apache and "Version 2.0, January 2004" in apache
    assert "END OF TERMS AND CONDITIONS" in apache


def test_citation_cff_names_this_version_its_licences_and_the_paper() -> None:
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    workspace = tomllib.loads((ROOT / "Cargo.toml").read_text())["workspace"]["package"]
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert str(cff["version"]) == workspace["version"]
    assert " OR ".join(cff["license"]) == workspace["license"]
    paper = cff["preferred-citation"]
    assert paper["title"] == "GRP Model for Sensorimotor Learning"
    assert [(a["given-names"], a["family-names"]) for a in paper["authors"]] == [
        ("Tianyu", "Li"),
        ("Bolun", "Dai"),
    ]
    for entry in (cff, paper):
        assert entry["title"] and entry["authors"] and entry["type"]


def test_no_manifest_names_a_repository_that_does_not_exist() -> None:
    for path in manifests():
        text = path.read_text()
        assert not re.search(r"^\s*repository\s*=", text, re.M), path
        assert "example.invalid" not in text, path


def test_one_python_version_is_claimed_and_it_is_the_one_tested() -> None:
    pyproject = tomllib.loads((ROOT / "py" / "pyproject.toml").read_text())["project"]
    assert pyproject["requires-python"] == ">=3.11"
    assert "Python **3.11 or newer**" in (ROOT / "README.md").read_text()
    assert "Python 3.11 or newer" in (ROOT / "py" / "README.md").read_text()
    assert sys.version_info >= (3, 11)
