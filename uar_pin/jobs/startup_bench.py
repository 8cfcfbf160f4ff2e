"""``uar bench``'s start-up keys: what a user waits for, timed as whole processes (``python -m uar_pin.cli``).

* ``help_wall_s``: ``uar --help`` (parsing imports nothing heavy: ``tests/test_cli_startup.py``);
* ``mission_import_s``: ``import uar_pin.jobs.mission`` and the matplotlib the mission draws with -- the
  floor under every mission run (NumPy, CasADi, Pinocchio, matplotlib);
* ``mission_wall_s``: ``uar mission --replay none`` on a warm compile cache (the replay left out), the
  whole process from its start to its exit;
* ``mission_with_replay_wall_s``: ``uar mission`` as a user runs it (the HTML replay included);
* ``fresh_cache_first_mission_s``: the same on an empty compile cache -- the first run a user makes,
  generating and compiling the closed loop's C.

Each is the median of ``repeats`` runs, the warm ones interleaved (help, import, mission, then again) so
that the machine's noise hits them alike; the fresh-cache runs each get a new empty cache folder. The
processes run this copy of ``uar_pin`` (its folder first on ``PYTHONPATH``), with the caller's
environment otherwise; the warm runs use the caller's cache (``$UAR_PIN_CACHE``, ...), filled first by
one run that is not counted.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["startup_benchmark", "time_process"]

_PACKAGE_ROOT = Path(__file__).resolve().parents[2]      # the folder holding this uar_pin


def _env(cache: str | None = None) -> dict:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(_PACKAGE_ROOT),
                                                                      os.environ.get("PYTHONPATH")])))
    if cache is not None:
        env["UAR_PIN_CACHE"] = cache
    return env


def time_process(args: list[str], env: dict, cwd: str | Path) -> float:
    """Wall time (s) of ``python ARGS`` from its start to its exit; a failed process is an error."""
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, *args], env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if run.returncode != 0:
        raise RuntimeError(f"`python {' '.join(args)}` failed (exit {run.returncode}): "
                           f"{(run.stderr.strip().splitlines() or [''])[-1]}")
    return wall


def startup_benchmark(repeats: int = 5, fresh_repeats: int = 2, progress=print) -> dict:
    """Time the start-up keys (module docstring); return them, with every sample.

    Parameters
    ----------
    repeats : int
        Interleaved runs of each warm measurement (medians are reported).
    fresh_repeats : int
        Runs on an empty compile cache (0: leave that measurement out; each compiles the closed loop).
    progress : callable
        Receives one line per stage.
    """
    mission = ["-m", "uar_pin.cli", "mission", "--replay", "none", "--out"]
    with_replay = ["-m", "uar_pin.cli", "mission", "--out"]
    probe = ("import uar_pin.jobs.mission, uar_pin.scenario.figures as f, mpl_toolkits.mplot3d; "
             "f.import_matplotlib()")
    with tempfile.TemporaryDirectory(prefix="uar-bench-startup-") as tmp:
        env = _env()
        progress("start-up: one mission run to fill the compile cache (not counted) ...")
        time_process(mission + [f"{tmp}/warmup"], env, tmp)
        samples: dict[str, list[float]] = {"help_wall_s": [], "mission_import_s": [], "mission_wall_s": [],
                                           "mission_with_replay_wall_s": []}
        for k in range(repeats):
            samples["help_wall_s"].append(time_process(["-m", "uar_pin.cli", "--help"], env, tmp))
            samples["mission_import_s"].append(time_process(["-c", probe], env, tmp))
            samples["mission_wall_s"].append(time_process(mission + [f"{tmp}/warm{k}"], env, tmp))
            samples["mission_with_replay_wall_s"].append(time_process(with_replay + [f"{tmp}/replay{k}"], env, tmp))
        fresh = []
        for k in range(fresh_repeats):
            with tempfile.TemporaryDirectory(prefix="cache-", dir=tmp) as cache:
                fresh.append(time_process(mission + [f"{tmp}/fresh{k}"], _env(cache), tmp))
    out = {key: statistics.median(v) for key, v in samples.items()}
    out["samples_s"] = dict(samples)
    if fresh:
        out["fresh_cache_first_mission_s"] = statistics.median(fresh)
        out["samples_s"]["fresh_cache_first_mission_s"] = fresh
    progress(f"start-up: uar --help {out['help_wall_s']:.2f} s, imports {out['mission_import_s']:.2f} s, "
             f"uar mission --replay none {out['mission_wall_s']:.2f} s warm "
             f"({out['mission_with_replay_wall_s']:.2f} s with the replay)"
             + (f", {out['fresh_cache_first_mission_s']:.2f} s on a fresh cache" if fresh else "")
             + f" (medians of {repeats}" + (f" and {fresh_repeats}" if fresh else "") + " runs)")
    return out
