"""The paired comparison (``uar compare``) and the breaking-point sweep (``uar sweep``), end to end on tiny
campaigns, and their statistics on hand-made rows."""

from __future__ import annotations

import json

import numpy as np
import pytest

from uar_pin.cli import main
from uar_pin.core.errors import UarError
from uar_pin.control.kinds import kind_names
from uar_pin.jobs.compare import CompareError, mc_config_text, profile_statistics, run_comparison
from uar_pin.jobs.montecarlo import load_mc_config, run_campaign
from uar_pin.jobs.sweep import limits, min_trials_for_target, run_sweep
from uar_pin.scenario.conditions import ConditionsError, parse_conditions, profile_text, realise
from uar_pin.scenario.stats import wilson
from uar_pin.sim.turbulence import INTENSITIES

KINDS = kind_names()[:2]      # the campaigns here fly two registered kinds: a pair is what the tests need


def _row(kind, trial, success, failed=(), rmse=(0.01, 0.01, 0.01), diverged=None):
    return {"controller": kind, "trial": trial, "success": success, "failed": list(failed),
            "rmse": dict(zip("xyz", rmse)), "max_error": dict(zip("xyz", rmse)), "diverged_at": diverged}


def test_profile_statistics_pairs_by_trial():
    rows = [_row("a", i, True, rmse=(0.01 + i * 1e-3,) * 3) for i in range(6)]      # b has no trial 5: 5 pairs
    rows += [_row("b", i, i in (0, 2, 4), ("grasp",) if i == 1 else (), rmse=(0.02 + i * 1e-3,) * 3)
             for i in (0, 1, 2, 4)]
    rows.append(_row("b", 3, False, ("grasp", "in_control"), rmse=(np.nan,) * 3, diverged=12.0))
    got = profile_statistics(rows, ("a", "b"))
    assert got["kinds"]["a"]["successes"] == 6 and got["kinds"]["a"]["ci95"] == list(wilson(6, 6))
    assert got["kinds"]["b"]["failures_by_criterion"]["grasp"] == 2 and got["kinds"]["b"]["diverged"] == 1
    (pair,) = got["pairs"]
    assert pair["trials"] == 5
    assert (pair["success"]["only_a"], pair["success"]["only_b"], pair["success"]["both"]) == (2, 0, 3)
    assert pair["criteria"]["in_control"]["only_b"] == 1 and pair["criteria"]["release"]["p"] == 1.0
    r = pair["rmse"]["x"]
    assert r["a_better"] == 5 and r["pairs_both_flew"] == 4
    assert r["median_difference"] == pytest.approx(-0.01, abs=1e-12)
    assert pair["rmse"]["3d"]["median_difference"] == pytest.approx(-0.01 * np.sqrt(3), abs=1e-12)


def test_mc_config_text_is_a_valid_config(tmp_path):
    path = tmp_path / "mc.toml"
    path.write_text(mc_config_text(seed=4, mass_scale=[1.2, 1.2]))
    cfg = load_mc_config(path)
    assert cfg["seed"] == 4 and cfg["mass_scale"] == [1.2, 1.2] and cfg["gusts"] == 2
    with pytest.raises(CompareError, match="montecarlo.mass_error"):
        mc_config_text(mass_error=0.1)


def test_profile_text_and_numeric_turbulence():
    text = profile_text("outdoor", {"environment.turbulence": INTENSITIES["light"], "sensing.position.latency_s": 0.1})
    c = parse_conditions(text, "swept")
    assert c.turbulence == INTENSITIES["light"] and c.sensing["position"].latency_s == 0.1
    named = parse_conditions(profile_text("outdoor", {"sensing.position.latency_s": 0.1}), "named")
    assert named.turbulence == "light"
    w_num = realise(c, 5, 4000, 0.001, 8, 6)["wind_velocity"]
    w_name = realise(named, 5, 4000, 0.001, 8, 6)["wind_velocity"]
    np.testing.assert_array_equal(w_num, w_name)            # the number is what the name stands for, bit for bit
    still = parse_conditions(profile_text("outdoor", {"environment.turbulence": 0}), "still")
    assert still.turbulence == "none"
    with pytest.raises(ConditionsError, match="environment.turbulence = -1"):
        profile_text("outdoor", {"environment.turbulence": -1})
    with pytest.raises(ConditionsError, match="sensing.position.latency: expected a key"):
        profile_text("lab", {"sensing.position.latency": 0.1})


def test_limits_stop_at_the_first_level_below_target():
    levels = [0.0, 0.1, 0.2, 0.3]
    assert limits(levels, [1.0, 0.96, 0.9, 0.97], [0.95, 0.9, 0.8, 0.9]) == (0.1, 0.0)
    assert limits(levels, [0.9, 1.0, 1.0, 1.0], [0.8, 0.9, 0.9, 0.9]) == (None, None)
    assert limits([0.3, 0.0], [1.0, 1.0], [0.96, 0.96]) == (0.3, 0.3)       # in increasing order, whatever given
    assert min_trials_for_target(0.95) == 73


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare") / "c"
    return out, run_comparison(3, out, profiles=("ideal",), kinds=KINDS, progress=False)


def test_comparison_end_to_end(tiny, tmp_path):
    out, res = tiny
    kinds = KINDS
    prof = res["profiles"]["ideal"]
    assert set(prof["kinds"]) == set(kinds) and len(prof["pairs"]) == len(kinds) * (len(kinds) - 1) // 2
    assert prof["gains"] == "built-in" and not res["tuned"] and "not tuned" in res["tuning"]
    # the statistics are those of the campaign's own rows, which a campaign run alone reproduces
    alone = run_campaign(3, tmp_path / "alone", kinds=kinds, conditions="ideal", progress=False)
    for k in kinds:
        assert prof["kinds"][k]["successes"] == alone[k]["successes"]
        assert prof["kinds"][k]["rmse_median"]["x"] == alone[k]["rmse_median"]["x"]
    saved = json.loads((out / "comparison.json").read_text())
    assert saved["profiles"]["ideal"]["pairs"][0]["success"] == prof["pairs"][0]["success"]
    md = (out / "comparison.md").read_text()
    assert "McNemar" in md and "Wilcoxon" in md and "/3 |" in md
    assert (out / "comparison.png").stat().st_size > 10_000 and (out / "report.html").exists()


def test_comparison_resumes_and_refuses(tiny):
    out, res = tiny
    log = out / "ideal" / "campaign" / "trials.jsonl"
    lines = log.read_text().splitlines(keepends=True)
    log.write_text("".join(lines[:-2]) + lines[-2][:10])         # two trials lost, one line cut by a kill
    with pytest.raises(CompareError, match="exists: expected --resume"):
        run_comparison(3, out, profiles=("ideal",), kinds=KINDS, progress=False)
    with pytest.raises(CompareError, match="trials = 3 in the comparison being resumed, 4 now"):
        run_comparison(4, out, profiles=("ideal",), kinds=KINDS, progress=False, resume=True)
    again = run_comparison(3, out, profiles=("ideal",), kinds=KINDS, progress=False, resume=True)
    assert again["profiles"]["ideal"]["pairs"] == res["profiles"]["ideal"]["pairs"]
    assert len(log.read_text().splitlines()) == len(lines)


def test_settings_refuse_changes_but_let_kinds_grow(tmp_path):
    from uar_pin.jobs.compare import check_settings

    path = tmp_path / "compare.json"
    check_settings(path, {"trials": 3, "kinds": ["a", "b"]}, False, "comparison")
    with pytest.raises(CompareError, match="exists: expected --resume"):
        check_settings(path, {"trials": 3, "kinds": ["a", "b"]}, False, "comparison")
    check_settings(path, {"trials": 3, "kinds": ["a", "b", "c"]}, True, "comparison")     # a kind added
    assert json.loads(path.read_text())["kinds"] == ["a", "b", "c"]
    with pytest.raises(CompareError, match=r"kinds = \['a', 'b', 'c'\] in the comparison being resumed"):
        check_settings(path, {"trials": 3, "kinds": ["a", "b"]}, True, "comparison")       # ... never removed
    with pytest.raises(CompareError, match="trials = 3 in the comparison being resumed, 4 now"):
        check_settings(path, {"trials": 4, "kinds": ["a", "b", "c"]}, True, "comparison")
    path.write_text("[1]")
    with pytest.raises(CompareError, match="expected the comparison's settings"):
        check_settings(path, {"trials": 4}, True, "comparison")


@pytest.mark.parametrize("kwargs, error, match", [
    ({"profiles": ("lab", "windy")}, ConditionsError, "--profiles = 'windy'"),
    ({"kinds": ("ladrc", "nope")}, CompareError, "--kinds = 'ladrc,nope': expected distinct registered"),
    ({"kinds": ("pid",)}, CompareError, "at least two kinds"),
    ({"profiles": ("lab", "lab")}, CompareError, "distinct profile"),
    ({"tune_config": "t.toml"}, CompareError, "--tune-config = t.toml: expected --tune-budget with it"),
    ({"tune_budget": 10, "tune_loop": "wings"}, CompareError,
     r"--tune-loop = 'wings': expected one of \['position', 'attitude', 'arm', 'all'\]"),
    ({"tune_budget": 10, "tune_config": "no_such_tuning.toml"}, UarError, "no_such_tuning.toml"),
])
def test_bad_comparison_requests_fail_before_any_work(tmp_path, kwargs, error, match):
    with pytest.raises(error, match=match):
        run_comparison(2, tmp_path / "c", progress=False, **kwargs)
    assert not (tmp_path / "c").exists()


def test_sweep_of_mass_error(tmp_path):
    res = run_sweep("mass_error", [0.0, 1.5], 2, tmp_path / "s", base="ideal", kinds=KINDS, progress=False)
    assert [lv["level"] for lv in res["levels"]] == [0.0, 1.5]
    heavy = [lv for lv in res["levels"] if lv["level"] == 1.5][0]
    for k in KINDS:                                  # 2.5 times the mass: more than the rotors can lift
        assert heavy[k]["successes"] == 0
        assert res["limits"][k]["limit"] in (0.0, None) and res["limits"][k]["strict_limit"] is None
    draws = [json.loads(line)["draws"]["mass_scale"]
             for line in (tmp_path / "s" / "mass_error_1.5" / "campaign" / "trials.jsonl").read_text().splitlines()]
    assert draws == [2.5] * len(draws)
    assert (tmp_path / "s" / "sweep.png").stat().st_size > 10_000
    md = (tmp_path / "s" / "sweep.md").read_text()
    assert "needs >= 73 trials" in md
    for k in KINDS:
        assert not res["limits"][k]["limit_at_top"]      # every kind fell below 95 % at 1.5
    assert "| >= " not in md


def test_sweep_cli_and_bad_levels(tmp_path, capsys):
    assert main(["sweep", "--variable", "latency", "--levels", "0,-0.1", "--trials", "2", "--out",
                 str(tmp_path / "s"), "--no-progress"]) == 1
    assert "--levels = '0,-0.1': expected distinct finite levels >= 0 (s)" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["sweep", "--variable", "latency", "--levels", "0,x", "--out", str(tmp_path / "s")])
    assert "expected numbers, separated by commas" in capsys.readouterr().err
    assert main(["compare", "--profiles", "ideal", "--kinds", "pid", "--out", str(tmp_path / "c")]) == 1
    assert "at least two kinds" in capsys.readouterr().err


def test_tuned_comparison_flies_each_kinds_tuned_gains(tiny, tmp_path, monkeypatch):
    """With a budget every kind is tuned once per profile with the same budget, cost and seeds, and its campaign
    flies the gains file the tuner wrote (a stand-in tuner here: it writes each kind's defaults x 0.8)."""
    import dataclasses

    import uar_pin
    import uar_pin.tuning.run as tuning_run
    from uar_pin.control.gains import CascadeGains, default_gains
    from uar_pin.control.kinds import controller_kind

    calls, configs = [], []

    def fake_run_tuning(loop_name, controller="ladrc", budget=8000, seed=0, out=None, resume=False,
                        progress=True, robot=None, config=None, cost="step", conditions=None, trials=None,
                        trial_seed=None):
        calls.append((loop_name, controller, budget, seed, cost, conditions, trials, trial_seed))
        configs.append(config)
        g = default_gains(uar_pin.load_robot(), controller)
        fields = controller_kind(controller).gain_fields()
        scaled = CascadeGains(controller, {c: dataclasses.replace(v, **{f: 0.8 * getattr(v, f) for f in fields})
                                           for c, v in g.channels.items()})
        out.mkdir(parents=True, exist_ok=True)
        (out / "gains.toml").write_text(scaled.to_toml())
        (out / "tuning.json").write_text("{}")

    monkeypatch.setattr(tuning_run, "run_tuning", fake_run_tuning)
    out = tmp_path / "tuned"
    cfg = tmp_path / "tuning.toml"
    cfg.write_text("[abc]\nfood_sources = 6\n[mission]\nmargin_weight = 2.0\n")
    res = run_comparison(3, out, profiles=("ideal",), kinds=KINDS, tune_budget=50, tune_trials=2, seed=0,
                         progress=False, tune_config=cfg, tune_loop="all")
    assert sorted(c[1] for c in calls) == sorted(KINDS)
    assert {c[:1] + c[2:] for c in calls} == {("all", 50, 0, "mission", "ideal", 2, 1)}
    # every kind tuned under the one config given, recorded for --resume
    assert {(c.food_sources, c.mission.margin_weight) for c in configs} == {(6, 2.0)}
    assert json.loads((out / "compare.json").read_text())["tune_config"] == cfg.read_text()
    assert res["tuned"] and "50 evaluations" in res["tuning"] and str(cfg) in res["tuning"]
    camp = json.loads((out / "ideal" / "campaign" / "campaign.json").read_text())
    assert set(camp["gains"]) == set(KINDS)
    untuned = tiny[1]["profiles"]["ideal"]["kinds"]
    for k in KINDS:                                  # other gains, other flights
        assert res["profiles"]["ideal"]["kinds"][k]["rmse_median"] != untuned[k]["rmse_median"]
    run_comparison(3, out, profiles=("ideal",), kinds=KINDS, tune_budget=50, tune_trials=2, seed=0, progress=False,
                   resume=True, tune_config=cfg, tune_loop="all")
    assert len(calls) == len(KINDS)           # a finished tuning is not run again
    cfg.write_text("[mission]\nmargin_weight = 0.5\n")
    with pytest.raises(CompareError, match="tune_config = .* in the comparison being resumed"):
        run_comparison(3, out, profiles=("ideal",), kinds=KINDS, tune_budget=50, tune_trials=2, seed=0,
                       progress=False, resume=True, tune_config=cfg, tune_loop="all")


def test_outputs_of_a_profile_where_every_trial_failed(tmp_path):
    """0 of n: the interval's lower end is 0 (to rounding) and the figure, tables and report are still written."""
    from uar_pin.jobs.compare import write_outputs

    rows = [_row(k, i, False, ("landed",), diverged=3.0 if i % 2 else None) for k in ("a", "b") for i in range(4)]
    (tmp_path / "windy" / "campaign").mkdir(parents=True)
    (tmp_path / "windy" / "campaign" / "trials.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    result = {"trials": 4, "kinds": ["a", "b"], "seed": 0, "tuning": "not tuned", "wall_time_s": 1.0,
              "profiles": {"windy": {"profile": "windy", **profile_statistics(rows, ("a", "b"))}}}
    write_outputs(result, tmp_path)
    assert result["profiles"]["windy"]["kinds"]["a"]["ci95"][0] == pytest.approx(0.0, abs=1e-12)
    assert "| windy | a | 0/4 | 0.0 % |" in (tmp_path / "comparison.md").read_text()
    assert (tmp_path / "comparison.png").stat().st_size > 10_000


def test_sweep_flies_the_gains_given(tmp_path):
    """``gains``: that kind flies the file's gains at every level (its campaigns record it, its flights differ
    from the built-in gains'); a gains file of a kind not flown is refused before any output, and a resumed sweep
    whose gains file changed is refused."""
    import dataclasses

    import uar_pin
    from uar_pin.control.gains import CascadeGains, default_gains
    from uar_pin.control.kinds import controller_kind
    from uar_pin.jobs.montecarlo import McError

    g = default_gains(uar_pin.load_robot(), "pid")
    fields = controller_kind("pid").gain_fields()
    softer = CascadeGains("pid", {c: dataclasses.replace(v, **{f: 0.8 * getattr(v, f) for f in fields})
                                  for c, v in g.channels.items()})
    path = tmp_path / "pid.toml"
    path.write_text(softer.to_toml())
    with pytest.raises(McError, match="--gains geometric=.*: expected a controller this campaign flies"):
        run_sweep("mass_error", [0.0], 2, tmp_path / "bad", base="ideal", kinds=("ladrc", "pid"), progress=False,
                  gains={"geometric": str(path)})
    assert not (tmp_path / "bad").exists()
    plain = run_sweep("mass_error", [0.0], 2, tmp_path / "plain", base="ideal", kinds=("ladrc", "pid"),
                      progress=False)
    tuned = run_sweep("mass_error", [0.0], 2, tmp_path / "tuned", base="ideal", kinds=("ladrc", "pid"),
                      progress=False, gains={"pid": str(path)})
    camp = json.loads((tmp_path / "tuned" / "mass_error_0" / "campaign" / "campaign.json").read_text())
    assert camp["gains"] == {"pid": str(path.resolve())} and tuned["gains"] == {"pid": str(path.resolve())}
    assert "pid from " in (tmp_path / "tuned" / "sweep.md").read_text()
    rows = {name: [json.loads(line) for line in (tmp_path / name / "mass_error_0" / "campaign" / "trials.jsonl")
                   .read_text().splitlines()] for name in ("plain", "tuned")}
    rmse = {name: {(r["controller"], r["trial"]): r["rmse"] for r in rs} for name, rs in rows.items()}
    assert all(rmse["plain"][("ladrc", i)] == rmse["tuned"][("ladrc", i)] for i in range(2))   # the same trials
    assert all(rmse["plain"][("pid", i)] != rmse["tuned"][("pid", i)] for i in range(2))       # other gains
    assert plain["gains"] == "built-in"
    path.write_text(g.to_toml())
    with pytest.raises(CompareError, match="gains = .* in the sweep being resumed"):
        run_sweep("mass_error", [0.0], 2, tmp_path / "tuned", base="ideal", kinds=("ladrc", "pid"), progress=False,
                  gains={"pid": str(path)}, resume=True)


def test_campaign_comparison_and_sweep_fly_the_root_they_are_given(tmp_path):
    """``root="freeflyer"`` (``--root``) reaches every trial of a campaign, a comparison and a sweep: the
    free-flyer trials' per-channel RMSE equal the Euler root's on the same draws to 1e-8 relative (the roots'
    trajectories agree to ~1e-10), the written Monte-Carlo configs and the settings name the root, and a
    campaign refuses to resume on another root."""
    rows = {}
    for root in ("euler", "freeflyer"):
        run_campaign(2, tmp_path / root, kinds=("pid",), progress=False, root=root)
        rows[root] = sorted((json.loads(line) for line in (tmp_path / root / "trials.jsonl").read_text().splitlines()),
                            key=lambda r: r["trial"])
        assert json.loads((tmp_path / root / "campaign.json").read_text())["root"] == root
    for a, b in zip(rows["euler"], rows["freeflyer"]):
        assert a["success"] == b["success"] and a["draws"] == b["draws"]
        for channel, rmse in a["tracking_rmse"].items():
            assert b["tracking_rmse"][channel] == pytest.approx(rmse, rel=1e-8), channel
    with pytest.raises(UarError, match="montecarlo.root = 'freeflyer' in the campaign being resumed, 'euler' now"):
        run_campaign(3, tmp_path / "freeflyer", kinds=("pid",), progress=False, resume=True, root="euler")

    run_comparison(2, tmp_path / "c", profiles=("ideal",), kinds=("pid", "geometric"), progress=False,
                   root="freeflyer")
    assert load_mc_config(tmp_path / "c" / "montecarlo.toml")["root"] == "freeflyer"
    assert json.loads((tmp_path / "c" / "compare.json").read_text())["root"] == "freeflyer"
    compared = [json.loads(line) for line in
                (tmp_path / "c" / "ideal" / "campaign" / "trials.jsonl").read_text().splitlines()]
    assert all(r["success"] for r in compared)

    run_sweep("mass_error", [0.0], 2, tmp_path / "s", base="ideal", kinds=("pid",), progress=False, root="freeflyer")
    assert load_mc_config(tmp_path / "s" / "mass_error_0" / "montecarlo.toml")["root"] == "freeflyer"
    assert json.loads((tmp_path / "s" / "sweep_settings.json").read_text())["root"] == "freeflyer"
    with pytest.raises(CompareError, match="--root = 'quaternion'"):
        run_sweep("mass_error", [0.0], 2, tmp_path / "s2", kinds=("pid",), progress=False, root="quaternion")
