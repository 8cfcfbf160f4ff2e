"""Shared helpers: seeded random states, the stated tolerance, other robots' URDFs."""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

REPO = Path(__file__).resolve().parent.parent
N_STATES = 100  # seeded random states per equivalence check
RTOL = 1e-9     # relative tolerance of every symbolic-vs-numeric check


def assert_rel(actual, expected, rtol: float = RTOL, what: str = "") -> float:
    """Assert ``max|actual - expected| <= rtol * max(1, max|expected|)``; return the relative error.

    The scale is taken over the whole array, so entries that are zero in the
    reference do not turn a relative test into an impossible one.
    """
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    scale = max(1.0, float(np.max(np.abs(expected))) if expected.size else 1.0)
    err = float(np.max(np.abs(actual - expected))) / scale if expected.size else 0.0
    assert err <= rtol, f"{what}: relative error {err:.3e} > {rtol:.1e}"
    return err


def random_configuration(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    """A seeded random q: bounded joints within their limits (at most +-pi), unbounded ones in [-pi, pi], unit quaternions."""
    q = np.empty(model.nq)
    for j in model.joints[1:]:
        sl = slice(j.idx_q, j.idx_q + j.nq)
        short = j.shortname()
        if short == "JointModelFreeFlyer":
            quat = rng.normal(size=4)
            q[sl] = np.concatenate([rng.uniform(-2, 2, 3), quat / np.linalg.norm(quat)])
        elif short == "JointModelSpherical":
            quat = rng.normal(size=4)
            q[sl] = quat / np.linalg.norm(quat)
        elif short.startswith("JointModelRUB") or short == "JointModelRevoluteUnboundedUnaligned":
            a = rng.uniform(-np.pi, np.pi)
            q[sl] = [np.cos(a), np.sin(a)]
        else:
            lo = np.maximum(model.lowerPositionLimit[sl], -np.pi)
            hi = np.minimum(model.upperPositionLimit[sl], np.pi)
            q[sl] = rng.uniform(lo, hi)
    return q


def erd_urdf(relative: str) -> Path:
    """Path of a URDF shipped by the example-robot-data wheel (it installs data only, no Python module)."""
    root = importlib.metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots")
    path = Path(str(root)) / relative
    assert path.is_file(), f"example-robot-data has no {relative} (looked in {root})"
    return path


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)


def pytest_terminal_summary(terminalreporter):
    """Print the largest relative errors the equivalence tests measured (the numbers the closing notes quote)."""
    import sys

    rows = {}
    for name, mod in list(sys.modules.items()):
        if name.startswith("test_") and isinstance(getattr(mod, "ERRORS", None), dict):
            rows.update(mod.ERRORS)
    if rows:
        terminalreporter.section(f"largest errors measured (equivalences at relative {RTOL:g}; drifts: see the tests)")
        for key in sorted(rows):
            terminalreporter.write_line(f"{key:60s} {rows[key]:.2e}")


@pytest.fixture(scope="session")
def simulator():
    """The compiled plant (RK4, 1 ms), built once per test session (the compile cache makes later sessions fast)."""
    import uar_pin
    from uar_pin.sim.rollout import Simulator

    return Simulator(uar_pin.load_robot())
