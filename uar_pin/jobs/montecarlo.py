"""``uar montecarlo``: the mission under uncertainty, many times, with a success rate and its confidence.

Each trial flies the mission (:mod:`uar_pin.scenario.mission`) with its own draws from its own seeded
generator (trial ``i`` of seed ``s`` draws from ``default_rng([s, i])``, so a trial is the same whatever the
order, the batch or the machine): the true vehicle's masses and inertias, the bottle's mass, wind gusts, the
noise sequences and what the flight conditions draw -- listed in :mod:`uar_pin.scenario.trials`, which flies
the batches.

Results are appended to ``trials.jsonl`` one line per trial as soon as it
finishes, so an interrupted campaign resumes (``--resume``) with the trials
it has not run. ``summary.json`` and ``distributions.png`` hold the success
rate with a 95 % Wilson interval and the RMSE / maximum-error distributions.
The paper's real flights succeeded in 5 of 16 trials (31.25 %).

Trials run in batches through the compiled closed loop on all cores of this
machine (threads: the C code runs without the GIL), or, with
``scheduler="ADDRESS"``, on a Dask distributed cluster.

Each controller flies the mission's gains (its ``[controller] gains`` file for the mission's own kind, the
built-in defaults otherwise), or the gains file given for it (``gains={"ladrc": "tuned/gains.toml"}``,
``uar montecarlo --gains ladrc=tuned/gains.toml``): what a tuning run wrote flies the campaign.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..control.kinds import KIND_NAMES
from ..core import interrupt
from ..core.cluster import connect
from ..core.config import Checker
from ..core.files import check_resumed_settings, write_atomic
from ..scenario.stats import wilson
from ..scenario.mission import CRITERIA, evaluate_mission
from ..robot.model import ROOTS
from ..scenario.spec import check_gains, robot_file_of
from ..scenario.trials import (MC_CONFIG, McError, campaign_mission, campaign_robot, campaign_setup, fly_trials,
                               load_mc_config,
                               trial_row, trial_scenario, trial_start)

__all__ = ["MC_CONFIG", "McError", "load_mc_config", "trial_scenario", "run_trials", "replay_one_trial", "run_campaign",
           "wilson", "same_trial", "SAME_TRIAL_RTOL"]

def run_trials(kind: str, indices, cfg: dict) -> list[dict]:
    """Fly trials ``indices`` with controller ``kind`` as one batch, all with the campaign's gains for ``kind``
    (``cfg["gains"][kind]``, else the mission's); one result dict per trial (:func:`uar_pin.scenario.trials.fly_trials`).

    Self-contained (builds its robot -- ``cfg["robot"]``, a robot file, or the mission's -- and compiled loop),
    so that it also runs on a Dask worker. ``cfg["workers"]``: threads for this batch (``None``: all cores),
    passed to the call -- the compiled loop, shared by the process, is not changed.
    """
    return fly_trials(kind, indices, cfg)


def replay_one_trial(kind: str, index: int, cfg: dict, path) -> tuple[dict, object]:
    """Fly trial ``index`` of controller ``kind`` again, alone, from its seed (the same draws, inputs and compiled
    loop as its batch, so the same flight), and write its 3D replay (:mod:`uar_pin.scenario.replay3d`) to
    ``path``. Returns the trial's row (as in ``trials.jsonl``) and the replay's :class:`ReplayInfo`."""
    from ..scenario.replay3d import write_run_replay

    robot, base, gains, loop = campaign_setup(kind, cfg)
    scn, d, x0, W = trial_start(base, cfg, index, loop, gains)
    res = loop.run(x0, W, gains)
    ev = evaluate_mission(res, scn, robot)
    info = write_run_replay(path, res, robot, scn, ev["ee_path"],
                            title=f"Monte-Carlo trial {index} ({kind}): {'success' if ev['success'] else 'FAILED'}")
    return trial_row(kind, index, scn, d, res, ev), info


SAME_TRIAL_RTOL = 1e-9    # the integrals of a trial summed in C (a running sum) against NumPy's (pairwise)
_SUMS = ("rmse", "tracking_rmse")   # the row's numbers that are sums over the flight


def same_trial(a: dict, b: dict, rtol: float = SAME_TRIAL_RTOL) -> bool:
    """Whether two rows of ``trials.jsonl`` record the same flight: every verdict, draw, failed criterion and
    maximum equal, the numbers that are sums (RMSE) within ``rtol`` (relative) -- the row of a trial's summary
    (:mod:`uar_pin.scenario.summary`) against the row of its whole trajectory differ by their summation
    order only."""
    if set(a) != set(b):
        return False
    for key in a:
        if key in _SUMS:
            if set(a[key]) != set(b[key]) or not all(
                    math.isclose(a[key][c], b[key][c], rel_tol=rtol, abs_tol=0.0) for c in a[key]):
                return False
        elif json.dumps(a[key], sort_keys=True, default=float) != json.dumps(b[key], sort_keys=True, default=float):
            return False
    return True


_ROW_KEYS = {"controller": str, "trial": int, "success": bool, "rmse": dict, "max_error": dict}
CAMPAIGN_KEYS = ("mission", "seed", "mass_scale", "inertia_scale", "payload_mass", "gusts", "gust_force",
                 "gust_duration", "robot", "conditions", "gains", "root")


def _read(path: Path) -> list[dict]:
    """The trials recorded in ``path`` (``trials.jsonl``), each line checked; a last line cut short by an
    interruption (no newline) is dropped, and that trial runs again (:func:`_drop_cut_line` removes it from the
    file before more trials are appended)."""
    if not path.exists():
        return []
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise McError(f"{path}: not UTF-8 text: expected the trials.jsonl a campaign writes") from None
    lines = text.split("\n")
    rows = []
    for n, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        if n == len(lines):                   # the last line, without its newline: cut by an interruption
            continue
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            raise McError(f"{path}:{n}: not a JSON object: expected one trial per line") from None
        if not isinstance(row, dict):
            raise McError(f"{path}:{n}: {line[:40]!r}: expected a JSON object (one trial)")
        for key, kind in _ROW_KEYS.items():
            if not isinstance(row.get(key), kind) or (kind is int and isinstance(row.get(key), bool)):
                raise McError(f"{path}:{n}: {key} = {row.get(key)!r}: expected a {kind.__name__} "
                              "(a trial as this command writes it)")
        if row["trial"] < 0 or not all(isinstance(row["rmse"].get(c), (int, float)) for c in ("x", "y", "z")):
            raise McError(f"{path}:{n}: trial {row['trial']!r}, rmse {row['rmse']!r}: expected a trial index >= 0 "
                          "and x, y, z RMSE numbers")
        rows.append(row)
    return rows


def _drop_cut_line(path: Path) -> None:
    """Cut ``path`` back to its last newline: a line a kill cut short (which :func:`_read` dropped) must not have
    the next trial appended to it, which would make one line of two and the file unreadable."""
    if not path.exists():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as fh:
            fh.truncate(data.rfind(b"\n") + 1)


def _check_campaign(out: Path, cfg: dict, resume: bool) -> None:
    """Record the campaign's settings in ``out/campaign.json``; on resume, refuse other settings, naming the
    first that differs."""
    path = out / "campaign.json"
    mine = {k: cfg.get(k) for k in CAMPAIGN_KEYS}
    if path.exists() and resume:
        check_resumed_settings(path, mine, "campaign", McError, label=lambda k: f"montecarlo.{k}",
                               missing=lambda k: "" if k in ("conditions", "root") else None)
    write_atomic(path, json.dumps(mine, indent=2, default=float))


def _summary(rows: list[dict], kinds) -> dict:
    out = {}
    for kind in kinds:
        mine = [r for r in rows if r["controller"] == kind]
        n, k = len(mine), sum(r["success"] for r in mine)
        lo, hi = wilson(k, n)
        failed = {c: sum(c in r["failed"] for r in mine) for c in CRITERIA}
        out[kind] = {"trials": n, "successes": k, "success_rate": k / n if n else None, "ci95": [lo, hi],
                     "failures_by_criterion": failed,
                     "rmse_median": {c: float(np.median([r["rmse"][c] for r in mine])) if n else None
                                     for c in ("x", "y", "z")},
                     "max_error_median": {c: float(np.median([r["max_error"][c] for r in mine])) if n else None
                                          for c in ("x", "y", "z")}}
    out["paper_real_flights"] = {"trials": 16, "successes": 5, "success_rate": 0.3125,
                                 "ci95": list(wilson(5, 16))}
    return out


def _plot(rows, kinds, path: Path) -> None:
    """``distributions.png``: RMSE and maximum-error histograms (cm); no pyplot, no backend switch."""
    from ..scenario.figures import new_figure, save_figure

    fig = new_figure(figsize=(11, 6))
    axes = fig.subplots(2, 3)
    for col, c in enumerate(("x", "y", "z")):
        for row, key in enumerate(("rmse", "max_error")):
            ax = axes[row, col]
            for kind in kinds:
                vals = [r[key][c] * 100 for r in rows if r["controller"] == kind]
                if vals:
                    ax.hist(vals, bins=20, alpha=0.6, label=kind)
            ax.set_xlabel(f"{c} {key.replace('_', ' ')} [cm]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("Monte-Carlo: tracking error distributions over the mission")
    fig.tight_layout()
    save_figure(fig, path)


def check_gains_files(gains: dict | None, kinds) -> dict | None:
    """``{kind: absolute path}`` of the gains files given per controller (``None``: none), each kind one flown."""
    if not gains:
        return None
    out = {}
    for kind, path in gains.items():
        if kind not in kinds:
            raise McError(f"--gains {kind}={path}: expected a controller this campaign flies "
                          f"({', '.join(kinds)})")
        if not Path(path).is_file():
            raise McError(f"--gains {kind}={path}: no such file: expected a gains TOML (e.g. a uar tune gains.toml)")
        out[kind] = str(Path(path).resolve())
    return out


def run_campaign(trials: int, out: str | Path, kinds=KIND_NAMES, config: str | Path | None = None,
                 resume: bool = False, scheduler: str | None = None, workers: int | None = None,
                 progress: bool = True, robot=None, scheduler_timeout: float | None = None,
                 replay_trial: int | None = None, conditions: str | None = None, gains: dict | None = None,
                 root: str | None = None) -> dict:
    """Run (or resume) a campaign of ``trials`` per controller; return the summary.

    Parameters
    ----------
    trials : int
        Trials per controller.
    out : path
        Folder for trials.jsonl, summary.json, distributions.png.
    kinds : sequence of str
        Registered controller kinds (default: all of them).
    config : path, optional
        Monte-Carlo config (:data:`MC_CONFIG`).
    resume : bool
        Keep the trials already in ``out/trials.jsonl`` and run the rest; without it an existing file is an
        error (nothing is overwritten).
    scheduler : str, optional
        Address of a Dask distributed scheduler to run the batches on.
    scheduler_timeout : float, optional
        s: how long the scheduler may take to answer (default :data:`uar_pin.core.cluster.SCHEDULER_TIMEOUT`, 10 s).
    workers : int, optional
        Threads for the local batches (default: all cores).
    progress : bool
        A ``tqdm`` bar of the trials.
    replay_trial : int, optional
        Also fly trial ``replay_trial`` (0 <= it < ``trials``) of each controller again from its seed and write
        its 3D replay, ``replay_trial<N>_<kind>.html`` (:func:`replay_one_trial`), embedded in ``report.html``.
    robot : str, Path or Robot, optional
        The robot to fly: a robot file, or a Robot read from one (its file is what every trial loads, so that
        trials run on Dask workers too); it wins over the mission file's ``[robot] file``. Default: the
        mission's robot (that file's, or the paper's).
    conditions : str, optional
        A flight-conditions profile (a shipped name or a file) for every trial; it wins over the config's
        ``conditions`` and the mission's ``[conditions]``.
    gains : dict, optional
        ``{kind: gains file}``: the gains each of these controllers flies (a ``gains.toml`` of ``uar tune``);
        the others fly the mission's.
    root : str, optional
        The plant's root joint for every trial ("euler" or "freeflyer"); it wins over the config's ``root`` and
        the mission's ``[robot] root``.
    """
    from tqdm import tqdm

    if trials < 1:
        raise McError(f"trials = {trials}: expected at least 1")
    if replay_trial is not None and not (isinstance(replay_trial, int) and 0 <= replay_trial < trials):
        raise McError(f"--replay-trial = {replay_trial!r}: expected a trial index from 0 to {trials - 1} "
                      f"(--trials {trials})")
    cfg = load_mc_config(config)
    cfg["robot"] = robot_file_of(robot, McError, "trials")
    if conditions is not None:
        cfg["conditions"] = str(Path(conditions).resolve()) if Path(conditions).suffix == ".toml" else conditions
    cfg["gains"] = check_gains_files(gains, kinds)
    if root is not None:
        cfg["root"] = Checker(McError, "--root").choice("root", root, ROOTS)
    robot = campaign_robot(cfg)                        # a bad robot or mission file fails here, before any trial
    for kind in kinds:                                 # ... and a bad conditions profile or gains file
        check_gains(campaign_mission(cfg, kind, robot if cfg["robot"] else None), robot)
    client = connect(scheduler, scheduler_timeout, McError) if scheduler else None   # fails here, before any output
    out = Path(out)
    log = out / "trials.jsonl"
    out.mkdir(parents=True, exist_ok=True)     # --resume with nothing recorded yet starts the campaign (a kill
                                               # before its first trial leaves nothing to continue from)
    if log.exists() and not resume:
        raise McError(f"{log} exists: expected --resume to continue that campaign, or another --out")
    done = {(r["controller"], r["trial"]) for r in _read(log)}
    _check_campaign(out, cfg, resume)
    _drop_cut_line(log)                                # after every check: a refused resume changes nothing
    todo = [(kind, i) for kind in kinds for i in range(trials) if (kind, i) not in done]
    batches = []
    for kind in kinds:
        idx = [i for k, i in todo if k == kind]
        batches += [(kind, idx[j:j + cfg["batch"]]) for j in range(0, len(idx), cfg["batch"])]
    start = time.perf_counter()
    bar = tqdm(total=len(todo), desc="trials", unit="trial", disable=not progress)
    cfg["workers"] = workers

    def record(rows):
        with log.open("a") as fh:
            for r in rows:
                fh.write(json.dumps(r, default=float) + "\n")
        bar.update(len(rows))
        interrupt.check()               # a Ctrl-C a library swallowed stops here, the batch saved

    if scheduler:
        from distributed import as_completed

        with client:
            futures = [client.submit(run_trials, kind, idx, cfg, pure=False) for kind, idx in batches]
            for fut in as_completed(futures):
                record(fut.result())
    else:
        for kind, idx in batches:
            record(run_trials(kind, idx, cfg))
    bar.close()
    rows = _read(log)
    summary = _summary(rows, kinds)
    summary["wall_time_s"] = time.perf_counter() - start
    summary["config"] = {k: v for k, v in cfg.items()}
    write_atomic(out / "summary.json", json.dumps(summary, indent=2, default=float))
    _plot(rows, kinds, out / "distributions.png")
    replays = {}
    if replay_trial is not None:
        for kind in kinds:
            row, info = replay_one_trial(kind, replay_trial, cfg, out / f"replay_trial{replay_trial}_{kind}.html")
            recorded = next(r for r in rows if r["controller"] == kind and r["trial"] == replay_trial)
            replays[kind] = (info.path.name, same_trial(row, recorded))
    _report(out, summary, kinds, replay_trial, replays)
    return summary


def _report(out: Path, summary: dict, kinds, index: int | None, replays: dict) -> None:
    """report.md and report.html of a campaign (:mod:`uar_pin.scenario.report`): the success rate with its 95 %
    Wilson interval beside the paper's real flights, failures per criterion, median errors, the distributions
    and the replayed trial."""
    from ..scenario.report import Report, Verdict, fmt

    rep = Report("uar-pin Monte-Carlo campaign over the mission", out)
    cfg = summary["config"]
    rep.text(f"Each trial flies the mission with its own draws (seed {cfg['seed']}): true mass x "
             f"{cfg['mass_scale'][0]:g}-{cfg['mass_scale'][1]:g}, inertia x {cfg['inertia_scale'][0]:g}-"
             f"{cfg['inertia_scale'][1]:g}, bottle {cfg['payload_mass'][0]:g}-{cfg['payload_mass'][1]:g} kg, "
             f"{cfg['gusts']} gusts up to {cfg['gust_force']:g} N; wall time {summary['wall_time_s']:.1f} s.")
    paper = summary["paper_real_flights"]
    rows = [[k, summary[k]["trials"], summary[k]["successes"],
             Verdict(f"{100 * summary[k]['success_rate']:.1f} %", summary[k]["successes"] == summary[k]["trials"]),
             f"{100 * summary[k]['ci95'][0]:.1f}-{100 * summary[k]['ci95'][1]:.1f} %"] for k in kinds]
    rows.append(["the paper's real flights", paper["trials"], paper["successes"],
                 f"{100 * paper['success_rate']:.1f} %", f"{100 * paper['ci95'][0]:.1f}-{100 * paper['ci95'][1]:.1f} %"])
    rep.table(["controller", "trials", "successes", "success rate", "95 % interval (Wilson)"], rows)
    crit = list(summary[kinds[0]]["failures_by_criterion"])
    rep.table(["failed criterion (trials)", *kinds],
              [[c, *(Verdict(str(summary[k]["failures_by_criterion"][c]), summary[k]["failures_by_criterion"][c] == 0)
                     for k in kinds)] for c in crit])
    rep.table(["median error (m)", *kinds],
              [[f"{c} {key.replace('_median', '').replace('_', ' ')}", *(fmt(summary[k][key][c]) for k in kinds)]
               for key in ("rmse_median", "max_error_median") for c in ("x", "y", "z")])
    rep.figure("distributions.png", "RMSE and maximum-error distributions over the trials")
    for kind, (name, same) in replays.items():
        rep.heading(f"trial {index} ({kind})")
        rep.text(f"Trial {index} flown again from its seed: " + ("the same result as in trials.jsonl." if same else
                 "NOT the result recorded in trials.jsonl (a campaign resumed with other settings?)."))
        rep.replay(name, f"3D replay of trial {index} ({kind})")
    rep.write()
