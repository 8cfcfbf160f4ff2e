"""The colony's batches on a Dask cluster (``uar tune --scheduler ADDRESS``), with the local run's results.

A phase of the bee colony (or a CMA-ES generation) is one batch of unit-cube points. Locally,
:meth:`~uar_pin.tuning.cost.TuningProblem.evaluate` runs it as one batch of compiled lane rollouts with
the cost summed inside C; on a cluster, :class:`ClusterEvaluator` sends it to the workers in chunks of
``problem.chunk`` points, one task each, and puts the costs back in the order of the points. Each worker
builds the problem once per process from a :class:`ProblemSpec` -- the loop, the controller, the tuning
config's text and the robot file -- and a point's cost does not depend on the batch it ran in (lanes are
bitwise the scalar loop, :mod:`uar_pin.sim.lanes`), so the cluster's costs equal the local run's bit for
bit: a tuning run with the same seed ends at the same gains, wherever its batches ran.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ProblemSpec", "ClusterEvaluator", "evaluate_chunk"]

_PROBLEMS: dict = {}


@dataclass(frozen=True)
class ProblemSpec:
    """What a worker needs to build a :class:`~uar_pin.tuning.cost.TuningProblem` itself (all plain text)."""

    loop: str                 # "attitude", "position", "arm"
    controller: str           # a registered controller kind
    config_text: str          # the tuning config's TOML
    config_source: str        # its file (errors name it; relative paths are relative to it)
    robot_file: str           # a robot file, "" for the paper's robot
    root: str = "euler"       # the plant's root joint the robot flies on

    def problem(self):
        """The problem, built once per process (a worker keeps it, and its compiled loop, between tasks)."""
        if self not in _PROBLEMS:
            from ..scenario.spec import scenario_robot
            from .config import parse_config
            from .cost import tuning_problem

            robot = scenario_robot(self.robot_file, self.root)
            config = parse_config(self.config_text, self.config_source, robot)
            _PROBLEMS[self] = tuning_problem(self.loop, self.controller, config, robot)
        return _PROBLEMS[self]


def evaluate_chunk(spec: ProblemSpec, U: np.ndarray) -> np.ndarray:
    """Costs of the points ``U`` (m, D), m at most ``problem.chunk``: one task on a worker."""
    return spec.problem().evaluate(U)


class ClusterEvaluator:
    """``evaluate(U) -> costs`` of a batch of points, its chunks run as tasks on the cluster of ``client``.

    Parameters
    ----------
    client : distributed.Client
        Connected (:func:`uar_pin.core.cluster.connect`); closed by the caller.
    spec : ProblemSpec
        The problem the workers build.
    chunk : int
        Points per task: the local problem's ``chunk``, so that the tasks are the local run's chunks.
    """

    def __init__(self, client, spec: ProblemSpec, chunk: int):
        self.client, self.spec, self.chunk = client, spec, int(chunk)

    def __call__(self, U: np.ndarray) -> np.ndarray:
        U = np.atleast_2d(np.asarray(U, dtype=float))
        futures = [self.client.submit(evaluate_chunk, self.spec, U[a:a + self.chunk], pure=False)
                   for a in range(0, U.shape[0], self.chunk)]
        costs = self.client.gather(futures)             # in the order of the points, whatever finished first
        return np.concatenate(costs) if costs else np.empty(0)
