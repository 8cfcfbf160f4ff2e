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
