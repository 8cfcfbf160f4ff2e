"""Vehicle parameters: the packaged file is valid and every kind of bad value is named."""

from __future__ import annotations

import re

import pytest

import uar_pin
from uar_pin.robot.params import DEFAULT_PARAMS_PATH, ParameterError, load_params


def test_packaged_parameters_hold_the_tables():
    p = uar_pin.default_params()
    assert p.body.mass == 3.64 and p.body.inertia == (7.2e-2, 6.9e-2, 1.1e-2)          # Table 1
    assert (p.arm.link1.mass, p.arm.link2.mass) == (0.164, 0.409)                        # Table 1
    assert p.arm.link1.inertia == (1.9e-4, 2.6e-4, 3.7e-4)
    assert p.arm.link2.inertia == (2.2e-4, 1.8e-4, 1.5e-4)
    assert (p.arm.link1.dh_a, p.arm.link1.dh_alpha_deg) == (0.050, 90.0)                 # Table 2
    assert (p.arm.link2.dh_a, p.arm.link2.dh_alpha_deg) == (0.103, 0.0)
    assert (p.arm.link1.lower_deg, p.arm.link1.upper_deg) == (-60.0, 10.0)
    assert (p.arm.link2.lower_deg, p.arm.link2.upper_deg) == (-90.0, 90.0)
    assert p.total_mass == pytest.approx(4.213)


def _edit(tmp_path, old: str, new: str):
    text = DEFAULT_PARAMS_PATH.read_text()
    assert re.search(old, text, flags=re.M), old
    path = tmp_path / "bad.toml"
    path.write_text(re.sub(old, new, text, count=1, flags=re.M))
    return path


@pytest.mark.parametrize("old, new, message", [
    (r"^mass = 3\.64 ", "mass = -3.64 ", r"body\.mass = -3\.64: expected a value > 0 \(kg\)"),
    (r"^mass = 3\.64 ", "mass = 'heavy' ", r"body\.mass = 'heavy': expected a finite number \(kg\)"),
    (r"^inertia = \[7\.2e-2, 6\.9e-2, 1\.1e-2\]", "inertia = [7.2e-2, 6.9e-2, 0.5]",
     r"body\.inertia = \[0\.072, 0\.069, 0\.5\]: expected principal moments obeying the triangle inequality"),
    (r"^inertia = \[7\.2e-2, 6\.9e-2, 1\.1e-2\]", "inertia = [7.2e-2, 6.9e-2]",
     r"body\.inertia = \[0\.072, 0\.069\]: expected a list of 3 numbers \(kg m\^2\)"),
    (r"^arm_length = 0\.275", "arm_lenght = 0.275", r"rotors\.arm_lenght = 0\.275: unknown key: expected one of \['arm_length', "),
    (r"^thrust_max = 15\.0", "thrust_max = 5.0", r"rotors\.thrust_max = 5\.0: expected more than the hover thrust"),
    (r"^spin = \[1, -1, 1, -1, 1, -1\]", "spin = [1, 1, 1, -1, 1, -1]", r"rotors\.spin = .*yaw-balanced"),
    (r"^lower_deg = -60\.0", "lower_deg = 20.0", r"arm\.link1\.lower_deg = 20\.0: expected less than arm\.link1\.upper_deg"),
    (r"^com_fraction = 0\.5 ", "com_fraction = 1.5 ", r"arm\.link1\.com_fraction = 1\.5: expected a value in \[0, 1\]"),
    (r"^gravity = 9\.81 .*$", "", r"gravity is missing: expected gravitational acceleration"),
])
def test_bad_value_is_named(tmp_path, old, new, message):
    path = _edit(tmp_path, old, new)
    with pytest.raises(ParameterError, match=message) as info:
        load_params(path)
    assert str(info.value).startswith(str(path))


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(ParameterError, match="cannot read the parameter file"):
        load_params(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[body\nmass = 1")
    with pytest.raises(ParameterError, match="not valid TOML"):
        load_params(bad)


def test_parameters_are_frozen():
    p = uar_pin.default_params()
    with pytest.raises(AttributeError):
        p.gravity = 1.0  # type: ignore[misc]
