"""``uar --help`` and every argument error answer before a heavy import (NumPy, CasADi, Pinocchio, matplotlib).

Each case runs ``uar_pin.cli.main`` in a fresh interpreter and reads ``sys.modules`` after argparse has
printed the help or the error, so a module-level import that creeps into the parsing path fails here.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import REPO

HEAVY = ("numpy", "casadi", "pinocchio", "matplotlib")

_PROBE = f"""
import sys
from uar_pin.cli import main
try:
    status = main(sys.argv[1:])
except SystemExit as exc:
    status = exc.code
print(status, *[m for m in {HEAVY!r} if m in sys.modules])
"""

CASES = {
    "--help": (["--help"], 0),
    "a command's --help": (["simulate", "--help"], 0),
    "no command": ([], 2),
    "unknown command": (["fly"], 2),
    "simulate without a scenario": (["simulate"], 2),
    "simulate without --out": (["simulate", "my.toml"], 2),
    "tune without --loop": (["tune", "--out", "o"], 2),
    "montecarlo without --out": (["montecarlo", "--trials", "3"], 2),
    "a bad choice": (["mission", "--controller", "lqr"], 2),
    "a bad root": (["model", "--root", "quaternion"], 2),
    "not a number": (["codegen", "--out", "o", "--dt", "fast"], 2),
    "an unknown option": (["mission", "--fast"], 2),
    "a robot file with a URDF": (["model", "my.urdf", "--robot", "my.toml"], 2),
    "a command's --robot help": (["codegen", "--help"], 0),
}


@pytest.mark.parametrize("case", CASES)
def test_parsing_imports_nothing_heavy(case):
    argv, status = CASES[case]
    run = subprocess.run([sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, cwd=REPO,
                         timeout=60)
    assert run.returncode == 0, run.stderr
    words = run.stdout.splitlines()[-1].split()
    assert int(words[0]) == status, f"uar {' '.join(argv)}: exit status {words[0]}, expected {status}\n{run.stderr}"
    assert words[1:] == [], f"uar {' '.join(argv)} imported {words[1:]} before answering"
    if status == 2:   # argparse's usage line and one error line, no traceback
        assert "Traceback" not in run.stderr and run.stderr.splitlines()[-1].startswith("uar")
        assert "error: " in run.stderr.splitlines()[-1]


@pytest.mark.parametrize("argv,option", [
    (["bench", "--steps", "0"], "--steps"), (["bench", "--repeats", "-1"], "--repeats"),
    (["codegen", "--out", "x", "--dt", "-0.001"], "--dt"), (["codegen", "--out", "x", "--dt", "nan"], "--dt"),
    (["codegen", "--out", "x", "--dt", "inf"], "--dt"), (["montecarlo", "--out", "x", "--workers", "-2"], "--workers"),
    (["montecarlo", "--out", "x", "--trials", "0"], "--trials"), (["tune", "--loop", "arm", "--out", "x",
                                                                   "--budget", "0"], "--budget"),
    (["tune", "--loop", "arm", "--out", "x", "--seed", "-3"], "--seed"), (["bench", "--steps", "2.5"], "--steps"),
])
def test_bad_numbers_are_usage_errors_naming_the_option(argv, option, capsys):
    """Every numeric option is checked for type, finiteness and range by the parser (exit 2, the option named)."""
    from uar_pin.cli import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {option}" in err and "expected" in err
