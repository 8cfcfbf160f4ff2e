"""The one TOML reader and the one checker (uar_pin.core.config): every check, and a message naming file, key, value."""

from __future__ import annotations

import math
import re

import pytest

from uar_pin.core.config import Checker, parse_toml, range_phrase, read_text, read_toml
from uar_pin.core.errors import UarError


class FileError(UarError):
    """A stand-in for a layer's own error class."""


SOURCE = "f.toml"


def _fails(call, message: str):
    """``call()`` raises FileError with one line ``f.toml: ...`` matching ``message``."""
    with pytest.raises(FileError) as info:
        call()
    text = str(info.value)
    assert text.startswith(f"{SOURCE}: ") and "\n" not in text, text
    assert re.search(message, text), text
    return text


@pytest.fixture
def chk():
    return Checker(FileError, SOURCE)


# ---- the reader ---------------------------------------------------------------------------------------------------

def test_read_toml_returns_the_table(tmp_path):
    path = tmp_path / "ok.toml"
    path.write_text('[sim]\nduration = 2.0\nname = "hover"\n')
    assert read_toml(path, "scenario", FileError) == {"sim": {"duration": 2.0, "name": "hover"}}
    assert read_toml(str(path), "scenario", FileError)["sim"]["duration"] == 2.0


@pytest.mark.parametrize("case, reason", [
    ("missing", r"cannot read the scenario: No such file or directory"),
    ("folder", r"cannot read the scenario: Is a directory"),
    ("latin-1", r"cannot read the scenario: not UTF-8 text"),
    ("bad TOML", r"not valid TOML: .*line 1"),
])
def test_read_toml_names_the_file_in_one_line(tmp_path, case, reason):
    path = {"missing": tmp_path / "nope.toml", "folder": tmp_path}.get(case, tmp_path / "bad.toml")
    if case == "latin-1":
        path.write_bytes("duration = 1.0 # \u00e9t\u00e9\n".encode("latin-1"))
    elif case == "bad TOML":
        path.write_text("[sim\nduration = 1.0\n")
    with pytest.raises(FileError) as info:
        read_toml(path, "scenario", FileError)
    text = str(info.value)
    assert text.startswith(f"{path}: ") and "\n" not in text and re.search(reason, text), text
    assert info.value.__cause__ is None and info.value.__suppress_context__      # no chained traceback


def test_the_reader_takes_another_name_and_text_in_hand(tmp_path):
    with pytest.raises(FileError, match=r"^packaged\.toml \(packaged\): cannot read the parameter file"):
        read_text(tmp_path / "x.toml", "parameter file", FileError, source="packaged.toml (packaged)")
    assert parse_toml("a = 1", SOURCE, FileError) == {"a": 1}
    _fails(lambda: parse_toml("a = ", SOURCE, FileError), r"^f\.toml: not valid TOML")


def test_read_text_reads_a_packaged_resource():
    from importlib import resources

    text = read_text(resources.files("uar_pin.robot") / "data" / "uar_params.toml", "parameter file", FileError)
    assert "gravity" in text


# ---- keys and tables ----------------------------------------------------------------------------------------------

def test_unknown_key_is_never_a_silent_default(chk):
    _fails(lambda: chk.keys({"duratoin": 1.0}, ["duration", "dt"], "sim"),
           r"^f\.toml: sim\.duratoin = 1\.0: unknown key: expected one of \['duration', 'dt'\]$")
    _fails(lambda: chk.keys({"duratoin": 1.0}, ["duration"], "[sim]"), r"\[sim\] duratoin = 1\.0: unknown key")
    _fails(lambda: chk.keys({"kp": 5}, ["wo"], "[roll]", unknown="key for ladrc"),
           r"\[roll\] kp = 5: unknown key for ladrc: expected one of \['wo'\]")
    _fails(lambda: chk.keys({"seed": 1}, ["sim"]), r"^f\.toml: seed = 1: unknown key")


def test_unknown_table_is_an_unknown_section(chk):
    _fails(lambda: chk.keys({"simulation": {"duration": 1.0}}, ["sim"]),
           r"^f\.toml: \[simulation\]: unknown section: expected one of \['sim'\]$")
    _fails(lambda: chk.keys({"rol": {}}, ["roll"], section="channel"), r"\[rol\]: unknown channel")
    _fails(lambda: chk.keys({"step": {}}, ["steps"], "[reference]"), r"\[reference\.step\]: unknown section")


def test_missing_key(chk):
    assert chk.keys({"a": 1, "b": 2}, ["a", "b"], required=["a"]) == {"a": 1, "b": 2}
    _fails(lambda: chk.keys({"a": 1}, ["a", "b"], "steps[0]", required=["a", "b"]),
           r"steps\[0\]\.b is missing: expected all of \['a', 'b'\]")
    _fails(lambda: chk.keys({}, ["gravity"], required=["gravity"], missing=lambda k: "g (m/s^2)"),
           r"^f\.toml: gravity is missing: expected g \(m/s\^2\)$")
    assert chk.present({"a": 1}, "a") == 1
    _fails(lambda: chk.present({}, "wc", "[roll]", "all of ['wo', 'wc']"), r"\[roll\] wc is missing")


def test_tables_and_lists_of_tables(chk):
    assert chk.table("sim", {"dt": 1}) == {"dt": 1}
    _fails(lambda: chk.table("sim", 3), r"sim = 3: expected a table \[sim\]$")
    assert chk.tables("reference.steps", [{"time": 1.0}, {}]) == [{"time": 1.0}, {}]
    assert chk.tables("reference.steps", []) == []
    _fails(lambda: chk.tables("reference.steps", [{"time": 1.0}, 2]), r"expected \[\[reference\.steps\]\] tables")
    _fails(lambda: chk.tables("reference.steps", {"time": 1.0}), r"expected \[\[reference\.steps\]\] tables")
    _fails(lambda: chk.tables("arm.steps", [], nonempty=True), r"arm\.steps = \[\]: expected at least one "
                                                                  r"\[\[arm\.steps\]\] table")


# ---- values -------------------------------------------------------------------------------------------------------

def test_strings_choices_booleans(chk):
    assert chk.string("controller.gains", "") == ""
    _fails(lambda: chk.string("controller.gains", 3), r"controller\.gains = 3: expected a string")
    assert chk.choice("controller.kind", "pid", ("ladrc", "pid")) == "pid"
    _fails(lambda: chk.choice("controller.kind", "lqr", ("ladrc", "pid")),
           r"controller\.kind = 'lqr': expected one of \['ladrc', 'pid'\]")
    _fails(lambda: chk.choice("kind", None, ("ladrc", "pid"), "'ladrc' or 'pid'"),
           r"kind = None: expected 'ladrc' or 'pid'")
    _fails(lambda: chk.choice("n", True, (1, 2)), r"n = True: expected one of \[1, 2\]")     # true is not 1
    assert chk.boolean("abc.start_from_defaults", False) is False
    _fails(lambda: chk.boolean("abc.start_from_defaults", 1), r"= 1: expected true or false")


def test_integers_with_range(chk):
    assert chk.integer("sim.seed", 3, lo=0) == 3
    _fails(lambda: chk.integer("sim.seed", -1, lo=0), r"sim\.seed = -1: expected an integer >= 0")
    _fails(lambda: chk.integer("sim.seed", 1.0, lo=0), r"sim\.seed = 1\.0: expected an integer >= 0")
    _fails(lambda: chk.integer("sim.seed", True, lo=0), r"sim\.seed = True: expected an integer >= 0")
    _fails(lambda: chk.integer("n", 11, lo=1, hi=10), r"n = 11: expected an integer in \[1, 10\]")
    _fails(lambda: chk.integer("n", "2"), r"n = '2': expected an integer$")
    _fails(lambda: chk.integer("abc.food_sources", 1, lo=2, expected="an integer >= 2 (a partner)"),
           r"abc\.food_sources = 1: expected an integer >= 2 \(a partner\)")


@pytest.mark.parametrize("value, kwargs, message", [
    ("long", {"lo": 0.0, "lo_open": True}, r"sim\.x = 'long': expected a number > 0$"),
    (True, {}, r"sim\.x = True: expected a finite number$"),
    (math.nan, {}, r"sim\.x = nan: expected a finite number$"),
    (math.inf, {}, r"sim\.x = inf: expected a finite number$"),
    (0.0, {"lo": 0.0, "lo_open": True}, r"sim\.x = 0\.0: expected a number > 0$"),
    (-1, {"lo": 0.0}, r"sim\.x = -1: expected a number >= 0$"),
    (1.0, {"lo": 0.0, "lo_open": True, "hi": 1.0, "hi_open": True}, r"sim\.x = 1\.0: expected a number in \(0, 1\)$"),
    (1.5, {"lo": 0.0, "hi": 1.0}, r"sim\.x = 1\.5: expected a number in \[0, 1\]$"),
    (700.0, {"lo": 0.0, "lo_open": True, "hi": 600.0}, r"= 700\.0: expected a number in \(0, 600\]$"),
    (3.0, {"hi": 2.0, "hi_open": True}, r"= 3\.0: expected a number < 2$"),
    (-math.inf, {"lo": 0.0, "inf": True}, r"= -inf: expected a number >= 0 \(or inf\)$"),
    (math.nan, {"inf": True}, r"= nan: expected a number \(or inf\)$"),
    (-2.0, {"lo": 0.0, "expected": "a weight >= 0 (finite)"}, r"= -2\.0: expected a weight >= 0 \(finite\)$"),
])
def test_a_bad_number_is_named(chk, value, kwargs, message):
    _fails(lambda: chk.number("sim.x", value, **kwargs), message)


def test_good_numbers_are_floats_and_inf_only_where_asked(chk):
    assert chk.number("x", 2) == 2.0 and isinstance(chk.number("x", 2), float)
    assert chk.number("x", 0.0, lo=0.0) == 0.0
    assert chk.number("x", 1.0, lo=0.0, hi=1.0) == 1.0
    assert chk.number("payload.grasp_time", math.inf, lo=0.0, inf=True) == math.inf
    _fails(lambda: chk.number("payload.grasp_time", math.inf, lo=0.0), r"= inf: expected a number >= 0$")


def test_vectors_of_fixed_length(chk):
    assert chk.vector("wind.force", [1, 0.0, -2.5], 3) == (1.0, 0.0, -2.5)
    _fails(lambda: chk.vector("wind.force", [1.0, 2.0], 3),
           r"wind\.force = \[1\.0, 2\.0\]: expected a list of 3 numbers$")
    _fails(lambda: chk.vector("wind.force", "up", 3), r"= 'up': expected a list of 3 numbers$")
    _fails(lambda: chk.vector("wind.force", [1.0, math.inf, 0.0], 3), r"expected a list of 3 finite numbers$")
    _fails(lambda: chk.vector("wind.force", [1.0, True, 0.0], 3), r"expected a list of 3 finite numbers$")
    _fails(lambda: chk.vector("body.inertia", [1.0], 3, unit="kg m^2"), r"expected a list of 3 numbers \(kg m\^2\)$")
    assert chk.vector("rotors.spin", [1, -1.0], 2, integer=True) == (1, -1)
    _fails(lambda: chk.vector("rotors.spin", [1, 0.5], 2, integer=True), r"expected a list of 2 integers$")
    assert chk.vector("body.size", [0.1, 0.2], 2, lo=0.0, lo_open=True) == (0.1, 0.2)
    _fails(lambda: chk.vector("body.size", [0.1, 0.0], 2, lo=0.0, lo_open=True, unit="m"),
           r"body\.size = \[0\.1, 0\.0\]: expected a list of 2 numbers > 0 \(m\)$")


def test_ranges_low_high(chk):
    assert chk.interval("montecarlo.mass_scale", [0.9, 1.1], lo=0.0) == (0.9, 1.1)
    assert chk.interval("montecarlo.mass_scale", [1, 1]) == (1.0, 1.0)
    _fails(lambda: chk.interval("montecarlo.mass_scale", [1.2, 0.8], lo=0.0),
           r"montecarlo\.mass_scale = \[1\.2, 0\.8\]: expected \[low, high\] with low <= high \(1\.2 > 0\.8\)$")
    _fails(lambda: chk.interval("montecarlo.mass_scale", [-0.1, 0.8], lo=0.0),
           r"= \[-0\.1, 0\.8\]: expected \[low, high\]: two finite numbers >= 0$")
    _fails(lambda: chk.interval("m", [0.1, math.inf]), r"expected \[low, high\]: two finite numbers$")
    _fails(lambda: chk.interval("m", [0.3]), r"m = \[0\.3\]: expected \[low, high\]")
    _fails(lambda: chk.interval("attitude.ladrc.wc", [0.0, 2.0], lo=0.0, lo_open=True, names=("lower", "upper"),
                                noun="factors"), r"expected \[lower, upper\]: two finite factors > 0$")


def test_rules_over_several_keys_and_values_not_from_a_file():
    chk = Checker(FileError, SOURCE)
    _fails(lambda: chk.error_at("sim.dt = 2.0: expected <= sim.duration"), r"^f\.toml: sim\.dt = 2\.0: expected")
    bare = Checker(FileError, "")
    with pytest.raises(FileError, match=r"^\[roll\] wo = -1: expected a finite number > 0$"):
        bare.number("[roll] wo", -1, lo=0.0, lo_open=True, expected="a finite number > 0")


def test_range_phrase():
    assert range_phrase() == "a finite number"
    assert range_phrase(0.0, lo_open=True) == "a number > 0"
    assert range_phrase(0.0, 1.0, False, True, noun="a value") == "a value in [0, 1)"
    assert range_phrase(0.0, inf=True) == "a number >= 0 (or inf)"
    assert range_phrase(hi=5.0) == "a number <= 5"


def test_every_error_is_a_uar_error_and_a_value_error(chk):
    with pytest.raises(UarError):
        chk.number("x", "y")
    with pytest.raises(ValueError):
        chk.number("x", "y")


def test_no_other_module_parses_toml():
    """The package reads TOML in one place (this module), so that every file is read the same way."""
    from conftest import REPO

    reader = REPO / "uar_pin" / "core" / "config.py"
    users = sorted(str(p.relative_to(REPO)) for p in (REPO / "uar_pin").rglob("*.py")
                   if p != reader and "tomllib" in p.read_text())
    assert users == [], f"modules parsing TOML themselves (use uar_pin.core.config): {users}"
