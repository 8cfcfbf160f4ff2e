"""``uar compare``: a fair, paired comparison of the controller kinds under each flight-conditions profile.

For each profile (``ideal``, ``lab``, ``outdoor`` or a profile file):

1. optionally (``tune_budget``), every kind is tuned with **the same budget and the same cost**: the robust
   mission cost of :func:`uar_pin.tuning.run.run_tuning` (``cost="mission"``: the mission under that profile,
   measurement noise on, averaged over ``tune_trials`` sampled trials with common random numbers) on the
   ``tune_loop`` loop (or every loop: ``"all"``), seeded with ``seed`` and trial seed ``seed + 1`` -- trials
   the campaign never flies (campaign trial ``i`` draws from ``default_rng([seed, i])``) -- under one tuning
   config for every kind (``tune_config``: its ``[abc]`` colony and its ``[mission]`` weights; default the
   built-in config). Without a budget every kind flies its built-in
   gains, and the outputs say so;
2. one Monte-Carlo campaign (:func:`uar_pin.jobs.montecarlo.run_campaign`) with every kind on the same trials:
   trial ``i`` draws the same vehicle, bottle, gusts, noise and conditions for every kind, so the samples are
   **paired**;
3. the statistics (:mod:`uar_pin.scenario.stats`): per kind the success rate with its 95 % Wilson interval and
   the failures per criterion; per pair of kinds McNemar's exact test on success and on each criterion's
   failure (the discordant counts beside it), and Wilcoxon's signed-rank test on the per-trial RMSE of x, y, z
   and the 3D position (a diverged trial ranked worst) with the median paired difference.

Outputs in ``out``: ``compare.json`` (the settings, checked on ``--resume``), ``montecarlo.toml`` (the
campaigns' config), one folder per profile (``<profile>/campaign``: the campaign's own outputs;
``<profile>/tuning/<kind>``: each tuning run), and, rewritten after every profile (so an interrupted comparison
keeps what it measured), ``comparison.json``, ``comparison.md`` (the tables), ``comparison.png`` (success
rates with their intervals, the 3D RMSE distributions) and ``report.html``. Each campaign is checkpointed by
its ``trials.jsonl``; ``resume`` continues the profile that was cut, the finished ones cost nothing.
"""

from __future__ import annotations

import itertools
import json
import time
from pathlib import Path

import numpy as np

from ..core.errors import UarError
from ..core.files import check_resumed_settings, write_atomic
from ..scenario.stats import paired_success, rmse_3d, wilcoxon_paired, wilson

__all__ = ["CompareError", "check_kinds", "mc_config_text", "profile_statistics", "run_comparison"]

AXES = ("x", "y", "z", "3d")           # RMSE samples compared: per axis and the 3D position
TUNE_SEED_OFFSET = 1                   # the tuning's trial seed: seed + 1, apart from the campaign's trials


class CompareError(UarError):
    """An invalid comparison or sweep request; the message names the option, the value and the expectation."""


def check_kinds(kinds, option: str = "--kinds") -> tuple[str, ...]:
    """``kinds`` (None: every registered kind, :func:`uar_pin.control.kinds.kind_names`), each registered, at
    least two and none twice -- a paired comparison needs two."""
    from ..control.kinds import kind_names

    known = kind_names()
    kinds = tuple(known if kinds is None else kinds)
    bad = [k for k in kinds if k not in known]
    if bad or len(set(kinds)) != len(kinds) or len(kinds) < 1:
        raise CompareError(f"{option} = {','.join(kinds)!r}: expected distinct registered controller kinds "
                           f"from {list(known)}")
    return kinds


def mc_config_text(**settings) -> str:
    """A Monte-Carlo config file (:data:`uar_pin.jobs.montecarlo.MC_CONFIG`'s keys) with ``settings`` written
    over the defaults; validated by :func:`uar_pin.jobs.montecarlo.load_mc_config` when a campaign reads it."""
    from ..core.config import parse_toml
    from .montecarlo import MC_CONFIG, McError

    values = parse_toml(MC_CONFIG, "<built-in>", McError)["montecarlo"]
    unknown = sorted(set(settings) - set(values))
    if unknown:
        raise CompareError(f"montecarlo.{unknown[0]}: expected a key of the Monte-Carlo config")
    values.update(settings)
    return "[montecarlo]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in values.items())


def _rows_by_kind(rows: list[dict], kinds) -> dict:
    """``{kind: {trial: row}}`` of a campaign's rows."""
    return {k: {r["trial"]: r for r in rows if r["controller"] == k} for k in kinds}


def _rmse(row: dict, axis: str) -> float:
    return rmse_3d(row["rmse"]) if axis == "3d" else float(row["rmse"][axis])


def profile_statistics(rows: list[dict], kinds) -> dict:
    """The statistics of one campaign's rows (module docstring): ``{"kinds": {kind: ...}, "pairs": [...]}``.

    Pairs are formed on the trial indices both kinds flew. RMSE values are in m.
    """
    from .mission import CRITERIA

    by = _rows_by_kind(rows, kinds)
    out = {"kinds": {}, "pairs": []}
    for k in kinds:
        mine = list(by[k].values())
        n, s = len(mine), sum(r["success"] for r in mine)
        flew = [r for r in mine if r.get("diverged_at") is None]
        out["kinds"][k] = {
            "trials": n, "successes": s, "success_rate": s / n if n else None, "ci95": list(wilson(s, n)),
            "failures_by_criterion": {c: sum(c in r["failed"] for r in mine) for c in CRITERIA},
            "diverged": n - len(flew),
            "rmse_median": {a: float(np.median([_rmse(r, a) for r in flew])) if flew else None for a in AXES}}
    for a, b in itertools.combinations(kinds, 2):
        common = sorted(set(by[a]) & set(by[b]))
        ra, rb = [by[a][i] for i in common], [by[b][i] for i in common]
        div_a = [r.get("diverged_at") is not None for r in ra]
        div_b = [r.get("diverged_at") is not None for r in rb]
        out["pairs"].append({
            "a": a, "b": b, "trials": len(common),
            "success": paired_success([r["success"] for r in ra], [r["success"] for r in rb]),
            "criteria": {c: paired_success([c in r["failed"] for r in ra], [c in r["failed"] for r in rb])
                         for c in CRITERIA},
            "rmse": {x: wilcoxon_paired([_rmse(r, x) for r in ra], [_rmse(r, x) for r in rb], div_a, div_b)
                     for x in AXES}})
    return out


def _settings(trials, profiles, kinds, seed, tune_budget, tune_trials, tune_loop, robot, tune_config=None,
              root: str | None = None) -> dict:
    mine = {"trials": trials, "profiles": list(profiles), "kinds": list(kinds), "seed": seed,
            "tune_budget": tune_budget, "tune_trials": tune_trials if tune_budget else None,
            "tune_loop": tune_loop if tune_budget else None, "robot": robot}
    if root not in (None, "euler"):                 # recorded off the default only: older records still resume
        mine["root"] = root
    if tune_budget and tune_config is not None:     # the config's text: a resumed comparison tunes the same way
        mine["tune_config"] = tune_config.text
    return mine


def check_settings(path: Path, mine: dict, resume: bool, what: str, error=CompareError) -> None:
    """Record a job's settings in ``path``; without ``resume`` an existing record is an error (nothing is
    overwritten), with it a record of other settings is refused, naming the first that differs -- except that
    ``kinds`` may grow (a kind added to a finished comparison flies the same trials; the others' are kept)."""
    if path.exists():
        if not resume:
            raise error(f"{path} exists: expected --resume to continue that {what}, or another --out")
        check_resumed_settings(path, mine, what, error, may_grow=("kinds",))
    write_atomic(path, json.dumps(mine, indent=2))


def _tuned_gains(profile: str, kinds, folder: Path, budget: int, trials: int, loop: str, seed: int,
                 robot, progress: bool, config=None) -> dict:
    """``{kind: gains.toml}`` of every kind tuned on ``profile`` with the same budget and robust cost; a run
    whose ``gains.toml`` and ``tuning.json`` exist is not run again, a cut one resumes from its checkpoint."""
    from ..tuning.run import run_tuning

    out = {}
    for kind in kinds:
        where = folder / kind
        if not ((where / "gains.toml").exists() and (where / "tuning.json").exists()):
            run_tuning(loop, controller=kind, budget=budget, seed=seed, out=where,
                       resume=(where / "checkpoint.json").exists(), progress=progress, robot=robot,
                       config=config, cost="mission", conditions=profile, trials=trials, trial_seed=seed + TUNE_SEED_OFFSET)
        out[kind] = where / "gains.toml"
    return out


def _check_tuning_available() -> None:
    """The robust mission cost must exist in :func:`run_tuning` for ``tune_budget``."""
    import inspect

    from ..tuning.run import run_tuning

    if "cost" not in inspect.signature(run_tuning).parameters:
        raise CompareError("--tune-budget: this uar-pin's `uar tune` has no mission cost (cost=\"mission\"): "
                           "expected no --tune-budget (the comparison then flies the built-in gains)")


def run_comparison(trials: int, out, profiles=("ideal", "lab", "outdoor"), kinds=None, seed: int = 0,
                   tune_budget: int | None = None, tune_trials: int = 4, tune_loop: str = "position",
                   resume: bool = False, workers: int | None = None, progress: bool = True,
                   robot: str | None = None, tune_config=None, root: str | None = None) -> dict:
    """Run (or resume) the comparison (module docstring); return ``comparison.json``'s content.

    Parameters
    ----------
    trials : int
        Paired trials per kind per profile.
    out : path
        Output folder.
    profiles : sequence of str
        Conditions profiles: shipped names or profile files.
    kinds : sequence of str, optional
        Registered controller kinds (default: every registered kind).
    seed : int
        The campaigns' seed (trial ``i`` draws from ``default_rng([seed, i])``) and the tuners'.
    tune_budget : int, optional
        Closed-loop evaluations per kind per profile for the tuning; None: the built-in gains.
    tune_trials : int
        Sampled mission trials the robust cost averages.
    tune_loop : str
        The loop tuned (``attitude``, ``position`` or ``arm``), or ``"all"``: every loop's channels.
    resume : bool
        Continue the comparison in ``out`` (the same settings).
    workers : int, optional
        Threads for the compiled batches (default: all cores).
    progress : bool
        Progress bars (profiles, then each campaign's trials).
    robot : str, optional
        A robot file (default: the paper's hexarotor).
    tune_config : path, optional
        The tuning config TOML every kind is tuned with (``uar tune --print-config``; its ``[abc]`` colony
        and ``[mission]`` weights; the trials, their seed and the profile are the comparison's). Default: the
        built-in config.
    root : str, optional
        The plant's root joint every trial and every tuner flies ("euler", the default, or "freeflyer").
    """
    from tqdm import tqdm

    from ..scenario.conditions import load_conditions
    from .montecarlo import run_campaign

    if trials < 1:
        raise CompareError(f"--trials = {trials}: expected at least 1")
    kinds = check_kinds(kinds)
    if len(kinds) < 2:
        raise CompareError(f"--kinds = {','.join(kinds)!r}: expected at least two kinds to compare")
    profiles = tuple(profiles)
    names = [_profile_name(p) for p in profiles]
    if not profiles or len(set(names)) != len(names):
        raise CompareError(f"--profiles = {','.join(profiles)!r}: expected distinct profile names or files (of "
                           "distinct names: each names its results' folder)")
    for p in profiles:
        load_conditions(p, source="--profiles")            # a bad profile fails here, before any trial
    if tune_budget is not None:
        if tune_budget < 1 or tune_trials < 1:
            raise CompareError(f"--tune-budget = {tune_budget}, --tune-trials = {tune_trials}: expected both >= 1")
        _check_tuning_available()
    elif tune_config is not None:
        raise CompareError(f"--tune-config = {tune_config}: expected --tune-budget with it (without a budget "
                           "nothing is tuned)")
    robot_obj = None
    if robot is not None or root not in (None, "euler"):   # the robot the tuners fly, on the campaigns' root
        from ..robot.model import ROOTS, load_robot

        if root is not None and root not in ROOTS:
            raise CompareError(f"--root = {root!r}: expected one of {list(ROOTS)}")
        robot_obj = load_robot(robot_file=robot, root=root or "euler") if robot else load_robot(root=root)
    tuning_config = None
    if tune_budget is not None:
        from ..robot.model import load_robot
        from ..tuning.config import load_config
        from ..tuning.mission_cost import ALL_LOOPS

        loops = [n for n, chans in (robot_obj or load_robot()).loops.items() if chans]
        if tune_loop != ALL_LOOPS and tune_loop not in loops:
            raise CompareError(f"--tune-loop = {tune_loop!r}: expected one of {[*loops, ALL_LOOPS]}")
        tuning_config = load_config(tune_config, robot_obj)   # a bad tuning config fails here, before any trial
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    check_settings(out / "compare.json", _settings(trials, profiles, kinds, seed, tune_budget, tune_trials,
                                                   tune_loop, robot, tuning_config, root), resume, "comparison")
    mc_config = write_atomic(out / "montecarlo.toml", mc_config_text(seed=seed, root=root or ""))
    result = {"trials": trials, "kinds": list(kinds), "seed": seed, "tuned": tune_budget is not None,
              "tuning": (f"each kind's {tune_loop} loop tuned on the mission cost under the profile, "
                         f"{tune_budget} evaluations, {tune_trials} trials (trial seed {seed + TUNE_SEED_OFFSET}), "
                         f"tuning config {tuning_config.source}"
                         if tune_budget else "not tuned: every kind flies its built-in gains"),
              "profiles": {}}
    start = time.perf_counter()
    bar = tqdm(profiles, desc="profiles", unit="profile", disable=not progress)
    for profile, name in zip(bar, names):
        bar.set_postfix_str(name)
        gains = None
        if tune_budget:
            gains = _tuned_gains(profile, kinds, out / name / "tuning", tune_budget, tune_trials, tune_loop, seed,
                                 robot_obj, progress, tuning_config)
        summary = run_campaign(trials, out / name / "campaign", kinds=kinds, config=mc_config, resume=True,
                               workers=workers, progress=progress, robot=robot, conditions=profile, gains=gains)
        rows = _read_rows(out / name / "campaign")
        result["profiles"][name] = {"profile": profile, "wall_time_s": summary["wall_time_s"],
                                    "gains": {k: str(v) for k, v in (gains or {}).items()} or "built-in",
                                    **profile_statistics(rows, kinds)}
        result["wall_time_s"] = time.perf_counter() - start
        write_outputs(result, out)                           # after every profile: a cut run keeps its tables
    bar.close()
    return result


def _profile_name(profile: str) -> str:
    """The name of a profile's results: a shipped name itself, a file's stem."""
    return Path(profile).stem if profile.endswith(".toml") else profile


def _read_rows(folder: Path) -> list[dict]:
    from .montecarlo import _read

    return _read(folder / "trials.jsonl")


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def _cm(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:+.3f}"


def _p(p: float) -> str:
    return f"{p:.3g}" if p >= 1e-4 else f"{p:.1e}"


def tables(result: dict) -> list[tuple[str, list, list]]:
    """The comparison's tables: ``(title, header, rows)``, shared by comparison.md and report.html."""
    kinds = result["kinds"]
    out = []
    rows = []
    for name, prof in result["profiles"].items():
        for k in kinds:
            s = prof["kinds"][k]
            rows.append([name, k, f"{s['successes']}/{s['trials']}", _pct(s["success_rate"]),
                         f"{100 * s['ci95'][0]:.1f}-{100 * s['ci95'][1]:.1f} %", s["diverged"],
                         *(f"{100 * s['rmse_median'][a]:.3f}" if s["rmse_median"][a] is not None else "-"
                           for a in AXES)])
    out.append(("Success rate per profile and kind (95 % Wilson interval); median RMSE over the trials that flew "
                "to the end (cm)", ["profile", "kind", "successes", "rate", "95 % interval", "diverged",
                                    *(f"RMSE {a} (cm)" for a in AXES)], rows))
    rows = []
    for name, prof in result["profiles"].items():
        for pr in prof["pairs"]:
            s = pr["success"]
            rows.append([name, f"{pr['a']} vs {pr['b']}", pr["trials"], s["both"], s["only_a"], s["only_b"],
                         s["neither"], _p(s["p"]),
                         *(f"{_cm(pr['rmse'][a]['median_difference'])} (p {_p(pr['rmse'][a]['p'])})" for a in AXES)])
    out.append(("Paired tests: success (McNemar exact; only A / only B = discordant pairs) and RMSE (Wilcoxon "
                "signed-rank; median of A - B in cm over the pairs that both flew to the end, p in brackets; a "
                "diverged trial ranks worst)",
                ["profile", "A vs B", "pairs", "both succeed", "only A", "only B", "neither", "McNemar p",
                 *(f"RMSE {a}: A - B (cm)" for a in AXES)], rows))
    rows = []
    for name, prof in result["profiles"].items():
        for pr in prof["pairs"]:
            for c, s in pr["criteria"].items():
                rows.append([name, f"{pr['a']} vs {pr['b']}", c, prof["kinds"][pr["a"]]["failures_by_criterion"][c],
                             prof["kinds"][pr["b"]]["failures_by_criterion"][c], s["only_a"], s["only_b"],
                             _p(s["p"])])
    out.append(("Failures per criterion (trials), with McNemar's exact test on each criterion's failure",
                ["profile", "A vs B", "criterion", "A failed", "B failed", "only A failed", "only B failed",
                 "McNemar p"], rows))
    return out


def _figure(result: dict, rmse_cm: dict, path: Path) -> None:
    """``comparison.png``: success rate with its 95 % Wilson interval per profile and kind; the 3D RMSE (cm) of
    ``rmse_cm[profile][kind]``."""
    from ..scenario.figures import new_figure, save_figure

    kinds, names = result["kinds"], list(result["profiles"])
    fig = new_figure(figsize=(11, 4.2))
    ax, bx = fig.subplots(1, 2)
    width = 0.8 / len(kinds)
    for j, k in enumerate(kinds):
        xs = np.arange(len(names)) + (j - (len(kinds) - 1) / 2) * width
        stats = [result["profiles"][n]["kinds"][k] for n in names]
        rate = np.array([100 * (s["success_rate"] or 0.0) for s in stats])
        lo = np.clip(rate - np.array([100 * s["ci95"][0] for s in stats]), 0.0, None)   # >= 0 (rounding at 0 %)
        hi = np.clip(np.array([100 * s["ci95"][1] for s in stats]) - rate, 0.0, None)
        ax.bar(xs, rate, width * 0.9, yerr=[lo, hi], capsize=4, label=k)
    ax.axhline(95, color="k", lw=0.8, ls="--", label="95 %")
    ax.set_xticks(np.arange(len(names)), names)
    ax.set_ylabel("mission success [%] (95 % Wilson interval)")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis="y")
    bx.set_title("3D position RMSE per trial (trials that flew to the end)", fontsize=10)
    data, labels = [], []
    for name in names:
        for k in kinds:
            data.append(rmse_cm[name][k] or [np.nan])
            labels.append(f"{name}\n{k}")
    bx.boxplot(data, showfliers=True, flierprops={"markersize": 2})
    bx.set_xticks(np.arange(1, len(labels) + 1), labels)
    bx.set_yscale("log")
    bx.set_ylabel("3D RMSE [cm]")
    bx.tick_params(axis="x", labelsize=7)
    bx.grid(alpha=0.3, axis="y")
    fig.suptitle(f"Paired comparison, {result['trials']} trials per kind per profile ({result['tuning']})",
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def write_outputs(result: dict, out: Path) -> None:
    """comparison.json, comparison.md, comparison.png and report.html of ``result``, each written whole."""
    from ..scenario.report import Report

    rmse_cm = {}                                       # the 3D RMSE per trial that flew to the end, cm
    for name in result["profiles"]:
        by = _rows_by_kind(_read_rows(out / name / "campaign"), result["kinds"])
        rmse_cm[name] = {k: [100 * rmse_3d(r["rmse"]) for r in by[k].values() if r.get("diverged_at") is None]
                         for k in result["kinds"]}
    _figure(result, rmse_cm, out / "comparison.png")
    rep = Report("uar-pin: paired comparison of the controllers under flight conditions", out)
    rep.text(f"{result['trials']} paired trials per kind per profile (campaign seed {result['seed']}; trial i draws "
             f"the same for every kind); {result['tuning']}. Wall time of the run that wrote this: "
             f"{result['wall_time_s']:.0f} s.")
    for title, header, rows in tables(result):
        rep.heading(title.split(":")[0].split(" (")[0])
        rep.text(title)
        rep.table(header, rows)
    rep.figure("comparison.png", "success rates with their 95 % Wilson intervals; 3D RMSE per trial")
    write_atomic(out / "comparison.md", rep.markdown())
    write_atomic(out / "report.html", rep.html())
    write_atomic(out / "comparison.json", json.dumps(result, indent=2, default=float))
