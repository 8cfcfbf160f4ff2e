"""A Monte-Carlo campaign on a Dask LocalCluster, with its throughput (a benchmark, not a test).

    python benchmarks/montecarlo_cluster.py --trials 10000 --json mc_cluster.json

Starts a ``distributed.LocalCluster`` on this machine (``--workers`` processes, one thread each), runs
``uar montecarlo``'s campaign on it (:func:`uar_pin.jobs.montecarlo.run_campaign` with ``scheduler=``
the cluster's address: the batches go to the workers, the results come back to ``trials.jsonl``), and
reports trials per second and simulated env-steps per second (trials x the mission's steps / wall time)
with the success rate and its 95 % interval. Each trial is the 50 s mission at 1 ms: 50,000 closed-loop
steps, then the mission's criteria in Python. The wall time includes the workers' start-up (each loads
the robot and its compiled loop from the cache once).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10_000, help="trials (default 10,000)")
    parser.add_argument("--controller", default="ladrc", help="controller kind (default ladrc)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                        help="worker processes of the LocalCluster (default: the cores)")
    parser.add_argument("--out", default=None, help="campaign folder (default: a temporary one)")
    parser.add_argument("--json", default=None, help="write the figures to this JSON file")
    args = parser.parse_args(argv)

    from distributed import LocalCluster

    from uar_pin.core.files import write_atomic
    from uar_pin.jobs.mission import mission_scenario
    from uar_pin.jobs.montecarlo import run_campaign

    steps = mission_scenario().n_steps
    with tempfile.TemporaryDirectory(prefix="uar-mc-cluster-") as tmp:
        out = Path(args.out or Path(tmp) / "campaign")
        start = time.perf_counter()
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster:
            summary = run_campaign(args.trials, out, kinds=(args.controller,), scheduler=cluster.scheduler_address,
                                   workers=1)
        wall = time.perf_counter() - start
    s = summary[args.controller]
    result = {
        "trials": args.trials, "controller": args.controller, "cluster_workers": args.workers,
        "threads_per_worker": 1, "steps_per_trial": steps, "wall_s": wall,
        "campaign_wall_s": summary["wall_time_s"],
        "trials_per_s": args.trials / wall, "env_steps_per_s": args.trials * steps / wall,
        "success_rate": s["success_rate"], "success_ci95": s["ci95"],
        "machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                    "python": platform.python_version()},
    }
    print(f"{args.trials} trials on a LocalCluster of {args.workers} workers: {wall:.0f} s, "
          f"{result['trials_per_s']:.2f} trials/s, {result['env_steps_per_s'] / 1e6:.2f} M env-steps/s; "
          f"success {100 * s['success_rate']:.1f} %")
    if args.json:
        write_atomic(args.json, json.dumps(result, indent=2, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
