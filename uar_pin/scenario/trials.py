"""A Monte-Carlo trial of the mission: its settings, its draws and flying a batch of trials.

Each trial flies the mission (:mod:`uar_pin.scenario.mission`) with, drawn from its own
seeded generator (trial ``i`` of seed ``s`` draws from ``default_rng([s, i])``,
so a trial is the same whatever the order, the batch or the machine):

* the true vehicle's masses and rotational inertias (``mass_scale``,
  ``inertia_scale``, uniform in their ranges) -- the controller keeps its
  nominal model;
* the bottle's mass (``payload_mass``, uniform);
* ``gusts`` wind gusts: random start in the flight, random duration, random
  horizontal direction, amplitude up to ``gust_force``;
* the noise sequences (input and measurement noise with the mission's
  variances, a fresh seed per trial);
* under flight conditions (``conditions``: a profile, or the mission's own ``[conditions]``), everything
  they draw from that trial seed (:mod:`uar_pin.scenario.conditions`): the rotors' thrust coefficients, the
  bottle's offset, the sensors' noise and bias walks, the turbulence.

:func:`fly_trials` flies a batch of trials through the compiled closed loop in one ``run_batch`` call, each
trial (row) with its own gains if asked: the campaign (``uar montecarlo``, :mod:`uar_pin.jobs.montecarlo`)
flies one gain set on many trials, the mission tuning cost (:mod:`uar_pin.tuning.mission_cost`) many gain sets
on the same few trials (common random numbers). A trial's flight does not depend on its batch or its place in
it (lanes are bitwise the scalar loop, :mod:`uar_pin.sim.lanes`).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..core.config import Checker, parse_toml, read_toml
from ..core.errors import UarError
from ..robot.model import ROOTS, on_root
from .conditions import conditions_constants
from .inputs import build_inputs, shared_inputs_key
from .mission import evaluate_mission, mission_scenario
from .spec import Gust, check_gains, flown_robot, with_conditions

__all__ = ["MC_CONFIG", "McError", "load_mc_config", "trial_scenario", "campaign_robot", "campaign_mission",
           "campaign_setup", "fly_trials", "trial_start", "trial_row"]

MC_CONFIG = '''\
# uar-pin Monte-Carlo campaign over the mission (uar montecarlo --config THIS.toml). SI units.
[montecarlo]
mission = ""                 # mission TOML ("" = the built-in mission)
seed = 0                     # campaign seed: trial i draws from default_rng([seed, i])
mass_scale = [0.9, 1.1]      # true masses / nominal, uniform
inertia_scale = [0.8, 1.25]  # true rotational inertias / nominal, uniform
payload_mass = [0.25, 0.35]  # kg, the bottle, uniform
gusts = 2                    # wind gusts per trial
gust_force = 3.0             # N, largest gust (horizontal, random direction)
gust_duration = [0.5, 2.0]   # s, uniform
batch = 16                   # trials per compiled batch (16: two threads of 8 SIMD lanes)
conditions = ""              # flight conditions profile ("ideal", "lab", "outdoor" or a file; "" = the mission's)
root = ""                    # plant root joint: "euler" or "freeflyer" ("" = the mission's [robot] root, else euler)
'''

class McError(UarError):
    """An invalid Monte-Carlo config; the message names file, key, value and expectation."""


def load_mc_config(path: str | Path | None = None) -> dict:
    """The campaign settings: the defaults of :data:`MC_CONFIG`, updated from ``path``'s ``[montecarlo]``.

    Raises
    ------
    McError
        Unreadable file or bad TOML, a section other than ``[montecarlo]``, an unknown key, or a bad value
        (ranges are ``[low, high]`` with ``0 < low <= high``, the payload's ``0 <= low``; counts are integers; the
        gust force a number >= 0).
    """
    defaults = parse_toml(MC_CONFIG, "<built-in>", McError)["montecarlo"]
    if path is None:
        return dict(defaults, source="<built-in>")
    chk = Checker(McError, str(path))
    table = chk.keys(read_toml(path, "Monte-Carlo config", McError), ["montecarlo"], required=["montecarlo"],
                     missing=lambda _: "a [montecarlo] section")
    given = chk.keys(chk.table("montecarlo", table["montecarlo"]), defaults, "[montecarlo]")
    out = dict(defaults, source=str(path))
    for key, raw in given.items():
        name = f"montecarlo.{key}"
        if key in ("mission", "conditions"):
            out[key] = chk.string(name, raw)
        elif key == "root":
            out[key] = chk.choice(name, raw, ("", *ROOTS))
        elif key in ("seed", "gusts", "batch"):
            out[key] = chk.integer(name, raw, lo=1 if key == "batch" else 0)
        elif key == "gust_force":
            out[key] = chk.number(name, raw, lo=0.0)
        else:                                   # mass_scale, inertia_scale, payload_mass, gust_duration
            # a scale of 0 is no vehicle at all, a gust of 0 s none: those ranges start above 0
            out[key] = list(chk.interval(name, raw, lo=0.0, lo_open=key != "payload_mass"))
    for key in ("mission", "conditions"):     # files relative to the config (a profile name stays a name)
        if out[key] and not Path(out[key]).is_absolute() and (key == "mission" or out[key].endswith(".toml")):
            out[key] = str(Path(path).parent / out[key])
    return out


def trial_scenario(base, cfg: dict, index: int):
    """The mission of trial ``index``, with its draws (module docstring); also returns the draws."""
    rng = np.random.default_rng([int(cfg["seed"]), int(index)])
    draws = {
        "mass_scale": float(rng.uniform(*cfg["mass_scale"])),
        "inertia_scale": float(rng.uniform(*cfg["inertia_scale"])),
        "payload_mass": float(rng.uniform(*cfg["payload_mass"])),
        "noise_seed": int(rng.integers(2 ** 31)),
    }
    gusts = []
    for _ in range(int(cfg["gusts"])):
        start = float(rng.uniform(2.0, max(2.0, base.duration - 5.0)))
        direction = float(rng.uniform(0, 2 * np.pi))
        amplitude = float(rng.uniform(0, cfg["gust_force"]))
        gusts.append(Gust(start, float(rng.uniform(*cfg["gust_duration"])),
                          (amplitude * math.cos(direction), amplitude * math.sin(direction), 0.0)))
    draws["gusts"] = [dataclasses.asdict(g) for g in gusts]
    scn = dataclasses.replace(base, mass_scale=draws["mass_scale"], inertia_scale=draws["inertia_scale"],
                              payload_mass=draws["payload_mass"], seed=draws["noise_seed"],
                              gusts=base.gusts + tuple(gusts))
    return scn, draws


def campaign_robot(cfg: dict):
    """The robot of a campaign: ``cfg["robot"]`` (a robot file; it wins over the mission file's ``[robot]``), or
    the mission's own (its ``[robot] file``, or the paper's). Loaded once per process."""
    from ..scenario.spec import scenario_robot

    if cfg.get("robot"):
        return scenario_robot(cfg["robot"])
    return mission_scenario(cfg["mission"] or None).robot()


def campaign_mission(cfg: dict, kind: str, robot=None):
    """The mission every trial of ``cfg`` starts from, for controller ``kind``: ``cfg["mission"]`` (or the built-in
    one, for ``robot``; ``robot`` also wins over the file's ``[robot]``) under ``cfg["conditions"]`` (or its own
    ``[conditions]``), flown with ``cfg["gains"][kind]`` (a gains file) when given, else with the mission file's
    gains (or the built-in defaults)."""
    base = with_conditions(mission_scenario(cfg["mission"] or None, kind, robot), cfg.get("conditions") or None)
    gains_file = (cfg.get("gains") or {}).get(kind)
    if gains_file:
        base = dataclasses.replace(base, gains_path=str(Path(gains_file).resolve()))
    return base


_SETUPS: dict = {}      # the last few campaigns' robot, mission and gains (a batch need not parse its files again)


def campaign_setup(kind: str, cfg: dict):
    """``(robot, base mission, gains, compiled loop)`` of a campaign's trials with controller ``kind``: the
    robot (:func:`campaign_robot`), the mission of :func:`campaign_mission`, its gains checked, the loop
    of :func:`uar_pin.scenario.run.closed_loop`. Kept for the next batch of the same settings, files unchanged
    (keyed by their paths and modification times)."""
    from .run import closed_loop

    def stamp(path):
        p = Path(path) if path else None
        return (str(p), p.stat().st_mtime_ns) if p is not None and p.is_file() else path

    key = (kind, stamp(cfg["mission"]), stamp(cfg.get("robot")), stamp(cfg.get("conditions")),
           stamp((cfg.get("gains") or {}).get(kind)), cfg.get("root", ""))
    if key not in _SETUPS:
        robot = campaign_robot(cfg)
        base = campaign_mission(cfg, kind, robot if cfg.get("robot") else None)
        robot = flown_robot(base, robot)                 # on the mission's [robot] root
        if cfg.get("root"):                              # ... unless the campaign names one
            robot = on_root(robot, cfg["root"])
        if len(_SETUPS) >= 4:
            _SETUPS.pop(next(iter(_SETUPS)))
        _SETUPS[key] = (robot, base, check_gains(base, robot))
    robot, base, gains = _SETUPS[key]
    return robot, base, gains, closed_loop(robot, kind, base.dt, base.conditions, base.observer_lag)


def fly_trials(kind: str, indices, cfg: dict, gains=None, setup=None) -> list[dict]:
    """Fly trials ``indices`` with controller ``kind`` as one batch; one result dict (:func:`trial_row`) per trial.

    No trajectory is kept: the metrics and criteria accumulate inside the compiled rollout
    (:mod:`uar_pin.scenario.summary`), and the inputs, initial states and summaries live in buffers kept from
    batch to batch.

    Parameters
    ----------
    kind : str
        A registered controller kind.
    indices : sequence of int
        Trial indices (each drawn from ``default_rng([cfg["seed"], index])``); an index may repeat.
    cfg : dict
        Campaign settings (:func:`load_mc_config`, plus ``"robot"``: a robot file or "", ``"gains"``: ``{kind:
        gains file}``, ``"workers"``: threads for this batch, ``None`` for all cores -- passed to the call, the
        compiled loop, shared by the process, is not changed).
    gains : list of CascadeGains, optional
        One gain set per trial (row) of the batch; default: the mission's (:func:`campaign_mission`) for all.
    setup : tuple, optional
        ``(robot, base mission, its gains, compiled loop)`` to fly (default: :func:`campaign_setup`'s, from
        ``cfg`` -- what a Dask worker loads); the mission cost passes its own robot's.
    """
    from .summary import summary_loop

    robot, base, own, loop = setup or campaign_setup(kind, cfg)   # the loop is shared by the process: the worker count goes with the call
    indices = [int(i) for i in indices]
    gain_sets = [own] * len(indices) if gains is None else list(gains)
    if len(gain_sets) != len(indices):
        raise ValueError(f"{len(gain_sets)} gain sets for {len(indices)} trials: expected one per trial")
    summ = summary_loop(loop)
    b, n = len(indices), base.n_steps
    W, tags = summ.acc.input_buffer(b, n)
    X0 = np.empty((b, loop.nx))
    scns, draws = [], []
    for j, (i, g) in enumerate(zip(indices, gain_sets)):
        scn, d, X0[j] = trial_start(base, cfg, i, loop, g, inputs=False)
        scns.append(scn)
        draws.append(d)
    shared = shared_inputs_key(base, loop)      # what a row holds from the last batch need not be written again

    def inputs(j):
        holds, tags[j] = tags[j] == shared, None
        build_inputs(scns[j], loop, out=W[j], shared_in_out=holds)
        tags[j] = shared

    inputs(0)                                   # here: the shared template is made once, then
    workers = cfg.get("workers") or loop.engine.workers
    if b > 1:             # the other trials' on the rollout's threads (NumPy's draws and copies let go of the GIL)
        list(summ.acc.engine.pool(workers).map(inputs, range(1, b)))
    P = (np.broadcast_to(loop.parameters(gain_sets[0]), (b, loop.cascade.n_param)) if gains is None else
         np.stack([loop.parameters(g) for g in gain_sets]))
    t = 0.0 + np.arange(n + 1) * base.dt                      # the times of a run's states (make_result's)

    def step_at(time_s):                                      # the state the mission's criteria read, if flown
        k = int(np.searchsorted(t, time_s))
        return k if k <= n else -1

    results = summ.run(X0, W, P, [step_at(scn.grasp_time) for scn in scns],
                       [step_at(scn.release_time) for scn in scns], [scn.failure_rule for scn in scns],
                       workers=cfg.get("workers") or None)
    return [trial_row(kind, i, scn, d, res, evaluate_mission(res, scn, robot, path=False))
            for i, scn, d, res in zip(indices, scns, draws, results)]


def trial_start(base, cfg: dict, index: int, loop, gains, inputs: bool = True, out=None):
    """Trial ``index``'s scenario, draws, initial closed-loop state and inputs (as every batch builds them;
    written into ``out`` (n, nw) when given; ``inputs=False``: without them -- three values returned)."""
    scn, d = trial_scenario(base, cfg, index)
    if not scn.conditions.ideal:              # what the conditions drew for this trial, for the record
        drawn = conditions_constants(scn.conditions, scn.seed, loop.plant.robot.rotors.count)
        d["conditions"] = {"rotor_thrust_coefficient": drawn["thrust_coefficient"].tolist(),
                           "bottle_offset_m": drawn["bottle_offset"].tolist()}
    x0 = loop.initial_state(gains, scn.q0(), payload_mass=0.0, mass_scale=scn.mass_scale)
    if not inputs:
        return scn, d, x0
    _, W = build_inputs(scn, loop, out=out)
    return scn, d, x0, W


def trial_row(kind: str, index: int, scn, draws: dict, res, ev: dict) -> dict:
    """The line of ``trials.jsonl`` for one trial: its draws, verdict and errors."""
    return {"controller": kind, "trial": int(index), "draws": draws, "success": ev["success"],
            "failed": ev["failed"],
            "rmse": {c: ev["tracking"][c]["rmse"] for c in ("x", "y", "z")},
            "max_error": {c: ev["tracking"][c]["max_error"] for c in ("x", "y", "z")},
            "max_tilt_deg": ev["criteria"]["attitude"]["max_tilt_deg"],
            "grasp_distance_m": ev["criteria"]["grasp"]["distance_m"],
            "release_distance_m": ev["criteria"]["release"]["distance_m"],
            "landing_height_error_m": ev["criteria"]["landed"]["height_error_m"],
            "landing_speed_m_s": ev["criteria"]["landed"]["speed_m_s"],
            "saturation_fraction": res.saturation_fraction, "diverged_at": res.divergence_time,
            "lost_control_at": (ev["criteria"]["in_control"]["failure"] or {}).get("time"),
            "tracking_rmse": {c: m["rmse"] for c, m in ev["tracking"].items()},
            **({} if scn.conditions.ideal else {"conditions": scn.conditions.name})}


