"""``uar mission``'s figures, drawn by a process forked before the flight: the same figures as drawn in line
from the run, and a figure that fails (or a figure process that dies) fails the mission, never a missing file."""

from __future__ import annotations

import os
import pickle

import numpy as np
import pytest
from PIL import Image

import uar_pin
from uar_pin.core.forked import can_fork
from uar_pin.jobs.mission import run_mission
from uar_pin.scenario import figures
from uar_pin.scenario.figures import FlightRecord, conditions_figure, flight_record, mission_figures, scenario_figures
from uar_pin.scenario.mission import end_effector_positions, mission_scenario
from uar_pin.scenario.run import run_scenario
from uar_pin.scenario.spec import parse_scenario, with_conditions

SHORT = "[sim]\nduration = 0.4\n"


@pytest.fixture(scope="module")
def robot():
    return uar_pin.load_robot()


def _pixels(path):
    return np.asarray(Image.open(path))


@pytest.mark.parametrize("conditions", ["ideal", "lab"])
def test_figures_of_a_pickled_record_are_those_of_the_run(tmp_path, robot, conditions):
    """Every figure drawn from the run itself and from its record after a pickle round trip (what the figure
    process is sent): pixel for pixel the same; under flight conditions the conditions figure too."""
    scn = with_conditions(parse_scenario(SHORT, "<short>"), conditions)
    result, _ = run_scenario(scn, robot)
    record = pickle.loads(pickle.dumps(flight_record(result)))
    assert isinstance(record, FlightRecord) and flight_record(record) is record
    assert (record.measured is None) == (conditions == "ideal")
    ee = end_effector_positions(robot, result.q)
    mission = mission_scenario().mission
    drawn = {}
    for name, source in (("run", result), ("record", record)):
        out = tmp_path / name
        paths = scenario_figures(source, out, "t") + mission_figures(source, mission, robot, ee, out, "t", gif=False)
        extra = conditions_figure(source, out, "t")
        drawn[name] = sorted(p.name for p in paths + ([extra] if extra else []))
    assert drawn["run"] == drawn["record"]
    assert ("conditions.png" in drawn["run"]) == (conditions != "ideal")
    for png in drawn["run"]:
        assert np.array_equal(_pixels(tmp_path / "run" / png), _pixels(tmp_path / "record" / png)), png


def _broken_observer(rec, path, title):
    raise ValueError(f"observer figure: no data for {path.name}")


def _dead_observer(rec, path, title):
    os._exit(5)


def test_a_figure_that_fails_fails_the_mission(tmp_path, robot, monkeypatch):
    monkeypatch.setattr(figures, "_observer", _broken_observer)     # the figure process is forked after this
    with pytest.raises(ValueError, match="observer figure: no data for observer.png"):
        run_mission(out=tmp_path / "out", replay="none", robot=robot, progress=lambda _: None)
    assert not (tmp_path / "out" / "report.md").exists()            # no report claiming the figures


@pytest.mark.skipif(not can_fork(), reason="without fork the figures are drawn in line: nothing to die")
def test_a_figure_process_that_dies_fails_the_mission_naming_it(tmp_path, robot, monkeypatch):
    monkeypatch.setattr(figures, "_observer", _dead_observer)
    with pytest.raises(RuntimeError, match="drawing the mission figures stopped"):
        run_mission(out=tmp_path / "out", replay="none", robot=robot, progress=lambda _: None)


def test_figures_made_ahead_draw_the_same_pixels_and_are_taken(tmp_path, robot):
    """:func:`prebuild` (what the figure process does while the flight is computed): every figure drawn on its
    empty figure made ahead is pixel for pixel the one made when asked for; each made-ahead figure is taken."""
    scn = with_conditions(parse_scenario(SHORT, "<short>"), "lab")
    result, _ = run_scenario(scn, robot)
    ee = end_effector_positions(robot, result.q)
    mission = mission_scenario().mission
    names = [*figures.MISSION_FIGURES, "arm.png", "actuators.png", "observer.png", "conditions.png"]
    for name in ("fresh", "ahead"):
        if name == "ahead":
            assert list(figures.prebuild(names, robot.channels, tuple(robot.loops["arm"]))) == names
        out = tmp_path / name
        scenario_figures(result, out, "t", skip=("position.png", "attitude.png"))
        mission_figures(result, mission, robot, ee, out, "t", gif=False)
        conditions_figure(result, out, "t")
    assert not any(figures._READY.values())
    for name in names:
        assert np.array_equal(_pixels(tmp_path / "fresh" / name), _pixels(tmp_path / "ahead" / name)), name
