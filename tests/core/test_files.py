"""Output locations are checked before any work: one line naming the option, the path and the reason."""

from __future__ import annotations

import subprocess
import sys

import pytest

from conftest import REPO
from uar_pin.core.errors import UarError
from uar_pin.core.files import OutputError, check_output_dir, check_output_file


def test_a_good_folder_is_accepted_and_nothing_is_created(tmp_path):
    target = tmp_path / "a" / "b"
    assert check_output_dir(target) == target
    assert not (tmp_path / "a").exists()              # the check creates nothing
    assert check_output_dir(tmp_path) == tmp_path
    assert check_output_file(tmp_path / "x" / "bench.json", "--json") == tmp_path / "x" / "bench.json"
    assert list(tmp_path.iterdir()) == []             # and leaves no probe file behind


@pytest.mark.parametrize("case", ["file", "under_file", "long_name", "empty"])
def test_bad_folders_are_one_line(tmp_path, case):
    (tmp_path / "f.txt").write_text("x")
    path, words = {
        "file": (tmp_path / "f.txt", "expected a folder (it is a file)"),
        "under_file": (tmp_path / "f.txt" / "out", "is a file"),
        "long_name": (tmp_path / ("n" * 300), "expected names of at most"),
        "empty": ("", "expected a folder"),
    }[case]
    with pytest.raises(OutputError) as err:
        check_output_dir(path, "--out")
    message = str(err.value)
    assert message.startswith("--out = ") and words in message and "\n" not in message
    assert isinstance(err.value, UarError)


def test_bad_files_are_one_line(tmp_path):
    with pytest.raises(OutputError, match=r"^--json = .*: expected a file \(it is a folder\)$"):
        check_output_file(tmp_path, "--json")
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(OutputError, match=r"is a file"):
        check_output_file(tmp_path / "f.txt" / "x.json", "--json")


_COMMANDS = [
    ["simulate", "SCN", "--out", "BAD"],
    ["mission", "--out", "BAD"],
    ["montecarlo", "--trials", "2", "--out", "BAD"],
    ["tune", "--loop", "attitude", "--out", "BAD"],
    ["codegen", "--out", "BAD"],
    ["codegen", "--embedded", "--out", "BAD"],
]


@pytest.mark.parametrize("argv", _COMMANDS, ids=lambda a: " ".join(a[:2]))
def test_every_command_rejects_a_bad_out_before_any_work(tmp_path, argv):
    """`--out` a file: exit 1, one line, and neither Pinocchio nor CasADi was loaded (nothing compiled)."""
    bad = tmp_path / "taken.txt"
    bad.write_text("not a folder")
    scn = tmp_path / "s.toml"
    scn.write_text("[sim]\\nduration = 1.0\\n")
    args = [str(bad) if a == "BAD" else str(scn) if a == "SCN" else a for a in argv]
    code = ("import sys; from uar_pin.cli import main; status = main(%r); "
            "print('LOADED', ' '.join(m for m in ('pinocchio', 'casadi') if m in sys.modules)); "
            "sys.exit(status)" % (args,))
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert run.returncode == 1, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("uar: error: --out = ") and "is a file" in lines[0], run.stderr
    assert run.stdout.strip() == "LOADED", f"heavy modules loaded before the check: {run.stdout}"
    assert bad.read_text() == "not a folder"


def test_json_and_write_urdf_that_are_folders(tmp_path):
    from uar_pin.cli import main

    assert main(["bench", "--json", str(tmp_path)]) == 1
    assert main(["model", "--write-urdf", str(tmp_path)]) == 1
    assert main(["model", "--write-robot", str(tmp_path)]) == 1


def test_write_atomic_is_whole_or_nothing(tmp_path, monkeypatch):
    import os

    from uar_pin.core.files import write_atomic

    path = tmp_path / "metrics.json"
    write_atomic(path, '{"ok": 1}')
    assert path.read_text() == '{"ok": 1}' and sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]

    def killed(src, dst):          # the process dies between writing the temporary file and the rename
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(path, '{"ok": 2, "half": ')
    assert path.read_text() == '{"ok": 1}'                               # the old file, whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]  # and no temporary left behind


def test_a_run_too_large_for_memory_is_refused_before_any_work(monkeypatch, capsys):
    import uar_pin
    from uar_pin.core.resources import ResourceError, check_memory, memory_limit
    from uar_pin.scenario.run import run_scenario
    from uar_pin.scenario.spec import parse_scenario

    monkeypatch.setenv("UAR_PIN_MEMORY_LIMIT", "1GB")
    assert memory_limit() == 1e9
    scn = parse_scenario("[sim]\nduration = 1e7\n", "huge.toml")          # 1e10 steps at 1 ms
    with pytest.raises(ResourceError, match=r"^huge.toml: sim.duration = 1e\+07 s at sim.dt = 0.001 s \(10000000000 "
                                            r"steps\) would need about .* TiB of memory: expected at most 953.7 MiB"):
        run_scenario(scn, uar_pin.load_robot())
    check_memory(1e8, "small")                                             # under the limit: nothing
    for bad in ("lots", "-1", "0", "5XB"):
        monkeypatch.setenv("UAR_PIN_MEMORY_LIMIT", bad)
        with pytest.raises(ResourceError, match="UAR_PIN_MEMORY_LIMIT"):
            memory_limit()
    monkeypatch.setenv("UAR_PIN_MEMORY_LIMIT", "0.25")
    assert 0 < memory_limit() < 2 ** 50


def test_savez_atomic_writes_what_numpy_reads_back_deflating_only_what_shrinks(tmp_path):
    """Every array comes back bit for bit (dtype and shape too); a member of random doubles is stored, one of a
    few repeated values deflated; nothing else is left in the folder."""
    import zipfile

    import numpy as np

    from uar_pin.core.files import savez_atomic

    rng = np.random.default_rng(7)
    arrays = dict(noisy=rng.standard_normal((50_000, 8)), steps=np.repeat(rng.standard_normal(50), 8_000),
                  small=np.arange(5, dtype=np.int32), names=np.array(["x", "yaw", "eps1"]), scalar=np.float64(2.5),
                  empty=np.zeros((0, 3)))
    path = savez_atomic(tmp_path / "trajectory.npz", **arrays)
    with np.load(path) as back:
        assert back.files == list(arrays)
        for name, value in arrays.items():
            assert back[name].dtype == np.asarray(value).dtype and np.array_equal(back[name], value), name
    with zipfile.ZipFile(path) as zf:
        kinds = {info.filename: info.compress_type for info in zf.infolist()}
    assert kinds["noisy.npy"] == zipfile.ZIP_STORED
    assert kinds["steps.npy"] == kinds["small.npy"] == kinds["names.npy"] == zipfile.ZIP_DEFLATED
    assert list(tmp_path.iterdir()) == [path]
