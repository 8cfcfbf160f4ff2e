"""``uar simulate``: one scenario on the compiled closed loop -> metrics.json, trajectory.npz, plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..sim.closedloop import ClosedLoop, ClosedLoopResult
from .metrics import scenario_metrics, tracked_reference
from ..sim.plant import PlantOptions
from .inputs import build_inputs
from .spec import Scenario, check_gains
from ..core.files import write_atomic
from ..core.resources import check_memory
from ..sim.closedloop import input_layout
from ..sim.plant import PlantLayout
from ..control.cascade import CascadeOptions

__all__ = ["run_scenario", "write_outputs", "check_scenario_memory"]

_LOOPS: dict = {}


def closed_loop(robot, kind: str, dt: float, conditions=None) -> ClosedLoop:
    """The compiled closed loop for this robot, controller and step (built once per process), under flight
    ``conditions`` (:class:`uar_pin.scenario.conditions.Conditions`; None or ideal: the loop without any)."""
    key = (robot.urdf_text, repr(robot.spec), robot.params, robot.root, robot.payload_mass, kind, dt)  # all it depends on
    if conditions is not None and not conditions.ideal:
        key += conditions.structure(len(robot.channels), dt)
    if key not in _LOOPS:
        if conditions is None or conditions.ideal:
            _LOOPS[key] = ClosedLoop(robot, kind, PlantOptions(dt=dt))
        else:
            divider = conditions.attitude_divider(dt)
            _LOOPS[key] = ClosedLoop(robot, kind, PlantOptions(dt=dt, **conditions.plant_flags()),
                                     CascadeOptions(kind=kind, dt=dt, **({} if divider is None else
                                                                         {"attitude_divider": divider})),
                                     sensing=conditions.sensing_model(len(robot.channels), dt),
                                     plant_robot=conditions.plant_robot(robot))
    return _LOOPS[key]


def check_scenario_memory(scn: Scenario, robot) -> None:
    """Refuse, in one line with the estimate, a scenario whose rollout would not fit in memory
    (:func:`uar_pin.core.resources.check_memory`): every state of every step is kept, with its inputs."""
    nc, nj, nr = len(robot.channels), robot.joints.count, robot.rotors.count
    _, nw, _ = input_layout(nc, nj)
    nx = PlantLayout.of(robot).nx + 5 * nc + 2 + nr + nj + 2       # plant, controller, saturation count
    if not scn.conditions.ideal:                                    # the sensors' state, the conditions' inputs
        nx += scn.conditions.sensing_model(nc, scn.dt).n_state
        nw += nr + 3
    check_memory((scn.n_steps + 1) * (2 * nw + nx) * 8.0,
                 f"{scn.source}: sim.duration = {scn.duration:g} s at sim.dt = {scn.dt:g} s ({scn.n_steps} steps)")


def run_scenario(scn: Scenario, robot=None) -> tuple[ClosedLoopResult, dict]:
    """Simulate ``scn``; return the result and its metrics (:func:`uar_pin.scenario.metrics.scenario_metrics`)."""
    robot = robot or scn.robot()
    check_scenario_memory(scn, robot)          # before the gains, the compile and the inputs
    gains = check_gains(scn, robot)
    loop = closed_loop(robot, scn.kind, scn.dt, scn.conditions)
    _, W = build_inputs(scn, loop)
    x0 = loop.initial_state(gains, scn.q0(), payload_mass=scn.payload_mass if scn.grasp_time <= 0 else 0.0,
                            mass_scale=scn.mass_scale)
    result = loop.run(x0, W, gains)
    metrics = scenario_metrics(result, scn.steps, scn.failure_rule)
    metrics["controller"] = scn.kind
    metrics["scenario"] = scn.source
    if not scn.conditions.ideal:
        metrics["conditions"] = scn.conditions.name
    return result, metrics


def write_outputs(result: ClosedLoopResult, metrics: dict, out: str | Path, title: str = "") -> list[Path]:
    """Write ``metrics.json``, ``trajectory.npz`` and the PNG figures into ``out``; return the paths."""
    from .figures import conditions_figure, scenario_figures

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False, default=float))
    n = len(result.t)
    np.savez_compressed(
        out / "trajectory.npz", t=result.t, q=result.q, v=result.v, reference=tracked_reference(result),
        rotor_thrust=result.thrust, thrust_cmd=result.thrust_cmd, joint_torque=result.arm_torque,
        observer=result.observer, inputs=result.W[:max(n - 1, 0)],
        channels=np.array(result.loop.channels))
    paths = [out / "metrics.json", out / "trajectory.npz"] + scenario_figures(result, out, title)
    extra = conditions_figure(result, out, title)          # only under flight conditions
    return paths + ([extra] if extra is not None else [])
