"""The controller registry: the built-in kinds, a clear error for an unknown one, and a kind added from outside
the package (one file, one registration) flying through the same cascade, gains files and closed loop."""

from __future__ import annotations

import numpy as np
import pytest

import uar_pin
from uar_pin.control import kinds
from uar_pin.control.gains import CascadeGains, default_gains, load_gains
from uar_pin.control.kinds import KIND_NAMES, GainsError, controller_kind


def test_the_registry_holds_ladrc_pid_and_geometric():
    assert KIND_NAMES == ("ladrc", "pid", "geometric")
    for name in KIND_NAMES:
        kind = controller_kind(name)
        assert kind.name == name
        assert len(kind.gains(*[1.0] * len(kind.gain_fields())).vector()) == kinds.N_GAIN
        assert set(kind.units) == set(kind.gain_fields())
        assert set(kind.tuned_gains) <= set(kind.gain_fields())


def test_an_unknown_kind_is_one_clear_line():
    with pytest.raises(GainsError, match=r"^kind = 'lqr': expected 'ladrc' or 'pid' or 'geometric'$"):
        controller_kind("lqr")
    with pytest.raises(GainsError, match="expected 'ladrc' or 'pid' or 'geometric'"):
        default_gains(uar_pin.load_robot(), "lqr")


@pytest.fixture
def pd_registered(monkeypatch):
    monkeypatch.setitem(kinds._MODULES, "pd", "pd_kind")     # = register_kind("pd", "pd_kind"), undone after the test
    return controller_kind("pd")


def test_a_kind_added_from_outside_flies_the_same_cascade(pd_registered, tmp_path):
    from uar_pin.sim.closedloop import ClosedLoop
    from uar_pin.sim.plant import PlantOptions

    robot = uar_pin.load_robot()
    gains = default_gains(robot, "pd")
    assert gains.kind == "pd" and gains.channels["roll"].kp == pytest.approx(10.0 ** 2 / robot.nominal.b0["roll"])
    # its gains file round-trips through the one reader
    path = tmp_path / "pd.toml"
    path.write_text(gains.to_toml())
    assert load_gains(path, robot) == gains
    assert "kp = " in path.read_text() and "# N m per unit error" in path.read_text()

    loop = ClosedLoop(robot, "pd", PlantOptions(dt=1e-3))
    n = 3000
    x0 = loop.initial_state(gains)
    ref = np.tile(x0[:8], (n, 1))
    ref[:, 5] = 0.1                        # a 0.1 rad roll step (an offset on the position loop's command)
    res = loop.run(x0, loop.inputs(n, reference=ref, horizontal=np.zeros(n)), gains)
    assert not res.diverged
    # at rest at the trim the robot holds still; the roll follows its step (critically damped at 10 rad/s)
    assert abs(res.q[-1, 5] - 0.1) < 0.01 * 0.1
    assert abs(res.q[-1, 2] - x0[2]) < 0.05


def test_gains_of_another_kind_are_refused(pd_registered):
    robot = uar_pin.load_robot()
    from uar_pin.control.cascade import Cascade, CascadeOptions

    cascade = Cascade.build(robot, CascadeOptions(kind="pd"))
    with pytest.raises(GainsError, match="gains of kind 'ladrc' for a 'pd' cascade"):
        cascade.parameters(default_gains(robot, "ladrc"))
    with pytest.raises(GainsError, match="kind = 'nope'"):
        CascadeGains("nope", {})


def test_a_registered_kind_is_accepted_by_scenario_files(pd_registered):
    from uar_pin.scenario.spec import ScenarioError, parse_scenario

    text = '[controller]\nkind = "pd"\n'
    assert parse_scenario(text, "pd.toml").kind == "pd"
    kinds._MODULES.pop("pd")
    with pytest.raises(ScenarioError, match=r"pd.toml: controller.kind = 'pd': expected one of \['ladrc', 'pid', 'geometric'\]"):
        parse_scenario(text, "pd.toml")
