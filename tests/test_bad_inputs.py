"""Every bad input gets one clear line (issue 11, item 8): a table of bad inputs across every command.

Each row is ``(argv, files, code, words)``: the command line, the files the case writes in a fresh folder
(name -> text, bytes, or ``DIR`` for a folder), the exit status it must end with and the words its message
must contain. For every row: the exit status; the words; for status 1 exactly one line on stderr,
``uar: error: ...``, and for status 2 argparse's usage and error lines naming the option; no traceback; and
nothing left behind in the folder but the files the case wrote (no empty result folder, no half-written
output). The rows run in-process (``uar_pin.cli.main``) in that folder, and each is rejected before any
compile or simulation, so the whole table takes seconds.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import REPO
from uar_pin.cli import main
from uar_pin.jobs.montecarlo import MC_CONFIG
from uar_pin.scenario.spec import DEFAULT_CONFIG as SCENARIO
from uar_pin.tuning.config import DEFAULT_CONFIG as TUNING

DIR = object()           # in a case's files: a folder instead of a file
NOT_UTF8 = b"\xff\xfe\x00\x81 not text \x80"

QUAD_TOML = (REPO / "urdf" / "quad_arm1.toml").read_text()
QUAD_URDF = (REPO / "urdf" / "quad_arm1.urdf").read_text()
UAR_URDF = (REPO / "urdf" / "uar.urdf").read_text()
PARAMS = (REPO / "uar_pin" / "robot" / "data" / "uar_params.toml").read_text()


def sub(text: str, old: str, new: str) -> str:
    """``text`` with the first ``old`` replaced by ``new`` (which must be there: a row never tests nothing)."""
    assert old in text, old
    return text.replace(old, new, 1)


def drop(text: str, pattern: str) -> str:
    """``text`` without the first match of the regular expression ``pattern``."""
    new, n = re.subn(pattern, "", text, count=1, flags=re.S)
    assert n == 1, pattern
    return new


CASES: dict[str, tuple] = {}


def case(name: str, argv, files, code: int, *words: str) -> None:
    assert name not in CASES, name
    CASES[name] = (list(argv), dict(files), code, words)


def robot_case(name, toml, code, *words, urdf=QUAD_URDF, argv=("model", "--robot", "r.toml")):
    """A robot file ``toml`` beside the URDF ``urdf`` (as quad_arm1.urdf), checked by ``argv``."""
    case(name, argv, {"r.toml": toml, "quad_arm1.urdf": urdf}, code, *words)


def urdf_case(name, urdf, code, *words):
    """quad_arm1's robot file beside the URDF ``urdf``, checked by ``uar model --robot``."""
    robot_case(name, QUAD_TOML, code, *words, urdf=urdf)


# ---- usage errors (exit 2): argparse's usage line and one error line naming the option --------------------
S = {"s.toml": SCENARIO}                      # a good scenario, for rows whose fault is elsewhere
TUNE = ("tune", "--loop", "attitude", "--out", "o")
MC = ("montecarlo", "--out", "o")
EMB = ("codegen", "--embedded", "--out", "o")

case("no command", [], {}, 2, "required", "command")
case("unknown command", ["fly"], {}, 2, "invalid choice", "fly")
case("unknown option", ["simulate", "s.toml", "--out", "o", "--fast"], S, 2, "unrecognized arguments", "--fast")
case("model bad root", ["model", "--root", "sideways"], {}, 2, "--root", "sideways")
case("model robot and urdf", ["model", "--robot", "r.toml", "x.urdf"], {}, 2, "--robot", "no URDF argument")
case("model robot and params", ["model", "--robot", "r.toml", "--params", "p.toml"], {}, 2, "--robot", "--params")
case("simulate nothing", ["simulate"], {}, 2, "config", "--out")
case("simulate no out", ["simulate", "s.toml"], S, 2, "required", "--out")
case("tune no loop", ["tune", "--out", "o"], {}, 2, "required", "--loop")
case("tune no out", ["tune", "--loop", "arm"], {}, 2, "required", "--out")
case("tune bad loop", ["tune", "--loop", "yaw", "--out", "o"], {}, 2, "--loop", "yaw")
case("tune budget 0", [*TUNE, "--budget", "0"], {}, 2, "--budget", "an integer >= 1")
case("tune budget text", [*TUNE, "--budget", "many"], {}, 2, "--budget", "'many'")
case("tune budget float", [*TUNE, "--budget", "1.5"], {}, 2, "--budget", "an integer")
case("tune seed negative", [*TUNE, "--seed", "-1"], {}, 2, "--seed", "an integer >= 0")
case("tune bad controller", [*TUNE, "--controller", "mpc"], {}, 2, "--controller", "mpc")
case("tune bad optimizer", [*TUNE, "--optimizer", "pso"], {}, 2, "--optimizer", "pso")
case("tune config without value", [*TUNE, "--config"], {}, 2, "--config", "expected one argument")
case("montecarlo no out", ["montecarlo"], {}, 2, "required", "--out")
case("montecarlo trials 0", [*MC, "--trials", "0"], {}, 2, "--trials", "an integer >= 1")
case("montecarlo trials text", [*MC, "--trials", "ten"], {}, 2, "--trials", "'ten'")
case("montecarlo workers -2", [*MC, "--workers", "-2"], {}, 2, "--workers", "an integer >= 1")
case("montecarlo workers 0", [*MC, "--workers", "0"], {}, 2, "--workers", "an integer >= 1")
case("montecarlo bad controller", [*MC, "--controller", "all"], {}, 2, "--controller", "all")
case("mission bad controller", ["mission", "--controller", "lqr"], {}, 2, "--controller", "lqr")
case("mission unknown option", ["mission", "--gif"], {}, 2, "unrecognized arguments", "--gif")
case("codegen no out", ["codegen"], {}, 2, "required", "--out")
case("codegen dt negative", ["codegen", "--out", "o", "--dt", "-0.001"], {}, 2, "--dt", "a finite time > 0 s")
case("embedded dt negative", [*EMB, "--dt", "-0.001"], {}, 2, "--dt", "a finite time > 0 s")
case("codegen dt 0", ["codegen", "--out", "o", "--dt", "0"], {}, 2, "--dt", "a finite time > 0 s")
case("codegen dt nan", ["codegen", "--out", "o", "--dt", "nan"], {}, 2, "--dt", "'nan'")
case("codegen dt inf", ["codegen", "--out", "o", "--dt", "inf"], {}, 2, "--dt", "'inf'")
case("codegen dt text", ["codegen", "--out", "o", "--dt", "1ms"], {}, 2, "--dt", "'1ms'")
case("embedded bad precision", [*EMB, "--precision", "half"], {}, 2, "--precision", "half")
case("embedded bad kind", [*EMB, "--kind", "mpc"], {}, 2, "--kind", "mpc")
case("bench steps 0", ["bench", "--steps", "0"], {}, 2, "--steps", "an integer >= 1")
case("bench steps negative", ["bench", "--steps", "-5"], {}, 2, "--steps", "an integer >= 1")
case("bench steps exponent", ["bench", "--steps", "1e3"], {}, 2, "--steps", "'1e3'")
case("bench repeats 0", ["bench", "--repeats", "0"], {}, 2, "--repeats", "an integer >= 1")
case("bench repeats nan", ["bench", "--repeats", "nan"], {}, 2, "--repeats", "'nan'")
case("bench robot without value", ["bench", "--robot"], {}, 2, "--robot", "expected one argument")

# ---- output locations (exit 1, before any work) ---------------------------------------------------------
LONG = "n" * 300
F = {"f": "a file\n"}
case("simulate out is a file", ["simulate", "s.toml", "--out", "f"], {**S, **F}, 1, "--out = 'f'", "expected a folder")
case("simulate out under a file", ["simulate", "s.toml", "--out", "f/o"], {**S, **F}, 1, "--out", "f is a file")
case("simulate out too long", ["simulate", "s.toml", "--out", LONG], S, 1, "--out", "at most", "bytes")
case("simulate out empty", ["simulate", "s.toml", "--out", ""], S, 1, "--out = ''", "expected a folder")
case("mission out is a file", ["mission", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("mission out under a file", ["mission", "--out", "f/deep/o"], F, 1, "--out", "f is a file")
case("tune out is a file", ["tune", "--loop", "attitude", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("tune out too long", ["tune", "--loop", "attitude", "--out", f"o/{LONG}"], {}, 1, "--out", "at most")
case("montecarlo out is a file", ["montecarlo", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("montecarlo out under a file", ["montecarlo", "--out", "f/o"], F, 1, "--out", "f is a file")
case("codegen out is a file", ["codegen", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("embedded out under a file", ["codegen", "--embedded", "--out", "f/o"], F, 1, "--out", "f is a file")
case("bench json is a folder", ["bench", "--json", "d"], {"d": DIR}, 1, "--json = 'd'", "expected a file")
case("bench json under a file", ["bench", "--json", "f/b.json"], F, 1, "--json", "f is a file")
case("bench json empty", ["bench", "--json", ""], {}, 1, "--json = ''", "expected a file name")
case("write-urdf is a folder", ["model", "--write-urdf", "d"], {"d": DIR}, 1, "--write-urdf = 'd'", "expected a file")
case("write-urdf under a file", ["model", "--write-urdf", "f/u.urdf"], F, 1, "--write-urdf", "f is a file")
case("write-robot is a folder", ["model", "--write-robot", "d"], {"d": DIR}, 1, "--write-robot = 'd'", "expected a file")
case("write-robot too long", ["model", "--write-robot", LONG + ".toml"], {}, 1, "--write-robot", "at most")

# ---- files that cannot be read, in every format (exit 1) -------------------------------------------------
READERS = {   # format: (argv with FILE where the file goes, the words of its kind)
    "scenario": (["simulate", "FILE", "--out", "o"], "scenario"),
    "mission": (["mission", "--config", "FILE", "--out", "o"], "mission"),
    "tuning config": ([*TUNE, "--config", "FILE"], "tuning config"),
    "Monte-Carlo config": ([*MC, "--config", "FILE"], "Monte-Carlo config"),
    "gains": ([*EMB, "--gains", "FILE"], "gains file"),
    "parameters": (["model", "--params", "FILE"], "parameter"),
    "robot file": (["model", "--robot", "FILE"], "robot file"),
    "URDF": (["model", "FILE"], "URDF"),
}
for fmt, (argv, what) in READERS.items():
    def at(name):
        return [name if a == "FILE" else a for a in argv]
    case(f"{fmt}: missing", at("nope.toml"), {}, 1, "nope.toml", "No such file")
    case(f"{fmt}: a folder", at("d"), {"d": DIR}, 1, "d: ", "directory")
    case(f"{fmt}: not UTF-8", at("b.toml"), {"b.toml": NOT_UTF8}, 1, "b.toml: ", "not UTF-8")
    if fmt == "URDF":
        case(f"{fmt}: not XML", at("b.urdf"), {"b.urdf": "<robot><link name='a'>"}, 1, "b.urdf: ", "XML")
    else:
        case(f"{fmt}: invalid TOML", at("b.toml"), {"b.toml": "[sim\nx = = 1\n"}, 1, "b.toml: ", "not valid TOML")
for cmd in (["simulate", "s.toml", "--out", "o"], ["mission"], [*TUNE], [*MC], ["codegen", "--out", "o"], ["bench"]):
    case(f"{cmd[0]} robot file missing", [*cmd, "--robot", "nope.toml"], S, 1, "nope.toml", "robot file")


# ---- the check every row gets ---------------------------------------------------------------------------
def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _make(root: Path, files: dict) -> None:
    for name, content in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if content is DIR:
            path.mkdir()
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)


def test_the_table_is_large_enough():
    assert len(CASES) >= 150, len(CASES)
    assert len({tuple(argv) + tuple(sorted((k, v if v is DIR else hash(v)) for k, v in files.items()))
                for argv, files, _, _ in CASES.values()}) == len(CASES), "two rows are the same case"


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input(name, tmp_path, monkeypatch, capsys):
    argv, files, code, words = CASES[name]
    monkeypatch.chdir(tmp_path)
    _make(tmp_path, files)
    before = _tree(tmp_path)
    try:
        status = main(argv)
    except SystemExit as exc:       # argparse's usage errors
        status = exc.code
    out, err = capsys.readouterr()
    assert status == code, f"exit status {status}, expected {code}: {err}"
    assert "Traceback" not in out + err
    lines = err.strip().splitlines()
    if code == 1:
        assert len(lines) == 1 and lines[0].startswith("uar: error: "), err
    elif code == 2:
        assert lines[0].startswith("usage: uar") and re.match(r"uar( \w+)?: error: ", lines[-1]), err
    for word in words:
        assert word in lines[-1], f"{word!r} not in {lines[-1]!r}"
    assert _tree(tmp_path) == before, f"left behind: {sorted(_tree(tmp_path) - before)}"
