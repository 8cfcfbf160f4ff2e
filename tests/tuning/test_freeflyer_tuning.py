"""Tuning on the free-flyer root: the cost scores the Euler view the controllers measure, not the quaternion.

The two roots fly the same dynamics (their trajectories agree to ~1e-10, tests/sim), so for the same gains the
Eq. 41 cost must agree too; and on the free-flyer root the cost summed in C (``uar_pin.tuning.accumulate``,
through ``ClosedLoop.euler_q``) must equal the one computed in NumPy from the whole trajectory
(``TuningProblem.cost_of_batch``, through ``ClosedLoop.euler_states``).
"""

from __future__ import annotations

import numpy as np
import pytest

from uar_pin import load_robot
from uar_pin.control.gains import LadrcGains
from uar_pin.tuning.cost import tuning_problem

RTOL_ROOTS = 1e-6        # the roots' trajectories differ by ~1e-10 (rad); the cost's integrals a little more
RTOL_INTEGRALS = 1e-9    # in C vs NumPy: the order of summation only


@pytest.fixture(scope="module")
def problems():
    return {root: tuning_problem("attitude", "ladrc", robot=load_robot(root=root)) for root in ("euler", "freeflyer")}


def _gain_sets(p, rng):
    d = p.defaults.channels["roll"]
    sets = [p.defaults] + [p.space.gains(u) for u in rng.uniform(0.0, 1.0, size=(4, p.space.dim))]
    sets.append(p.defaults.with_channels(roll=LadrcGains(d.wo, d.wc, -d.b0)))      # a wrong sign: diverges
    return sets


def test_free_flyer_cost_is_the_euler_roots(problems, rng):
    """Six seeded gain sets (one diverging): the free-flyer root's costs, settling times and overshoots are the
    Euler root's (costs relative RTOL_ROOTS, settling and divergence the same)."""
    sets = _gain_sets(problems["euler"], rng)
    euler, free = (problems[r].cost_of_gains(sets) for r in ("euler", "freeflyer"))
    assert {r["diverged"] for r in euler} == {True, False}
    for a, b in zip(euler, free):
        assert a["diverged"] == b["diverged"]
        assert b["cost"] == pytest.approx(a["cost"], rel=RTOL_ROOTS)
        for sa, sb in zip(a["steps"], b["steps"]):
            assert sa["settled"] == sb["settled"] and sa["settling_time"] == pytest.approx(sb["settling_time"],
                                                                                            abs=1e-9)
            assert sb["overshoot"] == pytest.approx(sa["overshoot"], rel=RTOL_ROOTS, abs=1e-9)


def test_free_flyer_cost_in_c_equals_numpy(problems, rng):
    """The in-C cost on the free-flyer root equals NumPy's on the same rollouts' states; the scored columns are
    the Euler view, not the state's quaternion entries."""
    p = problems["freeflyer"]
    sets = _gain_sets(p, rng)
    states, bad = p.simulate_states(sets)
    ref, got = p.cost_of_batch(states, bad), p.cost_of_gains(sets)
    for r, g in zip(ref, got):
        assert r["diverged"] == g["diverged"]
        assert g["cost"] == pytest.approx(r["cost"], rel=RTOL_INTEGRALS)
    flew = np.flatnonzero(bad < 0)[0]
    scored = p.scored(states[flew])
    assert not np.allclose(scored, states[flew][:, p.cols])          # quaternion entries are not the angles
    euler_q, _ = p.loop.euler_states(states[flew])
    np.testing.assert_array_equal(scored, euler_q[:, p.cols])


SMALL = """\
[abc]
food_sources = 8
limit = 6

[attitude]
duration = 1.0

[[attitude.steps]]
channel = "roll"
time = 0.1
value = 0.2
"""


def test_tune_on_the_free_flyer_root_records_it_and_resumes_only_on_it(tmp_path):
    """`run_tuning` on a free-flyer robot tunes it (a lower cost than the defaults' after a few cycles), writes
    its root to tuning.json and the checkpoint, resumes on that root and refuses to on the other; a checkpoint
    written before roots were recorded resumes as the Euler root's."""
    import json

    from uar_pin.tuning.config import TuningError, load_config
    from uar_pin.tuning.run import run_tuning

    (tmp_path / "small.toml").write_text(SMALL)
    config = load_config(tmp_path / "small.toml")
    kw = dict(budget=56, seed=1, config=config, progress=False, plots=False)
    free = load_robot(root="freeflyer")
    out = tmp_path / "ff"
    part = run_tuning("attitude", out=out, max_cycles=1, robot=free, **kw)
    assert json.loads((out / "tuning.json").read_text())["root"] == "freeflyer"
    assert json.loads((out / "checkpoint.json").read_text())["root"] == "freeflyer"
    with pytest.raises(TuningError, match="root = 'freeflyer': expected 'euler'"):
        run_tuning("attitude", out=out, resume=True, **kw)
    done = run_tuning("attitude", out=out, resume=True, robot=free, **kw)
    assert done.finished and done.best_cost < done.default_cost and done.evaluations > part.evaluations

    euler = tmp_path / "euler"
    run_tuning("attitude", out=euler, max_cycles=1, **kw)
    state = json.loads((euler / "checkpoint.json").read_text())
    assert state.pop("root") == "euler"
    (euler / "checkpoint.json").write_text(json.dumps(state))                    # as an older version wrote it
    assert run_tuning("attitude", out=euler, resume=True, **kw).finished
