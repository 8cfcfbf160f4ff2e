"""Statistics of campaigns: a success rate's interval and the paired tests between two controllers.

Two controllers flown over the *same* trials (trial ``i`` of a campaign draws the same for every kind,
:mod:`uar_pin.jobs.montecarlo`) give paired samples, so they are compared pair by pair:

* **success rate**: the Wilson score interval (Wilson 1927; Newcombe 1998, method 3), which keeps its coverage
  near 0 and 1 where the normal approximation does not;
* **paired success** (or the failure of one criterion): McNemar's test, exact -- under the null hypothesis
  the pairs where exactly one controller succeeds (the *discordant* pairs, ``b`` won by A, ``c`` by B) split
  as a fair coin, so the two-sided p-value is the binomial test of ``b`` successes in ``b + c`` draws with
  ``p = 1/2`` (``scipy.stats.binomtest``); concordant pairs carry no information;
* **paired RMSE**: the Wilcoxon signed-rank test on the per-trial differences (``scipy.stats.wilcoxon``,
  two-sided, zero differences dropped -- Wilcoxon's own rule). A trial that **diverged** (or whose RMSE is not
  finite) has no RMSE over the mission: it enters as *worse than every trial that flew to the end* -- a common
  value above the largest finite RMSE of the two samples -- so a divergence counts as a loss of its pair, and
  two divergences tie (a zero difference, dropped). A trial that failed a criterion but flew to the end keeps
  its measured RMSE. The median paired difference is reported over the pairs where both flew to the end.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["Z95", "wilson", "mcnemar_exact", "paired_success", "ranked_rmse", "wilcoxon_paired", "rmse_3d"]

Z95 = 1.959963984540054          # the standard normal's 97.5 % quantile


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % for the default ``z``); ``(0, 1)`` for ``n = 0``.

    ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)`` with ``p = successes / n``.
    """
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def mcnemar_exact(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value of ``b`` and ``c`` discordant pairs (1 when there are none)."""
    from scipy.stats import binomtest

    if b + c == 0:
        return 1.0
    return float(binomtest(int(b), int(b + c), 0.5, alternative="two-sided").pvalue)


def paired_success(a, b) -> dict:
    """McNemar's exact test of two paired boolean samples (True: success, or whatever event is compared).

    Returns ``n`` (pairs), ``both``, ``neither``, ``only_a``, ``only_b`` (the discordant counts) and ``p``.
    """
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError(f"paired samples of shapes {a.shape} and {b.shape}: expected two 1-D samples of one length")
    only_a, only_b = int(np.sum(a & ~b)), int(np.sum(~a & b))
    return {"n": int(a.size), "both": int(np.sum(a & b)), "neither": int(np.sum(~a & ~b)),
            "only_a": only_a, "only_b": only_b, "p": mcnemar_exact(only_a, only_b)}


def rmse_3d(rmse: dict) -> float:
    """The 3D position RMSE (m) from the per-axis ones over the same samples: ``sqrt(rx^2 + ry^2 + rz^2)``."""
    return float(math.sqrt(sum(float(rmse[c]) ** 2 for c in ("x", "y", "z"))))


def ranked_rmse(a, b, diverged_a=None, diverged_b=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two paired RMSE samples with every diverged or non-finite value replaced by one common value above
    the largest finite RMSE of both (module docstring), and the mask of pairs where both flew to the end."""
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    bad_a = ~np.isfinite(a) | (np.zeros(a.shape, bool) if diverged_a is None else np.asarray(diverged_a, bool))
    bad_b = ~np.isfinite(b) | (np.zeros(b.shape, bool) if diverged_b is None else np.asarray(diverged_b, bool))
    finite = np.concatenate([a[~bad_a], b[~bad_b]])
    worst = 2.0 * float(finite.max()) + 1.0 if finite.size else 1.0
    a[bad_a], b[bad_b] = worst, worst
    return a, b, ~bad_a & ~bad_b


def wilcoxon_paired(a, b, diverged_a=None, diverged_b=None) -> dict:
    """Wilcoxon signed-rank test of paired RMSE samples ``a`` and ``b`` (divergences ranked worst, see
    :func:`ranked_rmse`).

    Returns ``n`` (pairs), ``nonzero`` (pairs with a difference), ``p`` (two-sided; 1 when every difference is
    zero), ``a_better`` / ``b_better`` (pairs where that sample's RMSE is smaller), ``median_difference``
    (median of ``a - b`` over the pairs where both flew to the end, in the samples' unit; None if there is none)
    and ``pairs_both_flew``.
    """
    from scipy.stats import wilcoxon

    x, y, both = ranked_rmse(a, b, diverged_a, diverged_b)
    d = x - y
    nonzero = int(np.sum(d != 0))
    p = 1.0 if nonzero == 0 else float(wilcoxon(x, y, zero_method="wilcox", alternative="two-sided").pvalue)
    return {"n": int(d.size), "nonzero": nonzero, "p": p, "a_better": int(np.sum(d < 0)),
            "b_better": int(np.sum(d > 0)),
            "median_difference": float(np.median(d[both])) if both.any() else None,
            "pairs_both_flew": int(both.sum())}
