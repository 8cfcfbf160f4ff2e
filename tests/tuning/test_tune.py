"""Tuning (uar_pin.tuning.run, uar_pin.tuning.config, uar_pin.tuning.cost, uar_pin.tuning.colony): cost, config errors, ABC and CMA-ES, reproducibility, resume.

Kept small: a 2 s attitude scenario (two steps) and budgets of 40-120
closed-loop evaluations per run, a few hundred in all.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from uar_pin.tuning.colony import ArtificialBeeColony
from uar_pin.control import LadrcGains, PidGains, default_gains, load_gains
from uar_pin.tuning.config import TuningError, config_text, load_config, parse_config, print_config
from uar_pin.tuning.cost import tuning_problem
from uar_pin.tuning.run import run_tuning

SMALL = """\
[abc]
food_sources = 8
limit = 6

[cmaes]
population = 8

[attitude]
duration = 2.0

[[attitude.steps]]
channel = "roll"
time = 0.1
value = 0.2

[[attitude.steps]]
channel = "pitch"
time = 1.0
value = -0.2
"""

ERRORS: dict[str, float] = {}   # measured numbers, printed at the end of the run


@pytest.fixture(scope="module")
def small_config(tmp_path_factory):
    path = tmp_path_factory.mktemp("tuning") / "small.toml"
    path.write_text(SMALL)
    return load_config(path)


def _same_run(a, b):
    assert a.best_cost == b.best_cost
    assert np.array_equal(a.best_point, b.best_point)
    assert a.history == b.history
    assert a.evaluations == b.evaluations and a.cycles == b.cycles


# ---- the default config --------------------------------------------------------------------------------------------

def test_default_config_is_valid_and_printed(capsys):
    text = print_config()
    assert capsys.readouterr().out == config_text(None) == text
    cfg = parse_config(None)
    assert set(cfg.loops) == {"attitude", "position", "arm"}
    assert cfg.band == 0.02
    assert cfg.loops["attitude"].position_hold == "z" and cfg.loops["position"].position_hold == "xyz"
    assert cfg.loops["attitude"].box["ladrc"]["wo_ratio"] == (2.0, 30.0)


# ---- cost ---------------------------------------------------------------------------------------------------------

def test_cost_terms_of_the_default_gains(small_config):
    p = tuning_problem("attitude", "ladrc", small_config)
    r = p.evaluate_gains(p.defaults)
    assert not r["diverged"] and math.isfinite(r["cost"])
    assert [s["channel"] for s in r["steps"]] == ["roll", "pitch"]
    for s in r["steps"]:
        assert s["settled"] and 0.3 < s["settling_time"] < 0.9 and s["itae"] > 0 and s["effort"] > 0
    c1, c2, c3, c4 = p.lc.weights
    again = sum(c1 * s["itae"] + c2 * s["effort"] + c3 * s["settling_time"] + c4 * s["overshoot"]
                for s in r["steps"])
    assert r["cost"] == pytest.approx(again, rel=1e-12)
    # the batched cost (unit-cube point of the defaults) is the same number
    assert p.evaluate(p.space.default_point[None])[0] == pytest.approx(r["cost"], rel=1e-12)
    ERRORS["tune: default attitude cost (2 s scenario)"] = r["cost"]


@pytest.mark.parametrize("case", ["pid, kp x20, kd x0.05 (default scenario)", "ladrc, b0 of the wrong sign"])
def test_cost_is_finite_for_a_diverging_gain_set(small_config, case):
    if case.startswith("pid"):
        p = tuning_problem("attitude", "pid", None)
        d = p.defaults.channels["roll"]
        wild = p.defaults.with_channels(roll=PidGains(d.kp * 20, d.ki * 20, d.kd * 0.05, d.tf))
    else:
        p = tuning_problem("attitude", "ladrc", small_config)
        d = p.defaults.channels["roll"]
        wild = p.defaults.with_channels(roll=LadrcGains(d.wo, d.wc, -d.b0))
    r = p.evaluate_gains(wild)
    assert r["diverged"] and 0.0 < r["diverged_at"] < p.lc.duration
    assert math.isfinite(r["cost"])
    assert p.config.diverged_cost <= r["cost"] <= 2 * p.config.diverged_cost
    # in a batch next to a gain set that flies, and never NaN or inf
    X0 = np.stack([p.initial_state(g) for g in (wild, p.defaults)])
    states, bad = p.loop.engine.run_batch(X0, np.tile(p.W, (2, 1, 1)),
                                          np.stack([p.loop.parameters(g) for g in (wild, p.defaults)]))
    assert bad[0] >= 0 and bad[1] == -1
    assert np.isnan(states[0, -1]).all()
    costs = [p.cost_of_states(states[i], int(bad[i]))["cost"] for i in range(2)]
    assert all(math.isfinite(c) for c in costs) and costs[0] > costs[1]
    ERRORS[f"tune: diverged at (s), {case}"] = r["diverged_at"]


def test_a_step_that_does_not_settle_is_penalised(small_config):
    p = tuning_problem("attitude", "ladrc", small_config)
    slow = p.defaults.with_channels(roll=LadrcGains(wo=1.0, wc=0.5, b0=p.defaults.channels["roll"].b0))
    r = p.evaluate_gains(slow)
    roll = r["steps"][0]
    assert not r["diverged"] and not roll["settled"]
    assert roll["settling_time"] == pytest.approx(0.9, abs=2e-3)      # the whole window
    assert roll["cost"] > small_config.unsettled_penalty
    assert math.isfinite(r["cost"]) and r["cost"] < small_config.diverged_cost


# ---- config errors ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, pieces", [
    ("[abc]\nfood_source = 8\n", ["abc.food_source", "8", "known key"]),
    ("[attitude]\nc2 = -1.0\n", ["attitude.c2", "-1.0", "weight >= 0"]),
    ("[attitude]\nladrc = { wc = [3.0, 0.3] }\n", ["attitude.ladrc.wc", "[3.0, 0.3]", "lower <= upper"]),
    ("[attitude]\nladrc = { wc = [0.3] }\n", ["attitude.ladrc.wc", "[0.3]", "[lower, upper]"]),
    ("[attitude]\npid = { kp = [0.0, 2.0] }\n", ["attitude.pid.kp", "factors > 0"]),
    ("[attitude]\nladrc = { wo = [2.0, 30.0] }\n", ["attitude.ladrc.wo", "known key", "wo_ratio"]),
    ("[yaw_loop]\nduration = 1.0\n", ["[yaw_loop]", "unknown section", "unknown loop", "attitude"]),
    ("[attitude]\nchannels = [\"roll\", \"x\"]\n", ["attitude.channels", "'x' is not one"]),
    ("[[arm.steps]]\nchannel = \"roll\"\ntime = 0.5\nvalue = 0.1\n", ["arm.steps[0].channel", "'roll'", "eps1"]),
    ("[attitude]\nduration = 2.0\n", ["attitude.steps[2].time", "3.25", "[0, attitude.duration = 2)"]),
    ("[[position.steps]]\nchannel = \"z\"\ntime = 0.5\nvalue = 1.0\n", ["position.steps[0].value", "already 1"]),
    ("[cost]\nband = 1.5\n", ["cost.band", "1.5", "(0, 1)"]),
    ("[abc]\nfood_sources = 1\n", ["abc.food_sources", "1", ">= 2"]),
    ("[attitude\n", ["not valid TOML"]),
])
def test_a_bad_config_names_file_key_value_and_expectation(tmp_path, text, pieces):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(TuningError) as info:
        run_tuning("attitude", budget=10, config=path, progress=False)
    msg = str(info.value)
    assert msg.startswith(str(path)), msg
    for piece in pieces:
        assert piece in msg, (piece, msg)
    assert isinstance(info.value, ValueError)


def test_bad_requests_are_refused(tmp_path, small_config):
    with pytest.raises(TuningError, match="loop = 'yaw'"):
        run_tuning("yaw", progress=False)
    with pytest.raises(TuningError, match="optimizer = 'pso'"):
        run_tuning("attitude", optimizer="pso", progress=False)
    with pytest.raises(TuningError, match="budget = 4: expected >= abc.food_sources = 8"):
        run_tuning("attitude", budget=4, config=small_config, progress=False)
    with pytest.raises(TuningError, match="no checkpoint to resume"):
        run_tuning("attitude", budget=40, config=small_config, out=tmp_path / "none", resume=True, progress=False)
    with pytest.raises(TuningError, match="cannot read the tuning config"):
        load_config(tmp_path / "missing.toml")


# ---- ABC itself ---------------------------------------------------------------------------------------------------

def test_abc_phases_are_batches_and_minimise_a_quadratic():
    target = np.array([0.2, 0.7, 0.5])
    sizes = []

    def f(V):
        sizes.append(len(V))
        return np.sum((V - target) ** 2, axis=1)

    abc = ArtificialBeeColony(3, food_sources=10, limit=15, seed=1)
    abc.initialize(f)
    start = abc.best_f
    for _ in range(60):
        abc.step(f, 10_000)
    assert sizes[:3] == [10, 10, 10] and set(sizes) <= {10, 1}        # colony, employed, onlookers; scouts: 1
    assert abc.best_f < 1e-4 < start
    # one-dimension neighbours: a candidate differs from its source in at most one coordinate
    src = np.arange(10)
    V = abc._neighbours(src)
    assert np.all(np.count_nonzero(V != abc.X[src], axis=1) <= 1)
    # the state round-trips through JSON and continues identically
    twin = ArtificialBeeColony.from_state(json.loads(json.dumps(abc.state_dict())))
    abc.step(f, 10_000)
    twin.step(f, 10_000)
    assert np.array_equal(abc.X, twin.X) and np.array_equal(abc.f, twin.f)


# ---- the job ------------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("optimizer", ["abc", "cmaes"])
def test_tuning_lowers_the_cost_of_the_default_gains(tmp_path, small_config, optimizer):
    res = run_tuning("attitude", "ladrc", budget=120, seed=0, out=tmp_path, optimizer=optimizer,
                     config=small_config, progress=False)
    assert res.finished and res.evaluations == 120
    assert res.best_cost < res.default_cost
    assert all(b >= a for a, b in zip(res.history["best_cost"][1:], res.history["best_cost"]))   # non-increasing
    ERRORS[f"tune: {optimizer} best/default cost after 120 evaluations"] = res.best_cost / res.default_cost
    info = json.loads((tmp_path / "tuning.json").read_text())
    assert info["seed"] == 0 and info["evaluations"] == 120 and info["optimizer"] == optimizer
    assert info["best"]["cost"] == res.best_cost and info["default"]["cost"] == res.default_cost
    assert len(info["history"]["best_cost"]) == res.cycles + 1
    assert set(info["bounds"]) == {"yaw", "pitch", "roll"}
    assert set(info["history"]["best_parameters"]) == {f"{c}.{k}" for c in ("yaw", "pitch", "roll")
                                                       for k in ("wo", "wc", "b0")}
    for name in ("convergence.png", "parameters.png", "responses.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_gains_toml_loads_and_only_the_tuned_loop_changed(tmp_path, small_config, capsys):
    res = run_tuning("attitude", "ladrc", budget=40, seed=2, out=tmp_path, config=small_config, progress=False)
    cycles = (40 - small_config.food_sources) / (2 * small_config.food_sources)
    assert cycles < 5                    # a budget that hardly lets the colony search is said to be one
    assert (f"uar: warning: budget = 40 with abc.food_sources = {small_config.food_sources} is {cycles:.1f} colony "
            "cycles") in capsys.readouterr().err
    g = load_gains(tmp_path / "gains.toml")
    assert g == res.gains
    p = res.problem
    base = default_gains(p.robot, "ladrc")
    for c in ("x", "y", "z", "eps1", "eps2"):
        assert g.channels[c] == base.channels[c]
    for c, vals in res.values.items():
        assert vars(g.channels[c]) == vals
        lo, hi = p.space.bounds()[c]["wc"]
        assert lo <= g.channels[c].wc <= hi
    # what `uar simulate` reads as controller.gains
    from uar_pin.scenario.spec import parse_scenario
    scn = parse_scenario(f'[controller]\nkind = "ladrc"\ngains = "{tmp_path / "gains.toml"}"\n', "<test>")
    assert scn.gains(p.robot) == g


def test_pid_baseline_tunes_kp_ki_kd_with_tf_fixed(small_config):
    res = run_tuning("attitude", "pid", budget=40, seed=0, config=small_config, progress=False)
    p = res.problem
    assert p.space.names[:3] == ["yaw.kp", "yaw.ki", "yaw.kd"] and p.space.dim == 9
    for c in ("yaw", "pitch", "roll"):
        assert res.gains.channels[c].tf == p.defaults.channels[c].tf
    assert res.best_cost <= res.default_cost


@pytest.mark.parametrize("optimizer", ["abc", "cmaes"])
def test_same_seed_same_result_bit_for_bit(small_config, optimizer):
    kw = dict(budget=56, config=small_config, optimizer=optimizer, progress=False)
    a = run_tuning("attitude", seed=5, **kw)
    b = run_tuning("attitude", seed=5, **kw)
    _same_run(a, b)
    c = run_tuning("attitude", seed=6, **kw)
    assert c.history["best_point"] != a.history["best_point"]


@pytest.mark.parametrize("optimizer", ["abc", "cmaes"])
def test_resume_after_an_interruption_gives_the_uninterrupted_result(tmp_path, small_config, optimizer):
    kw = dict(budget=72, seed=1, config=small_config, optimizer=optimizer, progress=False, plots=False)
    whole = run_tuning("attitude", out=tmp_path / "whole", **kw)

    part = run_tuning("attitude", out=tmp_path / "cut", max_cycles=2, **kw)       # stopped after 2 cycles
    assert part.cycles == 2 and not part.finished
    assert load_gains(tmp_path / "cut" / "gains.toml") == part.gains               # best so far is on disk

    def ctrl_c(info):
        if info["cycle"] == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):                                          # Ctrl-C once cycle 3 is saved
        run_tuning("attitude", out=tmp_path / "cut", resume=True, callback=ctrl_c, **kw)
    info = json.loads((tmp_path / "cut" / "tuning.json").read_text())
    assert info["interrupted"] and not info["finished"]
    assert load_gains(tmp_path / "cut" / "gains.toml").kind == "ladrc"

    resumed = run_tuning("attitude", out=tmp_path / "cut", resume=True, **kw)
    _same_run(whole, resumed)
    assert (tmp_path / "whole" / "gains.toml").read_text() == (tmp_path / "cut" / "gains.toml").read_text()
    with pytest.raises(TuningError, match="seed = 1: expected 2"):
        run_tuning("attitude", out=tmp_path / "cut", resume=True, **{**kw, "seed": 2})


def test_a_swallowed_ctrl_c_stops_the_run_after_its_cycle(tmp_path, small_config):
    """A Ctrl-C whose KeyboardInterrupt a library swallowed (CasADi's overload resolution does: seen in `uar tune`
    interrupted at start-up, which then ran its whole budget) is still a request (uar_pin.core.interrupt): the run
    stops once the cycle is saved, as after a KeyboardInterrupt."""
    from uar_pin.core import interrupt

    def swallowed(info):
        if info["cycle"] == 2:
            interrupt.request()         # the handler ran; its exception never arrived

    try:
        with pytest.raises(KeyboardInterrupt):
            run_tuning("attitude", out=tmp_path, budget=72, seed=1, config=small_config, progress=False,
                       plots=False, callback=swallowed)
    finally:
        interrupt.clear()
    info = json.loads((tmp_path / "tuning.json").read_text())
    assert info["interrupted"] and not info["finished"] and info["cycles"] == 2


def test_a_corrupt_checkpoint_is_one_line(tmp_path, small_config):
    """Binary, truncated or wrongly shaped checkpoints are refused naming the file; nothing is rewritten."""
    from uar_pin.tuning.config import TuningError

    out = tmp_path / "run"
    kw = dict(budget=72, seed=1, config=small_config, progress=False, plots=False)
    run_tuning("attitude", out=out, max_cycles=1, **kw)
    ckpt = out / "checkpoint.json"
    good = ckpt.read_text()
    state = json.loads(good)
    broken = {
        "binary": b"\xff\xfe\x00\x01",
        "truncated": good[: len(good) // 2].encode(),
        "a list": b"[1, 2, 3]",
        "no optimizer state": json.dumps({k: v for k, v in state.items() if k != "optimizer_state"}).encode(),
        "bad history": json.dumps({**state, "history": {"cycle": 3}}).encode(),
    }
    for what, data in broken.items():
        ckpt.write_bytes(data)
        before = {p.name: p.read_bytes() for p in out.iterdir()}
        with pytest.raises(TuningError) as err:
            run_tuning("attitude", out=out, resume=True, **kw)
        assert str(err.value).startswith(str(ckpt)) and "\n" not in str(err.value), (what, str(err.value))
        assert {p.name: p.read_bytes() for p in out.iterdir()} == before, what


def test_resuming_with_another_config_names_the_difference(tmp_path, small_config):
    from uar_pin.tuning.config import TuningError, parse_config

    kw = dict(budget=72, seed=1, progress=False, plots=False)
    run_tuning("attitude", out=tmp_path / "run", max_cycles=1, config=small_config, **kw)
    other = parse_config(small_config.text.replace("[cost]", "[cost]\n# another run", 1)
                         if "[cost]" in small_config.text else small_config.text + "\n# another run\n", "other.toml")
    with pytest.raises(TuningError, match=r"made with another tuning config than other.toml \(line \d+: .* then, "
                                          r".* now\)"):
        run_tuning("attitude", out=tmp_path / "run", resume=True, config=other, **kw)


def test_printed_config_names_the_robots_own_joints():
    """`uar tune --print-config --robot X`: the arm section steps X's joints (what parse_config gives X without a
    file), and the paper's robot gets its own (the text main had: tests/tuning/test_arm_scenario.py)."""
    import uar_pin
    from conftest import REPO

    assert config_text(None) == config_text(uar_pin.load_robot())
    robot = uar_pin.load_robot(robot_file=str(REPO / "urdf" / "x8_arm3.toml"))
    text = config_text(robot)
    assert '"eps1"' not in text.split("[arm]")[1]
    printed, built_in = parse_config(text, robot=robot).loops["arm"], parse_config(None, robot=robot).loops["arm"]
    assert printed.channels == built_in.channels == tuple(robot.loops["arm"])
    assert printed.steps == built_in.steps and printed.duration == built_in.duration
