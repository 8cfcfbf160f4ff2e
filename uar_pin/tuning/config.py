"""The tuning config: which steps each loop is tuned on, the Eq. 41 weights, the search box, the optimizers.

:func:`config_text` (printed by ``uar tune --print-config``) holds every
key with its unit and meaning: :data:`DEFAULT_CONFIG` with the arm loop's
channels, duration and steps from the robot description (``Robot.arm_tuning``:
its robot file's ``[arm.tuning]``, :mod:`uar_pin.robot.armtuning`). A user's
file needs only the keys it changes and is read over the defaults by
:func:`load_config` / :func:`parse_config` into a frozen
:class:`TuningConfig`. Unknown keys, wrong types and impossible values
are refused with one line naming the file, the key, the value and what was
expected (:mod:`uar_pin.core.config`). The cost itself and the search space are
in :mod:`uar_pin.tuning.cost`.
"""

from __future__ import annotations

import json

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..control.gains import CHANNELS, LOOPS
from ..control.kinds import KIND_NAMES, controller_kind
from ..core.config import Checker, parse_toml, read_text
from ..core.errors import UarError
from ..robot.params import default_params
from ..robot.robotfile import paper_robot_spec
from ..scenario.spec import Step
from ..sim.plant import channel_hover_pose

__all__ = ["TuningError", "DEFAULT_CONFIG", "BOX_KEYS", "TuningConfig", "LoopConfig", "MissionCostConfig", "TuneStep",
           "parse_config", "config_text",
           "load_config", "print_config"]


class TuningError(UarError):
    """An invalid tuning config or tuning request; the message names file, key, value and what was expected."""


# every key but the arm loop's channels, duration and steps, which are the robot's (config_text writes them in)
DEFAULT_CONFIG = '''\
# uar-pin tuning config: uar tune --loop attitude|position|arm --out DIR [--config FILE]
# SI units: m, rad, s, N, N m. A file needs only the keys it changes; a [[LOOP.steps]] list, when
# given, replaces that loop's default steps.
#
# Cost of one gain set (Eq. 41), summed over the loop's reference steps k, each on its own clock
# t' = t - t_k over its window [t_k, t_(k+1)) (the last one until `duration`):
#     F = sum_k  c1 int t'|e| dt'  +  c2 int u^2 dt'  +  c3 t_s  +  c4 o_s
# e: tracking error of every channel of the loop (m or rad); u: the input every channel of the loop
# applied (after saturation; N on x y z, N m on the angles and joints) minus its hover value;
# t_s: settling time of the stepped channel (s); o_s: its overshoot (% of the step size).
# Units of the weights: c1 1/(m s^2) or 1/(rad s^2), c2 1/(N^2 s) or 1/(N^2 m^2 s), c3 1/s, c4 1/%.

[cost]
band = 0.02                 # settling band, fraction of the step size
unsettled_penalty = 10.0    # added per step not settled by the end of its window (t_s = the window)
diverged_cost = 1.0e6       # a rollout leaving the plant's bounds at t_div costs this x (2 - t_div / duration)

[mission]                   # the robust cost (uar tune --cost mission; uar_pin.tuning.mission_cost):
file = ""                   # mission TOML ("" = the built-in mission); any scenario file with a [mission] section
conditions = "lab"          # flight conditions during tuning: "ideal", "lab", "outdoor" or a profile file
trials = 4                  # K: Monte-Carlo trials every gain set flies (the same K for all: common random numbers)
trial_seed = 1000           # their draws: trial i from default_rng([trial_seed, i]) (fly the check on other seeds)
montecarlo = ""             # Monte-Carlo config whose draw ranges the trials use ("" = uar montecarlo's defaults)
position_scale = 0.01       # m: an RMSE of this much on x, y, z scores 1
angle_scale_deg = 1.0       # deg: an RMSE of this much on an angle or joint scores 1
attitude_weight = 0.3       # weight of the attitude loop's mean score beside the position loop's (1): an end
arm_weight = 0.3            # effector ~0.2 m from the hub moves ~0.35 cm per degree of attitude or joint error
margin_weight = 0.0         # weight of the criteria's margins: mean (measure / bound)^2 of grasp, release, landing
                            # height and speed, tilt -- near-misses of trials that passed (0: off)
batch = 16                  # rollouts per compiled batch (two threads of 8 SIMD lanes)

[abc]                       # artificial bee colony (Karaboga)
food_sources = 40           # SN: employed bees = onlookers = food sources; a cycle is 2 SN evaluations
limit = 40                  # failed trials after which a food source is abandoned (one scout per cycle)
start_from_defaults = true  # food source 0 starts at the default gains (the others uniform in the box)

[cmaes]                     # the peer: CMA-ES (package cmaes), on the same cost and box
population = 0              # lambda; 0 = the package's default 4 + floor(3 ln D)
sigma = 0.25                # initial step size, fraction of the (log-scaled) box; mean = the default gains

# ---- one table per loop: scenario, weights, search box -----------------------------------------
# channels: which of the loop's channels are tuned (the others, and the other loops, keep defaults).
# Box, per tuned channel, as factors: LADRC wc (x default wc), wo_ratio (wo / wc), b0 (x nominal b0);
# PID kp, ki, kd (x the bandwidth-matched default; tf stays at its default 1 / (10 wc)); geometric SE(3) the same
# (its gains are the PID's per channel, k_x/k_R, integral, k_v/k_Omega: uar_pin.control.geometric).

[attitude]
channels = ["yaw", "pitch", "roll"]
duration = 5.0              # s
position_hold = "z"         # "z": altitude hold only, attitude references straight from the steps (Fig. 7)
c1 = 100.0
c2 = 1.0
c3 = 1.0
c4 = 0.1
measurement_std = 0.0       # m, rad: white noise on every measured coordinate (the same sequence for all gains)
input_variance = 0.0        # N^2, (N m)^2: white noise on the thrust and body torques
noise_seed = 0              # without noise nothing penalises a fast observer: wo / wc ends at its upper bound;
                            # measurement_std = 0.001 makes the observer's noise cost part of c2's effort term
ladrc = { wc = [0.3, 3.0], wo_ratio = [2.0, 30.0], b0 = [0.5, 2.0] }
pid = { kp = [0.25, 4.0], ki = [0.25, 4.0], kd = [0.25, 4.0] }
geometric = { kp = [0.25, 4.0], ki = [0.25, 4.0], kd = [0.25, 4.0] }

[[attitude.steps]]
channel = "roll"            # one of the loop's channels
time = 0.25                 # s
value = 0.2                 # m or rad, absolute reference from `time` on

[[attitude.steps]]
channel = "pitch"
time = 1.75
value = -0.2

[[attitude.steps]]
channel = "yaw"
time = 3.25
value = 0.3

[position]
channels = ["x", "y", "z"]
duration = 12.0
position_hold = "xyz"       # hold x, y, z: the position loop commands pitch and roll
c1 = 10.0
c2 = 0.01
c3 = 1.0
c4 = 0.1
measurement_std = 0.0
input_variance = 0.0
noise_seed = 0
ladrc = { wc = [0.3, 3.0], wo_ratio = [2.0, 30.0], b0 = [0.5, 2.0] }
pid = { kp = [0.25, 4.0], ki = [0.25, 4.0], kd = [0.25, 4.0] }
geometric = { kp = [0.25, 4.0], ki = [0.25, 4.0], kd = [0.25, 4.0] }

[[position.steps]]
channel = "x"
time = 0.5
value = 1.0

[[position.steps]]
channel = "y"
time = 4.5
value = 1.0

[[position.steps]]
channel = "z"
time = 8.5
value = 1.5

[arm]
position_hold = "xyz"       # the vehicle holds its position while the arm moves
c1 = 100.0
c2 = 10.0
c3 = 1.0
c4 = 0.1
measurement_std = 0.0
input_variance = 0.0
noise_seed = 0
ladrc = { wc = [0.3, 3.0], wo_ratio = [2.0, 30.0], b0 = [0.5, 2.0] }
pid = { kp = [0.25, 4.0], ki = [0.25, 4.0], kd = [0.25, 4.0] }
geometric = { kp = [0.25, 4.0], ki = [0.25, 4.0], kd = [0.25, 4.0] }
'''

# the factors a tuner moves, per controller kind (each kind's tuning_keys)
BOX_KEYS = {name: controller_kind(name).tuning_keys for name in KIND_NAMES}


def config_text(robot=None) -> str:
    """The default tuning config for ``robot`` (default: the paper's): :data:`DEFAULT_CONFIG` with ``[arm]``'s
    channels, duration and steps the robot's (:func:`_arm_scenario`) -- what :func:`parse_config` gives it
    without a file."""
    arm = _arm_scenario(robot)
    head, keys = DEFAULT_CONFIG.split("\n[arm]\n")
    steps = "".join(f"\n[[arm.steps]]\nchannel = {json.dumps(st['channel'])}\ntime = {float(st['time'])!r}\n"
                    f"value = {float(st['value'])!r}\n" for st in arm["steps"])
    return (f"{head}\n[arm]\nchannels = {json.dumps(arm['channels'])}\nduration = {float(arm['duration'])!r}\n"
            f"{keys.rstrip()}\n{steps}")


def print_config(robot=None) -> str:
    """Print the default tuning config for ``robot`` (every key, with its unit and meaning; :func:`config_text`)
    and return it."""
    text = config_text(robot)
    print(text, end="")
    return text


TuneStep = Step  # a reference step of a tuning scenario is a scenario's reference step


@dataclass(frozen=True)
class LoopConfig:
    """One loop's tuning scenario, weights and search box (see :data:`DEFAULT_CONFIG`)."""

    name: str
    channels: tuple
    duration: float
    position_hold: str
    weights: tuple          # c1, c2, c3, c4
    measurement_std: float
    input_variance: float
    noise_seed: int
    box: dict               # {"ladrc": {"wc": (lo, hi), ...}, "pid": {...}}
    steps: tuple


@dataclass(frozen=True)
class MissionCostConfig:
    """The mission cost's settings (``[mission]`` of :data:`DEFAULT_CONFIG`; :mod:`uar_pin.tuning.mission_cost`)."""

    file: str               # mission TOML, "" for the built-in mission
    conditions: str         # profile name or file, "" for the mission's own [conditions]
    trials: int             # K >= 1
    trial_seed: int
    montecarlo: str         # Monte-Carlo config file, "" for the defaults
    position_scale: float   # m
    angle_scale: float      # rad
    attitude_weight: float
    arm_weight: float
    margin_weight: float
    batch: int


@dataclass(frozen=True)
class TuningConfig:
    """A validated tuning config."""

    source: str
    text: str
    band: float
    unsettled_penalty: float
    diverged_cost: float
    food_sources: int
    limit: int
    start_from_defaults: bool
    cmaes_population: int
    cmaes_sigma: float
    loops: dict = field(default_factory=dict)
    mission: MissionCostConfig | None = None


_DEFAULT_TABLE = parse_toml(DEFAULT_CONFIG, "<default tuning config>", TuningError)
_LOOP_KEYS = ("channels", "duration", "position_hold", "c1", "c2", "c3", "c4", "measurement_std",
              "input_variance", "noise_seed", *KIND_NAMES, "steps")


def _arm_scenario(robot) -> dict:
    """The arm loop's default channels (the joints its steps move, in the arm's order), duration and steps, in the
    config's layout: the robot description's (``robot.arm_tuning``; without a robot the paper's, from its
    parameter file)."""
    tuning = robot.arm_tuning if robot is not None else paper_robot_spec(default_params()).arm_tuning
    arm = robot.loops["arm"] if robot is not None else LOOPS["arm"]
    return {"channels": [c for c in arm if c in tuning.joints], "duration": tuning.duration,
            "steps": [{"channel": s.joint, "time": s.time, "value": s.value} for s in tuning.steps]}


def parse_config(text: str | None = None, source: str = "<tuning config>", robot=None) -> TuningConfig:
    """Validate tuning-config TOML ``text`` over the defaults (``None``: the defaults); errors name ``source``.

    Parameters
    ----------
    text : str, optional
        TOML in the layout of :func:`config_text`; only the keys it changes are needed.
    source : str
        The file's name, first in every message.
    robot : Robot, optional
        The robot tuned (default: the paper's): its loops' channels, and the arm loop's default channels,
        duration and steps (``robot.arm_tuning``).

    Returns
    -------
    TuningConfig

    Raises
    ------
    TuningError
        Bad TOML, an unknown section or key, or a bad value.
    """
    chk = Checker(TuningError, source)
    user = {} if text is None else parse_toml(text, source, TuningError)   # None: the defaults alone
    text = config_text(robot) if text is None else text
    loops_of = robot.loops if robot is not None else LOOPS
    channels_of = robot.channels if robot is not None else CHANNELS
    sections = ("cost", "mission", "abc", "cmaes", *LOOPS)
    chk.keys(user, sections, section="section (an unknown loop)")
    merged = {}
    for sec in sections:
        given = chk.table(sec, user.get(sec, {}))
        chk.keys(given, _LOOP_KEYS if sec in LOOPS else tuple(_DEFAULT_TABLE[sec]), sec)
        defaults = dict(_DEFAULT_TABLE[sec])
        if sec == "arm":
            defaults.update(_arm_scenario(robot))          # the robot's joints and steps
        merged[sec] = {**defaults, **given}

    cost, abc, cma = merged["cost"], merged["abc"], merged["cmaes"]
    band = chk.number("cost.band", cost["band"], lo=0.0, lo_open=True, hi=1.0, hi_open=True,
                      expected="a fraction in (0, 1)")
    unsettled = chk.number("cost.unsettled_penalty", cost["unsettled_penalty"], lo=0.0)
    diverged = chk.number("cost.diverged_cost", cost["diverged_cost"], lo=0.0, lo_open=True,
                          expected="a finite number > 0")
    sn = chk.integer("abc.food_sources", abc["food_sources"], lo=2,
                     expected="an integer >= 2 (a neighbour needs a partner)")
    limit = chk.integer("abc.limit", abc["limit"], lo=1)
    start_from_defaults = chk.boolean("abc.start_from_defaults", abc["start_from_defaults"])
    population = "0 (the package's default) or an integer >= 2"
    pop = chk.integer("cmaes.population", cma["population"], lo=0, expected=population)
    if pop == 1:
        chk.fail("cmaes.population", pop, population)
    sigma = chk.number("cmaes.sigma", cma["sigma"], lo=0.0, lo_open=True, hi=1.0,
                       expected="a fraction of the box in (0, 1]")

    mission = _mission_config(chk, merged["mission"], source)
    loops = {}
    for name, chans in loops_of.items():
        sec = merged[name]
        k = name
        given = sec["channels"]
        if not isinstance(given, list) or not given or not all(isinstance(c, str) for c in given):
            chk.fail(f"{k}.channels", given, f"a non-empty list of the {name} loop's channels {list(chans)}")
        for c in given:
            if c not in chans:
                chk.fail(f"{k}.channels", given, f"channels of the {name} loop: {list(chans)} ({c!r} is not one)")
        if len(set(given)) != len(given):
            chk.fail(f"{k}.channels", given, "each channel once")
        duration = chk.number(f"{k}.duration", sec["duration"], lo=0.0, lo_open=True, hi=600.0,
                              expected="a duration in (0, 600] s")
        hold = chk.choice(f"{k}.position_hold", sec["position_hold"], ("xyz", "z"), expected="'xyz' or 'z'")
        weights = tuple(chk.number(f"{k}.{c}", sec[c], lo=0.0, expected="a weight >= 0 (finite)")
                        for c in ("c1", "c2", "c3", "c4"))
        mstd = chk.number(f"{k}.measurement_std", sec["measurement_std"], lo=0.0)
        ivar = chk.number(f"{k}.input_variance", sec["input_variance"], lo=0.0)
        nseed = chk.integer(f"{k}.noise_seed", sec["noise_seed"], lo=0)
        box = {}
        for kind, keys in BOX_KEYS.items():
            given_box = chk.keys(chk.table(f"{k}.{kind}", sec[kind]), keys, f"{k}.{kind}")
            table = {**_DEFAULT_TABLE[name][kind], **given_box}
            box[kind] = {key: chk.interval(f"{k}.{kind}.{key}", table[key], lo=0.0, lo_open=True,
                                           names=("lower", "upper"), noun="factors") for key in keys}
        steps = []
        for i, st in enumerate(chk.tables(f"{k}.steps", sec["steps"], nonempty=True)):
            where = f"{k}.steps[{i}]"
            chk.keys(st, ("channel", "time", "value"), where, required=("channel", "time", "value"))
            channel = chk.choice(f"{where}.channel", st["channel"], chans,
                                 expected=f"one of the {name} loop's channels {list(chans)}")
            t = chk.number(f"{where}.time", st["time"], lo=0.0, hi=duration, hi_open=True,
                           expected=f"a time in [0, {k}.duration = {duration:g}) s")
            steps.append(TuneStep(channel, t, chk.number(f"{where}.value", st["value"])))
        times = [s.time for s in steps]
        if sorted(times) != times or len(set(times)) != len(times):
            chk.fail(f"{k}.steps", times, "strictly increasing times (one step at a time, in order)")
        ref = channel_hover_pose(channels_of)   # the hover start until a step
        for i, s in enumerate(steps):
            j = channels_of.index(s.channel)
            if abs(s.value - ref[j]) < 1e-9:
                chk.fail(f"{k}.steps[{i}].value", s.value, f"a change of {s.channel}'s reference (it is already "
                                                           f"{ref[j]:g} before the step)")
            ref[j] = s.value
        loops[name] = LoopConfig(name=name, channels=tuple(given), duration=duration, position_hold=hold,
                                 weights=weights, measurement_std=mstd, input_variance=ivar, noise_seed=nseed,
                                 box=box, steps=tuple(steps))
    return TuningConfig(source=source, text=text, band=band, unsettled_penalty=unsettled, diverged_cost=diverged,
                        food_sources=sn, limit=limit, start_from_defaults=start_from_defaults,
                        cmaes_population=pop, cmaes_sigma=sigma, loops=loops, mission=mission)


def _mission_config(chk: Checker, sec: dict, source: str) -> MissionCostConfig:
    """The ``[mission]`` table, checked; its files relative to the config's folder (a profile name stays a name)."""
    def rel(key, value):
        value = chk.string(f"mission.{key}", value)
        if value and not Path(value).is_absolute() and (key != "conditions" or value.endswith(".toml")) \
                and Path(source).parent.is_dir() and not source.startswith("<"):
            value = str(Path(source).parent / value)
        return value

    return MissionCostConfig(
        file=rel("file", sec["file"]), conditions=rel("conditions", sec["conditions"]),
        trials=chk.integer("mission.trials", sec["trials"], lo=1, expected="a number of trials >= 1"),
        trial_seed=chk.integer("mission.trial_seed", sec["trial_seed"], lo=0),
        montecarlo=rel("montecarlo", sec["montecarlo"]),
        position_scale=chk.number("mission.position_scale", sec["position_scale"], lo=0.0, lo_open=True,
                                  expected="a length > 0 (m)"),
        angle_scale=float(np.radians(chk.number("mission.angle_scale_deg", sec["angle_scale_deg"], lo=0.0,
                                                lo_open=True, expected="an angle > 0 (deg)"))),
        attitude_weight=chk.number("mission.attitude_weight", sec["attitude_weight"], lo=0.0),
        arm_weight=chk.number("mission.arm_weight", sec["arm_weight"], lo=0.0),
        margin_weight=chk.number("mission.margin_weight", sec["margin_weight"], lo=0.0),
        batch=chk.integer("mission.batch", sec["batch"], lo=1))


def load_config(path: str | Path | None, robot=None) -> TuningConfig:
    """Read and validate a tuning config file (``None``: the defaults) for ``robot`` (default: the paper's)."""
    if path is None:
        return parse_config(None, "<default tuning config>", robot)
    return parse_config(read_text(path, "tuning config", TuningError), str(path), robot)
