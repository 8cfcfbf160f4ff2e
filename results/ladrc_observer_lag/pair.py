"""Pair LADRC-with-observer_lag trials with PID's (same campaign seed, same trial index) and print the stats."""
import json, sys
from pathlib import Path
from uar_pin.scenario.stats import wilson, paired_success, wilcoxon_paired, rmse_3d
out = {}
for prof in ("ideal", "lab"):
    rows = [json.loads(l) for l in Path(f"/tmp/lagrun/{prof}/trials.jsonl").read_text().splitlines() if l.strip()]
    by = {}
    for r in rows:
        by.setdefault(r["controller"], {})[r["trial"]] = r
    idx = sorted(set(by["ladrc"]) & set(by["pid"]))
    a = [by["ladrc"][i]["success"] for i in idx]; b = [by["pid"][i]["success"] for i in idx]
    ps = paired_success(a, b)
    ra = [rmse_3d(by["ladrc"][i]["rmse"]) for i in idx]; rb = [rmse_3d(by["pid"][i]["rmse"]) for i in idx]
    da = [by["ladrc"][i]["diverged_at"] is not None for i in idx]; db = [by["pid"][i]["diverged_at"] is not None for i in idx]
    w = wilcoxon_paired(ra, rb, da, db)
    fails = {}
    for k in ("ladrc", "pid"):
        for i in idx:
            for c in by[k][i]["failed"]:
                fails.setdefault(k, {}).setdefault(c, 0); fails[k][c] += 1
    out[prof] = {"n": len(idx), "ladrc_lag": [sum(a), list(wilson(sum(a), len(a)))], "pid": [sum(b), list(wilson(sum(b), len(b)))],
                 "mcnemar": ps, "wilcoxon_3d": w, "failures": fails}
print(json.dumps(out, indent=1, default=float))
json.dump(out, open("/tmp/lagrun/paired.json", "w"), indent=1, default=float)
