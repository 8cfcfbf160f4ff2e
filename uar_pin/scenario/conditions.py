"""Flight conditions: how the sensors, the rotors, the air and the grasp differ from the ideal simulation.

A conditions profile is a TOML file (shipped: :data:`PROFILES`, ``uar_pin/scenario/profiles/*.toml``; or a
user's file) with four sections, every key required in a profile file (see ``ideal.toml``):

``[sensing.position]``, ``[sensing.attitude]``, ``[sensing.joints]`` -- per group of measured coordinates:
    ``rate_hz`` (Hz, or ``"step"``: every plant step; ``1 / (rate_hz dt)`` must be a whole number of steps),
    ``latency_s`` (s, ``round(latency_s / dt)`` steps), ``noise_std`` (m or rad, white, per plant step: the
    value a sample takes), ``bias_walk_std`` (m/sqrt(s) or rad/sqrt(s): the bias is a random walk whose
    increments over ``dt`` have the std ``bias_walk_std sqrt(dt)``, starting at 0).
``[actuation]``
    ``thrust_spread`` (1: std of each rotor's thrust coefficient over the nominal, drawn per run, normal,
    clipped at +-3 std), ``battery_fade`` (1: fraction of every rotor's thrust lost by the end of the run,
    **linear in time**: ``1 - battery_fade t / duration``), ``motor_time_constant`` (s, or ``"robot"``: the
    robot file's; the controller keeps the robot's), ``command_rate_hz`` (Hz, or ``"cascade"``: the
    attitude/arm loops' rate, which must divide the position loop's period).
``[environment]``
    ``turbulence`` (``"none"``, ``"light"``, ``"moderate"``, ``"severe"``: Dryden, :mod:`uar_pin.sim.turbulence`,
    with the mean wind of its log profile; needs ``hub_drag``; or a number: the wind ``W20`` at 20 ft in m/s that
    those names stand for -- 7.7, 15.4, 23.2 m/s -- so that a sweep can scale it, 0 meaning ``"none"``),
    ``wind_direction_deg`` (deg: where the mean wind blows towards, from world x towards y), ``height`` (m: the height of the turbulence scales, 3.048 to
    304.8 m), ``ground_effect``, ``hub_drag`` (true/false; :mod:`uar_pin.sim.plant`), ``air_density`` (kg/m^3).
``[grasp]``
    ``bottle_tolerance`` (m: the bottle's true position differs from the mission's by an offset, each
    coordinate uniform in +-this, drawn per run).

In a scenario or mission file, ``[conditions]`` names a profile (``profile = "lab"``, a shipped name or a
file relative to the scenario) and may override any of its keys in the same sub-tables
(``[conditions.sensing.position] latency_s = 0.02``); ``uar simulate|mission|montecarlo --conditions NAME|FILE``
replaces it. Without either, the scenario flies :data:`IDEAL`, which changes nothing.

Randomness: one seed per run, the scenario's ``sim.seed`` (a Monte-Carlo trial's own). The per-run constants
(rotor spread, bottle offset) come from ``default_rng([seed, 14, 0])``, the series (sensor noise and bias
walks, turbulence) from ``default_rng([seed, 14, 1])``: streams apart from the scenario's own noise, which is
therefore the same with and without conditions.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ..core.config import Checker, parse_toml, read_text
from ..core.errors import UarError
from ..sim.sensing import GROUPS, Sensing, group_slices
from ..sim.turbulence import INTENSITIES, dryden_scales, dryden_series, FT, H_MAX_FT, H_MIN_FT

__all__ = ["ConditionsError", "SensorGroup", "Conditions", "PROFILES", "IDEAL", "load_conditions",
           "parse_conditions", "conditions_from_scenario_table", "realise", "conditions_constants", "turbulence_w20",
           "profile_text"]

PROFILES = ("ideal", "lab", "outdoor")
TURBULENCE = ("none", *INTENSITIES)
STREAM = 14                                  # the conditions' random streams: default_rng([seed, 14, 0 | 1])
SPREAD_CLIP = 3.0                            # std: a rotor's thrust coefficient drawn within +-3 std


class ConditionsError(UarError):
    """An invalid conditions profile or [conditions] section; the message names file, key, value, expectation."""


@dataclass(frozen=True)
class SensorGroup:
    """One group of measured coordinates: rate (Hz; None every plant step), latency (s), white noise std
    (m or rad) and the std of the bias's rate (m/sqrt(s) or rad/sqrt(s))."""

    rate_hz: float | None
    latency_s: float
    noise_std: float
    bias_walk_std: float


@dataclass(frozen=True)
class Conditions:
    """A validated conditions profile (module docstring for every field's meaning and unit)."""

    name: str
    source: str
    sensing: dict                  # {group: SensorGroup}
    thrust_spread: float
    battery_fade: float
    motor_time_constant: float | None
    command_rate_hz: float | None
    turbulence: str | float        # a name of TURBULENCE, or W20 (m/s)
    wind_direction_deg: float
    height: float
    ground_effect: bool
    hub_drag: bool
    air_density: float
    bottle_tolerance: float

    @property
    def ideal(self) -> bool:
        """Nothing differs from the simulation without conditions."""
        s = all(g.rate_hz is None and g.latency_s == 0 and g.noise_std == 0 and g.bias_walk_std == 0
                for g in self.sensing.values())
        return (s and self.thrust_spread == 0 and self.battery_fade == 0 and self.motor_time_constant is None
                and self.command_rate_hz is None and self.turbulence == "none" and not self.ground_effect
                and not self.hub_drag and self.bottle_tolerance == 0)

    def check(self, dt: float, where: str = "") -> None:
        """The checks that need the plant step ``dt`` (s): rates a whole number of steps, the command rate a
        divisor of the position loop's period. ``where``: the name of the section in messages."""
        chk = Checker(ConditionsError, self.source)
        for g, s in self.sensing.items():
            if s.rate_hz is not None:
                _whole(chk, f"{where}sensing.{g}.rate_hz", s.rate_hz, dt)
        if self.command_rate_hz is not None:
            from ..control.cascade import CascadeOptions

            n = _whole(chk, f"{where}actuation.command_rate_hz", self.command_rate_hz, dt)
            pos = CascadeOptions().position_divider
            if pos % n:
                chk.fail(f"{where}actuation.command_rate_hz", self.command_rate_hz,
                         f"a rate whose period divides the position loop's {pos} steps (dt = {dt:g} s)")

    # --- what the compiled closed loop is built with -------------------------------------------------
    def plant_flags(self) -> dict:
        """The :class:`uar_pin.sim.plant.PlantOptions` switches and constants these conditions need."""
        return {"rotor_scale": self.thrust_spread > 0 or self.battery_fade > 0, "ground_effect": self.ground_effect,
                "hub_drag": self.hub_drag, "air_density": self.air_density}

    def sensing_model(self, n_channels: int, dt: float) -> Sensing:
        return Sensing.of(n_channels, dt, {g: s.rate_hz for g, s in self.sensing.items()},
                          {g: s.latency_s for g, s in self.sensing.items()})

    def attitude_divider(self, dt: float) -> int | None:
        """Plant steps per command update (None: the cascade's own)."""
        return None if self.command_rate_hz is None else int(round(1.0 / (self.command_rate_hz * dt)))

    def plant_robot(self, robot):
        """The true vehicle: ``robot`` with this motor time constant (None when it is the robot's own)."""
        if self.motor_time_constant is None:
            return None
        rotors = dataclasses.replace(robot.rotors, motor_time_constant=np.full(robot.rotors.count,
                                                                             self.motor_time_constant))
        return dataclasses.replace(robot, rotors=rotors)

    def structure(self, n_channels: int, dt: float) -> tuple:
        """What the compiled loop depends on (a cache key): plant flags, sensor steps, command divider, lag."""
        s = self.sensing_model(n_channels, dt)
        return (tuple(sorted(self.plant_flags().items())), tuple(sorted(s.period.items())),
                tuple(sorted(s.delay.items())), self.attitude_divider(dt), self.motor_time_constant)


def _whole(chk: Checker, key: str, rate: float, dt: float) -> int:
    """Steps per sample of ``rate`` Hz at ``dt`` s, which must be a whole number >= 1."""
    steps = 1.0 / (rate * dt)
    n = int(round(steps))
    if n < 1 or abs(steps - n) > 1e-6 * n:
        chk.fail(key, rate, f"a rate of a whole number of plant steps per sample (dt = {dt:g} s: "
                            f"{1 / dt:g} Hz divided by an integer)")
    return n


def _read_profile(name_or_file: str, where: str, base: Path | None = None) -> tuple[str, str, str]:
    """``(text, source, name)`` of a shipped profile name or a profile file (relative to ``base``); ``where``
    names the option or key that gave it, for a name that is neither."""
    if name_or_file in PROFILES:
        res = resources.files("uar_pin.scenario") / "profiles" / f"{name_or_file}.toml"
        return read_text(res, "conditions profile", ConditionsError, source=f"<profile {name_or_file}>"), \
            f"<profile {name_or_file}>", name_or_file
    path = Path(name_or_file)
    if not path.is_absolute() and base is not None:
        path = base / path
    if not path.suffix == ".toml" and not path.exists():
        raise ConditionsError(f"{where} = {name_or_file!r}: expected one of {list(PROFILES)} or a profile TOML "
                              "file")
    try:
        return read_text(path, "conditions profile", ConditionsError), str(path), path.stem
    except ConditionsError as exc:
        raise ConditionsError(f"{where} = {name_or_file!r}: {exc}") from None


_SENSOR_KEYS = ("rate_hz", "latency_s", "noise_std", "bias_walk_std")
_SECTIONS = {"actuation": ("thrust_spread", "battery_fade", "motor_time_constant", "command_rate_hz"),
             "environment": ("turbulence", "wind_direction_deg", "height", "ground_effect", "hub_drag",
                             "air_density"),
             "grasp": ("bottle_tolerance",)}


def _validate(table: dict, chk: Checker, name: str, where: str = "", partial: bool = False) -> dict:
    """The checked values of a profile table (``partial``: keys may be left out -- a scenario's overrides)."""
    out = {}
    chk.keys(table, ("sensing", *_SECTIONS), where.rstrip(".") if where else "",
             required=() if partial else ("sensing", *_SECTIONS))
    sensing = chk.keys(chk.table(f"{where}sensing", table.get("sensing", {})), GROUPS, f"{where}sensing",
                       required=() if partial else GROUPS)
    for g in GROUPS:
        key = f"{where}sensing.{g}"
        given = chk.keys(chk.table(key, sensing.get(g, {})), _SENSOR_KEYS, key,
                         required=() if partial else _SENSOR_KEYS)
        unit = "m" if g == "position" else "rad"
        for k, raw in given.items():
            if k == "rate_hz":
                out[("sensing", g, k)] = None if raw == "step" else chk.number(
                    f"{key}.{k}", raw, lo=0.0, lo_open=True, expected='a rate > 0 Hz or "step" (every plant step)')
            else:
                out[("sensing", g, k)] = chk.number(f"{key}.{k}", raw, lo=0.0, expected=(
                    f"a number >= 0 {'s' if k == 'latency_s' else unit + ('/sqrt(s)' if 'walk' in k else '')}"))
    for section, keys in _SECTIONS.items():
        key = f"{where}{section}"
        given = chk.keys(chk.table(key, table.get(section, {})), keys, key, required=() if partial else keys)
        for k, raw in given.items():
            full = f"{key}.{k}"
            if k in ("thrust_spread", "battery_fade"):
                v = chk.number(full, raw, lo=0.0, hi=1.0, hi_open=True)
            elif k == "motor_time_constant":
                v = None if raw == "robot" else chk.number(full, raw, lo=0.0, lo_open=True,
                                                           expected='a time > 0 s or "robot" (the robot file\'s)')
            elif k == "command_rate_hz":
                v = None if raw == "cascade" else chk.number(full, raw, lo=0.0, lo_open=True,
                                                             expected='a rate > 0 Hz or "cascade" (the cascade\'s own)')
            elif k == "turbulence":
                v = _turbulence(chk, full, raw)
            elif k in ("ground_effect", "hub_drag"):
                v = chk.boolean(full, raw)
            elif k == "height":
                v = chk.number(full, raw, lo=H_MIN_FT * FT, hi=H_MAX_FT * FT,
                               expected=f"a height from {H_MIN_FT * FT:g} to {H_MAX_FT * FT:g} m (10 to 1000 ft, "
                                        "the low-altitude Dryden forms)")
            elif k == "air_density":
                v = chk.number(full, raw, lo=0.0, lo_open=True)
            elif k == "wind_direction_deg":
                v = chk.number(full, raw)
            else:                                                   # bottle_tolerance
                v = chk.number(full, raw, lo=0.0)
            out[(section, k)] = v
    return out


def _turbulence(chk: Checker, key: str, raw):
    """A turbulence level: a name of :data:`TURBULENCE`, or a number, the wind ``W20`` at 20 ft (m/s, > 0) that
    sets the Dryden intensities and the mean wind (0 is ``"none"``): the continuous scale a sweep needs."""
    if isinstance(raw, (int, float)) and not isinstance(raw, bool):
        v = chk.number(key, raw, lo=0.0, expected=f"one of {list(TURBULENCE)} or a wind W20 >= 0 m/s at 20 ft")
        return "none" if v == 0 else v
    return chk.choice(key, raw, TURBULENCE)


def turbulence_w20(turbulence: str | float) -> float:
    """The wind at 20 ft (m/s) of a turbulence level (a name of :data:`TURBULENCE`, or W20 itself); 0 for
    ``"none"``."""
    if isinstance(turbulence, str):
        return 0.0 if turbulence == "none" else INTENSITIES[turbulence]
    return float(turbulence)


def _build(values: dict, name: str, source: str, chk: Checker, where: str = "") -> Conditions:
    c = Conditions(
        name=name, source=source,
        sensing={g: SensorGroup(*(values[("sensing", g, k)] for k in _SENSOR_KEYS)) for g in GROUPS},
        **{k: values[(s, k)] for s, keys in _SECTIONS.items() for k in keys})
    if c.turbulence != "none" and not c.hub_drag:
        chk.fail(f"{where}environment.turbulence", c.turbulence,
                 f'"none" when {where}environment.hub_drag = false (turbulence acts on the hub through its drag)')
    return c


def parse_conditions(text: str, source: str, name: str = "") -> Conditions:
    """Validate a profile file's TOML ``text`` (every key required; errors name ``source``)."""
    chk = Checker(ConditionsError, source)
    values = _validate(parse_toml(text, source, ConditionsError), chk, name)
    return _build(values, name or Path(source).stem, source, chk)


def load_conditions(name_or_file: str, base: Path | None = None, dt: float | None = None,
                    source: str = "--conditions") -> Conditions:
    """A shipped profile (:data:`PROFILES`) or a profile file (relative to ``base``), checked against the plant
    step ``dt`` (s) when given. ``source`` names where the name came from, for a name that is neither."""
    text, src, name = _read_profile(name_or_file, source, base)
    c = parse_conditions(text, src, name)
    if dt is not None:
        c.check(dt)
    return c


def profile_text(name_or_file: str, overrides: dict, source: str = "--conditions") -> str:
    """A complete profile file: the profile ``name_or_file`` (a shipped name or a file) with ``overrides``
    (``{"sensing.position.latency_s": 0.05, "environment.turbulence": 3.0, ...}``) written over its keys,
    validated before it is returned (a sweep writes one per level; comments are not kept)."""
    import json

    text, src, name = _read_profile(name_or_file, source)
    table = parse_toml(text, src, ConditionsError)
    for dotted, value in overrides.items():
        *path, key = dotted.split(".")
        node = table
        for part in path:
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict) or key not in node:
            raise ConditionsError(f"{src}: {dotted}: expected a key of the profile (e.g. sensing.position.latency_s)")
        node[key] = value
    lines = [f"# {name} with " + ", ".join(f"{k} = {v!r}" for k, v in overrides.items())]

    def emit(prefix: str, node: dict) -> None:
        scalars = {k: v for k, v in node.items() if not isinstance(v, dict)}
        if scalars:
            lines.append(f"\n[{prefix}]")
            lines.extend(f"{k} = {json.dumps(v)}" for k, v in scalars.items())
        for k, v in node.items():
            if isinstance(v, dict):
                emit(f"{prefix}.{k}" if prefix else k, v)

    emit("", table)
    out = "\n".join(lines) + "\n"
    parse_conditions(out, f"{src} with {overrides}", name)      # the overrides' values checked as a file's
    return out


def conditions_from_scenario_table(table: dict, chk: Checker, base: Path | None, dt: float) -> Conditions:
    """The ``[conditions]`` section of a scenario file: its ``profile`` (default ``"ideal"``) with the section's
    overrides, checked against the scenario's ``dt``; errors name the scenario file and ``conditions.KEY``."""
    table = chk.table("conditions", table)
    chk.keys(table, ("profile", "sensing", *_SECTIONS), "conditions")
    profile = chk.string("conditions.profile", table.get("profile", "ideal"))
    try:
        text, src, name = _read_profile(profile, f"{chk.source}: conditions.profile", base)
    except ConditionsError as exc:
        raise chk.error(str(exc)) from None
    try:
        base_values = _validate(parse_toml(text, src, ConditionsError), Checker(ConditionsError, src), name)
    except ConditionsError as exc:
        chk.error_at(f"conditions.profile = {profile!r}: {exc}")
    overrides = _validate({k: v for k, v in table.items() if k != "profile"}, chk, name, "conditions.",
                          partial=True)
    c = _build({**base_values, **overrides}, name + ("+overrides" if overrides else ""), chk.source, chk,
               "conditions.")
    try:
        c.check(dt, "conditions.")
    except ConditionsError as exc:
        raise chk.error(str(exc)) from None
    return c


IDEAL = load_conditions("ideal")


def conditions_constants(c: Conditions, seed: int, n_rotors: int) -> dict:
    """The per-run constants of ``c`` for run seed ``seed``: ``thrust_coefficient`` (rotors, 1: each rotor's
    thrust coefficient over the nominal) and ``bottle_offset`` (3, m)."""
    rng = np.random.default_rng([int(seed), STREAM, 0])
    spread = np.clip(rng.standard_normal(n_rotors), -SPREAD_CLIP, SPREAD_CLIP) * c.thrust_spread
    offset = rng.uniform(-1.0, 1.0, 3) * c.bottle_tolerance
    return {"thrust_coefficient": 1.0 + spread, "bottle_offset": offset}


def realise(c: Conditions, seed: int, n: int, dt: float, n_channels: int, n_rotors: int) -> dict:
    """The input series of ``c`` over ``n`` plant steps of ``dt`` s for run seed ``seed``.

    Returns
    -------
    dict
        ``measurement_noise`` (n, channels): white noise plus bias walks per group, to add to the scenario's;
        ``thrust_scale`` (n, rotors): spread times battery fade; ``wind_velocity`` (n, 3), m/s: mean wind plus
        Dryden gusts (zero without turbulence); and the constants of :func:`conditions_constants`.
    """
    out = conditions_constants(c, seed, n_rotors)
    rng = np.random.default_rng([int(seed), STREAM, 1])
    t = np.arange(n) * dt
    noise = np.zeros((n, n_channels))
    for g, sl in group_slices(n_channels).items():
        s, width = c.sensing[g], sl.stop - sl.start
        white = rng.standard_normal((n, width)) * s.noise_std
        walk = np.cumsum(rng.standard_normal((n, width)), axis=0) * (s.bias_walk_std * math.sqrt(dt))
        walk -= walk[0]                                       # the bias starts at 0
        noise[:, sl] = white + walk
    out["measurement_noise"] = noise
    duration = n * dt
    out["thrust_scale"] = out["thrust_coefficient"][None, :] * (1.0 - c.battery_fade * t / duration)[:, None]
    wind = np.zeros((n, 3))
    if c.turbulence != "none":
        scales = dryden_scales(turbulence_w20(c.turbulence), c.height)
        gust = dryden_series(n, dt, scales, rng)
        a = math.radians(c.wind_direction_deg)
        along, across = np.array([math.cos(a), math.sin(a), 0.0]), np.array([-math.sin(a), math.cos(a), 0.0])
        wind = ((scales.airspeed + gust[:, 0])[:, None] * along + gust[:, 1][:, None] * across
                + gust[:, 2][:, None] * np.array([0.0, 0.0, 1.0]))
    out["wind_velocity"] = wind
    return out
