"""Scenario files: a TOML config -> a validated :class:`Scenario` (its inputs: :mod:`.inputs`).

``uar simulate --print-config`` prints :data:`DEFAULT_CONFIG`, every key with
its unit and default. Anything unknown, mistyped or impossible is rejected with
one message naming the file, the key, the value and what was expected, before
anything is simulated.

References: every channel holds its initial value (the ``[initial]`` pose;
the hover point by default) until a ``[[reference.steps]]`` entry sets it to
``value`` from ``time`` on. With ``controller.position_hold = "xyz"`` (the
default) the position loop commands pitch and roll, and pitch/roll reference
steps are *offsets* added to its commands; with ``"z"`` only the altitude is
held and pitch/roll references are the attitude references (Fig. 7).
``[[disturbance.steps]]`` add a generalized force (``tau_D`` of Eq. 10: N on
x, y, z; N m on the angles and joints) for ``duration`` seconds (on the free-flyer root a body wrench:
:func:`uar_pin.scenario.inputs.disturbance_columns`).

The robot: ``[robot] file = "..."`` names a robot file (:mod:`uar_pin.robot.robotfile`);
the channels a scenario may name are that robot's (``x y z yaw pitch roll`` and one
per arm joint, named in the robot file). Without one, the paper's hexarotor.

Flight conditions: ``[conditions] profile = "lab"`` (a shipped profile or a profile file) with overrides of
any of its keys (:mod:`uar_pin.scenario.conditions`); without the section, the ``ideal`` profile, which
changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.config import Checker, parse_toml, read_text
from ..core.errors import UarError
from ..control.gains import CHANNELS, CascadeGains, GainsError, default_gains, load_gains
from ..control.kinds import kind_names
from ..robot.model import load_robot, on_root
from ..sim.plant import channel_hover_pose
from .conditions import IDEAL, Conditions, ConditionsError, conditions_from_scenario_table, load_conditions
from .health import DEFAULT_FAILURE_RULE, FAILURE_CONFIG, FailureRule, parse_failure_rule

__all__ = ["ScenarioError", "Scenario", "Step", "Disturbance", "Waypoint", "JointKnot", "Gust", "DEFAULT_CONFIG",
           "load_scenario", "parse_scenario", "check_gains", "robot_file_of", "flown_robot", "MISSION_KEYS", "MISSION_DERIVED",
           "with_conditions"]


class ScenarioError(UarError):
    """An invalid scenario file; the message names file, key, value and expectation."""


DEFAULT_CONFIG = '''\
# uar-pin scenario (uar simulate CONFIG.toml --out DIR). SI units: m, rad, s, N, N m, kg.

[robot]
file = ""                # robot file (uar model --print-robot); "" = the paper's hexarotor; relative to this file
root = ""                # the plant's root joint: "euler" (ZYX coordinates), "freeflyer" (quaternion on SE(3));
                         # "" = the robot's own (the Euler root, unless a robot loaded on the free-flyer is passed in)

[sim]
duration = 10.0          # s, simulated time
dt = 0.001               # s, plant step (the attitude and arm loops run every 2 steps, the position loop every 10)
seed = 0                 # seed of the noise sequences

[controller]
kind = "ladrc"           # "ladrc", "pid" (its poles at the same bandwidth) or "geometric" (SE(3), the PID's gains)
gains = ""               # gains TOML (as written by `uar tune`); "" = built-in defaults; relative to this file
position_hold = "xyz"    # "xyz": hold x, y, z (pitch/roll references are offsets); "z": altitude only (Fig. 7)
observer_lag = false     # true: the observers are told the thrust a model of the rotors' lag says they make

[initial]                # any of the robot's channels (x y z yaw pitch roll eps1 eps2 for the paper's; m, rad)
# z = 1.0                # (level, arm at zero, z = 1 m: uar_pin.sim.plant.HOVER_HEIGHT)

[vehicle]                # the true plant against the controller's nominal model
mass_scale = 1.0         # every body's mass times this
inertia_scale = 1.0      # every body's rotational inertia times this

[payload]
mass = 0.0               # kg, a point mass at the end effector
grasp_time = inf         # s, attached from this time ...
release_time = inf       # s, ... until this one

[noise]
input_variance = 0.0     # N^2, (N m)^2: white noise on the thrust and body torques (the paper uses 0.01)
arm_input_variance = 0.0 # (N m)^2: white noise on the joint torques
measurement_std = 0.0    # m, rad: white noise on every measured coordinate

[wind]
force = [0.0, 0.0, 0.0]  # N, constant force on the hub, world axes

# [[reference.steps]]    # repeat for more steps
# channel = "roll"       # x y z yaw pitch roll eps1 eps2
# time = 1.0             # s
# value = 0.2            # m or rad (absolute; pitch/roll: offset when position_hold = "xyz")

# [[reference.waypoints]] # smooth (minimum-jerk) moves of the position and yaw references
# time = 2.0             # s, start of the move
# duration = 4.0         # s
# x = 1.0                # any of x y z (m) and yaw (rad); the others hold

# [[reference.joints]]   # arm knots, cubic between them with zero velocity at each (as the paper's Table 4)
# time = 5.0             # s
# eps1_deg = 0.0         # deg (or eps1 in rad)
# eps2_deg = -30.0

# [[disturbance.steps]]
# channel = "roll"       # generalized force on that coordinate
# time = 5.0             # s
# value = 0.5            # N or N m
# duration = 1.0         # s

# [[wind.gusts]]         # extra wind force during a window
# time = 3.0             # s
# duration = 1.0         # s
# force = [2.0, 0.0, 0.0] # N, world axes

# [conditions]           # flight conditions (README "Flight conditions"; --conditions NAME|FILE replaces this)
# profile = "ideal"      # "ideal" (nothing changes), "lab" (motion capture), "outdoor" (RTK GNSS, light
#                        # turbulence), or a profile TOML (relative to this file); the keys below override it
# [conditions.sensing.position]   # also .attitude, .joints
# rate_hz = 200.0        # Hz, or "step" (every plant step); a whole number of plant steps per sample
# latency_s = 0.008      # s, delay from measurement to controller (round(latency_s / dt) steps)
# noise_std = 0.0005     # m (rad for attitude and joints), white, per sample
# bias_walk_std = 0.0    # m/sqrt(s) (rad/sqrt(s)): random-walk bias, std of its increments / sqrt(dt)
# [conditions.actuation]
# thrust_spread = 0.02   # 1, std of each rotor's thrust coefficient over nominal, drawn per run
# battery_fade = 0.01    # 1, thrust fraction lost by the end of the run, linear in time
# motor_time_constant = "robot"  # s, or "robot" (the robot file's; the controller keeps the robot's)
# command_rate_hz = "cascade"    # Hz, or "cascade" (the attitude loop's own, 500 Hz at dt = 1 ms)
# [conditions.environment]
# turbulence = "none"    # "none", "light", "moderate", "severe": Dryden (MIL-F-8785C) in its mean wind
# wind_direction_deg = 0.0  # deg, where the mean wind blows towards, from x towards y
# height = 3.048         # m, of the turbulence's scales (3.048 to 304.8 m)
# ground_effect = true   # Cheeseman-Bennett near z = 0 (rotor radius: the robot file's rotors.radius)
# hub_drag = true        # quadratic in the air-relative velocity (C_D A: the robot file's robot.drag_area)
# air_density = 1.225    # kg/m^3
# [conditions.grasp]
# bottle_tolerance = 0.005  # m, the bottle's true position: each coordinate uniform within +-this

''' + FAILURE_CONFIG   # [failure]: when a run has lost control (uar_pin.scenario.health)


@dataclass(frozen=True)
class Step:
    channel: str
    time: float
    value: float


@dataclass(frozen=True)
class Disturbance:
    channel: str
    time: float
    value: float
    duration: float


@dataclass(frozen=True)
class Waypoint:
    """A minimum-jerk move of some of x, y, z (m), yaw (rad) to ``targets`` over [time, time + duration]."""

    time: float
    duration: float
    targets: tuple  # ((channel, value), ...)


@dataclass(frozen=True)
class JointKnot:
    time: float
    angles: tuple  # rad, one per arm joint, in the robot's order


@dataclass(frozen=True)
class Gust:
    time: float
    duration: float
    force: tuple  # N, world axes


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see :data:`DEFAULT_CONFIG` for every field's meaning and unit)."""

    source: str
    duration: float
    dt: float
    seed: int
    kind: str
    gains_path: str
    position_hold: str
    initial: dict
    mass_scale: float
    inertia_scale: float
    payload_mass: float
    grasp_time: float
    release_time: float
    input_variance: float
    arm_input_variance: float
    measurement_std: float
    wind: tuple
    steps: tuple = field(default_factory=tuple)
    disturbances: tuple = field(default_factory=tuple)
    waypoints: tuple = field(default_factory=tuple)
    joints: tuple = field(default_factory=tuple)
    gusts: tuple = field(default_factory=tuple)
    mission: dict | None = None
    robot_file: str = ""
    root: str = ""               # [robot] root: "" (the robot's own), "euler" or "freeflyer"
    channels: tuple = CHANNELS
    observer_lag: bool = False   # [controller] observer_lag (uar_pin.control.cascade.CascadeOptions)

    def robot(self):
        """The scenario's robot (the robot file's, or the paper's) on its root, loaded once per process."""
        return scenario_robot(self.robot_file, self.root or "euler")
    failure_rule: FailureRule = DEFAULT_FAILURE_RULE   # [failure] (uar_pin.scenario.health)
    conditions: Conditions = IDEAL                      # [conditions] (uar_pin.scenario.conditions)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    def q0(self) -> np.ndarray:
        """Initial pose (nq): the hover start (:func:`uar_pin.sim.plant.hover_pose`) unless ``[initial]`` says
        otherwise."""
        q = channel_hover_pose(self.channels)
        for k, v in self.initial.items():
            q[self.channels.index(k)] = v
        return q

    def grasp_joints(self) -> np.ndarray:
        """The arm's pose at the grasp, rad: ``[mission] grasp_joints_deg``, or the joint reference at the grasp
        time."""
        given = self.mission.get("grasp_joints_deg") if self.mission else None
        if given is not None:
            return np.radians(np.asarray(given, dtype=float))
        from .inputs import reference_signals

        ref, _, _ = reference_signals(self, np.array([self.grasp_time]))
        return ref[0, 6:]

    def grasped_payload(self) -> tuple | None:
        """``(mass kg, arm joints rad)`` of the payload grasped during the run (the mass of ``[payload]``, the
        arm at :meth:`grasp_joints`), or None when nothing is grasped."""
        if not (self.payload_mass > 0.0 and np.isfinite(self.grasp_time) and self.grasp_time < self.duration):
            return None
        return self.payload_mass, self.grasp_joints()

    def gains(self, robot) -> CascadeGains:
        """The gains file's gains (validated), or the built-in defaults for this controller."""
        if not self.gains_path:
            return default_gains(robot, self.kind, payload=self.grasped_payload())
        path = Path(self.gains_path)
        if not path.is_absolute() and self.source and Path(self.source).parent.exists():
            path = Path(self.source).parent / path
        g = load_gains(path, robot)
        if g.kind != self.kind:
            raise ScenarioError(f"{self.source}: controller.gains = {self.gains_path!r} holds {g.kind!r} gains: "
                                f"expected {self.kind!r} (controller.kind)")
        return g


_SCHEMA = {
    "robot": {"file": "str", "root": ("", "euler", "freeflyer")},
    "sim": {"duration": "positive", "dt": "positive", "seed": "int"},
    "controller": {"kind": "controller kind", "gains": "str", "position_hold": ("xyz", "z"), "observer_lag": "bool"},
    "initial": {},                                  # the robot's channels: checked against them
    "vehicle": {"mass_scale": "positive", "inertia_scale": "positive"},
    "payload": {"mass": "nonneg", "grasp_time": "time", "release_time": "time"},
    "noise": {"input_variance": "nonneg", "arm_input_variance": "nonneg", "measurement_std": "nonneg"},
    "wind": {"force": "vec3"},
}
# the mission's success criteria (uar_pin.scenario.mission); all optional, a [mission] section switches them on
MISSION_KEYS = {"bottle": "vec3", "grasp_tolerance": "positive", "drop_center": "vec2", "drop_radius": "positive",
                "ground_height": "number", "landing_tolerance": "positive", "landing_speed": "positive",
                "max_tilt_deg": "positive", "grasp_joints_deg": "arm"}
# [mission] keys that may be left out: None in Scenario.mission, derived from the robot by uar_pin.scenario.mission
MISSION_DERIVED = ("bottle", "grasp_joints_deg")
_DEFAULTS = parse_toml(DEFAULT_CONFIG, "<default scenario>", ScenarioError)
_LISTS = {"reference": ("steps", "waypoints", "joints"), "disturbance": ("steps",)}


def _value(chk: Checker, raw, kind, key: str):
    """``raw`` checked as ``kind`` of :data:`_SCHEMA` / :data:`MISSION_KEYS`."""
    if kind == "str":
        return chk.string(key, raw)
    if isinstance(kind, tuple):
        return chk.choice(key, raw, kind)
    if kind == "bool":
        return chk.boolean(key, raw)
    if kind == "controller kind":
        return chk.choice(key, raw, kind_names())
    if kind == "int":
        return chk.integer(key, raw, lo=0)
    if kind in ("vec2", "vec3"):
        return chk.vector(key, raw, int(kind[-1]))
    if kind == "time":
        return chk.number(key, raw, lo=0.0, inf=True, expected="a time >= 0 s (or inf)")
    if kind == "positive":
        return chk.number(key, raw, lo=0.0, lo_open=True)
    if kind == "nonneg":
        return chk.number(key, raw, lo=0.0)
    return chk.number(key, raw)


def _list(table, name: str, item: str, chk: Checker) -> list:
    """The [[name.item]] tables of the config (its section ``name`` already checked to be a table)."""
    return chk.tables(f"{name}.{item}", table.get(name, {}).get(item, []))


def _entries(table, name: str, keys: tuple, chk: Checker, channels: tuple) -> list:
    out = []
    for k, entry in enumerate(_list(table, name, "steps", chk)):
        where = f"{name}.steps[{k}]"
        chk.keys(entry, keys, where, required=keys)
        vals = [chk.choice(f"{where}.channel", entry["channel"], channels),
                chk.number(f"{where}.time", entry["time"], lo=0.0, expected="a finite time >= 0 s"),
                chk.number(f"{where}.value", entry["value"])]
        if "duration" in keys:
            vals.append(chk.number(f"{where}.duration", entry["duration"], lo=0.0, lo_open=True))
        out.append(tuple(vals))
    return out


_ROBOTS: dict = {}


def robot_file_of(robot, error: type[UarError] = UarError, who: str = "workers") -> str:
    """The robot file of ``robot`` (a path, or a Robot read from a robot file) as an absolute path; "" for None
    (the paper's robot). What a job sends to processes that load the robot themselves (Dask workers):
    :func:`scenario_robot` loads it there. A Robot built from parameters has no file: ``error``."""
    if robot is None:
        return ""
    if isinstance(robot, (str, Path)):
        return str(Path(robot).resolve())
    if robot.spec.urdf is None:
        raise error(f"robot = the paper's robot from {robot.urdf_source}: expected a robot file (e.g. "
                    f"urdf/uar.toml) or None, which {who} can load on any worker")
    return str(Path(robot.spec.source).resolve())


def scenario_robot(robot_file: str = "", root: str = "euler"):
    """The robot of a scenario's ``[robot] file`` ("" : the paper's) on ``root``, loaded once per process per file
    content."""
    if not robot_file:
        key = ("", root)
    else:
        key = (str(Path(robot_file).resolve()), read_text(robot_file, "robot file", ScenarioError), root)
    if key not in _ROBOTS:
        _ROBOTS[key] = load_robot(robot_file=robot_file, root=root) if robot_file else load_robot(root=root)
    return _ROBOTS[key]


def flown_robot(scn: "Scenario", robot=None):
    """The robot ``scn`` flies: ``robot`` (default: the scenario's own, :meth:`Scenario.robot`) on the scenario's
    ``[robot] root`` when it names one (:func:`uar_pin.robot.model.on_root`), else as it is."""
    robot = robot or scn.robot()
    return on_root(robot, scn.root) if scn.root else robot


def parse_scenario(text: str, source: str = "<config>", robot=None) -> Scenario:
    """Validate scenario TOML ``text`` (errors name ``source``; relative paths are relative to it).

    ``robot``: the robot the scenario is for; it wins over the file's ``[robot] file`` (as ``--robot`` does
    on the command line). Default: the ``[robot] file``'s robot, or the paper's.
    """
    chk = Checker(ScenarioError, source)
    table = chk.keys(parse_toml(text, source, ScenarioError), [*_SCHEMA, *_LISTS, "mission", "failure",
                                                                "conditions"])
    for name, items in _LISTS.items():
        section = chk.table(name, table.get(name, {}), expected=" or ".join(f"[[{name}.{i}]]" for i in items)
                            + " tables")
        chk.keys(section, items, f"[{name}]")
    values = {}
    for section, keys in _SCHEMA.items():
        given = chk.table(section, table.get(section, {}))
        if section != "initial":
            chk.keys(given, [*keys, "gusts"] if section == "wind" else keys, f"[{section}]")
        if section == "initial":
            values["initial"] = dict(given)          # checked once the robot's channels are known
            continue
        for key, kind in keys.items():
            raw = given[key] if key in given else _DEFAULTS[section][key]
            values[f"{section}.{key}"] = _value(chk, raw, kind, f"{section}.{key}")
    if values["payload.release_time"] < values["payload.grasp_time"]:
        chk.fail("payload.release_time", values["payload.release_time"],
                 f">= payload.grasp_time = {values['payload.grasp_time']!r} s")
    if values["sim.dt"] > values["sim.duration"]:
        chk.fail("sim.dt", values["sim.dt"], "<= sim.duration")
    robot_file = values["robot.file"]
    if robot is not None:                            # the caller's robot wins over the file's
        robot_file = str(robot.spec.source) if robot.spec.urdf is not None else ""
    elif robot_file:
        path = Path(robot_file)
        if not path.is_absolute() and source and Path(source).parent.exists():
            path = Path(source).parent / path
        robot_file = str(path)
        try:
            robot = scenario_robot(robot_file)
        except UarError as exc:
            raise ScenarioError(f"{source}: robot.file = {values['robot.file']!r}: {exc}") from None
    channels = robot.channels if robot is not None else CHANNELS
    chk.keys(values["initial"], channels, "[initial]")
    initial = {k: chk.number(f"initial.{k}", v) for k, v in values["initial"].items()}
    steps = tuple(Step(*e) for e in _entries(table, "reference", ("channel", "time", "value"), chk, channels))
    dists = tuple(Disturbance(*e) for e in _entries(table, "disturbance", ("channel", "time", "value", "duration"),
                                                   chk, channels))
    waypoints = _waypoints(table, chk)
    joints = _joints(table, chk, channels[6:])
    gusts = _gusts(table, chk)
    # one rule for every timed event in every file: it must happen before the run ends (the tuning config's rule);
    # a joint knot is a point of the trajectory and may sit at the end
    end = values["sim.duration"]
    timed = ([(f"reference.steps[{k}].time", e.time) for k, e in enumerate(steps)]
             + [(f"disturbance.steps[{k}].time", e.time) for k, e in enumerate(dists)]
             + [(f"reference.waypoints (the move at {w.time:g} s).time", w.time) for w in waypoints]
             + [(f"reference.joints (the knot at {j.time:g} s).time", j.time) for j in joints if j.time > end]
             + [(f"wind.gusts (the gust at {g.time:g} s).time", g.time) for g in gusts]
             + [(f"payload.{k}", values[f"payload.{k}"]) for k in ("grasp_time", "release_time")
                if np.isfinite(values[f"payload.{k}"])])
    for key, t_event in timed:
        if t_event >= end:
            chk.fail(key, t_event, f"a time before the end of the run (sim.duration = {end:g} s)")
    mission = None
    if "mission" in table:
        given = chk.keys(chk.table("mission", table["mission"]), MISSION_KEYS, "[mission]",
                         required=[k for k in MISSION_KEYS if k not in MISSION_DERIVED])
        mission = {k: None if k not in given else
                   chk.vector(f"mission.{k}", given[k], len(channels) - 6, unit="deg") if kind == "arm" else
                   _value(chk, given[k], kind, f"mission.{k}") for k, kind in MISSION_KEYS.items()}
    failure_rule = parse_failure_rule(chk, chk.table("failure", table.get("failure", {})))
    conditions = IDEAL
    if "conditions" in table:
        base = Path(source).parent if source and Path(source).parent.exists() else None
        conditions = conditions_from_scenario_table(table["conditions"], chk, base, values["sim.dt"])
    return Scenario(
        source=source, duration=values["sim.duration"], dt=values["sim.dt"], seed=values["sim.seed"],
        kind=values["controller.kind"], gains_path=values["controller.gains"],
        position_hold=values["controller.position_hold"], observer_lag=values["controller.observer_lag"],
        initial=initial,
        mass_scale=values["vehicle.mass_scale"], inertia_scale=values["vehicle.inertia_scale"],
        payload_mass=values["payload.mass"], grasp_time=values["payload.grasp_time"],
        release_time=values["payload.release_time"], input_variance=values["noise.input_variance"],
        arm_input_variance=values["noise.arm_input_variance"], measurement_std=values["noise.measurement_std"],
        wind=values["wind.force"], steps=steps, disturbances=dists, waypoints=waypoints, joints=joints,
        gusts=gusts, mission=mission, robot_file=robot_file, root=values["robot.root"], channels=tuple(channels),
        failure_rule=failure_rule,
        conditions=conditions)


def _waypoints(table, chk: Checker) -> tuple:
    out, busy = [], {}
    coords = ("x", "y", "z", "yaw")
    for k, entry in enumerate(_list(table, "reference", "waypoints", chk)):
        where = f"reference.waypoints[{k}]"
        chk.keys(entry, ("time", "duration") + coords, where, required=("time", "duration"))
        t0 = chk.number(f"{where}.time", entry["time"], lo=0.0)
        dur = chk.number(f"{where}.duration", entry["duration"], lo=0.0, lo_open=True)
        targets = tuple((c, chk.number(f"{where}.{c}", entry[c])) for c in coords if c in entry)
        if not targets:
            chk.error_at(f"{where}: no target: expected at least one of {list(coords)}")
        for c, _ in targets:
            for (s0, s1, j) in busy.get(c, []):
                if t0 < s1 and s0 < t0 + dur:
                    chk.error_at(f"{where}.time = {t0!r}: the {c} move overlaps reference.waypoints[{j}] "
                                 f"({s0} to {s1} s): expected moves of one coordinate one after another")
            busy.setdefault(c, []).append((t0, t0 + dur, k))
        out.append(Waypoint(t0, dur, targets))
    return tuple(sorted(out, key=lambda w: w.time))


def _joints(table, chk: Checker, arm: tuple) -> tuple:
    """The ``[[reference.joints]]`` knots: a time and every arm joint's angle (``NAME`` rad or ``NAME_deg``)."""
    out = []
    for k, entry in enumerate(_list(table, "reference", "joints", chk)):
        where = f"reference.joints[{k}]"
        chk.keys(entry, ("time", *arm, *(f"{j}_deg" for j in arm)), where, required=("time",))
        t0 = chk.number(f"{where}.time", entry["time"], lo=0.0)
        angles = []
        for j in arm:
            if (j in entry) == (f"{j}_deg" in entry):
                chk.error_at(f"{where}: expected exactly one of {j} (rad) and {j}_deg (deg)")
            angles.append(chk.number(f"{where}.{j}", entry[j]) if j in entry else
                          math.radians(chk.number(f"{where}.{j}_deg", entry[f"{j}_deg"])))
        out.append(JointKnot(t0, tuple(angles)))
    out.sort(key=lambda j: j.time)
    if len({j.time for j in out}) != len(out):
        chk.error_at("reference.joints: two knots at one time: expected increasing times")
    return tuple(out)


def _gusts(table, chk: Checker) -> tuple:
    out = []
    for k, entry in enumerate(_list(table, "wind", "gusts", chk)):
        where = f"wind.gusts[{k}]"
        chk.keys(entry, ("time", "duration", "force"), where, required=("time", "duration", "force"))
        out.append(Gust(chk.number(f"{where}.time", entry["time"], lo=0.0),
                        chk.number(f"{where}.duration", entry["duration"], lo=0.0, lo_open=True),
                        chk.vector(f"{where}.force", entry["force"], 3)))
    return tuple(out)


def load_scenario(path: str | Path, robot=None) -> Scenario:
    """Read and validate a scenario file (``robot``: as :func:`parse_scenario`'s, it wins over the file's)."""
    return parse_scenario(read_text(path, "scenario", ScenarioError), str(path), robot)


def with_conditions(scn: Scenario, conditions: str | None) -> Scenario:
    """``scn`` flown under the profile ``conditions`` (a shipped name or a file; ``--conditions``), which
    replaces its ``[conditions]``; ``scn`` itself for None. Checked against the scenario's step."""
    if conditions is None:
        return scn
    try:
        c = load_conditions(conditions, dt=scn.dt)
    except ConditionsError as exc:
        raise ScenarioError(str(exc)) from None
    import dataclasses

    return dataclasses.replace(scn, conditions=c)


def check_gains(scn: Scenario, robot) -> CascadeGains:
    """Gains of the scenario, with a gains-file problem reported as a scenario error."""
    try:
        return scn.gains(robot)
    except GainsError as exc:
        raise ScenarioError(f"{scn.source}: controller.gains: {exc}") from None
