"""Faults during long work (issue 11, item 6): ``uar tune`` and ``uar montecarlo`` killed and resumed.

Each command runs as ``python -m uar_pin.cli ...`` in a subprocess and is
killed with SIGKILL at seeded random moments (``default_rng(11)``), by three
rules drawn in turn:

* ``random``: a uniform delay once the compiled closed loop is loaded (the
  work has begun), within ``2 / kills`` of the work's measured length (so that
  the kills spread over the whole run instead of the first one finishing it);
* ``change``: right after the resume file changes (``checkpoint.json``'s or
  ``trials.jsonl``'s size or mtime), plus 0-20 ms;
* ``tmp``: the output folder polled at ~2 kHz, killed the moment a
  temporary ``.*.tmp`` file (an atomic write under way) appears.

A kill "landed during a write" when a ``.*.tmp`` file is still there after
it. After every kill every JSON file of the folder parses, ``trials.jsonl``
has at most a cut last line (the reader drops it) and the next run resumes
(``--resume``; ``uar tune`` starts afresh when no checkpoint was written
yet). At the end the result equals an uninterrupted run bit for bit: tuning's
``tuning.json`` (wall times aside), ``gains.toml`` and checkpoint; the
campaign's trials (order aside, each once) and ``summary.json`` (wall time
aside).

Ctrl-C (SIGINT) in ``uar tune``, ``uar montecarlo``, ``uar mission`` and
``uar simulate`` exits 130 with one line, and leaves resumable state.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent / "tuning"))
from test_tune import SMALL  # noqa: E402  the small attitude config (2 s, two steps, colony of 8)

KILLS = {"tune": 16, "montecarlo": 15}      # SIGKILLs per command (>= 30 in all)
TUNE_BUDGET = 200                           # evaluations: ~12 ABC cycles of the small config
CTRL_C_TUNE_BUDGET = 100 * TUNE_BUDGET      # the Ctrl-C test's: the whole 200 take ~0.2 s, less than the time
                                            # between the first checkpoint and the signal on a fast machine
MC_TRIALS = 6                               # trials of LADRC, one per batch
COUNTS: dict[str, dict] = {}                # measured numbers, printed at the end


def _env() -> dict:
    """The test's own environment: the subprocesses run the same interpreter, package and compile cache."""
    return dict(os.environ)


def _start(argv: list[str], log: Path, **kw) -> subprocess.Popen:
    with open(log, "wb") as fh:
        return subprocess.Popen([sys.executable, "-m", "uar_pin.cli", *argv], stdout=fh, stderr=subprocess.STDOUT,
                                env=_env(), **kw)


def _loaded(proc: subprocess.Popen) -> bool:
    """The compiled closed loop is mapped into ``proc``: imports are over, the work has begun."""
    try:
        return "uar_closed_loop" in Path(f"/proc/{proc.pid}/maps").read_text()
    except OSError:
        return False


def _temporaries(out: Path) -> list[str]:
    try:
        return [n for n in os.listdir(out) if n.startswith(".") and n.endswith(".tmp")]
    except FileNotFoundError:
        return []


def _stamp(path: Path):
    try:
        st = path.stat()
        return st.st_mtime_ns, st.st_size
    except FileNotFoundError:
        return None


def _run_and_kill(argv, out: Path, log: Path, rule: str, rng, work_s: float, watched: Path) -> tuple[int, list]:
    """Run ``argv`` and SIGKILL it by ``rule``; returns (exit status, the temporaries of writes under way)."""
    proc = _start(argv, log)
    extra = float(rng.uniform(0.0, 0.02))
    delay = float(rng.uniform(0.0, work_s))
    changes_wanted = tmp_wanted = 1
    seen, t_loaded, last, tmp_before, tmp_seen = 0, None, _stamp(watched), False, 0
    deadline = time.monotonic() + 120
    while proc.poll() is None:
        assert time.monotonic() < deadline, f"{argv}: still running after 120 s"
        if rule == "tmp":
            now = bool(_temporaries(out))
            if now and not tmp_before:
                tmp_seen += 1
                if tmp_seen >= tmp_wanted:
                    break
            tmp_before = now
            time.sleep(0.0005)
            continue
        if rule == "change":
            st = _stamp(watched)
            if st != last:
                seen, last = seen + 1, st
                if seen >= changes_wanted:
                    time.sleep(extra)
                    break
            time.sleep(0.001)
            continue
        if t_loaded is None:          # rule == "random"
            if _loaded(proc):
                t_loaded = time.monotonic()
            time.sleep(0.005)
        elif time.monotonic() - t_loaded >= delay:
            break
        else:
            time.sleep(0.001)
    if proc.poll() is not None:       # it finished before the rule fired
        return proc.wait(), []
    proc.send_signal(signal.SIGKILL)
    rc = proc.wait()
    return rc, _temporaries(out)


def _check_files(out: Path) -> None:
    """Every JSON file of ``out`` parses; ``trials.jsonl`` has at most a cut last line and its reader accepts it."""
    from uar_pin.jobs.montecarlo import _read

    if not out.exists():
        return
    for path in out.iterdir():
        if path.name.startswith("."):
            continue                                  # an atomic write's temporary: never read back
        if path.suffix == ".json":
            json.loads(path.read_bytes().decode("utf-8"))
        elif path.suffix == ".jsonl":
            lines = path.read_bytes().decode("utf-8").split("\n")
            for line in lines[:-1]:                   # every line with its newline is a whole trial
                assert isinstance(json.loads(line), dict), f"{path}: {line[:60]!r}"
            _read(path)


def _kill_and_resume(name: str, argv_fresh, argv_resume, out: Path, watched: Path, work_s: float, rng,
                     tmp_path: Path) -> dict:
    counts = {"kills": 0, "resumes": 0, "fresh_restarts": 0, "during_write": 0, "finished_before_kill": 0,
              "writes_cut": {}, "rules": {"random": 0, "change": 0, "tmp": 0}}
    rules = ("random", "change", "tmp")
    run = 0
    while counts["kills"] < KILLS[name]:
        rule = rules[run % 3]
        resume = name == "montecarlo" or (out / "checkpoint.json").exists()
        argv = argv_resume if resume else argv_fresh
        counts["resumes" if resume else "fresh_restarts"] += run > 0
        rc, writing = _run_and_kill(argv, out, tmp_path / f"{name}-{run}.log", rule, rng, work_s, watched)
        run += 1
        if rc == -signal.SIGKILL:
            counts["kills"] += 1
            counts["rules"][rule] += 1
            counts["during_write"] += bool(writing)
            for name_ in writing:
                counts["writes_cut"][name_] = counts["writes_cut"].get(name_, 0) + 1
        else:
            assert rc == 0, (tmp_path / f"{name}-{run - 1}.log").read_text()
            counts["finished_before_kill"] += 1
        _check_files(out)
    if (out / "checkpoint.json").exists():
        counts["done_before_final_run"] = json.loads((out / "checkpoint.json").read_text())["history"]["evaluations"][-1]
    elif (out / "trials.jsonl").exists():
        counts["done_before_final_run"] = (out / "trials.jsonl").read_text().count("\n")
    log = tmp_path / f"{name}-final.log"
    proc = _start(argv_resume, log)
    assert proc.wait(timeout=120) == 0, log.read_text()
    counts["resumes"] += 1
    _check_files(out)
    assert not _temporaries(out), _temporaries(out)     # every write the kills cut short was done again
    return counts


def _timed(argv, log: Path) -> tuple[float, float]:
    """Run ``argv`` to the end; (seconds until the closed loop was loaded, seconds in all)."""
    t0 = time.monotonic()
    proc = _start(argv, log)
    t_loaded = None
    while proc.poll() is None:
        if t_loaded is None and _loaded(proc):
            t_loaded = time.monotonic() - t0
        time.sleep(0.005)
    assert proc.wait() == 0, log.read_text()
    total = time.monotonic() - t0
    return (t_loaded if t_loaded is not None else 0.0), total


@pytest.fixture(scope="module")
def configs(tmp_path_factory):
    d = tmp_path_factory.mktemp("kill")
    (d / "small.toml").write_text(SMALL)
    (d / "mc.toml").write_text("[montecarlo]\nbatch = 1\n")
    return d


def _tune_argv(configs: Path, out: Path, budget: int = TUNE_BUDGET) -> list[str]:
    return ["tune", "--loop", "attitude", "--budget", str(budget), "--config", str(configs / "small.toml"),
            "--out", str(out), "--no-progress"]


def _mc_argv(configs: Path, out: Path) -> list[str]:
    return ["montecarlo", "--trials", str(MC_TRIALS), "--controller", "ladrc", "--config", str(configs / "mc.toml"),
            "--out", str(out)]


def _without(d: dict, *keys) -> dict:
    return {k: v for k, v in d.items() if k not in keys}


def test_tune_killed_and_resumed_equals_an_uninterrupted_run(configs, tmp_path):
    t0 = time.monotonic()
    ref = tmp_path / "ref"
    t_loaded, total = _timed(_tune_argv(configs, ref), tmp_path / "ref.log")
    work_s = max(0.2, total - t_loaded) * 2 / KILLS["tune"]
    out = tmp_path / "cut"
    counts = _kill_and_resume("tune", _tune_argv(configs, out), _tune_argv(configs, out) + ["--resume"], out,
                              out / "checkpoint.json", work_s, np.random.default_rng(11), tmp_path)
    a, b = (json.loads((d / "tuning.json").read_text()) for d in (ref, out))
    assert _without(b, "wall_time_s", "evaluations_per_s") == _without(a, "wall_time_s", "evaluations_per_s")
    assert b["finished"] and not b["interrupted"] and b["evaluations"] == TUNE_BUDGET
    assert (out / "gains.toml").read_text() == (ref / "gains.toml").read_text()
    ca, cb = (json.loads((d / "checkpoint.json").read_text()) for d in (ref, out))
    assert _without(cb, "wall_time") == _without(ca, "wall_time")
    counts["wall_s"] = time.monotonic() - t0
    COUNTS["tune"] = counts


def test_montecarlo_killed_and_resumed_equals_an_uninterrupted_run(configs, tmp_path):
    t0 = time.monotonic()
    ref = tmp_path / "ref"
    t_loaded, total = _timed(_mc_argv(configs, ref), tmp_path / "ref.log")
    work_s = max(0.2, total - t_loaded) * 2 / KILLS["montecarlo"]
    out = tmp_path / "cut"
    counts = _kill_and_resume("montecarlo", _mc_argv(configs, out), _mc_argv(configs, out) + ["--resume"], out,
                              out / "trials.jsonl", work_s, np.random.default_rng(12), tmp_path)
    rows = {}
    for d in (ref, out):
        lines = (d / "trials.jsonl").read_text().splitlines()
        rows[d] = sorted((json.loads(line) for line in lines), key=lambda r: (r["controller"], r["trial"]))
        assert [r["trial"] for r in rows[d]] == list(range(MC_TRIALS))          # each trial once
    assert rows[out] == rows[ref]
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (ref, out))
    assert _without(sb, "wall_time_s") == _without(sa, "wall_time_s")
    counts["wall_s"] = time.monotonic() - t0
    COUNTS["montecarlo"] = counts


# ---- Ctrl-C --------------------------------------------------------------------------------------------------------

def _interrupt(argv, log: Path, ready) -> str:
    """Run ``argv``, send SIGINT once ``ready()`` holds (the work under way); return its output (exit 130)."""
    proc = _start(argv, log)
    deadline = time.monotonic() + 120
    while not (_loaded(proc) and ready()):
        assert proc.poll() is None, f"{argv} ended before it could be interrupted:\n{log.read_text()}"
        assert time.monotonic() < deadline
        time.sleep(0.005)
    time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    rc = proc.wait(timeout=60)
    text = log.read_text()
    assert rc == 130, text
    assert "Traceback" not in text and "uar: interrupted" in text, text
    return text


@pytest.mark.parametrize("command", ["tune", "montecarlo", "mission", "simulate"])
def test_ctrl_c_exits_130_and_leaves_resumable_state(command, configs, tmp_path):
    out = tmp_path / "out"
    if command == "tune":
        _interrupt(_tune_argv(configs, out, CTRL_C_TUNE_BUDGET), tmp_path / "log",
                   lambda: (out / "checkpoint.json").exists())
        from uar_pin.tuning.checkpoint import read_checkpoint
        from uar_pin.tuning.config import load_config
        from uar_pin.tuning.optimizers import OPTIMIZER_CLASSES

        cfg = load_config(configs / "small.toml")
        state = read_checkpoint(out / "checkpoint.json", {"loop": "attitude", "controller": "ladrc",
                                                          "optimizer": "abc", "seed": 0, "config": cfg.text},
                                cfg.source)
        OPTIMIZER_CLASSES["abc"].from_state(state["optimizer_state"])
        assert state["history"]["evaluations"][-1] < CTRL_C_TUNE_BUDGET
        info = json.loads((out / "tuning.json").read_text())
        assert info["interrupted"] and not info["finished"] and (out / "gains.toml").exists()
    elif command == "montecarlo":
        _interrupt(_mc_argv(configs, out), tmp_path / "log", lambda: (out / "trials.jsonl").exists())
        from uar_pin.jobs.montecarlo import _read

        rows = _read(out / "trials.jsonl")
        assert 1 <= len(rows) < MC_TRIALS
        assert not (out / "summary.json").exists()          # no summary of a campaign that did not end
    elif command == "mission":
        _interrupt(["mission", "--out", str(out), "--no-gif"], tmp_path / "log", lambda: True)
        assert not (out / "report.md").exists()
    else:
        scn = tmp_path / "long.toml"
        scn.write_text("[sim]\nduration = 200.0\n")
        _interrupt(["simulate", str(scn), "--out", str(out)], tmp_path / "log", lambda: True)
        assert not (out / "metrics.json").exists()
    assert not _temporaries(out)


def teardown_module(module):
    for name, c in COUNTS.items():
        print(f"\n{name}: {c}")


# ---- a line cut by a kill ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("cut", ["before its newline", "mid-line"])
def test_a_trial_appended_after_a_cut_line_starts_a_line_of_its_own(cut, tmp_path):
    """A kill may cut ``trials.jsonl``'s last line anywhere; the resumed campaign re-runs that trial and
    the file stays one whole trial per line (before the fix the next trial was appended to the cut line,
    and the campaign could never be read again; SIGKILL rarely cuts a line -- one trial is one write -- so
    the cut is made here by hand)."""
    from uar_pin.jobs.montecarlo import _read, run_campaign

    out = tmp_path / "mc"
    whole = run_campaign(2, out, kinds=("ladrc",), progress=False)
    log = out / "trials.jsonl"
    data = log.read_bytes()
    log.write_bytes(data[:-1] if cut == "before its newline" else data[:len(data) - 40])
    assert len(_read(log)) == 1                                          # the cut trial is dropped ...
    again = run_campaign(2, out, kinds=("ladrc",), resume=True, progress=False)
    assert sorted(log.read_text().splitlines()) == sorted(data.decode().splitlines())
    assert [r["trial"] for r in _read(log)] == [0, 1]                    # ... and run again, once
    assert _without(again, "wall_time_s") == _without(whole, "wall_time_s")
