"""Tuning that improves the flight (issue 14, part 4): the step cost against the mission cost, checked on fresh seeds.

    python benchmarks/robust_tuning.py --out runs/robust --budget 80 --trials 4 --campaign 40

For each controller kind (every registered one, or ``--controllers``), on the paper's robot:

1. the new user's way: tune the position loop on its step sequence (Eq. 41, ``--step-budget`` evaluations);
2. the robust way: tune the position loop on the mission cost (:mod:`uar_pin.tuning.mission_cost`) under
   ``--conditions`` (``lab``) over ``--trials`` K sampled trials (seed ``--trial-seed``), ``--budget`` evaluations;
3. fly a Monte-Carlo campaign of ``--campaign`` N trials on FRESH seeds (campaign seed ``--campaign-seed``, not the
   tuning's trial seed) under the same profile with the default, the step-tuned and the mission-tuned gains --
   the same N trials for all three (paired).

Writes ``robust_tuning.json`` (every number) and ``robust_tuning.md`` (the table: median x/y RMSE, success with
its 95 % Wilson interval, the paired tests against the default gains, and the *fresh cost*: the mission cost's
per-trial score, :func:`uar_pin.tuning.mission_cost.trial_score`, on the campaign's fresh trials -- the job the
tuner was given, measured where it did not tune) into ``--out``. ``--rescore`` recomputes the fresh costs and the
tables of a finished run from its campaigns' ``trials.jsonl`` without flying anything. An experiment, not a test:
what it prints is what it measured.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path


def main(argv=None) -> int:
    from uar_pin.control.kinds import KIND_NAMES

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="robust_tuning_out", help="output folder")
    parser.add_argument("--controllers", nargs="+", default=list(KIND_NAMES), help="controller kinds (default: all)")
    parser.add_argument("--loop", default="position", help="loop tuned (default position; all: every loop, mission "
                        "cost only -- the step cost then tunes the position loop)")
    parser.add_argument("--budget", type=int, default=80, help="evaluations of the mission-cost tuning (default 80)")
    parser.add_argument("--step-budget", type=int, nargs="+", default=[4000],
                        help="evaluations of the step-cost tuning, one run each (default 4000, the issue's)")
    parser.add_argument("--food-sources", type=int, default=8,
                        help="ABC colony of the mission-cost tuning (default 8: 16 evaluations per cycle)")
    parser.add_argument("--step-food-sources", type=int, default=40,
                        help="ABC colony of the step-cost tuning (default 40, the tuning config's)")
    parser.add_argument("--trials", type=int, default=4, help="K, trials per gain set of the mission cost (default 4)")
    parser.add_argument("--trial-seed", type=int, default=1000, help="seed of the tuning trials (default 1000)")
    parser.add_argument("--campaign", type=int, default=40, help="N, fresh trials per campaign (default 40)")
    parser.add_argument("--campaign-seed", type=int, default=2026, help="seed of the campaigns (default 2026)")
    parser.add_argument("--margin-weight", type=float, default=0.0,
                        help="the mission cost's [mission] margin_weight (default 0: off)")
    parser.add_argument("--conditions", default="lab", help="flight conditions of tuning and campaigns (default lab)")
    parser.add_argument("--rescore", action="store_true", help="recompute the fresh costs and tables of the run in "
                        "--out from its campaigns (nothing is flown)")
    args = parser.parse_args(argv)
    if args.rescore:
        return rescore(Path(args.out))
    if args.campaign_seed == args.trial_seed:
        parser.error("--campaign-seed must differ from --trial-seed: the check flies fresh seeds")

    from uar_pin.core.files import write_atomic
    from uar_pin.jobs.montecarlo import run_campaign, wilson
    from uar_pin.tuning.run import run_tuning

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tuning_cfg, step_cfg = out / "tuning_mission.toml", out / "tuning_step.toml"
    write_atomic(tuning_cfg, f"[abc]\nfood_sources = {args.food_sources}\nlimit = {2 * args.food_sources}\n"
                             f"[mission]\nmargin_weight = {args.margin_weight}\n")
    write_atomic(step_cfg, f"[abc]\nfood_sources = {args.step_food_sources}\n")
    mc_cfg = out / "montecarlo.toml"
    write_atomic(mc_cfg, f"[montecarlo]\nseed = {args.campaign_seed}\n")
    report = {"settings": vars(args), "controllers": {}}
    for kind in args.controllers:
        mine = report["controllers"][kind] = {}
        step_runs = []
        for budget in args.step_budget:
            t0 = time.perf_counter()
            label = f"step-tuned ({budget})"
            step = run_tuning("position" if args.loop == "all" else args.loop, kind, budget, 0,
                              out / kind / f"step{budget}", config=step_cfg, progress=True, plots=False)
            mine[f"tuning {label}"] = {"cost_default": step.default_cost, "cost_tuned": step.best_cost,
                                       "evaluations": step.evaluations, "wall_s": time.perf_counter() - t0,
                                       "values": step.values}
            step_runs.append((label, out / kind / f"step{budget}" / "gains.toml"))
        t0 = time.perf_counter()
        robust = run_tuning(args.loop, kind, args.budget, 0, out / kind / "mission", config=tuning_cfg,
                            cost="mission", conditions=args.conditions, trials=args.trials,
                            trial_seed=args.trial_seed, progress=True)
        mine["tuning mission-tuned"] = {"cost_default": robust.default_cost, "cost_tuned": robust.best_cost,
                                  "evaluations": robust.evaluations, "wall_s": time.perf_counter() - t0,
                                  "values": robust.values}
        runs = {}
        for label, gains in (("default", None), *step_runs,
                             ("mission-tuned", out / kind / "mission" / "gains.toml")):
            folder = out / kind / ("campaign_" + label.replace(" (", "").replace(")", ""))
            t0 = time.perf_counter()
            s = run_campaign(args.campaign, folder, kinds=(kind,), config=mc_cfg, conditions=args.conditions,
                             gains=None if gains is None else {kind: str(gains)}, progress=True,
                             resume=(folder / "trials.jsonl").exists())[kind]
            runs[label] = {r["trial"]: r for r in _rows(folder / "trials.jsonl")}
            mine.setdefault("campaign_folders", {})[label] = str(folder)
            lo, hi = wilson(s["successes"], s["trials"])
            mine[label] = {"trials": s["trials"], "successes": s["successes"], "success_rate": s["success_rate"],
                           "wilson95": [lo, hi], "rmse_median_m": s["rmse_median"],
                           "failures_by_criterion": s["failures_by_criterion"], "wall_s": time.perf_counter() - t0}
            if label != "default":           # paired with the default gains, trial by trial (the same draws)
                mine[label]["paired"] = paired(runs["default"], runs[label])
            print(f"{kind} {label}: {s['successes']}/{s['trials']} successes, median x/y RMSE "
                  f"{100 * s['rmse_median']['x']:.2f}/{100 * s['rmse_median']['y']:.2f} cm", flush=True)
    add_fresh_costs(report, out)
    write_atomic(out / "robust_tuning.json", json.dumps(report, indent=2, default=float))
    write_atomic(out / "robust_tuning.md", table(report))
    print(table(report))
    return 0


def add_fresh_costs(report: dict, out: Path) -> None:
    """Score every campaign's trials with the mission cost the tuner used (the same scales, weights, K and
    margin weight): per gain set the mean fresh cost and, against the default gains, Wilcoxon's signed-rank test
    on the per-trial scores (``fresh_cost``)."""
    import dataclasses

    import numpy as np

    import uar_pin
    from uar_pin.scenario.stats import wilcoxon_paired
    from uar_pin.tuning.config import load_config
    from uar_pin.tuning.mission_cost import mission_problem

    a = report["settings"]
    robot = uar_pin.load_robot()
    cfg = load_config(out / "tuning_mission.toml", robot)
    cfg = dataclasses.replace(cfg, mission=dataclasses.replace(cfg.mission, conditions=a["conditions"],
                                                               trials=a["trials"], trial_seed=a["trial_seed"]))
    for kind, mine in report["controllers"].items():
        problem = mission_problem(a["loop"], kind, cfg, robot)
        folders = mine.get("campaign_folders") or {
            label: str(out / kind / ("campaign_" + label.replace(" (", "").replace(")", "")))
            for label in mine if not label.startswith("tuning ") and label != "campaign_folders"}
        runs = {label: {r["trial"]: r for r in _rows(Path(folder) / "trials.jsonl")} for label, folder in folders.items()}
        base = runs["default"]
        for label, rows in runs.items():
            common = sorted(set(base) & set(rows))
            s = np.array(problem.cost_of_rows([rows[t] for t in common])["scores"])
            entry = {"mean": float(np.mean(s)), "median": float(np.median(s)), "trials": len(common)}
            if label != "default":
                b = np.array(problem.cost_of_rows([base[t] for t in common])["scores"])
                w = wilcoxon_paired(s, b)
                entry["wilcoxon_tuned_minus_default"] = {"p": w["p"], "median_difference": w["median_difference"],
                                                         "tuned_better": w["a_better"], "default_better": w["b_better"]}
            mine[label]["fresh_cost"] = entry


def rescore(out: Path) -> int:
    """``--rescore``: the fresh costs and tables of the finished run in ``out``, from its files."""
    from uar_pin.core.files import write_atomic

    report = json.loads((out / "robust_tuning.json").read_text())
    add_fresh_costs(report, out)
    write_atomic(out / "robust_tuning.json", json.dumps(report, indent=2, default=float))
    write_atomic(out / "robust_tuning.md", table(report))
    print(table(report))
    return 0


def _rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def paired(before: dict, after: dict) -> dict:
    """Trial-by-trial comparison of two campaigns on the same trials: the horizontal RMSE
    ``sqrt(rmse_x^2 + rmse_y^2)`` (m) -- its median difference and how many trials it lowered -- the trials
    each one alone succeeded in (McNemar's discordant pairs, with the exact test's p) and Wilcoxon's signed-rank
    test of the tuned against the default RMSE on x, y, z and the 3D position (a diverged trial ranked worst;
    :mod:`uar_pin.scenario.stats`)."""
    import numpy as np

    from uar_pin.scenario.stats import paired_success, rmse_3d, wilcoxon_paired

    common = sorted(set(before) & set(after))
    h = {k: np.array([math.hypot(r[t]["rmse"]["x"], r[t]["rmse"]["y"]) for t in common])
         for k, r in (("before", before), ("after", after))}
    d = h["after"] - h["before"]
    success = paired_success([after[t]["success"] for t in common], [before[t]["success"] for t in common])

    def sample(rows, axis):
        return [rmse_3d(rows[t]["rmse"]) if axis == "3d" else rows[t]["rmse"][axis] for t in common]

    def diverged(rows):
        return [rows[t]["diverged_at"] is not None for t in common]

    wilcoxon = {axis: wilcoxon_paired(sample(after, axis), sample(before, axis), diverged(after), diverged(before))
                for axis in ("x", "y", "z", "3d")}
    return {"trials": len(common), "xy_rmse_median_m": {"default": float(np.median(h["before"])),
                                                        "tuned": float(np.median(h["after"]))},
            "xy_rmse_median_difference_m": float(np.median(d)), "trials_xy_rmse_lower": int(np.sum(d < 0)),
            "only_default_succeeded": success["only_b"], "only_tuned_succeeded": success["only_a"],
            "mcnemar_p": success["p"], "wilcoxon_tuned_minus_default": wilcoxon}


def table(report: dict) -> str:
    """The markdown table of a run: per controller and gain set, the tuning cost, median x/y/z RMSE, success."""
    a = report["settings"]
    lines = [f"Loop tuned: {a['loop']}; conditions {a['conditions']}; mission cost K = {a['trials']} trials "
             f"(seed {a['trial_seed']}), margin weight {a['margin_weight']:g}, {a['budget']} evaluations, ABC colony "
             f"{a['food_sources']}; step cost "
             f"(Eq. 41) {' and '.join(map(str, a['step_budget']))} evaluations, colony {a['step_food_sources']}; "
             "tuning costs: the step cost's for step-tuned rows, the mission cost's for mission-tuned; "
             f"campaigns: {a['campaign']} fresh trials (seed {a['campaign_seed']}), the "
             "same trials for every gain set.", "",
             "| controller | gains | tuning cost (default -> tuned) | median RMSE x / y / z (cm) | median xy RMSE (cm), "
             "paired: trials lowered | 3D RMSE, tuned - default: median (cm), Wilcoxon p | success | 95 % Wilson "
             "| only default / only tuned succeeded, McNemar p | fresh cost: mean (tuned - default: median, Wilcoxon p) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for kind, r in report["controllers"].items():
        for label in [k for k in r if not k.startswith("tuning ") and k != "campaign_folders"]:
            c = r[label]
            m = c["rmse_median_m"]
            t = r.get(f"tuning {label}")
            tc = "" if t is None else f"{t['cost_default']:.4g} -> {t['cost_tuned']:.4g}"
            p = c.get("paired")
            xy = w3 = mc = ""
            if p is not None:
                xy = (f"{100 * p['xy_rmse_median_m']['tuned']:.2f} (default "
                      f"{100 * p['xy_rmse_median_m']['default']:.2f}), {p['trials_xy_rmse_lower']}/{p['trials']}")
                w = p["wilcoxon_tuned_minus_default"]["3d"]
                md = w["median_difference"]
                w3 = f"{'n/a' if md is None else f'{100 * md:+.3f}'}, p {w['p']:.2g}"
                mc = f"{p['only_default_succeeded']} / {p['only_tuned_succeeded']}, p {p['mcnemar_p']:.2g}"
            f = c.get("fresh_cost")
            fc = ""
            if f is not None:
                fc = f"{f['mean']:.4g}"
                fw = f.get("wilcoxon_tuned_minus_default")
                if fw is not None:
                    md = fw["median_difference"]
                    fc += f" ({'n/a' if md is None else f'{md:+.3g}'}, p {fw['p']:.2g})"
            lines.append(f"| {kind} | {label} | {tc} | {100 * m['x']:.2f} / {100 * m['y']:.2f} / {100 * m['z']:.2f} "
                         f"| {xy} | {w3} | {c['successes']}/{c['trials']} | {100 * c['wilson95'][0]:.1f}-"
                         f"{100 * c['wilson95'][1]:.1f} % | {mc} | {fc} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
