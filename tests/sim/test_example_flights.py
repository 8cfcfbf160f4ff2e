"""The example robots fly with their defaults: hover held, a step on every channel followed, not saturating.

Each robot is one the toolkit was not written for (`urdf/*.toml`): a quadrotor with a 1-joint arm, a coaxial
X8 with a 3-joint arm, a hexarotor with +-20 deg tilted rotors and a 2-joint arm, and a CAD-style URDF whose
rotors are given as poses. Their gains are `default_gains(robot)`: b0 and bandwidths from the robot
(`uar_pin.control.gains`), nothing tuned. Measured settling times are printed at the end of the run.
"""

from __future__ import annotations

import numpy as np
import pytest

import uar_pin
from conftest import REPO
from uar_pin.control.gains import default_gains
from uar_pin.scenario.metrics import step_metrics
from uar_pin.sim.closedloop import ClosedLoop
from uar_pin.sim.plant import PlantOptions

ROBOTS = ("quad_arm1", "x8_arm3", "hex_tilt_arm2", "cad_arm")
STEP = {"x": 0.5, "y": 0.5, "z": 0.5, "yaw": 0.2, "pitch": 0.1, "roll": 0.1}   # m, rad; arm joints 0.3 rad
DURATION = 8.0          # s: 1 s of hover, then the step
ERRORS: dict = {}       # printed at the end of the run (tests/conftest.py)
HOVER_TOL = 1e-3        # m, rad: the largest departure from the hover start in 8 s (exact trim: ~1e-12; a CoM off
                        # the hub's axis or inertias in rotated frames leave the decoupling's trim slightly off)
FINAL_TOL = 0.05        # of the step: the error 7 s after it
SATURATED_AT_MOST = 0.5  # of the attitude updates


@pytest.fixture(scope="module", params=ROBOTS)
def flight(request):
    robot = uar_pin.load_robot(robot_file=REPO / "urdf" / f"{request.param}.toml")
    loop = ClosedLoop(robot, "ladrc", PlantOptions(dt=1e-3))
    return request.param, robot, loop, default_gains(robot, "ladrc")


def _fly(loop, gains, channel=None, size=0.0):
    n = int(DURATION / loop.dt)
    x0 = loop.initial_state(gains)
    nc = len(loop.channels)
    ref = np.tile(x0[:nc], (n, 1))
    hold = np.ones(n)
    if channel in ("pitch", "roll"):        # attitude steps with the position loop off (Fig. 7's setting)
        ref[:, 4:6] = 0.0
        hold[:] = 0.0
    if channel is not None:
        ref[1000:, loop.channels.index(channel)] += size
    return loop.run(x0, loop.inputs(n, reference=ref, horizontal=hold), gains), ref


def test_hover_is_held(flight):
    name, robot, loop, gains = flight
    res, ref = _fly(loop, gains)
    assert not res.diverged
    err = np.abs(res.q - np.vstack([ref, ref[-1:]])).max()
    ERRORS[f"{name}: hover, largest error over {DURATION:g} s"] = err
    assert err < HOVER_TOL, f"{name} drifts {err:.2e} from the hover start"
    assert res.saturation_fraction == 0.0


def test_a_step_on_every_channel_is_followed(flight):
    name, robot, loop, gains = flight
    failures = []
    for c in robot.channels:
        size = STEP.get(c, 0.3)
        res, ref = _fly(loop, gains, c, size)
        i = robot.channels.index(c)
        m = step_metrics(res.t, res.q[:, i], ref[-1, i], ref[0, i], 1.0)
        final = abs(res.q[-1, i] - ref[-1, i]) / size
        ERRORS[f"{name}: {c} step {size:g}: settling time (s)"] = m["settling_time"] if m["settled"] else float("nan")
        ok = not res.diverged and final < FINAL_TOL and res.saturation_fraction < SATURATED_AT_MOST
        if not ok:
            failures.append(f"{c}: settled={m['settled']} final error {100 * final:.1f} % of the step, "
                            f"saturated {100 * res.saturation_fraction:.0f} %, diverged={res.diverged}")
    assert not failures, f"{name} with its default gains:\n" + "\n".join(failures)
