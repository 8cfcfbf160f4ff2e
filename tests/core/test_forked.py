"""Work run alongside in a forked child: its files are there after the block, its exceptions come back."""

from __future__ import annotations

import os

import pytest

from uar_pin.core.errors import UarError
from uar_pin.core.forked import ChildTraceback, alongside, can_fork


def test_the_child_works_while_the_parent_does(tmp_path):
    def work():
        (tmp_path / "child.txt").write_text(str(os.getpid()))

    with alongside(work):
        (tmp_path / "parent.txt").write_text(str(os.getpid()))
    child, parent = (int((tmp_path / f"{n}.txt").read_text()) for n in ("child", "parent"))
    assert parent == os.getpid()
    assert (child != parent) == can_fork()      # in a fork where there is one; in line otherwise


class _Bad(UarError):
    pass


def test_an_exception_in_the_child_is_raised_in_the_parent():
    def work():
        raise _Bad("cfg.toml: x = 3: expected at most 2")

    with pytest.raises(_Bad, match="x = 3: expected at most 2") as err:
        with alongside(work):
            pass
    if can_fork():
        assert isinstance(err.value.__cause__, ChildTraceback) and "work" in str(err.value.__cause__)


def test_a_child_that_dies_is_an_error():
    with pytest.raises(RuntimeError, match="drawing stopped"):
        with alongside(lambda: os._exit(3) if can_fork() else (_ for _ in ()).throw(
                RuntimeError("drawing stopped")), "drawing"):
            pass


def test_an_exception_in_the_block_wins_and_the_child_is_waited_for(tmp_path):
    def work():
        (tmp_path / "done").write_text("yes")

    with pytest.raises(KeyError):
        with alongside(work):
            raise KeyError("parent")
    assert (tmp_path / "done").read_text() == "yes"


# --- Worker: a process forked before the work, sent calls after it -------------------------------------------

import functools
import pickle

from uar_pin.core import forked
from uar_pin.core.forked import Worker


def _write(path, text):
    """A module-level call (picklable): append ``text`` and this process's id to ``path``."""
    with open(path, "a") as fh:
        fh.write(f"{text} {os.getpid()}\n")


def _raise(message):
    raise _Bad(message)


def _die():
    os._exit(3)


def _prepare_then_sleep(path):
    import time

    time.sleep(60)
    _write(path, "prepared")


def test_the_worker_prepares_then_runs_the_calls_in_order(tmp_path):
    log = tmp_path / "log.txt"
    with Worker(functools.partial(_write, log, "prepared"), "writing") as worker:
        _write(tmp_path / "parent.txt", "parent")
        worker.submit(functools.partial(_write, log, "first"))
        worker.submit(functools.partial(_write, log, "second"))
    lines = [line.split() for line in log.read_text().splitlines()]
    assert [w for w, _ in lines] == ["prepared", "first", "second"]
    assert len({pid for _, pid in lines}) == 1
    assert (int(lines[0][1]) != os.getpid()) == can_fork()        # in the worker where there is one


def test_a_failed_call_is_raised_in_the_parent_and_the_next_calls_still_run(tmp_path):
    with pytest.raises(_Bad, match="x = 3: expected at most 2") as err:
        with Worker(None, "checking") as worker:
            worker.submit(functools.partial(_raise, "cfg.toml: x = 3: expected at most 2"))
            worker.submit(functools.partial(_write, tmp_path / "after.txt", "after"))
    assert (tmp_path / "after.txt").read_text().startswith("after")
    if can_fork():
        assert isinstance(err.value.__cause__, ChildTraceback) and "_raise" in str(err.value.__cause__)


def test_a_failed_prepare_fails_every_call(tmp_path):
    with pytest.raises(_Bad, match="no matplotlib"):
        with Worker(functools.partial(_raise, "no matplotlib"), "drawing") as worker:
            worker.submit(functools.partial(_write, tmp_path / "never.txt", "x"))
    assert not (tmp_path / "never.txt").exists()


@pytest.mark.skipif(not can_fork(), reason="in line there is no process to die")
def test_a_worker_that_dies_is_an_error_naming_its_work():
    with pytest.raises(RuntimeError, match="drawing the figures stopped .* without an answer"):
        with Worker(None, "drawing the figures") as worker:
            worker.submit(_die)


def test_an_exception_in_the_block_wins_and_an_idle_worker_is_stopped_at_once(tmp_path):
    """Nothing was sent: the worker, still preparing (a minute's sleep), is ended, not waited for."""
    with pytest.raises(KeyError):
        with Worker(functools.partial(_prepare_then_sleep, tmp_path / "log.txt"), "sleeping") as worker:
            raise KeyError("parent")
    if can_fork():
        assert not worker._process.is_alive() and worker._process.exitcode != 0
    assert not (tmp_path / "log.txt").exists()


def test_an_exception_in_the_block_waits_for_the_calls_sent(tmp_path):
    with pytest.raises(KeyError):
        with Worker(None, "writing") as worker:
            worker.submit(functools.partial(_write, tmp_path / "done.txt", "done"))
            raise KeyError("parent")
    assert (tmp_path / "done.txt").read_text().startswith("done")


def test_without_fork_everything_runs_in_line_when_the_block_ends(tmp_path, monkeypatch):
    monkeypatch.setattr(forked, "can_fork", lambda: False)
    log = tmp_path / "log.txt"
    with Worker(functools.partial(_write, log, "prepared"), "writing") as worker:
        worker.submit(functools.partial(_write, log, "call"))
        assert not log.exists()                                     # nothing yet: at the end of the block
    assert [line.split() for line in log.read_text().splitlines()] == [["prepared", str(os.getpid())],
                                                                       ["call", str(os.getpid())]]


def test_a_call_that_does_not_pickle_is_refused_in_the_parent():
    with Worker(None, "nothing") as worker:
        if can_fork():
            with pytest.raises((pickle.PicklingError, AttributeError, TypeError)):
                worker.submit(lambda: None)


def _steps_forever(path):
    """A prepare whose optional steps never end: only a call arriving stops them."""
    def steps():
        while True:
            with open(path, "a") as fh:
                fh.write("step\n")
            yield
    return steps()


def test_the_optional_steps_of_prepare_give_way_to_the_first_call(tmp_path):
    """Never-ending steps: the call still runs (the worker stops stepping when it arrives; in line the steps
    are not run at all)."""
    with Worker(functools.partial(_steps_forever, tmp_path / "steps.txt"), "stepping") as worker:
        worker.submit(functools.partial(_write, tmp_path / "call.txt", "call"))
    assert (tmp_path / "call.txt").read_text().startswith("call")
    assert (tmp_path / "steps.txt").exists() == can_fork()
