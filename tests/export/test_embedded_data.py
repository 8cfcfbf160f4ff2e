"""The embedded library's run-time files are package data: found with importlib.resources, never in the repository.

The templates (``templates/*.in``) and the replay harness (``harness/``) are read through
:mod:`importlib.resources`; ``pyproject.toml``'s package-data globs ship every one of them in the wheel; a copy
of the package alone (no repository beside it) writes the same library and harness as the repository's; and
nothing in the package names the repository's ``codegen/`` folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from importlib import resources
from pathlib import Path

import pytest

import uar_pin.export.embedded as embedded
from uar_pin.export.embedded import HARNESS_DIR, HARNESS_FILES, copy_harness, write_embedded
from uar_pin.export.embedded.render import TEMPLATES, render, template_text

from conftest import REPO

PACKAGE = "uar_pin.export.embedded"


def test_templates_and_harness_are_found_through_importlib_resources():
    root = resources.files(PACKAGE)
    for name in TEMPLATES:
        ref = root.joinpath("templates", name)
        assert ref.is_file(), f"template {name} is not package data of {PACKAGE}"
        assert template_text(name) == ref.read_text(encoding="utf-8")
    for name in HARNESS_FILES:
        assert HARNESS_DIR.joinpath(name).is_file(), f"harness file {name} is not package data of {PACKAGE}"
    assert Path(str(HARNESS_DIR)).parent == Path(embedded.__file__).parent   # inside the package, not codegen/
    with pytest.raises(ValueError, match="template = 'uar_ctrl.cpp.in': expected one of"):
        template_text("uar_ctrl.cpp.in")


def test_render_reports_a_placeholder_without_a_value():
    with pytest.raises(ValueError, match=r"uar_ctrl.c.in: placeholders without a value: \['CASE_RULE', 'KIND', "
                                         r"'PRECISION'\]"):
        render("uar_ctrl.c.in", {})


def test_package_data_globs_ship_every_data_file():
    """Every non-Python file of the embedded package matches a glob of [tool.setuptools.package-data]."""
    config = tomllib.loads((REPO / "pyproject.toml").read_text())
    globs = config["tool"]["setuptools"]["package-data"][PACKAGE]
    base = REPO / Path(*PACKAGE.split("."))
    shipped = {p for g in globs for p in base.glob(g) if p.is_file()}
    data = {p for p in base.rglob("*") if p.is_file() and p.suffix not in (".py", ".pyc")
            and "__pycache__" not in p.parts}
    assert data, "no data files found"
    assert data <= shipped, f"not in the wheel: {sorted(str(p.relative_to(base)) for p in data - shipped)}"


def test_a_copy_of_the_package_alone_writes_the_same_library_and_harness(tmp_path):
    """The package copied where no repository is (only ``uar_pin/``): it writes the library and the harness
    byte for byte as the repository's package does -- so it reads no file outside itself."""
    site = tmp_path / "site"
    shutil.copytree(REPO / "uar_pin", site / "uar_pin", ignore=shutil.ignore_patterns("__pycache__"))
    script = ("import sys\n"
              "import uar_pin.export.embedded as e\n"
              f"assert e.__file__.startswith({str(site)!r}), e.__file__\n"
              "e.write_embedded(sys.argv[1], precision='float')\n"
              "e.copy_harness(sys.argv[2])\n")
    env = {**os.environ, "PYTHONPATH": str(site)}
    run = subprocess.run([sys.executable, "-c", script, str(tmp_path / "lib"), str(tmp_path / "harness")],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    write_embedded(tmp_path / "lib-repo", precision="float")
    copy_harness(tmp_path / "harness-repo")
    for got, ref in ((tmp_path / "lib", tmp_path / "lib-repo"), (tmp_path / "harness", tmp_path / "harness-repo")):
        names = sorted(p.name for p in ref.iterdir())
        assert sorted(p.name for p in got.iterdir()) == names
        for name in names:
            assert (got / name).read_bytes() == (ref / name).read_bytes(), f"{got.name}/{name} differs"
    assert sorted(p.name for p in (tmp_path / "harness").iterdir()) == sorted(HARNESS_FILES)


def test_nothing_in_the_package_refers_to_the_repositorys_codegen_folder():
    hits = []
    for path in (REPO / "uar_pin").rglob("*"):
        if path.is_file() and "__pycache__" not in path.parts:
            for i, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                if "codegen/" in line or "codegen\\" in line:
                    hits.append(f"{path.relative_to(REPO)}:{i}: {line.strip()}")
    assert not hits, "the package refers to the repository's codegen/ folder:\n" + "\n".join(hits)
