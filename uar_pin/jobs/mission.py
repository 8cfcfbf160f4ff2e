"""``uar mission``: the paper's pick-and-place experiment (Section 5) as the toolkit's main job.

The mission itself -- its scenario file (:data:`MISSION_CONFIG`), floor plan, timeline and success criteria
(:func:`evaluate_mission`) -- is defined in :mod:`uar_pin.scenario.mission` (re-exported here), so that the
tuning cost can judge a flight by it too; this module flies it and writes the metrics, figures, 3D replay and
report.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import itertools
import json
import math
import time
from pathlib import Path

from ..core.files import write_atomic
from ..core.forked import Worker, alongside
from ..scenario import mission as _mission
from ..scenario.mission import (CRITERIA, bottle_position, end_effector_positions, evaluate_mission, mission_config,
                                mission_scenario, placement_map)
from ..scenario.run import fly_scenario, run_metrics, write_outputs
from ..scenario.spec import Scenario, flown_robot, with_conditions

__all__ = ["MISSION_CONFIG", "mission_config", "mission_scenario", "bottle_position", "end_effector_positions",
           "evaluate_mission", "run_mission", "CRITERIA"]


def __getattr__(name: str):
    """``MISSION_CONFIG``: :data:`uar_pin.scenario.mission.MISSION_CONFIG`, rendered when first asked for."""
    if name == "MISSION_CONFIG":
        return _mission.MISSION_CONFIG
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


_FIGURES = (("path3d.png", "3D path"), ("position.png", "positions (Fig. 13)"), ("attitude.png", "attitude (Fig. 14)"),
            ("velocity.png", "linear velocities (Fig. 15)"), ("angular_velocity.png", "angular velocities (Fig. 16)"),
            ("joints.png", "joint angles and torques (Fig. 17)"), ("arm.png", "arm joints against their references"),
            ("actuators.png", "rotors"), ("observer.png", "LESO disturbance estimates"),
            ("conditions.png", "flight conditions: true against measured, wind, rotor scales"),
            ("replay.gif", "3D replay (GIF)"))


def _report(out: Path, runs: dict, wall: float, duration: float, robot) -> Path:
    """Write report.md and report.html (:mod:`uar_pin.scenario.report`): the metrics (Table 3's RMSE and maximum
    error), the criteria with their numbers, the figures and the 3D replay of each controller."""
    from ..scenario.report import Report, Verdict, fmt

    rep = Report("uar-pin pick-and-place mission", out)
    plant = "" if robot.root == "euler" else " (plant on the free-flyer root: the quaternion integrated on SE(3))"
    what = ("the paper's Section 5 experiment" if robot.params is not None else
            f"the pick-and-place mission with {Path(robot.spec.source).name}")
    rep.text(f"Simulated {duration:g} s of {what}{plant}; wall time {wall:.1f} s.")
    kinds = list(runs)
    rows = []
    for c in ("x", "y", "z"):
        for key in ("rmse", "max_error"):
            rows.append([f"{c} {key.replace('_', ' ')} (m)"] + [f"{runs[k]['tracking'][c][key]:.4f}" for k in kinds])
    for c in list(runs[kinds[0]]["tracking"])[3:]:
        rows.append([f"{c} rmse (deg)"] + [f"{math.degrees(runs[k]['tracking'][c]['rmse']):.3f}" for k in kinds])
    rows.append(["saturation (% of attitude updates)"] + [f"{100 * runs[k]['saturation_fraction']:.1f}" for k in kinds])
    for crit in CRITERIA:
        rows.append([crit] + [Verdict("ok" if runs[k]["criteria"][crit]["ok"] else "failed",
                                      runs[k]["criteria"][crit]["ok"]) for k in kinds])
    rows.append(["success"] + [Verdict("yes" if runs[k]["success"] else "no", runs[k]["success"]) for k in kinds])
    rep.table(["metric", *kinds], rows)
    rep.text("The paper's Table 3 is not a reference: its RMSE exceeds its maximum error on every axis "
             "(x 10.155 > 3.778 m, y 1.575 > 0.243 m, z 2.471 > 0.277 m), which is impossible.")
    for k in kinds:
        rep.heading(k)
        crit = runs[k]["criteria"]
        rep.table(["criterion", "value", "bound", "verdict"], [
            ["grasp: end effector to bottle (m)", fmt(crit["grasp"]["distance_m"]), fmt(crit["grasp"]["tolerance_m"]),
             Verdict("ok" if crit["grasp"]["ok"] else "failed", crit["grasp"]["ok"])],
            ["release: bottle to drop centre (m)", fmt(crit["release"]["distance_m"]), fmt(crit["release"]["radius_m"]),
             Verdict("ok" if crit["release"]["ok"] else "failed", crit["release"]["ok"])],
            ["landed: height error (m), speed (m/s)",
             f"{fmt(crit['landed']['height_error_m'])}, {fmt(crit['landed']['speed_m_s'])}", "",
             Verdict("ok" if crit["landed"]["ok"] else "failed", crit["landed"]["ok"])],
            ["attitude: largest roll/pitch (deg)", fmt(crit["attitude"]["max_tilt_deg"]),
             fmt(crit["attitude"]["limit_deg"]), Verdict("ok" if crit["attitude"]["ok"] else "failed",
                                                         crit["attitude"]["ok"])],
            ["in control", "" if crit["in_control"]["failure"] is None else str(crit["in_control"]["failure"]), "",
             Verdict("ok" if crit["in_control"]["ok"] else "failed", crit["in_control"]["ok"])]])
        rep.table(["channel (m or rad)", "rmse", "max error", "ITAE (s^2 m or s^2 rad)"],
                  [[c, fmt(m["rmse"]), fmt(m["max_error"]), fmt(m["itae"])] for c, m in runs[k]["tracking"].items()])
        rep.replay(f"{k}/replay.html", f"3D replay ({k})")
        for name, caption in _FIGURES:
            rep.figure(f"{k}/{name}", caption)
    md, _ = rep.write()
    return md


# the figures of one controller, in two halves of about equal drawing time (one per core)
_HERE = ("path3d.png", "observer.png", "arm.png", "actuators.png")       # with the end effector's path
_FORKED = ("position.png", "attitude.png", "velocity.png", "angular_velocity.png", "joints.png", "conditions.png")


def _prepare_figures(robot, scn: Scenario):
    """What the figure process does while the parent flies ``scn`` with ``robot``: matplotlib imported and warm
    (:func:`uar_pin.scenario.figures.warm_up`), the end effector's placement function built for the flight's
    length (:func:`uar_pin.scenario.mission.placement_map`); then, returned as
    steps, the figures made ahead, empty (:func:`uar_pin.scenario.figures.prebuild`, both halves in turn)."""
    from ..control.kinds import controller_kind
    from ..scenario.figures import prebuild, warm_up

    warm_up()
    placement_map(robot, scn.n_steps + 1)       # the end effector's path: one per state of the flight
    skip = {"observer.png"} if controller_kind(scn.kind).disturbance_state is None else set()
    skip |= {"conditions.png"} if scn.conditions.ideal else set()
    ahead = [n for pair in itertools.zip_longest(_HERE, _FORKED) for n in pair if n is not None and n not in skip]
    return prebuild(ahead, robot.channels, tuple(robot.loops["arm"]))     # one by one, until the flight is sent


def _draw(record, mission: dict, robot, folder: Path, title: str, names, ee=None) -> None:
    """The figures ``names`` of one mission run (``record``: its :class:`~uar_pin.scenario.figures.FlightRecord`;
    ``ee``: the end effector's path, needed by ``path3d.png`` and ``replay.gif``)."""
    from ..scenario.figures import (MISSION_FIGURES, SCENARIO_FIGURES, conditions_figure, mission_figures,
                                    scenario_figures)

    mine = set(names)
    scenario = [n for n in SCENARIO_FIGURES if n in mine and n not in MISSION_FIGURES]   # the mission draws 13, 14
    if scenario:
        scenario_figures(record, folder, title, skip=[n for n in SCENARIO_FIGURES if n not in scenario])
    if mine & set(MISSION_FIGURES) or "replay.gif" in mine:
        mission_figures(record, mission, robot, ee, folder, title=title, gif="replay.gif" in mine,
                        skip=[n for n in MISSION_FIGURES if n not in mine])
    if "conditions.png" in mine:
        conditions_figure(record, folder, title)     # only under flight conditions


def _mission_figures(record, mission: dict, robot, folder: Path, title: str, gif: bool, ee=None) -> None:
    """Every figure of one mission run (the figure process's call): half here, half (and the GIF, a third) in
    forked children (:func:`uar_pin.core.forked.alongside`) started warm; the end effector's path ``ee``
    placed here when not given."""
    with contextlib.ExitStack() as halves:
        halves.enter_context(alongside(functools.partial(_draw, record, mission, robot, folder, title, _FORKED),
                                       "drawing the mission figures"))
        ee = end_effector_positions(robot, record.q) if ee is None else ee
        if gif:
            halves.enter_context(alongside(functools.partial(_draw, record, mission, robot, folder, title,
                                                             ("replay.gif",), ee), "drawing the mission's GIF"))
        _draw(record, mission, robot, folder, title, _HERE, ee)


def run_mission(config: str | Path | None = None, kinds=("ladrc",), out: str | Path = "mission_out",
                gif: bool | None = None, progress=print, robot=None, replay: str = "html",
                conditions: str | None = None, root: str | None = None) -> dict:
    """Fly the mission with each controller in ``kinds``; write metrics, trajectories, figures and report.md.

    Parameters
    ----------
    config : path, optional
        Mission file (default: the built-in mission, :func:`mission_config` for the robot).
    kinds : sequence of str
        Controller kinds, flown one after the other.
    out : path
        Output folder.
    gif : bool, optional
        Deprecated (``uar mission --no-gif``): False drops the GIF from ``replay``, True adds it.
    replay : {"html", "gif", "both", "none"}
        The 3D replay to write per controller: ``replay.html`` (:mod:`uar_pin.scenario.replay3d`, the
        default), the matplotlib ``replay.gif``, both or none.
    progress : callable
        Receives one line per stage.
    robot : Robot, optional
        The robot to fly; it wins over the mission file's ``[robot] file`` (default: that file's robot, or
        the paper's).
    conditions : str, optional
        A flight-conditions profile (a shipped name or a file, :mod:`uar_pin.scenario.conditions`) replacing
        the mission file's ``[conditions]``.
    root : {"euler", "freeflyer"}, optional
        The plant's root joint, replacing the mission file's ``[robot] root`` (``uar mission --root``).

    Returns
    -------
    dict
        Per controller: the success criteria, tracking metrics and saturation.
    """
    from concurrent.futures import ThreadPoolExecutor

    from ..scenario.figures import flight_record
    from ..scenario.replay3d import replay_kinds, write_run_replay

    wanted = replay_kinds(replay)
    if gif is not None:
        wanted = wanted | {"gif"} if gif else wanted - {"gif"}
    start = time.perf_counter()
    out = Path(out)
    scenarios = {kind: with_conditions(mission_scenario(config, kind, robot), conditions) for kind in kinds}
    if root is not None:
        scenarios = {kind: dataclasses.replace(scn, root=root) for kind, scn in scenarios.items()}
    robots = {kind: flown_robot(scn, robot) for kind, scn in scenarios.items()}     # on the mission's [robot] root
    runs = {}
    # the figures are drawn by a process forked now: it imports matplotlib and draws a first figure (~0.7 s)
    # on the other core while this one builds the closed loop and flies, then is sent each flight's arrays
    with Worker(functools.partial(_prepare_figures, robots[kinds[0]], scenarios[kinds[0]]),
                "drawing the mission figures") as figures:
        for kind, scn in scenarios.items():
            flown = robots[kind]
            progress(f"flying the mission with {kind} ...")
            result = fly_scenario(scn, flown)
            folder = out / kind
            folder.mkdir(parents=True, exist_ok=True)
            # the figures first (they need the flight alone), then the metrics and the files while they draw;
            # with the HTML replay, which needs the end effector's path here, the figure process is sent it
            ee = end_effector_positions(flown, result.q) if "html" in wanted else None
            figures.submit(functools.partial(_mission_figures, flight_record(result), scn.mission, flown, folder,
                                             f"mission ({kind})", "gif" in wanted, ee))
            metrics = run_metrics(result, scn)
            mission = evaluate_mission(result, scn, flown, path=False)   # the path: above, for the replay and figures
            metrics["mission"] = mission
            with ThreadPoolExecutor(1) as pool:   # trajectory.npz compresses (zlib, GIL released) meanwhile
                written = pool.submit(write_outputs, result, metrics, folder, title=f"mission ({kind})",
                                      figures=False)
                if "html" in wanted:
                    info = write_run_replay(folder / "replay.html", result, flown, scn, ee,
                                            title=f"mission ({kind})")
                    progress(f"  replay: {info.path} ({info.size / 1e6:.1f} MB, {info.frames} frames at "
                             f"{info.fps:g} fps, written in {info.seconds:.1f} s)")
                written.result()                  # re-raises a failed write
            runs[kind] = {**mission, "saturation_fraction": metrics["saturation_fraction"], "root": flown.root}
            verdict = "success" if mission["success"] else "FAILED: " + ", ".join(mission["failed"])
            progress(f"  {kind}: {verdict}; x/y/z RMSE " + ", ".join(
                f"{mission['tracking'][c]['rmse']:.3f}" for c in ("x", "y", "z")) + " m")
    wall = time.perf_counter() - start          # the figures drawn
    first = scenarios[kinds[0]]
    report = _report(out, runs, wall, first.duration, robots[kinds[0]])
    write_atomic(out / "summary.json", json.dumps(runs, indent=2, default=float))
    progress(f"report: {report}")
    return runs
