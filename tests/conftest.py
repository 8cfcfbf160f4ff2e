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


def assert_self_contained(page: str) -> None:
    """``page`` (an HTML report or replay) is well-formed -- every element it opens is closed, in order -- and
    self-contained: no ``src``/``href`` but ``data:`` URIs, no ``http:``, ``https:`` or ``file:`` in an attribute
    or a CSS ``url()``, at any depth of ``<iframe srcdoc>``."""
    import re
    from html.parser import HTMLParser

    void = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}

    class Check(HTMLParser):
        def __init__(self):
            super().__init__(convert_charrefs=True)
            self.open, self.bad, self.inner = [], [], []

        def handle_starttag(self, tag, attrs):
            if tag not in void:
                self.open.append(tag)
            for key, value in attrs:
                value = value or ""
                if key in ("src", "href", "action", "poster", "data") and not value.startswith("data:"):
                    self.bad.append(f"<{tag} {key}={value[:60]!r}>")
                if key == "srcdoc":
                    self.inner.append(value)
                elif re.match(r"\s*(https?|file):", value, re.I):
                    self.bad.append(f"<{tag} {key}={value[:60]!r}>")

        def handle_endtag(self, tag):
            if tag in void:
                return
            assert self.open and self.open[-1] == tag, f"</{tag}> closes <{self.open[-1] if self.open else None}>"
            self.open.pop()

        def handle_data(self, data):
            if self.open and self.open[-1] == "style" and re.search(r"url\(\s*['\"]?(https?|file):", data, re.I):
                self.bad.append("a CSS url() from elsewhere")

    check = Check()
    check.feed(page)
    check.close()
    assert not check.open, f"unclosed elements: {check.open}"
    assert not check.bad, f"references outside the page: {check.bad[:5]}"
    for inner in check.inner:
        assert_self_contained(inner)


def metric_numbers(channels: dict, keys) -> list:
    """The numbers ``keys`` of every channel of a metrics.json's ``channels`` (or ``tracking``) that are not None."""
    return [m[k] for m in channels.values() for k in keys if m.get(k) is not None]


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
