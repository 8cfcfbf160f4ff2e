"""Every bad input gets one clear line (issue 11, item 8): a table of bad inputs across every command.

Each row is ``(argv, files, code, words)``: the command line, the files the case writes in a fresh folder
(name -> text, bytes, or ``DIR`` for a folder), the exit status it must end with and the words its message
must contain. For every row: the exit status; the words; for status 1 exactly one line on stderr,
``uar: error: ...``, and for status 2 argparse's usage and error lines naming the option; no traceback; and
nothing left behind in the folder but the files the case wrote (no empty result folder, no half-written
output). The rows run in-process (``uar_pin.cli.main``) in that folder, and each is rejected before any
compile or simulation, so the whole table takes seconds.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from conftest import REPO
from uar_pin.cli import main
from uar_pin.jobs.montecarlo import MC_CONFIG
from uar_pin.scenario.spec import DEFAULT_CONFIG as SCENARIO
from uar_pin.tuning.config import DEFAULT_CONFIG as TUNING

DIR = object()           # in a case's files: a folder instead of a file
NOT_UTF8 = b"\xff\xfe\x00\x81 not text \x80"

QUAD_TOML = (REPO / "urdf" / "quad_arm1.toml").read_text()
QUAD_URDF = (REPO / "urdf" / "quad_arm1.urdf").read_text()
UAR_URDF = (REPO / "urdf" / "uar.urdf").read_text()
PARAMS = (REPO / "uar_pin" / "robot" / "data" / "uar_params.toml").read_text()


def sub(text: str, old: str, new: str) -> str:
    """``text`` with the first ``old`` replaced by ``new`` (which must be there: a row never tests nothing)."""
    assert old in text, old
    return text.replace(old, new, 1)


def drop(text: str, pattern: str) -> str:
    """``text`` without the first match of the regular expression ``pattern``."""
    new, n = re.subn(pattern, "", text, count=1, flags=re.S)
    assert n == 1, pattern
    return new


CASES: dict[str, tuple] = {}


def case(name: str, argv, files, code: int, *words: str) -> None:
    assert name not in CASES, name
    CASES[name] = (list(argv), dict(files), code, words)


def robot_case(name, toml, code, *words, urdf=QUAD_URDF, argv=("model", "--robot", "r.toml")):
    """A robot file ``toml`` beside the URDF ``urdf`` (as quad_arm1.urdf), checked by ``argv``."""
    case(name, argv, {"r.toml": toml, "quad_arm1.urdf": urdf}, code, *words)


def urdf_case(name, urdf, code, *words):
    """quad_arm1's robot file beside the URDF ``urdf``, checked by ``uar model --robot``."""
    robot_case(name, QUAD_TOML, code, *words, urdf=urdf)


# ---- usage errors (exit 2): argparse's usage line and one error line naming the option --------------------
S = {"s.toml": SCENARIO}                      # a good scenario, for rows whose fault is elsewhere
TUNE = ("tune", "--loop", "attitude", "--out", "o")
MC = ("montecarlo", "--out", "o")
EMB = ("codegen", "--embedded", "--out", "o")

case("no command", [], {}, 2, "required", "command")
case("unknown command", ["fly"], {}, 2, "invalid choice", "fly")
case("unknown option", ["simulate", "s.toml", "--out", "o", "--fast"], S, 2, "unrecognized arguments", "--fast")
case("model bad root", ["model", "--root", "sideways"], {}, 2, "--root", "sideways")
case("model robot and urdf", ["model", "--robot", "r.toml", "x.urdf"], {}, 2, "--robot", "no URDF argument")
case("model robot and params", ["model", "--robot", "r.toml", "--params", "p.toml"], {}, 2, "--robot", "--params")
case("simulate nothing", ["simulate"], {}, 2, "config", "--out")
case("simulate no out", ["simulate", "s.toml"], S, 2, "required", "--out")
case("tune no loop", ["tune", "--out", "o"], {}, 2, "required", "--loop")
case("tune no out", ["tune", "--loop", "arm"], {}, 2, "required", "--out")
case("tune bad loop", ["tune", "--loop", "yaw", "--out", "o"], {}, 2, "--loop", "yaw")
case("tune budget 0", [*TUNE, "--budget", "0"], {}, 2, "--budget", "an integer >= 1")
case("tune budget text", [*TUNE, "--budget", "many"], {}, 2, "--budget", "'many'")
case("tune budget float", [*TUNE, "--budget", "1.5"], {}, 2, "--budget", "an integer")
case("tune seed negative", [*TUNE, "--seed", "-1"], {}, 2, "--seed", "an integer >= 0")
case("tune bad controller", [*TUNE, "--controller", "mpc"], {}, 2, "--controller", "mpc")
case("tune bad optimizer", [*TUNE, "--optimizer", "pso"], {}, 2, "--optimizer", "pso")
case("tune config without value", [*TUNE, "--config"], {}, 2, "--config", "expected one argument")
case("montecarlo no out", ["montecarlo"], {}, 2, "required", "--out")
case("montecarlo trials 0", [*MC, "--trials", "0"], {}, 2, "--trials", "an integer >= 1")
case("montecarlo trials text", [*MC, "--trials", "ten"], {}, 2, "--trials", "'ten'")
case("montecarlo workers -2", [*MC, "--workers", "-2"], {}, 2, "--workers", "an integer >= 1")
case("montecarlo workers 0", [*MC, "--workers", "0"], {}, 2, "--workers", "an integer >= 1")
case("montecarlo bad controller", [*MC, "--controller", "lqr"], {}, 2, "--controller", "lqr")
case("mission bad controller", ["mission", "--controller", "lqr"], {}, 2, "--controller", "lqr")
case("mission unknown option", ["mission", "--gif"], {}, 2, "unrecognized arguments", "--gif")
case("mission bad replay", ["mission", "--replay", "mp4"], {}, 2, "--replay", "mp4")
case("simulate bad replay", ["simulate", "s.toml", "--out", "o", "--replay", "video"], S, 2, "--replay", "video")
case("montecarlo replay trial negative", [*MC, "--replay-trial", "-1"], {}, 2, "--replay-trial", "an integer >= 0")
case("montecarlo replay trial past the trials", [*MC, "--trials", "2", "--replay-trial", "2"], {}, 1,
     "--replay-trial = 2", "from 0 to 1")
case("codegen no out", ["codegen"], {}, 2, "required", "--out")
case("codegen dt negative", ["codegen", "--out", "o", "--dt", "-0.001"], {}, 2, "--dt", "a finite time > 0 s")
case("embedded dt negative", [*EMB, "--dt", "-0.001"], {}, 2, "--dt", "a finite time > 0 s")
case("codegen dt 0", ["codegen", "--out", "o", "--dt", "0"], {}, 2, "--dt", "a finite time > 0 s")
case("codegen dt nan", ["codegen", "--out", "o", "--dt", "nan"], {}, 2, "--dt", "'nan'")
case("codegen dt inf", ["codegen", "--out", "o", "--dt", "inf"], {}, 2, "--dt", "'inf'")
case("codegen dt text", ["codegen", "--out", "o", "--dt", "1ms"], {}, 2, "--dt", "'1ms'")
case("embedded bad precision", [*EMB, "--precision", "half"], {}, 2, "--precision", "half")
case("embedded bad kind", [*EMB, "--kind", "mpc"], {}, 2, "--kind", "mpc")
case("bench steps 0", ["bench", "--steps", "0"], {}, 2, "--steps", "an integer >= 1")
case("bench steps negative", ["bench", "--steps", "-5"], {}, 2, "--steps", "an integer >= 1")
case("bench steps exponent", ["bench", "--steps", "1e3"], {}, 2, "--steps", "'1e3'")
case("bench repeats 0", ["bench", "--repeats", "0"], {}, 2, "--repeats", "an integer >= 1")
case("bench repeats nan", ["bench", "--repeats", "nan"], {}, 2, "--repeats", "'nan'")
case("bench robot without value", ["bench", "--robot"], {}, 2, "--robot", "expected one argument")
case("analyze no out", ["analyze"], {}, 2, "required", "--out")
case("analyze unknown kind", ["analyze", "--out", "o", "--kind", "mpc"], {}, 2, "--kind", "invalid choice", "mpc")
case("analyze gains without value", ["analyze", "--out", "o", "--gains"], {}, 2, "--gains", "expected one argument")
case("analyze delay negative", ["analyze", "--out", "o", "--delay", "-1"], {}, 2, "--delay", "an integer >= 0")
case("analyze delay fractional", ["analyze", "--out", "o", "--delay", "0.5"], {}, 2, "--delay", "'0.5'")

# ---- output locations (exit 1, before any work) ---------------------------------------------------------
LONG = "n" * 300
F = {"f": "a file\n"}
case("simulate out is a file", ["simulate", "s.toml", "--out", "f"], {**S, **F}, 1, "--out = 'f'", "expected a folder")
case("simulate out under a file", ["simulate", "s.toml", "--out", "f/o"], {**S, **F}, 1, "--out", "f is a file")
case("simulate out too long", ["simulate", "s.toml", "--out", LONG], S, 1, "--out", "at most", "bytes")
case("simulate out empty", ["simulate", "s.toml", "--out", ""], S, 1, "--out = ''", "expected a folder")
case("mission out is a file", ["mission", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("mission out under a file", ["mission", "--out", "f/deep/o"], F, 1, "--out", "f is a file")
case("tune out is a file", ["tune", "--loop", "attitude", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("tune out too long", ["tune", "--loop", "attitude", "--out", f"o/{LONG}"], {}, 1, "--out", "at most")
case("montecarlo out is a file", ["montecarlo", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("montecarlo out under a file", ["montecarlo", "--out", "f/o"], F, 1, "--out", "f is a file")
case("codegen out is a file", ["codegen", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("embedded out under a file", ["codegen", "--embedded", "--out", "f/o"], F, 1, "--out", "f is a file")
case("analyze out is a file", ["analyze", "--out", "f"], F, 1, "--out = 'f'", "expected a folder")
case("analyze out under a file", ["analyze", "--out", "f/o"], F, 1, "--out", "f is a file")
case("bench json is a folder", ["bench", "--json", "d"], {"d": DIR}, 1, "--json = 'd'", "expected a file")
case("bench json under a file", ["bench", "--json", "f/b.json"], F, 1, "--json", "f is a file")
case("bench json empty", ["bench", "--json", ""], {}, 1, "--json = ''", "expected a file name")
case("write-urdf is a folder", ["model", "--write-urdf", "d"], {"d": DIR}, 1, "--write-urdf = 'd'", "expected a file")
case("write-urdf under a file", ["model", "--write-urdf", "f/u.urdf"], F, 1, "--write-urdf", "f is a file")
case("write-robot is a folder", ["model", "--write-robot", "d"], {"d": DIR}, 1, "--write-robot = 'd'", "expected a file")
case("write-robot too long", ["model", "--write-robot", LONG + ".toml"], {}, 1, "--write-robot", "at most")

# ---- files that cannot be read, in every format (exit 1) -------------------------------------------------
READERS = {   # format: (argv with FILE where the file goes, the words of its kind)
    "scenario": (["simulate", "FILE", "--out", "o"], "scenario"),
    "mission": (["mission", "--config", "FILE", "--out", "o"], "mission"),
    "tuning config": ([*TUNE, "--config", "FILE"], "tuning config"),
    "Monte-Carlo config": ([*MC, "--config", "FILE"], "Monte-Carlo config"),
    "gains": ([*EMB, "--gains", "FILE"], "gains file"),
    "gains (analyze)": (["analyze", "--out", "o", "--gains", "FILE"], "gains file"),
    "parameters": (["model", "--params", "FILE"], "parameter"),
    "robot file": (["model", "--robot", "FILE"], "robot file"),
    "URDF": (["model", "FILE"], "URDF"),
}
for fmt, (argv, what) in READERS.items():
    def at(name):
        return [name if a == "FILE" else a for a in argv]
    case(f"{fmt}: missing", at("nope.toml"), {}, 1, "nope.toml", "No such file")
    case(f"{fmt}: a folder", at("d"), {"d": DIR}, 1, "d: ", "directory")
    case(f"{fmt}: not UTF-8", at("b.toml"), {"b.toml": NOT_UTF8}, 1, "b.toml: ", "not UTF-8")
    if fmt == "URDF":
        case(f"{fmt}: not XML", at("b.urdf"), {"b.urdf": "<robot><link name='a'>"}, 1, "b.urdf: ", "XML")
    else:
        case(f"{fmt}: invalid TOML", at("b.toml"), {"b.toml": "[sim\nx = = 1\n"}, 1, "b.toml: ", "not valid TOML")
for cmd in (["simulate", "s.toml", "--out", "o"], ["mission"], [*TUNE], [*MC], ["codegen", "--out", "o"], ["bench"],
            ["analyze", "--out", "o"]):
    case(f"{cmd[0]} robot file missing", [*cmd, "--robot", "nope.toml"], S, 1, "nope.toml", "robot file")



# ---- scenario files (uar simulate): sections, keys, types, NaN/inf, ranges, events after the end ---------
def scenario_case(name, text, *words, extra=None):
    case(f"scenario: {name}", ["simulate", "s.toml", "--out", "o"], {"s.toml": text, **(extra or {})}, 1,
         "s.toml: ", *words)


SHORT = sub(SCENARIO, "duration = 10.0", "duration = 2.0")
scenario_case("unknown section", SCENARIO + "\n[simulation]\ndt = 0.001\n", "simulation")
scenario_case("unknown key", sub(SCENARIO, "dt = 0.001", "dtt = 0.001"), "dtt")
scenario_case("top-level key", "dt = 0.001\n" + SCENARIO, "dt")
scenario_case("section as a value", "sim = 3\n", "sim")
scenario_case("dt text", sub(SCENARIO, "dt = 0.001", 'dt = "fast"'), "sim.dt")
scenario_case("dt nan", sub(SCENARIO, "dt = 0.001", "dt = nan"), "sim.dt = nan")
scenario_case("dt negative", sub(SCENARIO, "dt = 0.001", "dt = -0.001"), "sim.dt = -0.001")
scenario_case("duration inf", sub(SCENARIO, "duration = 10.0", "duration = inf"), "sim.duration = inf")
scenario_case("duration negative", sub(SCENARIO, "duration = 10.0", "duration = -1.0"), "sim.duration")
scenario_case("duration too long for memory", sub(SCENARIO, "duration = 10.0", "duration = 1e9"), "memory")
scenario_case("seed float", sub(SCENARIO, "seed = 0 ", "seed = 1.5 "), "sim.seed = 1.5")
scenario_case("seed negative", sub(SCENARIO, "seed = 0 ", "seed = -3 "), "sim.seed = -3")
scenario_case("controller kind", sub(SCENARIO, 'kind = "ladrc"', 'kind = "mpc"'), "controller.kind", "mpc")
scenario_case("position_hold", sub(SCENARIO, 'position_hold = "xyz"', 'position_hold = "xy"'),
              "controller.position_hold")
scenario_case("observer_lag", sub(SCENARIO, 'observer_lag = false', 'observer_lag = "yes"'),
              "controller.observer_lag")
scenario_case("gains missing", sub(SCENARIO, 'gains = ""', 'gains = "g.toml"'), "g.toml")
scenario_case("gains bad", sub(SCENARIO, 'gains = ""', 'gains = "g.toml"'), "g.toml", "wc = -1",
              extra={"g.toml": 'kind = "ladrc"\n[x]\nwc = -1.0\n'})
scenario_case("robot file missing", sub(SCENARIO, 'file = ""', 'file = "r.toml"'), "r.toml")
scenario_case("initial unknown channel", sub(SCENARIO, "# z = 1.0", "q = 1.0"), "initial", "q")
scenario_case("initial nan", sub(SCENARIO, "# z = 1.0", "z = nan"), "initial.z = nan")
scenario_case("initial text", sub(SCENARIO, "# z = 1.0", 'z = "high"'), "initial.z")
scenario_case("mass scale 0", sub(SCENARIO, "mass_scale = 1.0", "mass_scale = 0.0"), "vehicle.mass_scale = 0")
scenario_case("inertia scale negative", sub(SCENARIO, "inertia_scale = 1.0", "inertia_scale = -1.0"),
              "vehicle.inertia_scale")
scenario_case("payload mass negative", sub(SCENARIO, "mass = 0.0 ", "mass = -0.1 "), "payload.mass = -0.1")
scenario_case("release before grasp", sub(sub(SCENARIO, "grasp_time = inf", "grasp_time = 5.0"),
                                          "release_time = inf", "release_time = 2.0"), "release_time")
scenario_case("grasp after the end", sub(sub(SHORT, "mass = 0.0 ", "mass = 0.3 "), "grasp_time = inf",
                                         "grasp_time = 5.0"), "payload.grasp_time = 5", "end of the run")
scenario_case("input variance negative", sub(SCENARIO, "input_variance = 0.0 ", "input_variance = -1.0 "),
              "noise.input_variance")
scenario_case("measurement std nan", sub(SCENARIO, "measurement_std = 0.0", "measurement_std = nan"),
              "noise.measurement_std = nan")
scenario_case("arm variance inf", sub(SCENARIO, "arm_input_variance = 0.0", "arm_input_variance = inf"),
              "noise.arm_input_variance = inf")
scenario_case("wind two numbers", sub(SCENARIO, "force = [0.0, 0.0, 0.0]", "force = [0.0, 0.0]"), "wind.force")
scenario_case("wind inf", sub(SCENARIO, "force = [0.0, 0.0, 0.0]", "force = [0.0, 0.0, inf]"), "wind.force")
STEP = '\n[[reference.steps]]\nchannel = "{c}"\ntime = {t}\nvalue = {v}\n'
scenario_case("step channel", SCENARIO + STEP.format(c="w", t=1.0, v=0.2), "reference.steps[0].channel", "w")
scenario_case("step after the end", SHORT + STEP.format(c="roll", t=5.0, v=0.2), "reference.steps[0].time = 5",
              "end of the run")
scenario_case("step value nan", SCENARIO + STEP.format(c="roll", t=1.0, v="nan"), "reference.steps[0].value = nan")
scenario_case("step time negative", SCENARIO + STEP.format(c="roll", t=-1.0, v=0.2), "reference.steps[0].time")
scenario_case("step without value", SCENARIO + '\n[[reference.steps]]\nchannel = "roll"\ntime = 1.0\n',
              "reference.steps[0]", "value")
scenario_case("step unknown key", SCENARIO + STEP.format(c="roll", t=1.0, v=0.2) + "ramp = 1.0\n", "ramp")
WAYPOINT = "\n[[reference.waypoints]]\ntime = {t}\nduration = {d}\nx = {x}\n"
scenario_case("waypoint after the end", SHORT + WAYPOINT.format(t=3.0, d=1.0, x=1.0),
              "reference.waypoints (the move at 3 s).time = 3.0", "end of the run")
scenario_case("waypoint duration negative", SCENARIO + WAYPOINT.format(t=1.0, d=-1.0, x=1.0),
              "reference.waypoints[0].duration")
scenario_case("waypoint x inf", SCENARIO + WAYPOINT.format(t=1.0, d=1.0, x="inf"), "reference.waypoints[0].x")
scenario_case("waypoint roll", SCENARIO + WAYPOINT.format(t=1.0, d=1.0, x=1.0) + "roll = 0.1\n",
              "reference.waypoints[0]", "roll")
JOINTS = "\n[[reference.joints]]\ntime = {t}\neps1_deg = {e}\neps2_deg = 0.0\n"
scenario_case("joint knot after the end", SHORT + JOINTS.format(t=5.0, e=0.0), "reference.joints (the knot at 5 s).time = 5.0",
              "end of the run")
scenario_case("joint knot inf", SCENARIO + JOINTS.format(t=1.0, e="inf"), "reference.joints[0].eps1_deg = inf")
scenario_case("joint knot unknown joint", SCENARIO + "\n[[reference.joints]]\ntime = 1.0\nelbow_deg = 3.0\n",
              "reference.joints[0]", "elbow_deg")
DISTURBANCE = '\n[[disturbance.steps]]\nchannel = "roll"\ntime = {t}\nvalue = 0.5\nduration = {d}\n'
scenario_case("disturbance duration negative", SCENARIO + DISTURBANCE.format(t=1.0, d=-1.0),
              "disturbance.steps[0].duration")
scenario_case("disturbance after the end", SHORT + DISTURBANCE.format(t=5.0, d=1.0), "disturbance.steps[0].time = 5",
              "end of the run")
GUST = "\n[[wind.gusts]]\ntime = {t}\nduration = 1.0\nforce = {f}\n"
scenario_case("gust force nan", SCENARIO + GUST.format(t=1.0, f="[nan, 0.0, 0.0]"), "wind.gusts[0].force")
scenario_case("gust after the end", SHORT + GUST.format(t=5.0, f="[1.0, 0.0, 0.0]"), "wind.gusts (the gust at 5 s).time = 5.0",
              "end of the run")
scenario_case("tracking factor negative", sub(SCENARIO, "tracking_factor = 1.5", "tracking_factor = -1.5"),
              "failure.tracking_factor")
scenario_case("saturation limit above 1", sub(SCENARIO, "saturation_limit = 0.9", "saturation_limit = 2.0"),
              "failure.saturation_limit = 2")
scenario_case("saturation window 0", sub(SCENARIO, "saturation_window = 1.0", "saturation_window = 0.0"),
              "failure.saturation_window = 0")
scenario_case("unknown failure key", SCENARIO + "tilt_limit = 1.0\n", "tilt_limit")

# ---- flight conditions: a scenario's [conditions], a profile file, --conditions (uar_pin.scenario.conditions)
COND = "\n[conditions]\nprofile = \"lab\"\n"
LAB = (REPO / "uar_pin" / "scenario" / "profiles" / "lab.toml").read_text()
scenario_case("conditions unknown profile", SCENARIO + COND.replace("lab", "moon"), "conditions.profile = 'moon'",
              "ideal")
scenario_case("conditions profile missing file", SCENARIO + COND.replace("lab", "p.toml"),
              "conditions.profile = 'p.toml'", "cannot read")
scenario_case("conditions unknown key", SCENARIO + COND + "wind = 3.0\n", "conditions", "wind")
# (name, the [conditions.SECTION] table, its lines, the words of the message)
for name, section, lines, *words in [
        ("unknown group", "sensing.gps", "rate_hz = 5.0", "conditions.sensing", "gps"),
        ("unknown sensor key", "sensing.position", "rate = 5.0", "conditions.sensing.position", "rate"),
        ("latency negative", "sensing.position", "latency_s = -0.01", "conditions.sensing.position.latency_s = -0.01",
         ">= 0 s"),
        ("rate not whole steps", "sensing.position", "rate_hz = 120.0", "conditions.sensing.position.rate_hz = 120.0",
         "whole number of plant steps"),
        ("rate text", "sensing.attitude", 'rate_hz = "fast"', "conditions.sensing.attitude.rate_hz = 'fast'", '"step"'),
        ("noise nan", "sensing.joints", "noise_std = nan", "conditions.sensing.joints.noise_std = nan"),
        ("spread 1", "actuation", "thrust_spread = 1.0", "conditions.actuation.thrust_spread = 1.0"),
        ("fade negative", "actuation", "battery_fade = -0.1", "conditions.actuation.battery_fade = -0.1"),
        ("motor lag 0", "actuation", "motor_time_constant = 0.0", "conditions.actuation.motor_time_constant = 0.0",
         '"robot"'),
        ("command rate", "actuation", "command_rate_hz = 250.0", "conditions.actuation.command_rate_hz = 250.0",
         "position loop"),
        ("turbulence", "environment", 'turbulence = "strong"', "conditions.environment.turbulence = 'strong'",
         "moderate"),
        ("turbulence without drag", "environment", 'turbulence = "light"\nhub_drag = false',
         "conditions.environment.turbulence = 'light'", "hub_drag"),
        ("height below the forms", "environment", "height = 1.0", "conditions.environment.height = 1.0",
         "10 to 1000 ft"),
        ("ground effect text", "environment", "ground_effect = 1", "conditions.environment.ground_effect = 1",
         "true or false"),
        ("bottle tolerance negative", "grasp", "bottle_tolerance = -1.0", "conditions.grasp.bottle_tolerance = -1.0")]:
    scenario_case(f"conditions {name}", SCENARIO + COND + f"[conditions.{section}]\n{lines}\n", *words)
scenario_case("conditions profile with a bad key", SCENARIO + COND.replace("lab", "p.toml"),
              "conditions.profile = 'p.toml'", "p.toml: actuation.thrust_spread = -0.5",
              extra={"p.toml": sub(LAB, "thrust_spread = 0.02", "thrust_spread = -0.5")})
scenario_case("conditions profile missing a key", SCENARIO + COND.replace("lab", "p.toml"),
              "p.toml: grasp.bottle_tolerance is missing",
              extra={"p.toml": drop(LAB, r"bottle_tolerance = [^\n]*\n")})
case("--conditions: unknown name", ["simulate", "s.toml", "--out", "o", "--conditions", "moon"],
     {"s.toml": SCENARIO}, 1, "--conditions = 'moon'", "expected one of ['ideal', 'lab', 'outdoor']")
case("--conditions: profile file bad", ["simulate", "s.toml", "--out", "o", "--conditions", "p.toml"],
     {"s.toml": SCENARIO, "p.toml": sub(LAB, "latency_s = 0.008", "latency_s = inf")}, 1,
     "p.toml: sensing.position.latency_s = inf")
case("--conditions: mission, rate not whole", ["mission", "--conditions", "p.toml", "--out", "o"],
     {"p.toml": sub(LAB, "rate_hz = 200.0", "rate_hz = 300.0")}, 1,
     "p.toml: sensing.position.rate_hz = 300.0", "whole number")
case("--conditions: montecarlo unknown", [*MC, "--conditions", "windy"], {}, 1, "--conditions = 'windy'")

# ---- mission files (uar mission --config): a scenario with a [mission] section ---------------------------
MISSION = ('[sim]\nduration = 10.0\n[mission]\nbottle = [2.0, 0.0, 0.8]\ngrasp_tolerance = 0.05\n'
           'drop_center = [2.0, 2.0]\ndrop_radius = 0.3\nground_height = 0.3\nlanding_tolerance = 0.05\n'
           'landing_speed = 0.1\nmax_tilt_deg = 30.0\n')


def mission_case(name, text, *words):
    case(f"mission: {name}", ["mission", "--config", "m.toml"], {"m.toml": text}, 1, "m.toml: ", *words)


mission_case("unknown key", sub(MISSION, "drop_radius", "drop_raduis"), "drop_raduis")
mission_case("grasp tolerance negative", sub(MISSION, "grasp_tolerance = 0.05", "grasp_tolerance = -0.05"),
             "mission.grasp_tolerance")
mission_case("drop radius nan", sub(MISSION, "drop_radius = 0.3", "drop_radius = nan"), "mission.drop_radius = nan")
mission_case("bottle two numbers", sub(MISSION, "[2.0, 0.0, 0.8]", "[2.0, 0.0]"), "mission.bottle")
mission_case("drop center text", sub(MISSION, "[2.0, 2.0]", '"there"'), "mission.drop_center")
mission_case("max tilt inf", sub(MISSION, "max_tilt_deg = 30.0", "max_tilt_deg = inf"), "mission.max_tilt_deg = inf")
mission_case("waypoint after the end", MISSION + WAYPOINT.format(t=12.0, d=1.0, x=1.0),
             "reference.waypoints (the move at 12 s).time = 12.0",
             "end of the run")
mission_case("grasp after the end", MISSION + "[payload]\nmass = 0.3\ngrasp_time = 20.0\n", "payload.grasp_time = 20",
             "end of the run")
mission_case("dt nan", sub(MISSION, "duration = 10.0", "duration = 10.0\ndt = nan"), "sim.dt = nan")

# ---- tuning configs (uar tune --config) ------------------------------------------------------------------
def tuning_case(name, text, *words, loop="attitude"):
    case(f"tuning config: {name}", ["tune", "--loop", loop, "--out", "o", "--config", "t.toml"], {"t.toml": text},
         1, "t.toml: ", *words)


tuning_case("unknown section", "[yaw]\nc1 = 1.0\n", "yaw")
tuning_case("unknown key", "[cost]\nbandd = 0.02\n", "bandd")
tuning_case("band 0", "[cost]\nband = 0.0\n", "cost.band = 0")
tuning_case("band nan", "[cost]\nband = nan\n", "cost.band = nan")
tuning_case("food sources 0", "[abc]\nfood_sources = 0\n", "abc.food_sources = 0")
tuning_case("food sources float", "[abc]\nfood_sources = 2.5\n", "abc.food_sources = 2.5")
tuning_case("start from defaults text", '[abc]\nstart_from_defaults = "yes"\n', "abc.start_from_defaults")
tuning_case("sigma negative", "[cmaes]\nsigma = -0.25\n", "cmaes.sigma = -0.25")
tuning_case("population negative", "[cmaes]\npopulation = -4\n", "cmaes.population = -4")
tuning_case("weight negative", "[attitude]\nc1 = -1.0\n", "attitude.c1 = -1", "expected a weight >= 0")
tuning_case("weight inf", "[attitude]\nc2 = inf\n", "attitude.c2 = inf")
tuning_case("channel not of the loop", '[attitude]\nchannels = ["x"]\n', "attitude.channels")
tuning_case("duration inf", "[attitude]\nduration = inf\n", "attitude.duration = inf")
tuning_case("step after the end", TUNING.replace("time = 3.25", "time = 6.0"), "attitude.steps[2].time = 6")
tuning_case("step channel of another loop", '[[attitude.steps]]\nchannel = "x"\ntime = 1.0\nvalue = 1.0\n',
            "attitude.steps[0].channel")
tuning_case("box reversed", "[attitude]\nladrc = { wc = [3.0, 0.3], wo_ratio = [2.0, 30.0], b0 = [0.5, 2.0] }\n",
            "attitude.ladrc.wc")
tuning_case("box from 0", "[attitude]\npid = { kp = [0.0, 4.0], ki = [0.25, 4.0], kd = [0.25, 4.0] }\n",
            "attitude.pid.kp")
tuning_case("box unknown gain", "[attitude]\nladrc = { wc = [0.3, 3.0], kp = [1.0, 2.0] }\n", "attitude.ladrc", "kp")
tuning_case("noise seed negative", "[position]\nnoise_seed = -1\n", "position.noise_seed = -1", loop="position")
tuning_case("position hold", '[arm]\nposition_hold = "q"\n', "arm.position_hold", loop="arm")
tuning_case("measurement std nan", "[arm]\nmeasurement_std = nan\n", "arm.measurement_std = nan", loop="arm")

# ---- the mission cost (uar tune --cost mission; uar_pin.tuning.mission_cost) ----------------------------
TM = ("tune", "--loop", "position", "--out", "o", "--cost", "mission")
case("tune mission trials 0", [*TM, "--trials", "0"], {}, 2, "--trials", "an integer >= 1")
case("tune mission trial seed negative", [*TM, "--trial-seed", "-3"], {}, 2, "--trial-seed", "an integer >= 0")
case("tune bad cost", [*TUNE, "--cost", "flight"], {}, 2, "--cost", "flight")
case("tune mission unknown profile", [*TM, "--conditions", "windy"], {}, 1, "--conditions = 'windy'")
case("tune mission missing file", [*TM, "--mission", "m.toml"], {}, 1, "mission = 'm.toml'", "no such file")
case("tune mission file without [mission]", [*TM, "--mission", "s.toml"], S, 1, "s.toml", "no [mission] section")
case("tune all with the step cost", ["tune", "--loop", "all", "--out", "o"], {}, 1, "loop = 'all'",
     "cost = 'mission'")
case("tune step cost with trials", [*TUNE, "--trials", "4"], {}, 1, "trials = 4", "cost = 'mission'")
case("tune step cost with conditions", [*TUNE, "--conditions", "lab"], {}, 1, "conditions = 'lab'",
     "cost = 'mission'")
case("tune mission on a cluster", [*TM, "--scheduler", "tcp://127.0.0.1:1"], {}, 1, "scheduler", "cost = 'mission'")
tuning_case("mission trials 0", "[mission]\ntrials = 0\n", "mission.trials = 0", loop="position")
tuning_case("mission position scale 0", "[mission]\nposition_scale = 0.0\n", "mission.position_scale = 0",
            loop="position")
tuning_case("mission unknown key", "[mission]\nruns = 4\n", "runs", loop="position")
case("tuning config: mission unknown profile", [*TM, "--config", "t.toml"], {"t.toml": '[mission]\nconditions = "moon"\n'},
     1, "'moon'")
case("montecarlo gains not KIND=FILE", [*MC, "--gains", "g.toml"], {}, 1, "--gains 'g.toml'", "KIND=FILE")
case("montecarlo gains unknown kind", [*MC, "--gains", "mpc=g.toml"], {}, 1, "--gains 'mpc=g.toml'", "KIND=FILE")
case("montecarlo gains missing file", [*MC, "--gains", "ladrc=g.toml"], {}, 1, "--gains ladrc=g.toml", "no such file")
case("montecarlo gains kind not flown", [*MC, "--controller", "pid", "--gains", "ladrc=g.toml"], {"g.toml": ""}, 1,
     "--gains ladrc=g.toml", "a controller this campaign flies")
case("montecarlo gains of another kind", [*MC, "--controller", "pid", "--gains", "pid=g.toml"],
     {"g.toml": 'kind = "ladrc"\n'}, 1, "g.toml", "pid")


# ---- Monte-Carlo configs (uar montecarlo --config) -------------------------------------------------------
def mc_case(name, text, *words):
    case(f"Monte-Carlo config: {name}", [*MC, "--config", "mc.toml"], {"mc.toml": text}, 1, "mc.toml: ", *words)


mc_case("no section", "", "[montecarlo]")
mc_case("unknown section", MC_CONFIG + "[campaign]\nseed = 1\n", "campaign")
mc_case("unknown key", "[montecarlo]\ntrials = 20\n", "trials")
mc_case("mass scale 0", "[montecarlo]\nmass_scale = [0.0, 0.0]\n", "montecarlo.mass_scale")
mc_case("mass scale reversed", "[montecarlo]\nmass_scale = [1.1, 0.9]\n", "montecarlo.mass_scale")
mc_case("mass scale inf", "[montecarlo]\nmass_scale = [0.9, inf]\n", "montecarlo.mass_scale")
mc_case("inertia scale text", '[montecarlo]\ninertia_scale = "wide"\n', "montecarlo.inertia_scale")
mc_case("inertia scale three", "[montecarlo]\ninertia_scale = [0.8, 1.0, 1.25]\n", "montecarlo.inertia_scale")
mc_case("payload negative", "[montecarlo]\npayload_mass = [-0.1, 0.3]\n", "montecarlo.payload_mass")
mc_case("gusts negative", "[montecarlo]\ngusts = -1\n", "montecarlo.gusts = -1")
mc_case("gusts float", "[montecarlo]\ngusts = 2.5\n", "montecarlo.gusts = 2.5")
mc_case("gust force inf", "[montecarlo]\ngust_force = inf\n", "montecarlo.gust_force = inf")
mc_case("gust force negative", "[montecarlo]\ngust_force = -3.0\n", "montecarlo.gust_force = -3")
mc_case("gust duration 0", "[montecarlo]\ngust_duration = [0.0, 2.0]\n", "montecarlo.gust_duration")
mc_case("batch 0", "[montecarlo]\nbatch = 0\n", "montecarlo.batch = 0")
mc_case("seed negative", "[montecarlo]\nseed = -1\n", "montecarlo.seed = -1")
mc_case("mission number", "[montecarlo]\nmission = 3\n", "montecarlo.mission = 3")
mc_case("conditions number", "[montecarlo]\nconditions = 3\n", "montecarlo.conditions = 3")
case("Monte-Carlo config: mission missing", [*MC, "--config", "mc.toml"],
     {"mc.toml": '[montecarlo]\nmission = "m.toml"\n'}, 1, "m.toml")
case("Monte-Carlo config: mission bad", [*MC, "--config", "mc.toml"],
     {"mc.toml": '[montecarlo]\nmission = "m.toml"\n', "m.toml": sub(MISSION, "drop_radius = 0.3", "drop_radius = -1")},
     1, "m.toml: ", "mission.drop_radius")

# ---- gains files (uar codegen --embedded --gains; uar simulate's controller.gains) ----------------------
def gains_case(name, text, *words, kind="ladrc"):
    case(f"gains: {name}", [*EMB, "--kind", kind, "--gains", "g.toml"], {"g.toml": text}, 1, "g.toml: ", *words)


gains_case("no kind", "[x]\nwc = 2.5\n", "kind")
gains_case("unknown kind", 'kind = "mpc"\n', "mpc")
gains_case("unknown channel", 'kind = "ladrc"\n[w]\nwc = 2.5\n', "w")
gains_case("key of the other kind", 'kind = "ladrc"\n[x]\nkp = 2.5\n', "[x]", "kp")
gains_case("wc negative", 'kind = "ladrc"\n[x]\nwc = -2.5\n', "[x] wc = -2.5")
gains_case("wo nan", 'kind = "ladrc"\n[yaw]\nwo = nan\n', "[yaw] wo = nan")
gains_case("b0 text", 'kind = "ladrc"\n[z]\nb0 = "big"\n', "[z] b0")
gains_case("channel not a table", 'kind = "ladrc"\nx = 3.0\n', "x")
gains_case("pid tf inf", 'kind = "pid"\n[roll]\ntf = inf\n', "[roll] tf = inf", kind="pid")
gains_case("pid kd 0", 'kind = "pid"\n[pitch]\nkd = 0.0\n', "[pitch] kd = 0", kind="pid")
case("gains: analyze, kind not asked for", ["analyze", "--out", "o", "--kind", "pid", "--gains", "g.toml"],
     {"g.toml": 'kind = "ladrc"\n[x]\nwc = 2.0\n'}, 1, "g.toml: ", "kind = 'ladrc'", "--kind pid")
case("gains: analyze, wo negative", ["analyze", "--out", "o", "--gains", "g.toml"],
     {"g.toml": 'kind = "ladrc"\n[roll]\nwo = -100.0\n'}, 1, "g.toml: ", "[roll] wo = -100")

# ---- vehicle parameter files (uar model --params) --------------------------------------------------------
def params_case(name, text, *words):
    case(f"parameters: {name}", ["model", "--params", "p.toml"], {"p.toml": text}, 1, "p.toml: ", *words)


params_case("body mass negative", sub(PARAMS, "mass = 3.64", "mass = -3.64"), "body.mass = -3.64")
params_case("body mass nan", sub(PARAMS, "mass = 3.64", "mass = nan"), "body.mass = nan")
params_case("inertia two numbers", sub(PARAMS, "inertia = [7.2e-2, 6.9e-2, 1.1e-2]", "inertia = [7.2e-2, 6.9e-2]"),
            "body.inertia")
params_case("unknown key", sub(PARAMS, "mass = 3.64", "mass = 3.64\ncolour = 1"), "colour")
params_case("unknown section", PARAMS + "\n[camera]\nmass = 0.1\n", "camera")
params_case("missing key", sub(PARAMS, "mass = 3.64", ""), "body", "mass")
params_case("gravity inf", sub(PARAMS, "gravity = 9.81", "gravity = inf"), "gravity = inf")
params_case("thrust max below min", sub(PARAMS, "thrust_max = 15.0", "thrust_max = -1.0"), "rotors.thrust_max")
params_case("spin of 2", sub(PARAMS, "spin = [1, -1, 1, -1, 1, -1]", "spin = [1, -1, 1, -1, 1, 2]"), "rotors.spin")
params_case("joint limits reversed", sub(PARAMS, "upper_deg = 10.0", "upper_deg = -70.0"), "arm.link1")
params_case("motor lag negative", sub(PARAMS, "motor_time_constant = 0.03", "motor_time_constant = -0.03"),
            "rotors.motor_time_constant = -0.03")



# ---- robot files (uar model --robot; every command reads them the same way) -----------------------------
def robot_file_case(name, toml, *words):
    robot_case(f"robot file: {name}", toml, 1, "r.toml: ", *words)


Q = QUAD_TOML
robot_file_case("no [robot]", drop(Q, r"\[robot\].*?(?=\n\[rotors\])"), "[robot]")
robot_file_case("unknown section", Q + "\n[motors]\nkv = 900\n", "motors")
robot_file_case("unknown key", sub(Q, 'hub = "base_link"', 'hubb = "base_link"'), "hubb")
robot_case("robot file: urdf missing", sub(Q, 'urdf = "quad_arm1.urdf"', 'urdf = "nope.urdf"'), 1, "nope.urdf",
           "cannot read the URDF")
robot_file_case("urdf a number", sub(Q, 'urdf = "quad_arm1.urdf"', "urdf = 3"), "robot.urdf = 3")
robot_file_case("hub not a link", sub(Q, 'hub = "base_link"', 'hub = "chassis"'), "robot.hub", "chassis")
robot_file_case("hub on the arm", sub(Q, 'hub = "base_link"', 'hub = "arm_link"'), "robot.hub", "arm_link")
robot_file_case("end effector not a frame", sub(Q, 'end_effector = "ee"', 'end_effector = "hand"'),
                "robot.end_effector", "hand")
robot_file_case("end effector not on the arm", sub(Q, 'end_effector = "ee"', 'end_effector = "prop_rear_left"'),
                "robot.end_effector", "prop_rear_left")
robot_file_case("payload frame not a frame", sub(Q, 'payload_frame = "ee"', 'payload_frame = "claw"'),
                "robot.payload_frame", "claw")
robot_file_case("gravity negative", sub(Q, "gravity = 9.81", "gravity = -9.81"), "robot.gravity = -9.81")
robot_file_case("gravity nan", sub(Q, "gravity = 9.81", "gravity = nan"), "robot.gravity = nan")
robot_file_case("rotor frame missing", sub(Q, '"prop_rear_right"', '"prop_rear_middle"'), "rotors.frames",
                "prop_rear_middle")
robot_file_case("rotor frame twice", sub(Q, '"prop_rear_right"', '"prop_rear_left"'), "rotors.frames",
                "prop_rear_left")
robot_file_case("rotor frames and prefix", sub(Q, "spin = ", 'prefix = "prop"\nspin = '), "rotors", "prefix")
robot_file_case("rotor prefix matches nothing", drop(Q, r"frames = \[[^\]]*\]").replace(
    "spin = ", 'prefix = "rotor"\nspin = ', 1), "rotors.prefix", "rotor")
robot_file_case("no rotors", drop(Q, r"frames = \[[^\]]*\]"), "rotors")
robot_file_case("spins fewer than rotors", sub(Q, "spin = [1, -1, 1, -1]", "spin = [1, -1, 1]"), "rotors.spin")
robot_file_case("spin of 2", sub(Q, "spin = [1, -1, 1, -1]", "spin = [1, -1, 1, 2]"), "rotors.spin")
robot_file_case("spin text", sub(Q, "spin = [1, -1, 1, -1]", 'spin = "alternate"'), "rotors.spin")
robot_file_case("thrust max below min", sub(Q, "thrust_max = 7.4", "thrust_max = -1.0"), "thrust_max")
robot_file_case("thrust max list too short", sub(Q, "thrust_max = 7.4", "thrust_max = [7.4, 7.4]"),
                "rotors.thrust_max")
robot_file_case("thrust min negative", sub(Q, "thrust_min = 0.0", "thrust_min = -1.0"), "rotors.thrust_min = -1")
robot_file_case("drag ratio nan", sub(Q, "drag_to_thrust = 0.0135", "drag_to_thrust = nan"), "rotors.drag_to_thrust")
robot_file_case("motor lag negative", sub(Q, "motor_time_constant = 0.025", "motor_time_constant = -0.025"),
                "rotors.motor_time_constant")
robot_file_case("thrust coefficient text", sub(Q, "thrust_coefficient = 1.1e-5", 'thrust_coefficient = "k"'),
                "rotors.thrust_coefficient")
robot_file_case("thrust max inf", sub(Q, "thrust_max = 7.4", "thrust_max = inf"), "rotors.thrust_max")
POSE = "[[rotors.pose]]\nposition = {p}\naxis = {a}\n"
POSES = "".join(POSE.format(p=f"[{x}, {y}, 0.03]", a="[0.0, 0.0, 1.0]")
                for x, y in ((0.14, 0.14), (-0.14, 0.14), (-0.14, -0.14), (0.14, -0.14)))
POSED = drop(Q, r"frames = \[[^\]]*\]") + "\n" + POSES
robot_file_case("pose axis zero", POSED.replace("axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, 0.0]", 1),
                "rotors.pose[0].axis")
robot_file_case("pose position two numbers", POSED.replace("position = [0.14, 0.14, 0.03]", "position = [0.14, 0.14]"),
                "rotors.pose[0].position")
robot_file_case("pose and frames", Q + "\n" + POSES, "rotors")
robot_file_case("arm joint missing", sub(Q, 'joints = ["shoulder_pitch"]', 'joints = ["elbow"]'), "arm.joints", "elbow")
robot_file_case("arm joint fixed", sub(Q, 'joints = ["shoulder_pitch"]', 'joints = ["gripper_mount"]'), "arm.joints",
                "gripper_mount")
robot_file_case("arm names too many", sub(Q, 'names = ["shoulder"]', 'names = ["shoulder", "elbow"]'), "arm.names")
robot_file_case("arm name of a vehicle channel", sub(Q, 'names = ["shoulder"]', 'names = ["yaw"]'), "arm.names",
                "yaw")
robot_file_case("limit stiffness negative", sub(Q, "limit_stiffness = 20.0", "limit_stiffness = -20.0"),
                "arm.limit_stiffness = -20")
robot_file_case("override unknown joint", Q + "\n[arm.override.elbow]\nlower = -1.0\n", "arm.override", "elbow")
robot_file_case("override reversed", Q + "\n[arm.override.shoulder_pitch]\nlower = 1.0\nupper = -1.0\n",
                "arm.override.shoulder_pitch")
robot_file_case("override effort nan", Q + "\n[arm.override.shoulder_pitch]\neffort = nan\n",
                "arm.override.shoulder_pitch.effort = nan")
robot_file_case("override unknown key", Q + "\n[arm.override.shoulder_pitch]\nstiffness = 1.0\n", "stiffness")

# ---- URDFs (through quad_arm1's robot file, and the paper's robot's URDF argument) ----------------------
U = QUAD_URDF
GRIPPER = '<mass value="0.08"/>'
urdf_case("urdf: mass nan", sub(U, GRIPPER, '<mass value="nan"/>'), 1, "quad_arm1.urdf: ", "gripper", "nan")
urdf_case("urdf: mass inf", sub(U, GRIPPER, '<mass value="inf"/>'), 1, "quad_arm1.urdf: ", "gripper", "inf")
urdf_case("urdf: mass negative", sub(U, GRIPPER, '<mass value="-0.08"/>'), 1, "quad_arm1.urdf: ", "gripper",
          "-0.08")
urdf_case("urdf: mass text", sub(U, GRIPPER, '<mass value="heavy"/>'), 1, "quad_arm1.urdf: ", "gripper", "heavy")
ZERO = 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'
MASSLESS = sub(sub(sub(sub(U, '<mass value="0.22"/>', '<mass value="0"/>'), GRIPPER, '<mass value="0"/>'),
                   'ixx="0.001064" ixy="0" ixz="0" iyy="0.001064" iyz="0" izz="1.584e-05"', ZERO),
               'ixx="1.667e-05" ixy="0" ixz="0" iyy="3e-05" iyz="0" izz="3.467e-05"', ZERO)
urdf_case("urdf: massless arm (singular mass matrix)", MASSLESS, 1, "r.toml: ", "mass matrix", "eigenvalue 0",
          "shoulder")
urdf_case("urdf: inertial origin nan", sub(U, '<origin xyz="0 0 -0.015" rpy="0 0 0"/>\n      <mass',
                                           '<origin xyz="0 nan -0.015" rpy="0 0 0"/>\n      <mass'),
          1, "quad_arm1.urdf: ", "gripper", "nan")
urdf_case("urdf: inertial rpy inf", sub(U, '<origin xyz="0 0 -0.015" rpy="0 0 0"/>\n      <mass',
                                        '<origin xyz="0 0 -0.015" rpy="inf 0 0"/>\n      <mass'),
          1, "quad_arm1.urdf: ", "gripper", "inf")
urdf_case("urdf: inertia not positive definite", sub(U, 'ixx="1.667e-05" ixy="0"', 'ixx="1.667e-05" ixy="0.1"'),
          1, "quad_arm1.urdf: ", "gripper", "positive-definite")
urdf_case("urdf: inertia nan", sub(U, 'izz="3.467e-05"', 'izz="nan"'), 1, "quad_arm1.urdf: ", "gripper", "nan")
urdf_case("urdf: inertia negative", sub(U, 'izz="3.467e-05"', 'izz="-3.467e-05"'), 1, "quad_arm1.urdf: ", "gripper")
urdf_case("urdf: child link missing", sub(U, '<child link="gripper"/>', '<child link="grip"/>'),
          1, "quad_arm1.urdf: ", "grip")
urdf_case("urdf: limits reversed", sub(U, 'lower="-0.5" upper="1.8"', 'lower="1.8" upper="-0.5"'),
          1, "quad_arm1.urdf: ", "shoulder_pitch", "lower")
urdf_case("urdf: joint origin nan", sub(U, '<origin xyz="0 0 -0.05" rpy="0 0 0"/>', '<origin xyz="0 0 nan" rpy="0 0 0"/>'),
          1, "quad_arm1.urdf: ", "shoulder_pitch", "nan")
urdf_case("urdf: joint axis zero", sub(U, '<axis xyz="0 -1 0"/>', '<axis xyz="0 0 0"/>'),
          1, "quad_arm1.urdf: ", "shoulder_pitch", "axis")
urdf_case("urdf: effort negative", sub(U, 'effort="3"', 'effort="-3"'), 1, "quad_arm1.urdf: ", "effort")
urdf_case("urdf: not a robot", "<sdf version='1.6'/>", 1, "quad_arm1.urdf: ", "<robot>")
urdf_case("urdf: rotor frame dropped", drop(U, r'  <joint name="prop_rear_right_mount".*?</joint>\n'),
          1, "prop_rear_right")
PAPER_MASS = re.search(r'<mass value="[^"]+"/>', UAR_URDF).group(0)
for label, value in (("nan", "nan"), ("negative", "-1.0"), ("inf", "inf")):
    case(f"paper urdf: mass {label}", ["model", "u.urdf"], {"u.urdf": sub(UAR_URDF, PAPER_MASS, f'<mass value="{value}"/>')},
         1, "u.urdf: ", "base_link", value)
case("paper urdf: robot file's urdf used by simulate", ["simulate", "s.toml", "--out", "o", "--robot", "r.toml"],
     {**S, "r.toml": QUAD_TOML, "quad_arm1.urdf": sub(U, GRIPPER, '<mass value="-0.08"/>')}, 1, "quad_arm1.urdf: ",
     "gripper")
case("robot file through codegen", ["codegen", "--embedded", "--out", "o", "--robot", "r.toml"],
     {"r.toml": sub(Q, "spin = [1, -1, 1, -1]", "spin = [1, -1, 1]"), "quad_arm1.urdf": U}, 1, "r.toml: ", "rotors.spin")
case("robot file through tune", [*TUNE, "--robot", "r.toml"],
     {"r.toml": sub(Q, 'hub = "base_link"', 'hub = "chassis"'), "quad_arm1.urdf": U}, 1, "r.toml: ", "robot.hub")
case("robot file through montecarlo", [*MC, "--robot", "r.toml"],
     {"r.toml": sub(Q, "gravity = 9.81", "gravity = nan"), "quad_arm1.urdf": U}, 1, "r.toml: ", "robot.gravity")
case("robot file through analyze", ["analyze", "--out", "o", "--robot", "r.toml"],
     {"r.toml": sub(Q, "gravity = 9.81", "gravity = -1.0"), "quad_arm1.urdf": U}, 1, "r.toml: ", "robot.gravity")
case("robot file through bench", ["bench", "--robot", "r.toml"],
     {"r.toml": sub(Q, "thrust_max = 7.4", "thrust_max = inf"), "quad_arm1.urdf": U}, 1, "r.toml: ", "thrust_max")
case("robot file through mission", ["mission", "--robot", "r.toml"],
     {"r.toml": sub(Q, 'end_effector = "ee"', 'end_effector = "hand"'), "quad_arm1.urdf": U}, 1, "r.toml: ",
     "robot.end_effector")
case("scenario's robot file bad", ["simulate", "s.toml", "--out", "o"],
     {"s.toml": sub(SCENARIO, 'file = ""', 'file = "r.toml"'), "r.toml": sub(Q, "gravity = 9.81", "gravity = 0.0"),
      "quad_arm1.urdf": U}, 1, "r.toml: ", "robot.gravity = 0")

# ---- files read back: tuning checkpoints and Monte-Carlo trials (--resume) -------------------------------
RESUME_TUNE = [*TUNE, "--resume", "--budget", "40", "--no-progress"]
for label, content in (("binary", NOT_UTF8), ("truncated", '{"loop": "attitude", "evalu'), ("a list", "[1, 2, 3]\n")):
    case(f"tuning checkpoint: {label}", RESUME_TUNE, {"o/checkpoint.json": content}, 1, "o/checkpoint.json: ",
         "not a checkpoint this command wrote")
case("tuning checkpoint: wrong shape", RESUME_TUNE, {"o/checkpoint.json": '{"loop": "attitude"}\n'}, 1,
     "o/checkpoint.json: ", "format = None", "expected 'uar-pin tuning checkpoint 1'")


# ---- the check every row gets ---------------------------------------------------------------------------
def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _make(root: Path, files: dict) -> None:
    for name, content in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if content is DIR:
            path.mkdir()
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)


def test_the_table_is_large_enough():
    assert len(CASES) >= 150, len(CASES)
    assert len({tuple(argv) + tuple(sorted((k, v if v is DIR else hash(v)) for k, v in files.items()))
                for argv, files, _, _ in CASES.values()}) == len(CASES), "two rows are the same case"


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input(name, tmp_path, monkeypatch, capsys):
    argv, files, code, words = CASES[name]
    monkeypatch.chdir(tmp_path)
    _make(tmp_path, files)
    before = _tree(tmp_path)
    try:
        status = main(argv)
    except SystemExit as exc:       # argparse's usage errors
        status = exc.code
    out, err = capsys.readouterr()
    assert status == code, f"exit status {status}, expected {code}: {err}"
    assert "Traceback" not in out + err
    lines = err.strip().splitlines()
    if code == 1:
        assert len(lines) == 1 and lines[0].startswith("uar: error: "), err
    elif code == 2:
        assert lines[0].startswith("usage: uar") and re.match(r"uar( \w+)?: error: ", lines[-1]), err
    for word in words:
        assert word in lines[-1], f"{word!r} not in {lines[-1]!r}"
    assert _tree(tmp_path) == before, f"left behind: {sorted(_tree(tmp_path) - before)}"
