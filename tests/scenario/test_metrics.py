"""Settling time and overshoot (uar_pin.scenario.metrics.step_response): one definition, vectorised over a batch."""

from __future__ import annotations

import numpy as np
import pytest

from uar_pin.scenario.metrics import step_metrics, step_response


def test_step_response_of_a_batch_is_the_response_of_each_row():
    t = np.linspace(0.0, 4.0, 4001)
    rng = np.random.default_rng(20261213)
    tau = rng.uniform(0.1, 0.8, 5)
    y = 1.0 - np.exp(-t[None] / tau[:, None]) * np.cos(3.0 * t[None])       # steps from 0 to 1 at t = 0
    y[4] = 0.5 * (1.0 - np.exp(-t / 5.0))                                    # never reaches the band: unsettled
    batch = step_response(t, y, 1.0, 1.0)
    assert batch["settled"].tolist() == [True] * 4 + [False] and np.isnan(batch["settling_time"][4])
    for i in range(5):
        row = step_response(t, y[i], 1.0, 1.0)
        assert row["settled"] == batch["settled"][i]
        assert row["overshoot"] == batch["overshoot"][i]
        assert row["settling_time"] == batch["settling_time"][i] or not row["settled"]
        last_out = np.flatnonzero(np.abs(y[i] - 1.0) > 0.02)[-1]                # the definition, sample by sample
        if row["settled"]:
            assert row["settling_time"] == t[last_out + 1]
        assert row["overshoot"] == pytest.approx(100.0 * max(0.0, y[i].max() - 1.0), rel=1e-12, abs=0)


def test_step_response_of_a_downward_step_and_of_one_inside_the_band():
    t = np.arange(5) * 0.5
    down = step_response(t, np.array([1.0, 0.3, -0.2, -0.01, 0.0]), target=0.0, size=-1.0)
    assert down["settled"] and down["settling_time"] == 1.5 and down["overshoot"] == pytest.approx(20.0)
    flat = step_response(t, np.full(5, 0.99), target=1.0, size=1.0)
    assert flat["settled"] and flat["settling_time"] == 0.0 and flat["overshoot"] == 0.0


def test_step_metrics_windows_the_signal_and_calls_step_response():
    t = np.arange(0, 3.0, 0.01)
    y = np.where(t < 1.0, 0.0, 1.0 - np.exp(-(t - 1.0) / 0.1))
    m = step_metrics(t, y, target=1.0, before=0.0, t_step=1.0, t_end=2.0)
    w = (t >= 1.0) & (t < 2.0)
    r = step_response(t[w] - 1.0, y[w], 1.0, 1.0)
    assert m["settled"] and m["settling_time"] == r["settling_time"] and m["overshoot"] == r["overshoot"]
    assert step_metrics(t, y, target=0.0, before=0.0, t_step=1.0)["settling_time"] is None    # no step
