"""``uar sweep``: where each controller breaks -- the mission's success rate over one stress variable's levels.

At every level a paired Monte-Carlo campaign (:func:`uar_pin.jobs.montecarlo.run_campaign`) flies every kind on
the same trials under a base conditions profile (``base``, default ``lab``: the profile closest to a flight
the mission can pass, so that what breaks it is the swept variable), with only the swept variable changed:

``mass_error`` (1)
    the true vehicle's masses over the nominal the controller keeps, fixed at ``1 + level`` in every trial
    (the Monte-Carlo ``mass_scale`` range set to ``[1 + level, 1 + level]``; every other draw -- inertia,
    bottle, gusts, noise, conditions -- as in a campaign). ``level >= 0``: a heavier vehicle.
``turbulence`` (m/s)
    the Dryden turbulence of the profile set to the wind ``W20`` at 20 ft = ``level`` (the number that the
    named intensities stand for: light 7.7, moderate 15.4 m/s; it also sets the mean wind of the log profile,
    :mod:`uar_pin.sim.turbulence`), at the profile's height and wind direction; 0 is still air.
``latency`` (s)
    the position sensor's latency (``sensing.position.latency_s``: motion capture or satellite positioning,
    ``round(level / dt)`` plant steps); the attitude and joint sensors keep the profile's.

The trials are the same at every level (common random numbers: trial ``i`` draws from
``default_rng([seed, i])``), so the curve's steps are the variable's, not the draws'. The **limit** of a kind
is the largest level up to which the success rate stays >= 95 % (the level before the first one below it,
levels in increasing order; None when the first level is already below), and the stricter limit the same with
the Wilson interval's lower bound >= 95 % -- which needs at least 73 trials per level (73/73 has lower bound
95.0 %); with fewer the stricter limit is None and the outputs say why.

Outputs in ``out``: ``sweep_settings.json`` (checked on ``--resume``), one folder per level (its campaign and
the profile or config file it flew), and, rewritten after every level, ``sweep.json``, ``sweep.md``,
``sweep.png`` (success vs level, one line per kind, the intervals, the 95 % line) and ``report.html``.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..core.files import write_atomic
from ..scenario.stats import wilson
from .compare import CompareError, check_kinds, check_settings, mc_config_text

__all__ = ["VARIABLES", "SUCCESS_TARGET", "run_sweep", "limits", "min_trials_for_target", "write_outputs"]

VARIABLES = {"mass_error": ("true mass / nominal - 1", "1"),
             "turbulence": ("Dryden wind W20 at 20 ft", "m/s"),
             "latency": ("position sensor latency", "s")}
SUCCESS_TARGET = 0.95


def min_trials_for_target(target: float = SUCCESS_TARGET) -> int:
    """The fewest trials whose Wilson lower bound reaches ``target`` with every trial a success (73 for 95 %)."""
    n = 1
    while wilson(n, n)[0] < target:
        n += 1
    return n


def limits(levels, rates, lowers, target: float = SUCCESS_TARGET) -> tuple:
    """``(limit, strict_limit)``: the largest level up to which the rate (the Wilson lower bound) stays >=
    ``target``, levels in increasing order; None when the first level is below it."""
    def last_ok(values):
        best = None
        for level, v in sorted(zip(levels, values)):
            if v is None or v < target:
                break
            best = level
        return best

    return last_ok(rates), last_ok(lowers)


def _level_name(variable: str, level: float) -> str:
    return f"{variable}_{level:g}"


def _level_files(variable: str, level: float, base: str, seed: int, root: str = "") -> dict:
    """``{file name: text}`` of one level: its Monte-Carlo config, and the profile it flies unless that is
    ``base`` itself (validated here, so that every level is checked before any trial)."""
    from ..scenario.conditions import profile_text

    if variable == "mass_error":
        return {"montecarlo.toml": mc_config_text(seed=seed, root=root, mass_scale=[1 + level, 1 + level])}
    key = {"turbulence": "environment.turbulence", "latency": "sensing.position.latency_s"}[variable]
    return {"montecarlo.toml": mc_config_text(seed=seed, root=root),
            "profile.toml": profile_text(base, {key: level}, "--base")}


def run_sweep(variable: str, levels, trials: int, out, kinds=None, base: str = "lab", seed: int = 0,
              resume: bool = False, workers: int | None = None, progress: bool = True,
              robot: str | None = None, gains: dict | None = None, root: str | None = None) -> dict:
    """Run (or resume) the sweep (module docstring); return ``sweep.json``'s content.

    Parameters
    ----------
    variable : {"mass_error", "turbulence", "latency"}
    levels : sequence of float
        The variable's levels (units: :data:`VARIABLES`), each >= 0, distinct.
    trials : int
        Paired trials per kind per level.
    out : path
        Output folder.
    kinds : sequence of str, optional
        Registered controller kinds (default: every registered kind).
    base : str
        The conditions profile every level starts from (a shipped name or a file).
    seed : int
        The campaigns' seed, the same at every level.
    resume : bool
        Continue the sweep in ``out`` (the same settings).
    workers : int, optional
        Threads for the compiled batches.
    progress : bool
        Progress bars.
    robot : str, optional
        A robot file (default: the paper's hexarotor).
    gains : dict, optional
        ``{kind: gains TOML}``: those kinds fly these gains at every level (e.g. a ``uar tune`` result); the
        others their built-in gains.
    root : str, optional
        The plant's root joint every trial flies ("euler", the default, or "freeflyer").
    """
    from tqdm import tqdm

    from ..robot.model import ROOTS

    from ..scenario.conditions import load_conditions
    from .montecarlo import check_gains_files, run_campaign

    if variable not in VARIABLES:
        raise CompareError(f"--variable = {variable!r}: expected one of {list(VARIABLES)}")
    levels = [float(v) for v in levels]
    if not levels or len(set(levels)) != len(levels) or not all(math.isfinite(v) and v >= 0 for v in levels):
        raise CompareError(f"--levels = {','.join(f'{v:g}' for v in levels)!r}: expected distinct finite levels >= 0 "
                           f"({VARIABLES[variable][1]})")
    if trials < 1:
        raise CompareError(f"--trials = {trials}: expected at least 1")
    kinds = check_kinds(kinds)
    gains = check_gains_files(gains, kinds)             # each gains file is read against the robot at level one
    load_conditions(base, source="--base")
    levels = sorted(levels)
    if root is not None and root not in ROOTS:
        raise CompareError(f"--root = {root!r}: expected one of {list(ROOTS)}")
    files = {level: _level_files(variable, level, base, seed, root or "")   # all checked before any trial
             for level in levels}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    check_settings(out / "sweep_settings.json", {"variable": variable, "levels": levels, "trials": trials,
                                                 "kinds": list(kinds), "base": base, "seed": seed, "robot": robot,
                                                 **({"gains": _gains_texts(gains)} if gains else {}),
                                                 **({"root": root} if root not in (None, "euler") else {})},
                   resume, "sweep")
    result = {"variable": variable, "meaning": VARIABLES[variable][0], "unit": VARIABLES[variable][1],
              "base": base, "trials": trials, "kinds": list(kinds), "seed": seed, "target": SUCCESS_TARGET,
              "gains": gains or "built-in",
              "min_trials_for_strict_limit": min_trials_for_target(), "levels": []}
    start = time.perf_counter()
    for level in tqdm(levels, desc=f"{variable} levels", unit="level", disable=not progress):
        folder = out / _level_name(variable, level)
        folder.mkdir(parents=True, exist_ok=True)
        written = {name: write_atomic(folder / name, text) for name, text in files[level].items()}
        conditions = str(written["profile.toml"]) if "profile.toml" in written else base
        summary = run_campaign(trials, folder / "campaign", kinds=kinds, config=written["montecarlo.toml"],
                               resume=True, workers=workers, progress=progress, robot=robot, conditions=conditions,
                               gains=gains)
        result["levels"].append({"level": level, **{k: {
            "trials": summary[k]["trials"], "successes": summary[k]["successes"],
            "success_rate": summary[k]["success_rate"], "ci95": summary[k]["ci95"],
            "failures_by_criterion": summary[k]["failures_by_criterion"]} for k in kinds}})
        result["limits"] = {}
        done = result["levels"]
        for k in kinds:
            lim, strict = limits([lv["level"] for lv in done], [lv[k]["success_rate"] for lv in done],
                                 [lv[k]["ci95"][0] for lv in done])
            top = max(lv["level"] for lv in done)
            result["limits"][k] = {"limit": lim, "strict_limit": strict,
                                   "complete": len(done) == len(levels),
                                   "limit_at_top": lim == top, "strict_limit_at_top": strict == top}
        result["wall_time_s"] = time.perf_counter() - start
        write_outputs(result, out)
    return result


def _gains_texts(gains: dict) -> dict:
    """``{kind: the gains file's text}``: what a resumed sweep must fly again (the file, not only its name)."""
    return {k: Path(v).read_text() for k, v in gains.items()}


def _fmt_level(v, at_top: bool = False) -> str:
    """A limit as the tables show it: "none", the level, or ">= level" when it is the largest level swept (the
    success rate never fell below the target: the true limit lies beyond the sweep)."""
    return "none" if v is None else f">= {v:g}" if at_top else f"{v:g}"


def write_outputs(result: dict, out: Path) -> None:
    """sweep.json, sweep.md, sweep.png and report.html of ``result``, each written whole."""
    import json

    from ..scenario.figures import new_figure, save_figure
    from ..scenario.report import Report

    kinds, var, unit = result["kinds"], result["variable"], result["unit"]
    fig = new_figure(figsize=(7.5, 4.5))
    ax = fig.subplots()
    x = np.array([lv["level"] for lv in result["levels"]])
    for k in kinds:
        rate = np.array([100 * lv[k]["success_rate"] for lv in result["levels"]])
        lo = np.array([100 * lv[k]["ci95"][0] for lv in result["levels"]])
        hi = np.array([100 * lv[k]["ci95"][1] for lv in result["levels"]])
        line, = ax.plot(x, rate, "o-", label=k)
        ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.15)
    ax.axhline(100 * result["target"], color="k", ls="--", lw=0.8, label=f"{100 * result['target']:g} %")
    ax.set_xlabel(f"{result['meaning']} [{unit}]")
    ax.set_ylabel("mission success [%] (band: 95 % Wilson interval)")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"Where it breaks: {var} on the {Path(result['base']).stem} profile, {result['trials']} trials "
                 "per level", fontsize=10)
    fig.tight_layout()
    save_figure(fig, out / "sweep.png")
    rep = Report(f"uar-pin sweep: {var} ({result['meaning']}, {unit})", out)
    strict_note = ("" if result["trials"] >= result["min_trials_for_strict_limit"] else
                   f" (needs >= {result['min_trials_for_strict_limit']} trials per level: none with "
                   f"{result['trials']})")
    rep.text(f"Base profile {result['base']}; {result['trials']} paired trials per kind per level, the same trials "
             f"at every level (seed {result['seed']}). Limit: the largest level up to which the success rate "
             f"stays >= {100 * result['target']:g} % ('>=': it never fell below in the levels swept); strict: the same "
             f"for the Wilson lower bound{strict_note}. Gains: "
             + ("the built-in ones." if result.get("gains", "built-in") == "built-in" else
                "; ".join(f"{k} from {v}" for k, v in result["gains"].items()) + ", the others built-in."))
    rep.table(["kind", f"limit ({unit})", f"strict limit ({unit})"],
              [[k, _fmt_level(v["limit"], v["limit_at_top"]), _fmt_level(v["strict_limit"], v["strict_limit_at_top"])]
               for k, v in result["limits"].items()])
    rep.table([f"{var} ({unit})", *(f"{k}: successes, rate, 95 % interval" for k in kinds)],
              [[f"{lv['level']:g}", *(f"{lv[k]['successes']}/{lv[k]['trials']}, {100 * lv[k]['success_rate']:.1f} %, "
                                      f"{100 * lv[k]['ci95'][0]:.1f}-{100 * lv[k]['ci95'][1]:.1f} %" for k in kinds)]
               for lv in result["levels"]])
    rep.figure("sweep.png", "success rate vs level, one line per kind, with the 95 % line")
    write_atomic(out / "sweep.md", rep.markdown())
    write_atomic(out / "report.html", rep.html())
    write_atomic(out / "sweep.json", json.dumps(result, indent=2, default=float))
