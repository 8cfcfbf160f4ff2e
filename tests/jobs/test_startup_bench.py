"""The start-up benchmark's process timer: this copy of the package first on the path, failures named."""

from __future__ import annotations

import pytest

from conftest import REPO
from uar_pin.jobs.startup_bench import _env, time_process


def test_the_timed_processes_run_this_copy_of_the_package(tmp_path):
    probe = tmp_path / "where.txt"
    code = f"import uar_pin, pathlib; pathlib.Path({str(probe)!r}).write_text(uar_pin.__file__)"
    assert time_process(["-c", code], _env(), tmp_path) > 0.0
    assert probe.read_text() == str(REPO / "uar_pin" / "__init__.py")
    assert _env(str(tmp_path / "cache"))["UAR_PIN_CACHE"] == str(tmp_path / "cache")


def test_a_failed_process_is_an_error_with_its_last_line(tmp_path):
    with pytest.raises(RuntimeError, match=r"exit 3\): ValueError: no such mission"):
        time_process(["-c", "import sys; sys.stderr.write('ValueError: no such mission\\n'); sys.exit(3)"],
                     _env(), tmp_path)
