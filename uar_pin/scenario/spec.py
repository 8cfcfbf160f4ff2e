"""Scenario files: a TOML config -> a validated :class:`Scenario` -> closed-loop inputs.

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
x, y, z; N m on the angles and joints) for ``duration`` seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomllib

from ..core.errors import UarError
from ..control.gains import CHANNELS, CascadeGains, GainsError, default_gains, load_gains

__all__ = ["ScenarioError", "Scenario", "Step", "Disturbance", "Waypoint", "JointKnot", "Gust", "DEFAULT_CONFIG",
           "load_scenario", "parse_scenario", "build_inputs", "reference_signals", "MISSION_KEYS"]


class ScenarioError(UarError):
    """An invalid scenario file; the message names file, key, value and expectation."""


DEFAULT_CONFIG = '''\
# uar-pin scenario (uar simulate CONFIG.toml --out DIR). SI units: m, rad, s, N, N m, kg.

[sim]
duration = 10.0          # s, simulated time
dt = 0.001               # s, plant step (the attitude and arm loops run every 2 steps, the position loop every 10)
seed = 0                 # seed of the noise sequences

[controller]
kind = "ladrc"           # "ladrc" or "pid" (the PID's poles are placed at the same bandwidth)
gains = ""               # gains TOML (as written by `uar tune`); "" = built-in defaults; relative to this file
position_hold = "xyz"    # "xyz": hold x, y, z (pitch/roll references are offsets); "z": altitude only (Fig. 7)

[initial]                # any of x y z yaw pitch roll eps1 eps2 (m, rad); default: hover at z = 1 m
z = 1.0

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
'''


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
    eps1: float  # rad
    eps2: float  # rad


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

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))

    def q0(self) -> np.ndarray:
        """Initial pose (8): hover at z = 1 m unless ``[initial]`` says otherwise."""
        q = np.zeros(8)
        q[2] = 1.0
        for k, v in self.initial.items():
            q[CHANNELS.index(k)] = v
        return q

    def gains(self, robot) -> CascadeGains:
        """The gains file's gains (validated), or the built-in defaults for this controller."""
        if not self.gains_path:
            return default_gains(robot, self.kind)
        path = Path(self.gains_path)
        if not path.is_absolute() and self.source and Path(self.source).parent.exists():
            path = Path(self.source).parent / path
        g = load_gains(path, robot)
        if g.kind != self.kind:
            raise ScenarioError(f"{self.source}: controller.gains = {self.gains_path!r} holds {g.kind!r} gains: "
                                f"expected {self.kind!r} (controller.kind)")
        return g


_SCHEMA = {
    "sim": {"duration": "positive", "dt": "positive", "seed": "int"},
    "controller": {"kind": ("ladrc", "pid"), "gains": "str", "position_hold": ("xyz", "z")},
    "initial": {c: "number" for c in CHANNELS},
    "vehicle": {"mass_scale": "positive", "inertia_scale": "positive"},
    "payload": {"mass": "nonneg", "grasp_time": "time", "release_time": "time"},
    "noise": {"input_variance": "nonneg", "arm_input_variance": "nonneg", "measurement_std": "nonneg"},
    "wind": {"force": "vec3"},
}
# the mission's success criteria (uar_pin.mission); all optional, a [mission] section switches them on
MISSION_KEYS = {"bottle": "vec3", "grasp_tolerance": "positive", "drop_center": "vec2", "drop_radius": "positive",
                "ground_height": "number", "landing_tolerance": "positive", "landing_speed": "positive",
                "max_tilt_deg": "positive"}
_DEFAULTS = tomllib.loads(DEFAULT_CONFIG)


def _value(raw, kind, where):
    def fail(expected):
        raise ScenarioError(f"{where} = {raw!r}: expected {expected}")
    number = isinstance(raw, (int, float)) and not isinstance(raw, bool)
    if kind == "str":
        return raw if isinstance(raw, str) else fail("a string")
    if isinstance(kind, tuple):
        return raw if raw in kind else fail(f"one of {list(kind)}")
    if kind == "int":
        return int(raw) if isinstance(raw, int) and not isinstance(raw, bool) and raw >= 0 else fail("an integer >= 0")
    if kind in ("vec2", "vec3"):
        size = int(kind[-1])
        if not (isinstance(raw, list) and len(raw) == size and all(isinstance(x, (int, float)) and
                                                                  not isinstance(x, bool) and math.isfinite(x)
                                                                  for x in raw)):
            fail(f"a list of {size} finite numbers")
        return tuple(float(x) for x in raw)
    if not number:
        fail("a number")
    raw = float(raw)
    if kind == "time":
        return raw if raw >= 0 else fail("a time >= 0 s (or inf)")
    if not math.isfinite(raw):
        fail("a finite number")
    if kind == "positive" and raw <= 0:
        fail("a number > 0")
    if kind == "nonneg" and raw < 0:
        fail("a number >= 0")
    return raw


_LISTS = {"reference": ("steps", "waypoints", "joints"), "disturbance": ("steps",)}


def _list(table, name, item, source):
    """The [[name.item]] tables of the config, checked to be a list of tables."""
    section = table.get(name, {})
    if not isinstance(section, dict):
        raise ScenarioError(f"{source}: {name} = {section!r}: expected [[{name}.{item}]] tables")
    raw = section.get(item, [])
    if not isinstance(raw, list) or not all(isinstance(e, dict) for e in raw):
        raise ScenarioError(f"{source}: {name}.{item} = {raw!r}: expected [[{name}.{item}]] tables")
    return raw


def _entries(table, name, keys, source):
    raw = _list(table, name, "steps", source)
    out = []
    for k, entry in enumerate(raw):
        where = f"{source}: {name}.steps[{k}]"
        _check_keys(entry, where, keys, keys)
        channel = entry["channel"]
        if channel not in CHANNELS:
            raise ScenarioError(f"{where}.channel = {channel!r}: expected one of {list(CHANNELS)}")
        vals = [channel, _value(entry["time"], "time", f"{where}.time")]
        if not math.isfinite(vals[1]):
            raise ScenarioError(f"{where}.time = {entry['time']!r}: expected a finite time >= 0 s")
        vals.append(_value(entry["value"], "number", f"{where}.value"))
        if "duration" in keys:
            vals.append(_value(entry["duration"], "positive", f"{where}.duration"))
        out.append(tuple(vals))
    return out


def parse_scenario(text: str, source: str = "<config>") -> Scenario:
    """Validate scenario TOML ``text`` (errors name ``source``)."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    allowed = set(_SCHEMA) | {"reference", "disturbance", "mission"}
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise ScenarioError(f"{source}: [{unknown[0]}]: unknown section: expected one of {sorted(allowed)}")
    for name, items in _LISTS.items():
        section = table.get(name, {})
        extra = sorted(set(section) - set(items)) if isinstance(section, dict) else []
        if extra:
            raise ScenarioError(f"{source}: [{name}] {extra[0]!r}: unknown key: expected "
                                + " or ".join(f"[[{name}.{i}]]" for i in items) + " entries")
    values = {}
    for section, keys in _SCHEMA.items():
        given = dict(table.get(section, {})) if isinstance(table.get(section, {}), dict) else table.get(section)
        if section == "wind" and isinstance(given, dict):
            given.pop("gusts", None)
        if not isinstance(given, dict):
            raise ScenarioError(f"{source}: {section} = {given!r}: expected a table [{section}]")
        bad = sorted(set(given) - set(keys))
        if bad:
            raise ScenarioError(f"{source}: [{section}] {bad[0]} = {given[bad[0]]!r}: unknown key: expected one of "
                                f"{sorted(keys)}")
        if section == "initial":
            values["initial"] = {k: _value(v, "number", f"{source}: initial.{k}") for k, v in given.items()}
            continue
        for key, kind in keys.items():
            raw = given[key] if key in given else _DEFAULTS[section][key]
            values[f"{section}.{key}"] = _value(raw, kind, f"{source}: {section}.{key}")
    if values["payload.release_time"] < values["payload.grasp_time"]:
        raise ScenarioError(f"{source}: payload.release_time = {values['payload.release_time']!r}: expected >= "
                            f"payload.grasp_time = {values['payload.grasp_time']!r} s")
    if values["sim.dt"] > values["sim.duration"]:
        raise ScenarioError(f"{source}: sim.dt = {values['sim.dt']!r}: expected <= sim.duration")
    steps = tuple(Step(*e) for e in _entries(table, "reference", ("channel", "time", "value"), source))
    dists = tuple(Disturbance(*e) for e in _entries(table, "disturbance", ("channel", "time", "value", "duration"),
                                                   source))
    waypoints = _waypoints(table, source)
    joints = _joints(table, source)
    gusts = _gusts(table, source)
    mission = None
    if "mission" in table:
        given = table["mission"]
        if not isinstance(given, dict):
            raise ScenarioError(f"{source}: mission = {given!r}: expected a table [mission]")
        bad = sorted(set(given) - set(MISSION_KEYS))
        if bad:
            raise ScenarioError(f"{source}: [mission] {bad[0]} = {given[bad[0]]!r}: unknown key: expected one of "
                                f"{sorted(MISSION_KEYS)}")
        missing = sorted(set(MISSION_KEYS) - set(given))
        if missing:
            raise ScenarioError(f"{source}: [mission] has no {missing[0]}: expected all of {sorted(MISSION_KEYS)}")
        mission = {k: _value(given[k], kind, f"{source}: mission.{k}") for k, kind in MISSION_KEYS.items()}
    return Scenario(
        source=source, duration=values["sim.duration"], dt=values["sim.dt"], seed=values["sim.seed"],
        kind=values["controller.kind"], gains_path=values["controller.gains"],
        position_hold=values["controller.position_hold"], initial=values["initial"],
        mass_scale=values["vehicle.mass_scale"], inertia_scale=values["vehicle.inertia_scale"],
        payload_mass=values["payload.mass"], grasp_time=values["payload.grasp_time"],
        release_time=values["payload.release_time"], input_variance=values["noise.input_variance"],
        arm_input_variance=values["noise.arm_input_variance"], measurement_std=values["noise.measurement_std"],
        wind=values["wind.force"], steps=steps, disturbances=dists, waypoints=waypoints, joints=joints,
        gusts=gusts, mission=mission)


def _check_keys(entry, where, allowed, required):
    unknown = sorted(set(entry) - set(allowed))
    if unknown:
        raise ScenarioError(f"{where}.{unknown[0]} = {entry[unknown[0]]!r}: unknown key: expected {sorted(allowed)}")
    missing = [k for k in required if k not in entry]
    if missing:
        raise ScenarioError(f"{where} has no {missing[0]}: expected {list(required)}")


def _waypoints(table, source) -> tuple:
    out, busy = [], {}
    coords = ("x", "y", "z", "yaw")
    for k, entry in enumerate(_list(table, "reference", "waypoints", source)):
        where = f"{source}: reference.waypoints[{k}]"
        _check_keys(entry, where, ("time", "duration") + coords, ("time", "duration"))
        t0 = _value(entry["time"], "nonneg", f"{where}.time")
        dur = _value(entry["duration"], "positive", f"{where}.duration")
        targets = tuple((c, _value(entry[c], "number", f"{where}.{c}")) for c in coords if c in entry)
        if not targets:
            raise ScenarioError(f"{where}: no target: expected at least one of {list(coords)}")
        for c, _ in targets:
            for (s0, s1, j) in busy.get(c, []):
                if t0 < s1 and s0 < t0 + dur:
                    raise ScenarioError(f"{where}.time = {t0!r}: the {c} move overlaps reference.waypoints[{j}] "
                                        f"({s0} to {s1} s): expected moves of one coordinate one after another")
            busy.setdefault(c, []).append((t0, t0 + dur, k))
        out.append(Waypoint(t0, dur, targets))
    return tuple(sorted(out, key=lambda w: w.time))


def _joints(table, source) -> tuple:
    out = []
    for k, entry in enumerate(_list(table, "reference", "joints", source)):
        where = f"{source}: reference.joints[{k}]"
        _check_keys(entry, where, ("time", "eps1", "eps2", "eps1_deg", "eps2_deg"), ("time",))
        t0 = _value(entry["time"], "nonneg", f"{where}.time")
        angles = []
        for j in ("eps1", "eps2"):
            if (j in entry) == (f"{j}_deg" in entry):
                raise ScenarioError(f"{where}: expected exactly one of {j} (rad) and {j}_deg (deg)")
            angles.append(_value(entry[j], "number", f"{where}.{j}") if j in entry else
                          math.radians(_value(entry[f"{j}_deg"], "number", f"{where}.{j}_deg")))
        out.append(JointKnot(t0, *angles))
    out.sort(key=lambda j: j.time)
    if len({j.time for j in out}) != len(out):
        raise ScenarioError(f"{source}: reference.joints: two knots at one time: expected increasing times")
    return tuple(out)


def _gusts(table, source) -> tuple:
    out = []
    for k, entry in enumerate(_list(table, "wind", "gusts", source)):
        where = f"{source}: wind.gusts[{k}]"
        _check_keys(entry, where, ("time", "duration", "force"), ("time", "duration", "force"))
        out.append(Gust(_value(entry["time"], "nonneg", f"{where}.time"),
                        _value(entry["duration"], "positive", f"{where}.duration"),
                        _value(entry["force"], "vec3", f"{where}.force")))
    return tuple(out)


def reference_signals(scn: Scenario, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Reference, its rate and its acceleration (each (n, 8)) at times ``t``.

    Initial pose, then minimum-jerk waypoints, cubic joint knots, and steps
    (a step has zero rate: no feed-forward kick). The rates and accelerations
    are the analytic derivatives of the moves, for the controllers' feed-forward.
    """
    from .trajectory import cubic_through, minimum_jerk

    ref = np.tile(scn.q0(), (len(t), 1))
    rate, accel = np.zeros_like(ref), np.zeros_like(ref)
    if scn.position_hold == "xyz":
        ref[:, 4:6] = 0.0                      # pitch and roll: offsets on the position loop's commands
    current = {c: ref[0, CHANNELS.index(c)] for c in ("x", "y", "z", "yaw")}
    for w in scn.waypoints:
        for c, target in w.targets:
            i = CHANNELS.index(c)
            later = t >= w.time
            move = (t[later], w.time, w.time + w.duration, current[c], target)
            ref[later, i] = minimum_jerk(*move)
            rate[later, i] = minimum_jerk(*move, order=1)
            accel[later, i] = minimum_jerk(*move, order=2)
            current[c] = target
    if scn.joints:
        times = [j.time for j in scn.joints]
        knots = np.array([[j.eps1, j.eps2] for j in scn.joints])
        ref[:, 6:8] = cubic_through(t, times, knots)
        rate[:, 6:8] = cubic_through(t, times, knots, order=1)
        accel[:, 6:8] = cubic_through(t, times, knots, order=2)
    for s in sorted(scn.steps, key=lambda s: s.time):
        i = CHANNELS.index(s.channel)
        later = t >= s.time
        ref[later, i] = s.value
        rate[later, i] = accel[later, i] = 0.0
    return ref, rate, accel


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else "not UTF-8 text"
        raise ScenarioError(f"{path}: cannot read the scenario: {reason}") from None
    return parse_scenario(text, str(path))


def build_inputs(scn: Scenario, loop) -> tuple[np.ndarray, np.ndarray]:
    """Time grid (n,) and closed-loop inputs (n, NW) of a scenario (:mod:`uar_pin.closedloop`)."""
    from ..sim.closedloop import W_INDEX
    from ..sim.rollout import payload_schedule

    n = scn.n_steps
    t = np.arange(n) * scn.dt
    ref, ref_rate, ref_accel = reference_signals(scn, t)
    wind = np.tile(np.asarray(scn.wind, dtype=float), (n, 1))
    for gust in scn.gusts:
        wind[(t >= gust.time) & (t < gust.time + gust.duration)] += gust.force
    tau_D = np.zeros((n, 8))
    for d in scn.disturbances:
        tau_D[(t >= d.time) & (t < d.time + d.duration), CHANNELS.index(d.channel)] += d.value
    rng = np.random.default_rng(scn.seed)
    noise_in = np.zeros((n, 6))
    noise_in[:, 0:4] = rng.normal(0.0, math.sqrt(scn.input_variance), (n, 4))
    noise_in[:, 4:6] = rng.normal(0.0, math.sqrt(scn.arm_input_variance), (n, 2))
    noise_meas = rng.normal(0.0, scn.measurement_std, (n, 8))
    W = loop.inputs(n, reference=ref, reference_rate=ref_rate, reference_accel=ref_accel, tau_D=tau_D, wind=wind,
                    payload_mass=payload_schedule(t, scn.payload_mass, scn.grasp_time, scn.release_time),
                    mass_scale=scn.mass_scale, inertia_scale=scn.inertia_scale, input_noise=noise_in,
                    measurement_noise=noise_meas, horizontal=1.0 if scn.position_hold == "xyz" else 0.0)
    assert W.shape[1] == W_INDEX["horizontal"].stop
    return t, W


def check_gains(scn: Scenario, robot) -> CascadeGains:
    """Gains of the scenario, with a gains-file problem reported as a scenario error."""
    try:
        return scn.gains(robot)
    except GainsError as exc:
        raise ScenarioError(f"{scn.source}: controller.gains: {exc}") from None
