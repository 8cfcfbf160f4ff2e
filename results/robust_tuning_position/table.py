"""Table of the position-loop mission-cost tunings against the default gains on the benchmark's fresh trials.

    python results/robust_tuning_position/table.py ATT POS OUT ladrc pid geometric

ATT: the `benchmarks/robust_tuning.py --out` folder whose KIND/campaign_default campaigns (and tuning_mission.toml)
the tunings pair with; POS: the folder with KIND/mission (the `uar tune` output) and KIND/campaign_mission-tuned
(the `uar montecarlo` output on the same campaign seed); OUT: where robust_tuning_position.md/.json go.
"""
import json, sys, dataclasses
from pathlib import Path
import numpy as np
sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import robust_tuning as rt
import uar_pin
from uar_pin.scenario.stats import wilson, wilcoxon_paired
from uar_pin.tuning.config import load_config
from uar_pin.tuning.mission_cost import mission_problem

att_dir, pos_dir, out = map(Path, sys.argv[1:4]); kinds = sys.argv[4:]
robot = uar_pin.load_robot()
cfg = load_config(att_dir / "tuning_mission.toml", robot)
cfg = dataclasses.replace(cfg, mission=dataclasses.replace(cfg.mission, conditions="lab", trials=8, trial_seed=1000))
rows = lambda f: {r["trial"]: r for r in map(json.loads, open(f"{f}/trials.jsonl"))}
doc = {"loop": "position", "conditions": "lab", "trials_K": 8, "trial_seed": 1000, "margin_weight": 1.0,
       "budget": 320, "colony": 8, "campaign_seed": 2026, "controllers": {}}
lines = ["| controller | gains | tuning cost (default -> tuned) | median RMSE x / y / z (cm) | 3D RMSE, tuned - default: median (cm), trials lowered, Wilcoxon p | median attitude / arm RMSE (deg) | success | 95 % Wilson | only default / only tuned succeeded, McNemar p | fresh cost: mean (tuned - default: median, Wilcoxon p) |",
         "|---|---|---|---|---|---|---|---|---|---|"]
for kind in kinds:
    d = rows(att_dir / kind / "campaign_default"); t = rows(pos_dir / kind / "campaign_mission-tuned")
    info = json.loads(open(pos_dir / kind / "mission" / "tuning.json").read())
    p = rt.paired({i: d[i] for i in d}, {i: t[i] for i in t})
    prob = mission_problem("position", kind, cfg, robot)
    common = sorted(set(d) & set(t))
    fs = {lab: np.array(prob.cost_of_rows([r[i] for i in common])["scores"]) for lab, r in (("default", d), ("tuned", t))}
    fw = wilcoxon_paired(fs["tuned"], fs["default"])
    mine = doc["controllers"][kind] = {"tuning_cost": [info["default"]["cost"], info["best"]["cost"]], "paired": p,
                                         "fresh_cost": {"default": float(fs["default"].mean()), "tuned": float(fs["tuned"].mean()),
                                                        "wilcoxon": fw}}
    for lab, r in (("default", d), ("mission-tuned", t)):
        n = len(common); k = sum(r[i]["success"] for i in common); lo, hi = wilson(k, n)
        med = {c: float(np.median([r[i]["rmse"][c] for i in common])) for c in "xyz"}
        att = float(np.median([np.mean([r[i]["tracking_rmse"][c] for c in ("yaw", "pitch", "roll")]) for i in common])) * 180 / np.pi
        arm = float(np.median([np.mean([r[i]["tracking_rmse"][c] for c in robot.loops["arm"]]) for i in common])) * 180 / np.pi
        mine[lab] = {"trials": n, "successes": k, "wilson95": [lo, hi], "rmse_median_m": med, "attitude_rmse_median_deg": att,
                     "arm_rmse_median_deg": arm}
        tc = "" if lab == "default" else f"{info['default']['cost']:.4g} -> {info['best']['cost']:.4g}"
        w3 = mc = fc = ""
        fc = f"{fs['default' if lab == 'default' else 'tuned'].mean():.4g}"
        if lab != "default":
            w = p["wilcoxon_tuned_minus_default"]["3d"]
            w3 = f"{100 * w['median_difference']:+.3f}, {w['a_better']}/{n}, p {w['p']:.2g}"
            mc = f"{p['only_default_succeeded']} / {p['only_tuned_succeeded']}, p {p['mcnemar_p']:.2g}"
            fc += f" ({fw['median_difference']:+.3g}, p {fw['p']:.2g})"
        lines.append(f"| {kind} | {lab} | {tc} | {100*med['x']:.2f} / {100*med['y']:.2f} / {100*med['z']:.2f} | {w3} | {att:.2f} / {arm:.2f} | {k}/{n} | {100*lo:.1f}-{100*hi:.1f} % | {mc} | {fc} |")
head = ("Loop tuned: position; conditions lab; mission cost K = 8 trials (seed 1000), margin weight 1, 320 evaluations, ABC colony 8 "
        "(the tuning config robust_tuning_attitude/tuning_mission.toml); campaigns: the 500 fresh trials (seed 2026) of "
        "robust_tuning_attitude/, whose default-gain campaigns these pair with.\n\n")
out.mkdir(parents=True, exist_ok=True)
(out / "robust_tuning_position.md").write_text(head + "\n".join(lines) + "\n")
(out / "robust_tuning_position.json").write_text(json.dumps(doc, indent=2, default=float))
print(head + "\n".join(lines))
