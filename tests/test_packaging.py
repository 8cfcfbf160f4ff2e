"""The wheel holds the whole package: every module, every subpackage, every data file under ``uar_pin/``.

What the wheel must hold is found by scanning the source tree, not listed by hand, so a new subpackage
or template that ``pyproject.toml`` does not pick up fails here, not only in CI (which installs the wheel
in a fresh venv and flies the mission from it). Run as a script, ``python tests/test_packaging.py WHEEL``
checks a wheel built elsewhere (``.ci/run`` does) and exits 1 naming what is missing.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from importlib import metadata
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent   # not from conftest: the script mode imports nothing heavy
PACKAGE = REPO / "uar_pin"
# what the build reads besides the package (pyproject.toml's readme; the others if they ever appear)
BUILD_INPUTS = ("pyproject.toml", "README.md", "setup.py", "setup.cfg", "MANIFEST.in", "LICENSE")
# the layers of uar_pin/__init__.py: a floor for the scan, so that a broken scan cannot pass by finding nothing
LAYERS = ("core", "robot", "dynamics", "control", "sim", "scenario", "tuning", "jobs", "export")


def _ignored(path: Path) -> bool:
    return "__pycache__" in path.parts or path.suffix in (".pyc", ".pyo")


def expected_files(package: Path = PACKAGE) -> dict[str, str]:
    """Every file a wheel of ``package`` must hold.

    Parameters
    ----------
    package : Path
        The package's source folder (``uar_pin/``).

    Returns
    -------
    dict of str to str
        Wheel path (``uar_pin/robot/data/uar_params.toml``) -> what it is: ``"module"`` for a ``.py``
        file, ``"data"`` for any other file. A folder holding a ``.py`` file needs its ``__init__.py``
        (it is a package; setuptools' discovery finds only those).
    """
    files = {}
    for path in sorted(package.rglob("*")):
        if path.is_dir() or _ignored(path.relative_to(package)):
            continue
        wheel_path = path.relative_to(package.parent).as_posix()
        files[wheel_path] = "module" if path.suffix == ".py" else "data"
        if path.suffix == ".py":
            init = path.parent.relative_to(package.parent) / "__init__.py"
            files.setdefault(init.as_posix(), "module")
    return files


def missing_from_wheel(wheel: Path, package: Path = PACKAGE) -> list[str]:
    """What the wheel lacks, one line each: package files absent, files outside the package, no ``uar`` script."""
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        entry_points = next((zf.read(n).decode() for n in names if n.endswith(".dist-info/entry_points.txt")), "")
    problems = [f"{path} ({kind})" for path, kind in expected_files(package).items() if path not in names]
    top = package.name + "/"
    problems += [f"{n}: not part of the package" for n in sorted(names)
                 if not n.startswith(top) and ".dist-info/" not in n]
    if "uar = uar_pin.cli:main" not in entry_points:
        problems.append("entry_points.txt: no console script `uar = uar_pin.cli:main`")
    return problems


def _can_build_without_isolation() -> bool:
    """Whether this environment's setuptools builds a wheel by itself (bdist_wheel is built in from 70.1)."""
    try:
        version = tuple(int(p) for p in metadata.version("setuptools").split(".")[:2])
    except metadata.PackageNotFoundError:
        return False
    if version >= (70, 1):
        return True
    try:
        metadata.version("wheel")
        return True
    except metadata.PackageNotFoundError:
        return False


def build_wheel(out: Path) -> Path:
    """Build the wheel from a clean copy of the sources (no stale ``build/``, nothing written to the repository).

    With the ``test`` extra installed the environment builds it offline (``--no-build-isolation``); an
    environment whose setuptools cannot build wheels lets pip fetch the build backend of ``[build-system]``.
    """
    src = out / "src"
    src.mkdir()
    for name in BUILD_INPUTS:
        if (REPO / name).exists():
            shutil.copy2(REPO / name, src / name)
    shutil.copytree(PACKAGE, src / PACKAGE.name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo"))
    isolation = ["--no-build-isolation"] if _can_build_without_isolation() else []
    run = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--disable-pip-version-check", "-q",
                          *isolation, "-w", str(out / "dist"), str(src)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"pip wheel failed:\n{run.stdout}\n{run.stderr}"
    wheels = list((out / "dist").glob("uar_pin-*.whl"))
    assert len(wheels) == 1, f"expected one wheel, found {wheels}"
    return wheels[0]


def test_the_scan_sees_every_layer():
    files = expected_files()
    for layer in LAYERS:
        assert f"uar_pin/{layer}/__init__.py" in files, f"uar_pin/{layer}/ is not a package"
    assert files.get("uar_pin/robot/data/uar_params.toml") == "data"


def test_a_forgotten_file_is_caught(tmp_path):
    """The check itself: a wheel without a data file and without a subpackage's __init__ fails it."""
    wheel = tmp_path / "partial.whl"
    with zipfile.ZipFile(wheel, "w") as zf:
        for path in expected_files():
            if path not in ("uar_pin/robot/data/uar_params.toml", "uar_pin/sim/__init__.py"):
                zf.writestr(path, "")
        zf.writestr("uar_pin-0.1.0.dist-info/entry_points.txt", "[console_scripts]\nuar = uar_pin.cli:main\n")
    assert set(missing_from_wheel(wheel)) == {"uar_pin/robot/data/uar_params.toml (data)",
                                              "uar_pin/sim/__init__.py (module)"}


def test_the_wheel_holds_every_package_and_data_file(tmp_path):
    wheel = build_wheel(tmp_path)
    problems = missing_from_wheel(wheel)
    assert not problems, f"{wheel.name} lacks (see pyproject.toml's [tool.setuptools.*]):\n" + "\n".join(problems)


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python tests/test_packaging.py WHEEL")
    found = missing_from_wheel(Path(sys.argv[1]))
    for line in found:
        print(f"{sys.argv[1]}: missing {line}", file=sys.stderr)
    print(f"{sys.argv[1]}: {'incomplete' if found else 'holds every module and data file of uar_pin/'}")
    sys.exit(1 if found else 0)
