"""The tuning cost summed inside the compiled rollout (uar_pin.tuning.accumulate) equals the cost computed in
Python from the whole trajectory (TuningProblem.cost_of_batch)."""

from __future__ import annotations

import numpy as np
import pytest

from uar_pin.control.gains import LadrcGains
from uar_pin.tuning.cost import tuning_problem

ERRORS: dict[str, float] = {}
RTOL_INTEGRALS = 1e-9    # ITAE and effort: a running sum in C against NumPy's pairwise sum (measured ~1e-15)


@pytest.fixture(scope="module")
def attitude():
    return tuning_problem("attitude", "ladrc")


def _gain_sets(p, rng):
    d = p.defaults.channels["roll"]
    sets = [p.defaults, p.defaults.with_channels(roll=LadrcGains(wo=1.0, wc=0.5, b0=d.b0))]       # unsettled
    sets += [p.space.gains(u) for u in rng.uniform(0.0, 1.0, size=(9, p.space.dim))]
    sets.append(p.defaults.with_channels(roll=LadrcGains(d.wo, d.wc, -d.b0)))      # a wrong sign: diverges
    return sets


def test_in_c_cost_equals_python_cost(attitude, rng):
    """12 seeded gain sets (settled, unsettled, diverged): costs and every term agree; settling times, overshoots
    and divergence exactly, the integrals within RTOL_INTEGRALS."""
    p = attitude
    sets = _gain_sets(p, rng)
    states, bad = p.simulate_states(sets)
    ref = p.cost_of_batch(states, bad)
    got = p.cost_of_gains(sets)
    assert {r["diverged"] for r in ref} == {True, False}, "the seeded sets should include a diverging one"
    assert any(not s["settled"] for r in ref for s in r["steps"]), "and an unsettled step"
    worst = 0.0
    for r, g in zip(ref, got):
        assert r["diverged"] == g["diverged"] and r.get("diverged_at") == g.get("diverged_at")
        assert len(r["steps"]) == len(g["steps"])
        for a, b in zip(r["steps"], g["steps"]):
            assert (a["settled"], a["settling_time"], a["overshoot"]) == (b["settled"], b["settling_time"],
                                                                          b["overshoot"])
            for key in ("itae", "effort", "cost"):
                err = abs(a[key] - b[key]) / max(abs(a[key]), 1e-300)
                worst = max(worst, err)
                assert err <= RTOL_INTEGRALS, (key, a[key], b[key])
        worst = max(worst, abs(r["cost"] - g["cost"]) / r["cost"])
        assert abs(r["cost"] - g["cost"]) <= RTOL_INTEGRALS * r["cost"]
    ERRORS["tuning cost in C vs Python, relative"] = worst


def test_buffers_are_reused(attitude, rng):
    """Calls of the same or a smaller size reuse the accumulator's arrays (no allocation per call)."""
    p = attitude
    sets = _gain_sets(p, rng)[:6]
    p.cost_of_gains(sets)
    acc = p.accumulated().loop           # the buffers: uar_pin.sim.accumulating.AccumulatingLoop's
    ids = (id(acc._X0), id(acc._final), id(acc._bad), id(acc._P))
    first = [r["cost"] for r in p.cost_of_gains(sets)]
    again = [r["cost"] for r in p.cost_of_gains(sets[:3])]
    assert (id(acc._X0), id(acc._final), id(acc._bad), id(acc._P)) == ids
    assert again == first[:3]
