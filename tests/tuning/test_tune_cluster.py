"""``run_tuning(scheduler=...)``: the colony's batches on a Dask LocalCluster give the local run's result."""

from __future__ import annotations

import numpy as np
import pytest

from uar_pin.tuning.config import TuningError, parse_config
from uar_pin.tuning.run import run_tuning

# a 1 s attitude scenario with one step, 8 food sources: 40 evaluations, a few chunks per phase
SMALL = """\
[abc]
food_sources = 8
limit = 4

[cmaes]
population = 8

[attitude]
duration = 1.0

[[attitude.steps]]
channel = "roll"
time = 0.1
value = 0.2
"""


@pytest.fixture(scope="module")
def small_config():
    return parse_config(SMALL, "<cluster test config>")


@pytest.mark.parametrize("optimizer", ["abc", "cmaes"])
def test_tuning_on_a_local_cluster_equals_the_local_run(tmp_path, small_config, optimizer):
    from distributed import LocalCluster

    kw = dict(budget=40, seed=3, config=small_config, optimizer=optimizer, progress=False, plots=False)
    local = run_tuning("attitude", out=tmp_path / "local", **kw)
    # two workers: the chunks of one phase run at once and may come back in any order
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        remote = run_tuning("attitude", out=tmp_path / "dask", scheduler=cluster.scheduler_address, **kw)
        assert "evaluate_chunk" in cluster.scheduler.task_prefixes      # the batches did run there
    assert remote.evaluations == local.evaluations == 40
    assert remote.best_cost == local.best_cost                  # bit for bit: the same chunks, the same costs
    assert np.array_equal(remote.best_point, local.best_point)
    assert remote.history == local.history
    assert (tmp_path / "dask" / "gains.toml").read_text() == (tmp_path / "local" / "gains.toml").read_text()


def test_an_unreachable_scheduler_or_a_robot_without_a_file_is_one_line(tmp_path, small_config):
    from uar_pin.robot.model import load_robot

    with pytest.raises(TuningError, match=r"^--scheduler = 'tcp://127.0.0.1:9': no Dask scheduler answered "
                                          r"within 1 s .*: expected the address of a running scheduler$"):
        run_tuning("attitude", budget=8, config=small_config, progress=False, out=tmp_path / "t",
                   scheduler="tcp://127.0.0.1:9", scheduler_timeout=1.0)
    assert not (tmp_path / "t").exists()                        # nothing written for a run that did not start
    with pytest.raises(TuningError, match=r"expected a robot file .* which the tuning batches can load"):
        run_tuning("attitude", budget=8, config=small_config, progress=False, robot=load_robot(),
                   scheduler="tcp://127.0.0.1:9", scheduler_timeout=1.0)
