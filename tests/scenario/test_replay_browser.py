"""The 3D replay in a real browser: Debian's headless Chromium, driven by Playwright.

Playwright's Python package talks to the browser over its own protocol and runs the Debian ``chromium``
(``executable_path``; ``playwright install`` is never run, so no browser is downloaded). Software WebGL
(SwiftShader) draws the scene, as on a machine without a GPU. Each page is checked:

* it loads from ``file://`` with no JavaScript error (page errors and console errors collected);
* the scene is drawn with the robot in view: a screenshot with the robot differs from the same view with the
  robot hidden in enough pixels, and those pixels sit around the middle of the view (the camera frames the
  robot);
* the animation moves: two screenshots at different times of the run differ.

Under ``CI`` a missing Chromium or Playwright fails the test (it must run there; the README's test set-up
installs both); elsewhere it skips, saying what to install.
"""

from __future__ import annotations

import io
import os
import shutil

import numpy as np
import pytest

import uar_pin
from conftest import REPO
from uar_pin.scenario.replay3d import mission_scene, sample_frames, write_replay

SETUP = "bash .ci/install-debian-packages.sh (apt: chromium) and pip install -e '.[test]' (playwright)"
VIEW = {"width": 800, "height": 600}
ROBOT_PIXELS = 0.01          # the robot covers at least 1 % of the view ...
CENTRE = 0.25                # ... centred within 25 % of the view's size from its middle
MOVED_PIXELS = 0.005         # two times of the run differ in at least 0.5 % of the pixels


def _chromium() -> str:
    path = os.environ.get("UAR_PIN_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        path = None
    if path is None:
        if os.environ.get("CI"):
            pytest.fail(f"CI: no Chromium or no Playwright for the browser test: install them with {SETUP}")
        pytest.skip(f"no Chromium or no Playwright: install them with {SETUP}")
    return path


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    path = _chromium()
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=path, args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
        yield b
        b.close()


def _pages(tmp_path):
    """Two replays: the paper's robot with the mission's props, and cad_arm (inertia boxes and rotor discs)."""
    out = {}
    for name in ("uar", "cad_arm"):
        robot = uar_pin.load_robot() if name == "uar" else uar_pin.load_robot(robot_file=REPO / "urdf" / "cad_arm.toml")
        t = np.arange(0.0, 6.0 + 5e-4, 1e-3)
        q = np.zeros((len(t), 6 + robot.joints.count))
        q[:, 0] = 0.3 * t                                   # flies along x while turning, the arm swinging
        q[:, 2] = 1.0 + 0.1 * np.sin(t)
        q[:, 3] = 0.4 * t
        mid = (robot.joints.lower + robot.joints.upper) / 2
        q[:, 6:] = mid + 0.4 * (robot.joints.upper - robot.joints.lower) * np.sin(1.5 * t)[:, None]

        class Scn:
            mission = {"bottle": [1.0, 0.2, 0.8], "drop_center": [1.5, 0.5], "drop_radius": 0.3}
            grasp_time, release_time = 2.0, 4.0

        picks, fps = sample_frames(t)
        scene = mission_scene(Scn, t, q, q[:, :3] - [0.0, 0.0, 0.25], picks)
        out[name] = write_replay(tmp_path / f"{name}.html", robot, t, q, scene, title=name, fps=fps, picks=picks,
                                 warn=lambda s: None)
    return out


def _shot(page, path):
    from PIL import Image

    page.screenshot(path=str(path))
    return np.asarray(Image.open(io.BytesIO(path.read_bytes())).convert("RGB")).astype(int)


def _changed(a, b) -> np.ndarray:
    return np.abs(a - b).sum(axis=2) > 30


def test_the_replay_draws_the_robot_and_moves_in_chromium(tmp_path, browser):
    pages = _pages(tmp_path)
    for name, info in pages.items():
        page = browser.new_page(viewport=VIEW)
        errors = []
        page.on("pageerror", lambda e: errors.append(f"page error: {e}"))
        page.on("console", lambda m: errors.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
        page.goto(info.path.as_uri())
        page.wait_for_function("window.uarReplay && window.uarReplay.ready", timeout=15_000)
        assert page.evaluate("window.uarReplay.duration") == pytest.approx(info.duration)
        page.evaluate("window.uarReplay.seek(1.0)")
        early = _shot(page, tmp_path / f"{name}_t1.png")
        page.evaluate("window.uarReplay.viewer.scene_tree.find(['meshcat', 'robot']).set_property('visible', false);"
                      "window.uarReplay.viewer.render()")
        hidden = _shot(page, tmp_path / f"{name}_hidden.png")
        page.evaluate("window.uarReplay.viewer.scene_tree.find(['meshcat', 'robot']).set_property('visible', true);"
                      "window.uarReplay.seek(5.0)")
        late = _shot(page, tmp_path / f"{name}_t5.png")
        page.close()
        assert not errors, f"{name}: {errors}"
        robot = _changed(early, hidden)
        assert robot.mean() >= ROBOT_PIXELS, f"{name}: the robot covers {100 * robot.mean():.2f} % of the view"
        rows, cols = np.nonzero(robot)
        h, w = robot.shape
        assert abs(rows.mean() / h - 0.5) < CENTRE and abs(cols.mean() / w - 0.5) < CENTRE, \
            f"{name}: the robot is not framed (centre at {rows.mean() / h:.2f}, {cols.mean() / w:.2f} of the view)"
        moved = _changed(early, late).mean()
        assert moved >= MOVED_PIXELS, f"{name}: t = 1 s and 5 s differ in {100 * moved:.2f} % of the pixels"
