"""The thinned lines the figures draw keep every bucket's extremes (what a pixel column shows), in time order."""

from __future__ import annotations

import numpy as np

from uar_pin.scenario.figures import PLOT_POINTS, envelope, envelope_index


def test_the_envelope_keeps_every_extreme_of_every_bucket():
    rng = np.random.default_rng(7)
    n = 50_001
    t = np.linspace(0.0, 50.0, n)
    y = np.cumsum(rng.normal(size=n)) + 5.0 * (t > 20.0)           # a random walk with a step
    y[12_345] = 40.0                                                  # and a one-sample spike
    ts, ys = envelope(t, y)
    assert len(ts) <= PLOT_POINTS + 2 and np.all(np.diff(ts) > 0)
    assert ts[0] == t[0] and ts[-1] == t[-1]
    assert ys.max() == y.max() == 40.0 and ys.min() == y.min()
    width = -(-n // (PLOT_POINTS // 2))
    for b in range(0, n, width):                                      # each bucket's range is drawn exactly
        inside = (ts >= t[b]) & (ts <= t[min(b + width, n) - 1])
        assert ys[inside].max() == y[b:b + width].max() and ys[inside].min() == y[b:b + width].min()


def test_columns_short_series_and_nan():
    rng = np.random.default_rng(3)
    y = rng.normal(size=(10_000, 3))
    keep = envelope_index(y)
    for k in range(3):                                                # every column's extremes are in the union
        assert y[keep, k].max() == y[:, k].max() and y[keep, k].min() == y[:, k].min()
    short = rng.normal(size=PLOT_POINTS)
    assert np.array_equal(envelope_index(short), np.arange(PLOT_POINTS))
    z = rng.normal(size=20_000)
    z[15_000:] = np.nan                                               # a diverged run: the gap is drawn
    assert np.isnan(envelope(np.arange(20_000.0), z)[1]).any()
