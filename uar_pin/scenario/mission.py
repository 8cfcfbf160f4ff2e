"""The pick-and-place mission (Section 5): its scenario, its floor plan and its success criteria.

What flying it means (``uar mission``, :mod:`uar_pin.jobs.mission`) and what a Monte-Carlo trial or the
mission tuning cost (:mod:`uar_pin.scenario.trials`, :mod:`uar_pin.tuning.mission_cost`) judge a flight by.
The mission is a scenario file like any other (:data:`MISSION_CONFIG`,
printed by ``uar mission --print-config``): take off from the ground to 1 m,
fly to the pick point, grasp a 0.3 kg bottle, fly to the drop area, release
it, return and land, while the arm follows Table 4. Its ``[mission]``
section switches on the success criteria.

The paper's Fig. 10 (the experiment's floor plan) is not available, so the
geometry is this project's choice, documented here and in the config:

* the ground is at hub height 0.3 m (the landing gear is not modelled: no
  ground contact; "on the ground" is a reference height);
* pick point: the hub hovers at (2, 0, 1) m, yaw 0; the bottle stands where
  the end effector is there with the arm at its grasp pose (the paper's,
  Table 4: eps1 = -60 deg, eps2 = 0): (2.1325, 0, 0.8235) m for the paper's
  robot -- 13 cm ahead of and 18 cm below the hub;
* drop area: a disc of radius 0.3 m around (2, 2) m;
* timeline (s): take-off 1-5, fly to pick 6-16, grasp at 20 (the bottle is
  held from 20 s; the hub hovers over it 16-25), fly to drop 25-33, release at
  35 (hover 33-37), return 37-44, land 44.5-49, end 50. Table 4's knots
  (5, 13, 21, 27, 50 s) put the arm out at 13-21 s and back by 27 s.

The mission is the scenario's (its times, the hub's path, the payload, the criteria); the arm's poses are the
robot's: ``robot.arm_poses`` (:mod:`uar_pin.robot.armposes`), the ``[arm.mission]`` table of its description
(the paper's parameter file and ``urdf/uar.toml`` carry Table 4's rest (0, -30 deg) and grasp (-60, 0 deg)
poses) or, without one, the default rule (:func:`uar_pin.robot.armposes.default_arm_poses`: every joint at 0,
or the nearest point 10 % of its range inside its limits, out to a grasp pose each joint reaches towards the
limit it has more room to, by half that room, at most 45 deg). :func:`mission_config` writes the mission for a
robot (``uar mission --robot FILE``) from them:

* the arm starts at the rest pose (``[initial]``), and its knots (Table 4's times) go from rest out to the
  grasp pose and back; a mission file gives its own ``[[reference.joints]]`` knots, one angle per joint;
* ``[mission] grasp_joints_deg``: the arm's pose at the grasp (default: where the
  knots are at the grasp time);
* ``[mission] bottle``: where the end effector is at the grasp time -- the hub at
  its reference there (the pick point), level, the arm at ``grasp_joints_deg``
  (forward kinematics of the payload frame, :func:`bottle_position`). A mission
  file may give it; left out, it is derived.

Success criteria (all must hold; ``metrics.json`` says which failed):

1. ``grasp``: the end effector is within ``grasp_tolerance`` (5 cm) of the
   bottle at the grasp time;
2. ``release``: at the release time the end effector (the bottle) is above
   the drop area (horizontal distance to its centre <= ``drop_radius``);
3. ``landed``: at the end the hub is within ``landing_tolerance`` (5 cm) of
   the ground height and slower than ``landing_speed`` (0.1 m/s);
4. ``attitude``: |roll| and |pitch| stay below ``max_tilt_deg`` (30 deg);
5. ``in_control``: the run never lost control -- it did not diverge, no
   channel's tracking error grew beyond its bound and the actuators did not
   saturate for most of a window (:mod:`uar_pin.scenario.health`, with the
   mission file's ``[failure]`` numbers); the criterion holds the first
   ``failure`` (time, channel, reason) or null.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import casadi as ca
import numpy as np

from .health import assess
from .inputs import reference_signals
from .metrics import channel_metrics, tracked_reference
from .conditions import conditions_constants
from .spec import Scenario, ScenarioError, load_scenario, parse_scenario, scenario_robot
from ..dynamics.twin import frame_functions
from ..sim.closedloop import controller_robot
from ..sim.plant import Q_INDEX

__all__ = ["MISSION_CONFIG", "mission_config", "mission_scenario", "bottle_position", "end_effector_positions",
           "placement_map", "evaluate_mission", "CRITERIA"]

CRITERIA = ("grasp", "release", "landed", "attitude", "in_control")

# the mission file; what depends on the robot goes in the slots (mission_config): {robot} its [robot] file, {initial}
# the arm's rest pose, {grasp} its grasp pose and the bottle, {knots} its knots at Table 4's times
_TEMPLATE = '''\
# uar-pin pick-and-place mission (the paper's Section 5), a scenario file: uar simulate THIS.toml --out DIR.
# SI units: m, rad, s, N, kg (keys ending in _deg are degrees). Geometry: see uar_pin/scenario/mission.py.

{robot}[sim]
duration = 50.0          # s
dt = 0.001               # s, plant step
seed = 0                 # noise seed

[controller]
kind = "ladrc"           # "ladrc", "pid" or "geometric"
gains = ""               # a gains TOML from `uar tune` ("" = built-in defaults)
position_hold = "xyz"
observer_lag = false     # true: the LESOs are told the thrust a model of the rotors' lag says they make (LADRC)

[initial]                # on the ground: hub 0.3 m up, arm as Table 4 starts
z = 0.3
{initial}
[payload]                # the bottle
mass = 0.3               # kg
grasp_time = 20.0        # s, held from here ...
release_time = 35.0      # s, ... to here

[noise]
input_variance = 0.01    # N^2, (N m)^2 on thrust and body torques (the paper's)
arm_input_variance = 0.0
measurement_std = 0.001  # m, rad on every measured coordinate

[wind]
force = [0.0, 0.0, 0.0]  # N

# [conditions]           # flight conditions (--conditions wins): profile = "ideal" (none), "lab", "outdoor" or a
# profile = "lab"        # profile TOML; override its keys in [conditions.sensing.position] etc.
#                        # (every key with its unit: uar simulate --print-config)

[mission]
{grasp}grasp_tolerance = 0.05   # m
drop_center = [2.0, 2.0] # m
drop_radius = 0.3        # m
ground_height = 0.3      # m, hub height on the ground
landing_tolerance = 0.05 # m
landing_speed = 0.1      # m/s
max_tilt_deg = 30.0      # deg, on roll and pitch

[[reference.waypoints]]  # take off
time = 1.0
duration = 4.0
z = 1.0

[[reference.waypoints]]  # to the pick point
time = 6.0
duration = 10.0
x = 2.0

[[reference.waypoints]]  # to the drop area
time = 25.0
duration = 8.0
y = 2.0

[[reference.waypoints]]  # home
time = 37.0
duration = 7.0
x = 0.0
y = 0.0

[[reference.waypoints]]  # land
time = 44.5
duration = 4.5
z = 0.3

{knots}'''

_KNOT_TIMES = (5.0, 13.0, 21.0, 27.0, 50.0)     # Table 4's: rest, out to the grasp pose, hold, back, rest
_KNOT_POSES = ("rest", "grasp", "grasp", "rest", "rest")
_KNOTS_NOTE = "rest -> grasp pose -> rest (Table 4's times)"    # the knots' comment when the poses' note is empty


def __getattr__(name: str):
    """``MISSION_CONFIG``: the paper's mission, rendered from the paper's robot description when first asked for
    (its bottle is the arm's forward kinematics, which needs the robot)."""
    if name == "MISSION_CONFIG":
        return _paper_mission()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@functools.cache
def _paper_mission() -> str:
    return mission_config(scenario_robot())


def _short(x: float) -> str:
    """``x`` to four decimals, without trailing zeros (``-30.0``, ``2.1325``; never ``-0.0``)."""
    return repr(round(float(x), 4) + 0.0)


def _deg4(x: float) -> str:
    """A joint position (rad) as degrees with four decimals (``-30.0000``): a pose the mission derived."""
    return f"{math.degrees(x):.4f}"


def _from_parameters(robot) -> bool:
    """Whether ``robot`` (None: the paper's) was built from a parameter file, not a robot file: its mission file
    names no ``[robot] file`` and places the bottle as the paper's experiment file always did."""
    return robot is None or robot.spec.urdf is None


def mission_config(robot=None) -> str:
    """The built-in mission file for ``robot`` (default: the paper's robot; :data:`MISSION_CONFIG`).

    The paper's floor plan, timeline, payload and criteria with the robot's arm (``robot.arm_poses``, its
    description's ``[arm.mission]`` or the default rule): its rest pose at the start, Table 4's knot times
    out to its grasp pose and back, the bottle where its arm reaches there (:func:`bottle_position`). A robot
    from a robot file gets a ``[robot] file`` naming it and an explicit ``[mission] grasp_joints_deg``; the
    paper's robot from its parameter file gives the paper's experiment (:data:`MISSION_CONFIG`) as it is.
    """
    if robot is None:
        return _paper_mission()
    poses, names = robot.arm_poses, robot.joints.coordinates
    given = robot.origins["arm.mission"] != "default rule"
    deg = (lambda a: _short(math.degrees(a))) if given else _deg4   # the description's poses as given, derived: 4 dp
    knots = []
    for k, (t, pose) in enumerate(zip(_KNOT_TIMES, _KNOT_POSES)):
        angles = "".join(f"{n}_deg = {deg(a)}\n" for n, a in zip(names, getattr(poses, pose)))
        knots.append("[[reference.joints]]" + (f"     # {poses.note or _KNOTS_NOTE}" if k == 0 else "")
                     + f"\ntime = {t}\n{angles}")
    fill = dict(initial="".join(f"{n} = {float(r)!r}\n" for n, r in zip(names, poses.rest) if r != 0.0),
                knots="\n".join(knots))
    if _from_parameters(robot):
        fill["robot"], grasp = "", ""
    else:
        fill["robot"] = f'[robot]\nfile = "{Path(robot.spec.source).resolve()}"\n\n'
        grasp = f"grasp_joints_deg = [{', '.join(_deg4(a) for a in poses.grasp)}]   # the arm at the grasp\n"
    scn = parse_scenario(_TEMPLATE.format(grasp=grasp, **fill), f"<built-in mission for {robot.spec.source}>", robot)
    bottle = bottle_position(scn, robot)
    if _from_parameters(robot):     # written as the paper's experiment file writes it: with the pose it is placed for
        at = ", ".join(f"{n} = {round(math.degrees(a), 4):g} deg" if round(math.degrees(a), 4) else f"{n} = 0"
                       for n, a in zip(names, poses.grasp))
        line = (f"bottle = [{', '.join(_short(x) for x in bottle)}]   # m: the end effector at the pick point with "
                f"the arm at {at}\n")
    else:
        line = (f"bottle = [{', '.join(f'{x:.4f}' for x in bottle)}]   # m: the end effector at the pick point "
                "with the arm at the grasp pose\n")
    return _TEMPLATE.format(grasp=grasp + line, **fill)


def bottle_position(scn: Scenario, robot) -> np.ndarray:
    """Where the end effector is at the grasp, m (3,): the hub at its reference at ``scn.grasp_time`` (the pick
    point), level, the arm at the grasp pose (``[mission] grasp_joints_deg`` or the knots')."""
    ref, _, _ = reference_signals(scn, np.array([scn.grasp_time]))
    q = ref[0].copy()
    q[4:6] = 0.0                                    # level (pitch, roll)
    q[6:] = scn.grasp_joints()
    return end_effector_positions(robot, q[None, :])[0]


def mission_scenario(path: str | Path | None = None, kind: str | None = None, robot=None) -> Scenario:
    """The built-in mission (:func:`mission_config` for ``robot``), or the mission file at ``path``; ``kind``
    overrides its controller, ``robot`` its ``[robot] file``. The ``[mission]`` keys left out
    (``grasp_joints_deg``, ``bottle``) are derived (module docstring)."""
    if path is not None:
        scn = load_scenario(path, robot)
    else:
        scn = parse_scenario(mission_config(robot), "<built-in mission>", None if _from_parameters(robot) else robot)
    if scn.mission is None:
        raise ScenarioError(f"{scn.source}: no [mission] section: expected the mission's success criteria "
                            "(see `uar mission --print-config`)")
    mission = dict(scn.mission)
    mission["grasp_joints_deg"] = [float(a) for a in np.degrees(scn.grasp_joints())]
    if mission["bottle"] is None:
        mission["bottle"] = tuple(float(x) for x in bottle_position(scn, robot or scn.robot()))
    import dataclasses
    scn = dataclasses.replace(scn, mission=mission)
    if kind is not None and kind != scn.kind:
        scn = dataclasses.replace(scn, kind=kind, gains_path="" if scn.gains_path and kind != scn.kind else
                                  scn.gains_path)
    return scn


_PLACEMENTS: dict = {}      # the payload frame's placement function of the last few robots, and its last map


def end_effector_positions(robot, q: np.ndarray) -> np.ndarray:
    """World positions (n, 3) of the payload frame for the configurations ``q`` (n, nq of the Euler root: on either
    root, a result's ``q``, the Euler view), one vectorized call (:func:`placement_map`)."""
    _, p = placement_map(robot, q.shape[0])(ca.DM(q.T))
    return np.asarray(p).T


def placement_map(robot, n: int) -> ca.Function:
    """The payload frame's placement function of ``robot`` mapped over ``n`` Euler-root configurations (``q`` (nq, n) ->
    ``R`` (3, 3 n), ``p`` (3, n)): built once per robot, its map kept for the last ``n`` (building the map for a
    50 s mission's 50,001 samples takes about 0.05 s, which the mission's figure process spends before the
    flight arrives)."""
    key = (robot.urdf_text, repr(robot.spec), robot.root, robot.payload_frame)      # all the kinematics reads
    if key not in _PLACEMENTS:
        if len(_PLACEMENTS) >= 4:
            _PLACEMENTS.pop(next(iter(_PLACEMENTS)))
        euler = robot if robot.root == "euler" else controller_robot(robot)     # the same robot on the Euler root
        _PLACEMENTS[key] = (frame_functions(euler, euler.payload_frame)["placement"], {})
    placement, maps = _PLACEMENTS[key]
    if n not in maps:
        maps.clear()
        maps[n] = placement.map(n)
    return maps[n]


def evaluate_mission(result, scn: Scenario, robot, path: bool = True) -> dict:
    """Success criteria (module docstring) and the mission metrics of one run.

    ``result``: a :class:`~uar_pin.sim.closedloop.ClosedLoopResult`, or the
    :class:`~uar_pin.scenario.summary.RunSummary` a Monte-Carlo trial keeps instead of its trajectory (the same
    dict: the criteria and failure equal, the integrals to their summation order).
    ``path``: also return the end effector's whole path (``"ee_path"``, m (n + 1, 3), for the figures; a
    trajectory's only); without it the end effector is placed at the grasp and release times alone (what the
    criteria read, the same numbers).
    """
    from .summary import RunSummary

    if isinstance(result, RunSummary):
        if path:
            raise ValueError("path=True: a run summary keeps no end-effector path (expected path=False)")
        return _evaluate_summary(result, scn, robot)
    t, q, v = result.t, result.q, result.v
    needed = [k for k in (_row_at(t, scn.grasp_time), _row_at(t, scn.release_time)) if k is not None]
    if path:
        ee_path = end_effector_positions(robot, q)
        ee = {k: ee_path[k] for k in needed}
    else:
        ee = dict(zip(needed, end_effector_positions(robot, q[needed]))) if needed else {}
    ref = tracked_reference(result)
    dt = np.diff(t, prepend=t[0])
    u_app = result.xc[:, result.loop.cascade.index["u_app"]]
    out = _mission_verdict(
        scn, robot, t, ee, result.diverged, q[-1], v[-1], float(np.abs(q[:, Q_INDEX["tilt"]]).max()),
        assess(result, scn.failure_rule, reference=ref), result.divergence_time,
        {c: channel_metrics(t, q[:, i], ref[:, i]) for i, c in enumerate(result.loop.channels)},
        {"thrust_impulse_N_s": float(np.sum(result.thrust.sum(axis=1) * dt)),
         "joint_torque_sq_integral": float(np.sum((result.arm_torque ** 2).sum(axis=1) * dt)),
         "body_torque_sq_integral": float(np.sum((u_app[:, Q_INDEX["attitude"]] ** 2).sum(axis=1) * dt))})
    if path:
        out["ee_path"] = ee_path
    return out


def _row_at(t: np.ndarray, time_s: float) -> int | None:
    """The first row of ``t`` at or after ``time_s`` (s), or None past the run's end."""
    k = int(np.searchsorted(t, time_s))
    return None if k >= len(t) else k


def _evaluate_summary(s, scn: Scenario, robot) -> dict:
    """:func:`evaluate_mission` from a run summary (:mod:`uar_pin.scenario.summary`)."""
    t = s.t
    ee = {}
    for which, time_s in (("grasp", scn.grasp_time), ("release", scn.release_time)):
        k = _row_at(t, time_s)
        if k is not None:
            if int(s.acc[f"{which}_k"][0]) != k:
                raise ValueError(f"the run summary kept the {which} state at step {int(s.acc[f'{which}_k'][0])}, "
                                 f"the mission places it at step {k}: expected the scenario it was flown with")
            ee[k] = s.euler(s.state_at(which))[0]
    needed = sorted(ee)
    if needed:
        ee = dict(zip(needed, end_effector_positions(robot, np.array([ee[k] for k in needed]))))
    q_last, v_last = s.last
    a = s.acc
    return _mission_verdict(
        scn, robot, t, ee, s.diverged, q_last, v_last, float(a["tilt"][0]), s.assess(scn.failure_rule),
        s.divergence_time, s.tracking(),
        {"thrust_impulse_N_s": float(a["thrust_impulse"][0]),
         "joint_torque_sq_integral": float(a["joint_torque_sq"][0]),
         "body_torque_sq_integral": float(a["body_torque_sq"][0])})


def _mission_verdict(scn: Scenario, robot, t: np.ndarray, ee: dict, diverged: bool, q_last: np.ndarray,
                     v_last: np.ndarray, tilt: float, failure, divergence_time, tracking: dict, effort: dict) -> dict:
    """The criteria (module docstring) and metrics from what they read: the run's times ``t`` (s), the end
    effector ``ee`` at the grasp's and release's rows (m), the last state's Euler ``q``, ``v``, the largest
    ``|pitch|``, ``|roll|`` (rad), the first failure (:func:`uar_pin.scenario.health.assess`), the tracking
    metrics per channel and the control-effort integrals."""
    m = scn.mission
    out = {"criteria": {}, "success": False}
    k = _row_at(t, scn.grasp_time)
    bottle = np.asarray(m["bottle"], dtype=float)
    offset = None
    if not scn.conditions.ideal:            # the bottle is where the conditions put it, not where it was planned
        offset = conditions_constants(scn.conditions, scn.seed, robot.rotors.count)["bottle_offset"]
        bottle = bottle + offset
    grasp_error = None if k is None else float(np.linalg.norm(ee[k] - bottle))
    out["criteria"]["grasp"] = {"ok": grasp_error is not None and grasp_error <= m["grasp_tolerance"],
                                "distance_m": grasp_error, "tolerance_m": m["grasp_tolerance"]}
    if offset is not None:
        out["criteria"]["grasp"]["bottle_offset_m"] = [float(x) for x in offset]
    k = _row_at(t, scn.release_time)
    drop_error = None if k is None else float(np.linalg.norm(ee[k][0:2] - np.asarray(m["drop_center"])))
    out["criteria"]["release"] = {"ok": drop_error is not None and drop_error <= m["drop_radius"],
                                  "distance_m": drop_error, "radius_m": m["drop_radius"]}
    end_ok = not diverged and abs(t[-1] - (scn.n_steps * scn.dt)) < 1.5 * scn.dt
    height_error = float(abs(q_last[2] - m["ground_height"]))
    speed = float(np.linalg.norm(v_last[Q_INDEX["position"]]))
    out["criteria"]["landed"] = {"ok": end_ok and height_error <= m["landing_tolerance"] and
                                 speed <= m["landing_speed"], "height_error_m": height_error, "speed_m_s": speed}
    tilt = float(np.degrees(tilt))
    out["criteria"]["attitude"] = {"ok": tilt < m["max_tilt_deg"], "max_tilt_deg": tilt,
                                   "limit_deg": m["max_tilt_deg"]}
    out["criteria"]["in_control"] = {"ok": failure is None, "failure": failure, "diverged_at": divergence_time}
    out["failed"] = [c for c in CRITERIA if not out["criteria"][c]["ok"]]
    out["success"] = not out["failed"]
    out["tracking"] = tracking
    out["control_effort"] = effort
    return out
