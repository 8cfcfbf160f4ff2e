"""``uar simulate``: one scenario on the compiled closed loop -> metrics.json, trajectory.npz, plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..sim.closedloop import ClosedLoop, ClosedLoopResult
from .metrics import scenario_metrics, tracked_reference
from ..control.cascade import CascadeOptions
from ..sim.plant import PlantOptions
from .inputs import build_inputs
from .spec import Scenario, check_gains, flown_robot
from ..core.files import savez_atomic, write_atomic
from ..core.resources import check_memory
from ..sim.closedloop import input_layout
from ..sim.plant import PlantLayout
from ..control.cascade import CascadeOptions

__all__ = ["run_scenario", "fly_scenario", "run_metrics", "write_outputs", "check_scenario_memory"]

_LOOPS: dict = {}


def closed_loop(robot, kind: str, dt: float, conditions=None, observer_lag: bool = False) -> ClosedLoop:
    """The compiled closed loop for this robot, controller and step (built once per process), under flight
    ``conditions`` (:class:`uar_pin.scenario.conditions.Conditions`; None or ideal: the loop without any);
    ``observer_lag``: :attr:`~uar_pin.control.cascade.CascadeOptions.observer_lag`."""
    key = (robot.urdf_text, repr(robot.spec), robot.params, robot.root, robot.payload_mass, kind, dt,
           observer_lag)                                                            # all it depends on
    if conditions is not None and not conditions.ideal:
        key += conditions.structure(len(robot.channels), dt)
    if key not in _LOOPS:
        if conditions is None or conditions.ideal:
            _LOOPS[key] = ClosedLoop(robot, kind, PlantOptions(dt=dt), CascadeOptions(kind=kind, observer_lag=observer_lag))
        else:
            divider = conditions.attitude_divider(dt)
            _LOOPS[key] = ClosedLoop(robot, kind, PlantOptions(dt=dt, **conditions.plant_flags()),
                                     CascadeOptions(kind=kind, dt=dt, observer_lag=observer_lag,
                                                    **({} if divider is None else {"attitude_divider": divider})),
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


def fly_scenario(scn: Scenario, robot=None) -> ClosedLoopResult:
    """Simulate ``scn`` (its robot, or ``robot``); return the closed-loop result (no metrics: :func:`run_scenario`)."""
    robot = flown_robot(scn, robot)           # on the scenario's [robot] root
    check_scenario_memory(scn, robot)          # before the gains, the compile and the inputs
    gains = check_gains(scn, robot)
    loop = closed_loop(robot, scn.kind, scn.dt, scn.conditions, scn.observer_lag)
    _, W = build_inputs(scn, loop)
    x0 = loop.initial_state(gains, scn.q0(), payload_mass=scn.payload_mass if scn.grasp_time <= 0 else 0.0,
                            mass_scale=scn.mass_scale)
    return loop.run(x0, W, gains)


def run_scenario(scn: Scenario, robot=None) -> tuple[ClosedLoopResult, dict]:
    """Simulate ``scn``; return the result and its metrics (:func:`run_metrics`)."""
    result = fly_scenario(scn, robot)
    return result, run_metrics(result, scn)


def run_metrics(result: ClosedLoopResult, scn: Scenario) -> dict:
    """The metrics of a run of ``scn`` (:func:`uar_pin.scenario.metrics.scenario_metrics`, with the controller,
    the scenario's source and its flight conditions named)."""
    metrics = scenario_metrics(result, scn.steps, scn.failure_rule)
    metrics["controller"] = scn.kind
    metrics["scenario"] = scn.source
    if not scn.conditions.ideal:
        metrics["conditions"] = scn.conditions.name
    return metrics


def write_outputs(result: ClosedLoopResult, metrics: dict, out: str | Path, title: str = "", replay: str = "none",
                  scn: Scenario | None = None, report: bool = False, skip_figures=(), figures: bool = True
                  ) -> list[Path]:
    """Write ``metrics.json``, ``trajectory.npz`` and the PNG figures into ``out``; return the paths.

    ``replay`` (``uar simulate --replay``): also ``replay.html`` (:mod:`uar_pin.scenario.replay3d`), ``replay.gif``,
    both or none; ``report``: also ``report.md`` and ``report.html`` (:func:`write_report`); ``scn``: the scenario
    run (its source and controller name the report); ``skip_figures``: figure file names left to the caller
    (:func:`uar_pin.scenario.figures.scenario_figures`); ``figures=False``: no PNG figure at all (the caller
    draws them elsewhere: ``uar mission``'s figure process), and matplotlib is not imported.
    """
    from concurrent.futures import ThreadPoolExecutor

    from .replay3d import replay_kinds, write_run_replay

    wanted = replay_kinds(replay)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False, default=float))
    n = len(result.t)
    arrays = dict(t=result.t, q=result.q, v=result.v, reference=tracked_reference(result),
                  rotor_thrust=result.thrust, thrust_cmd=result.thrust_cmd, joint_torque=result.arm_torque,
                  observer=result.observer, inputs=result.W[:max(n - 1, 0)], channels=np.array(result.loop.channels))
    drawn = []
    if figures:
        from .figures import conditions_figure, scenario_figures

        with ThreadPoolExecutor(1) as pool:    # the trajectory compresses (zlib, GIL released) while figures draw
            npz = pool.submit(savez_atomic, out / "trajectory.npz", **arrays)
            drawn = scenario_figures(result, out, title, skip_figures)
            extra = conditions_figure(result, out, title)      # only under flight conditions
            drawn += [extra] if extra is not None else []
            npz.result()                       # re-raises a failed write
    else:
        savez_atomic(out / "trajectory.npz", **arrays)
    paths = [out / "metrics.json", out / "trajectory.npz"] + drawn
    robot = result.loop.plant.robot
    if "html" in wanted:
        paths.append(write_run_replay(out / "replay.html", result, robot, scn, title=title).path)
    if "gif" in wanted:          # the hub's path bounds the view (the GIF draws the arm from the model)
        from .figures import replay_gif

        paths.append(replay_gif(robot, result.t, result.q, result.q[:, :3], None, out / "replay.gif", title))
    if report:
        paths += list(write_report(metrics, out, title))
    return paths


_SCENARIO_FIGURES = (("position.png", "position"), ("attitude.png", "attitude"), ("arm.png", "arm joints"),
                     ("actuators.png", "actuators"), ("observer.png", "LESO disturbance estimates"),
                     ("conditions.png", "flight conditions: true against measured, wind, rotor scales"),
                     ("replay.gif", "3D replay (GIF)"))


def write_report(metrics: dict, out: str | Path, title: str = "") -> tuple[Path, Path]:
    """``report.md`` and ``report.html`` of a scenario run (:mod:`uar_pin.scenario.report`): whether it stayed in
    control, the metrics of ``metrics.json`` per channel, the figures and the 3D replay found in ``out``."""
    from .report import Report, Verdict, fmt

    rep = Report(f"uar-pin scenario: {title}" if title else "uar-pin scenario", Path(out))
    failure = metrics["failure"]
    rep.text(f"Scenario {metrics['scenario']}, controller {metrics['controller']}: {metrics['duration']:.2f} s "
             "simulated.")
    rep.table(["check", "value", "verdict"], [
        ["in control", "" if failure is None else f"failed at t = {failure['time']:.3f} s on {failure['channel']}: "
         f"{failure['reason']} ({failure['detail']})", Verdict("ok" if failure is None else "failed", failure is None)],
        ["diverged", fmt(metrics["diverged_at"]) if metrics["diverged"] else "no",
         Verdict("no" if not metrics["diverged"] else "yes", not metrics["diverged"])],
        ["saturation (fraction of attitude updates)", fmt(metrics["saturation_fraction"]), ""]])
    keys = ("rmse", "max_error", "itae", "settling_time", "overshoot")
    rep.table(["channel (m or rad)", *(k.replace("_", " ") for k in keys)],
              [[c, *(fmt(m.get(k)) for k in keys)] for c, m in metrics["channels"].items()])
    rep.replay("replay.html", "3D replay")
    for name, caption in _SCENARIO_FIGURES:
        rep.figure(name, caption)
    return rep.write()
