"""Figures leave the process's matplotlib state alone: no backend switch at import or when drawing, no pyplot."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import REPO

# run in a fresh interpreter whose backend is not Agg (svg needs no display), so that a switch would show
CODE = r"""
import json, sys
import matplotlib
before = matplotlib.get_backend()
import uar_pin.scenario.figures, uar_pin.jobs.montecarlo, uar_pin.jobs.mission, uar_pin.tuning.run
import uar_pin.tuning.figures
after_import = matplotlib.get_backend()
from uar_pin.scenario.run import run_scenario, write_outputs
from uar_pin.scenario.spec import parse_scenario
from uar_pin.jobs.montecarlo import _plot
result, metrics = run_scenario(parse_scenario("[sim]\nduration = 0.3\n", "<figures test>"))
paths = write_outputs(result, metrics, sys.argv[1], "figures test")
row = {"controller": "ladrc", "rmse": {"x": 0.01, "y": 0.02, "z": 0.03}, "max_error": {"x": 0.1, "y": 0.2, "z": 0.3}}
_plot([row, row], ("ladrc",), __import__("pathlib").Path(sys.argv[1]) / "distributions.png")
print(json.dumps({"before": before, "after_import": after_import, "after": matplotlib.get_backend(),
                  "pyplot": "matplotlib.pyplot" in sys.modules, "pngs": [str(p) for p in paths if str(p).endswith(".png")]}))
"""


def test_figures_neither_switch_the_backend_nor_use_pyplot(tmp_path):
    env = dict(os.environ, MPLBACKEND="svg", PYTHONPATH=os.pathsep.join(
        filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    run = subprocess.run([sys.executable, "-c", CODE, str(tmp_path)], capture_output=True, text=True, env=env,
                         cwd=REPO, timeout=600)
    assert run.returncode == 0, run.stderr
    seen = json.loads(run.stdout.strip().splitlines()[-1])
    assert seen["before"] == seen["after_import"] == seen["after"] == "svg", seen
    assert not seen["pyplot"], "a figure module imported matplotlib.pyplot"
    assert len(seen["pngs"]) >= 4
    for path in seen["pngs"] + [str(tmp_path / "distributions.png")]:
        with open(path, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n", path


def test_the_gif_replay_of_a_plain_scenario(tmp_path):
    """`uar simulate --replay gif`: the GIF of a run without a mission (no bottle), written whole."""
    import numpy as np
    from PIL import Image

    import uar_pin
    from uar_pin.scenario.figures import replay_gif

    robot = uar_pin.load_robot()
    t = np.linspace(0.0, 1.0, 101)
    q = np.zeros((101, 8))
    q[:, 0], q[:, 2] = t, 1.0
    path = replay_gif(robot, t, q, q[:, :3], None, tmp_path / "replay.gif", "plain", frames=4)
    assert Image.open(path).n_frames == 4 and list(tmp_path.iterdir()) == [path]
