"""Monte-Carlo trials per second of two source trees, interleaved (a benchmark, not a test).

    python benchmarks/montecarlo_trials.py --before OLD_CHECKOUT --after . --trials 32 --repeats 3 \\
        --conditions ideal,lab --json mc_trials.json

Each measurement is a fresh process on one tree (``PYTHONPATH=TREE``): it loads the robot and the compiled loop
(from the compile cache), flies one warm batch, then times ``--trials`` trials of
:func:`uar_pin.jobs.montecarlo.run_trials` in batches as ``uar montecarlo`` makes them (the tree's own default
batch size, or ``--batch``; the 50 s mission, the paper's robot, LADRC, the built-in campaign settings, all
cores) -- the trials one process of ``uar montecarlo`` runs, start-up and report excluded. The trees alternate
(before, after, before, after, ...) so that both see the same load on a shared machine; the medians and their
ratio are reported per conditions profile.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
from pathlib import Path

_CHILD = r"""
import json, sys, time
from uar_pin.jobs.montecarlo import load_mc_config, run_trials
trials, batch, conditions = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
cfg = load_mc_config()
cfg["conditions"] = conditions
batch = batch or cfg["batch"]                               # 0: the tree's own default, as `uar montecarlo`
run_trials("ladrc", range(batch), cfg)                      # warm: compiled, buffers allocated
t0 = time.perf_counter()
rows = [r for a in range(batch, batch + trials, batch) for r in run_trials("ladrc", range(a, a + batch), cfg)]
seconds = time.perf_counter() - t0
import uar_pin
print(json.dumps({"trials_per_s": len(rows) / seconds, "successes": sum(r["success"] for r in rows),
                  "trials": len(rows), "batch": batch, "package": uar_pin.__file__}))
"""


def measure(tree: Path, trials: int, batch: int, conditions: str) -> dict:
    """One process on ``tree``: its trials per second."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    run = subprocess.run([sys.executable, "-c", _CHILD, str(trials), str(batch), conditions], env=env, cwd=tree,
                         capture_output=True, text=True, check=True)      # cwd: `-c` puts it first on the path
    return json.loads(run.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, help="the source tree before (a checkout holding uar_pin/)")
    parser.add_argument("--after", default=str(Path(__file__).resolve().parents[1]),
                        help="the source tree after (default: this one)")
    parser.add_argument("--trials", type=int, default=32, help="timed trials per process (default 32)")
    parser.add_argument("--batch", type=int, default=0,
                        help="trials per batch (default 0: each tree's own `uar montecarlo` default)")
    parser.add_argument("--repeats", type=int, default=3, help="processes per tree and profile (default 3)")
    parser.add_argument("--conditions", default="ideal,lab", help="profiles, comma-separated (default ideal,lab)")
    parser.add_argument("--json", default=None, help="write the figures to this JSON file")
    args = parser.parse_args(argv)
    trees = {"before": Path(args.before).resolve(), "after": Path(args.after).resolve()}
    out = {"trials": args.trials, "batch": args.batch or "each tree's default", "repeats": args.repeats,
           "trees": {k: str(v) for k, v in trees.items()},
           "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                       "load_average_start": os.getloadavg()}, "profiles": {}}
    for conditions in args.conditions.split(","):
        rates, batches = {k: [] for k in trees}, {}
        for _ in range(args.repeats):
            for label, tree in trees.items():
                m = measure(tree, args.trials, args.batch, conditions)
                rates[label].append(m["trials_per_s"])
                batches[label] = m["batch"]
                if not m["package"].startswith(str(tree)):
                    raise SystemExit(f"{label}: imported {m['package']}, not the tree {tree}")
        med = {k: statistics.median(v) for k, v in rates.items()}
        out["profiles"][conditions] = {"trials_per_s": rates, "median": med, "speedup": med["after"] / med["before"],
                                       "batch": batches}
        print(f"{conditions}: before {med['before']:.2f} trials/s (batches of {batches['before']}), after "
              f"{med['after']:.2f} trials/s (batches of {batches['after']}): "
              f"{med['after'] / med['before']:.1f}x (each the median of {args.repeats} processes)", flush=True)
    out["machine"]["load_average_end"] = os.getloadavg()
    if args.json:
        from uar_pin.core.files import write_atomic

        write_atomic(args.json, json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
