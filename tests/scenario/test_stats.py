"""The campaign statistics against textbook values, closed forms and SciPy on seeded data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from uar_pin.scenario.stats import mcnemar_exact, paired_success, ranked_rmse, rmse_3d, wilcoxon_paired, wilson


# Newcombe (1998), "Two-sided confidence intervals for the single proportion", Stat. Med. 17, Table I, method 3
# (the Wilson score interval without continuity correction), printed to 4 decimals
@pytest.mark.parametrize("k, n, lo, hi", [(81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605),
                                          (0, 20, 0.0, 0.1611), (1, 29, 0.0061, 0.1718)])
def test_wilson_matches_newcombes_table(k, n, lo, hi):
    got = wilson(k, n)
    assert got == pytest.approx((lo, hi), abs=5e-5)


def test_wilson_is_the_score_inversion():
    """Each bound p0 solves |k/n - p0| = z sqrt(p0 (1 - p0) / n): the score test's boundary (1e-12)."""
    z = sps.norm.ppf(0.975)
    for k, n in [(3, 10), (97, 100), (500, 500), (1, 7)]:
        for p0 in wilson(k, n):
            if 0 < p0 < 1:
                assert abs(k / n - p0) == pytest.approx(z * math.sqrt(p0 * (1 - p0) / n), abs=1e-12)
    assert wilson(0, 0) == (0.0, 1.0)
    assert wilson(73, 73)[0] >= 0.95 > wilson(72, 72)[0]          # the strict 95 % limit needs 73 trials


def test_mcnemar_exact_known_tables():
    # b = 1, c = 9: 2 P(X <= 1), X ~ Bin(10, 1/2) = 2 (1 + 10) / 1024
    assert mcnemar_exact(1, 9) == pytest.approx(22 / 1024, abs=1e-15)
    assert mcnemar_exact(9, 1) == pytest.approx(22 / 1024, abs=1e-15)
    assert mcnemar_exact(0, 5) == pytest.approx(2 / 32, abs=1e-15)
    assert mcnemar_exact(3, 3) == 1.0 and mcnemar_exact(0, 0) == 1.0
    # b = 2, c = 12: 2 (1 + 14 + 91) / 2^14
    assert mcnemar_exact(2, 12) == pytest.approx(2 * 106 / 2 ** 14, abs=1e-15)


def test_paired_success_counts_the_table():
    rng = np.random.default_rng(7)
    a, b = rng.random(200) < 0.9, rng.random(200) < 0.7
    got = paired_success(a, b)
    assert got["both"] + got["neither"] + got["only_a"] + got["only_b"] == 200
    assert got["only_a"] == int(np.sum(a & ~b)) and got["only_b"] == int(np.sum(~a & b))
    assert got["p"] == pytest.approx(sps.binomtest(got["only_a"], got["only_a"] + got["only_b"]).pvalue, abs=1e-15)
    assert got["p"] < 1e-3                          # 90 % against 70 % over 200 pairs is told apart
    with pytest.raises(ValueError, match="one length"):
        paired_success(a, b[:-1])


def test_wilcoxon_matches_scipy_on_finite_data():
    rng = np.random.default_rng(11)
    a = rng.lognormal(-4.0, 0.3, 300)
    b = a * rng.lognormal(0.05, 0.1, 300)           # b about 5 % worse, pair by pair
    got = wilcoxon_paired(a, b)
    assert got["p"] == pytest.approx(sps.wilcoxon(a, b).pvalue, rel=1e-12)
    assert got["p"] < 1e-6 and got["a_better"] > got["b_better"]
    assert got["median_difference"] == pytest.approx(float(np.median(a - b)), abs=1e-15)


def test_wilcoxon_symmetric_differences_give_no_evidence():
    """Differences symmetric about 0 (each +d paired with a -d): the signed-rank statistic is at its centre,
    p = 1 to 1e-12; identical samples have no nonzero difference and p = 1."""
    rng = np.random.default_rng(3)
    d = rng.integers(1, 11, 50) / 1024.0            # dyadic: base + d - base is d exactly, the |d| tie exactly
    base = rng.integers(20, 50, 100) / 1024.0
    got = wilcoxon_paired(base, base + np.concatenate([d, -d]))
    assert got["p"] == pytest.approx(1.0, abs=1e-12)
    assert got["a_better"] == got["b_better"] == 50
    same = wilcoxon_paired(base, base)
    assert same["p"] == 1.0 and same["nonzero"] == 0


def test_divergences_rank_worst():
    a = np.array([0.01, 0.02, np.nan, 0.03])
    b = np.array([0.02, 0.01, 0.05, 0.04])
    x, y, both = ranked_rmse(a, b, diverged_b=[False, True, False, False])
    worst = x[2]
    assert worst > max(0.05, 0.04, 0.03) and y[1] == worst        # one value above every finite RMSE
    assert both.tolist() == [True, False, False, True]
    got = wilcoxon_paired(a, b, diverged_b=[False, True, False, False])
    assert got["median_difference"] == pytest.approx(np.median([0.01 - 0.02, 0.03 - 0.04]), abs=1e-15)
    assert got["pairs_both_flew"] == 2
    # a sample that diverges every time loses every pair that the other flew to the end
    rng = np.random.default_rng(5)
    a = rng.uniform(0.01, 0.02, 30)
    all_bad = wilcoxon_paired(a, np.full(30, np.inf))
    assert all_bad["a_better"] == 30 and all_bad["p"] < 1e-5 and all_bad["median_difference"] is None


def test_rmse_3d():
    assert rmse_3d({"x": 0.03, "y": 0.04, "z": 0.12}) == pytest.approx(0.13, abs=1e-15)
