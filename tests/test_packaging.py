"""Packaging facts that CI must notice if they break: one version, declared dependencies
equal to the imported ones, the licence and the typing marker shipped."""

from __future__ import annotations

import ast
import importlib.metadata
import re
import sys
from pathlib import Path

import pytest

import cclearn

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = ROOT / "pyproject.toml"
SOURCE = ROOT / "src" / "cclearn"
# import name → distribution name, where they differ
DISTRIBUTIONS = {"sklearn": "scikit-learn"}

pytestmark = pytest.mark.skipif(
    not PYPROJECT.exists(), reason="needs the source tree (pyproject.toml), not an installed wheel"
)


def _pyproject() -> dict:
    if sys.version_info >= (3, 11):
        import tomllib

        return tomllib.loads(PYPROJECT.read_text())
    pytest.skip("tomllib needs Python 3.11")


def _third_party_imports() -> set[str]:
    stdlib = set(sys.stdlib_module_names)
    found = set()
    for path in SOURCE.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top not in stdlib and top != "cclearn":
                    found.add(DISTRIBUTIONS.get(top, top))
    return found


def test_version_has_one_source():
    project = _pyproject()["project"]
    assert "version" not in project and "version" in project["dynamic"]
    assert importlib.metadata.version("cclearn") == cclearn.__version__


def _names(requirements) -> set[str]:
    return {re.split(r"[<>=!~ \[]", requirement)[0].lower() for requirement in requirements}


def test_declared_dependencies_are_the_imported_ones():
    project = _pyproject()["project"]
    declared = _names(project["dependencies"])
    # imported on demand
    optional = _names(
        project["optional-dependencies"]["cluster"] + project["optional-dependencies"]["urdf"]
    )
    assert _third_party_imports() - optional == declared
    assert optional <= _third_party_imports()


def test_minimum_versions_pin_every_declared_floor():
    pins = {}
    for line in (ROOT / ".ci" / "min-versions.txt").read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, version = line.split("==")
            pins[name.lower()] = version
    for requirement in _pyproject()["project"]["dependencies"]:
        name, floor = re.match(r"([A-Za-z0-9_.-]+)>=([0-9.]+)", requirement).groups()
        assert pins[name.lower()].startswith(floor), (name, floor, pins[name.lower()])


def test_licence_and_typing_marker_are_shipped():
    project = _pyproject()
    assert project["project"]["license"] == "BSD-3-Clause"
    assert "BSD 3-Clause License" in (ROOT / "LICENSE").read_text()
    assert (SOURCE / "py.typed").exists()
    assert "py.typed" in project["tool"]["setuptools"]["package-data"]["cclearn"]
