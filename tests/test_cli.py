"""`uar model --check`: a summary for a good URDF, one clear line for each kind of bad one."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import uar_pin
from uar_pin.cli import main
from uar_pin.robot.urdf import urdf_text

GOOD = urdf_text(uar_pin.default_params())


def _run(capsys, argv):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_check_prints_a_summary(capsys):
    code, out, err = _run(capsys, ["model", "--check"])
    assert code == 0 and err == ""
    assert "nq = 8, nv = 8" in out
    assert "base_link 3.640 kg, link1 0.164 kg, link2 0.409 kg" in out
    assert "total mass    4.213 kg" in out
    assert re.search(r"1  \+0\.2382  \+0\.1375  \+0\.0000  0\.2750    30\.0         \+1", out)
    code, out, _ = _run(capsys, ["model", "--check", "--root", "freeflyer"])
    assert code == 0 and "nq = 9, nv = 8" in out


def _mutate(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, 1)


def _drop_element(tag: str, name: str) -> str:
    pattern = re.compile(rf'  <{tag} name="{name}"[^>]*?(/>\n|>.*?</{tag}>\n)', re.S)
    assert pattern.search(GOOD), name
    return pattern.sub("", GOOD, count=1)


BAD = {
    "missing link": (_mutate('<child link="link2"/>', '<child link="link_two"/>'),
                     r'<joint name="arm_joint2"><child link="link_two">: expected the name of a defined link'),
    "missing joint": (_drop_element("joint", "arm_joint2"),
                      r'no <joint name="arm_joint2">: expected the arm joints arm_joint1 and arm_joint2'),
    "negative mass": (_mutate('<mass value="0.164"/>', '<mass value="-0.164"/>'),
                      r'<link name="link1"><mass value="-0.164">: expected a mass >= 0 kg'),
    "inertia not positive definite": (
        _mutate('ixx="0.072" ixy="0" ixz="0"', 'ixx="0.072" ixy="0.5" ixz="0"'),
        r'<link name="base_link"><inertia> has principal moments \[.*\] kg m\^2: expected a positive-definite'),
    "lower limit above upper": (
        _mutate('lower="-1.0471975511965976" upper="0.17453292519943295"',
                'lower="0.5" upper="0.17453292519943295"'),
        r'<joint name="arm_joint1"><limit lower="0.5" upper="0.17453292519943295">: expected lower <= upper'),
    "rotor frame missing": (_drop_element("joint", "rotor3_joint").replace(
        re.search(r'  <link name="rotor3">.*?</link>\n', GOOD, re.S).group(0), ""),
        r'no <link name="rotor3">: expected the frames rotor1, rotor2, rotor3, rotor4, rotor5, rotor6 and ee'),
    "not XML": ("<robot><link name='a'>", r"not well-formed XML .*: expected a URDF document"),
    "not a robot": ("<sdf version='1.6'/>", r"root element <sdf>: expected <robot>"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_urdf_gives_one_clear_line(tmp_path, capsys, case):
    text, message = BAD[case]
    path = tmp_path / "robot.urdf"
    path.write_text(text)
    code, out, err = _run(capsys, ["model", "--check", str(path)])
    assert code == 1
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"uar: error: {path}: "), lines[0]
    assert re.search(message, lines[0]), lines[0]


def test_unreadable_files(tmp_path, capsys):
    code, _, err = _run(capsys, ["model", "--check", str(tmp_path / "nope.urdf")])
    assert code == 1 and re.fullmatch(rf"uar: error: {tmp_path}/nope.urdf: cannot read the URDF: .*\n", err)
    code, _, err = _run(capsys, ["model", "--check", str(tmp_path)])
    assert code == 1 and "cannot read the URDF" in err
    binary = tmp_path / "binary.urdf"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    code, _, err = _run(capsys, ["model", "--check", str(binary)])
    assert code == 1 and "cannot read the URDF: not UTF-8 text" in err


def test_bad_parameter_file(tmp_path, capsys):
    bad = tmp_path / "p.toml"
    bad.write_text("gravity = -9.81\n")
    code, _, err = _run(capsys, ["model", "--check", "--params", str(bad)])
    assert code == 1 and err == f"uar: error: {bad}: gravity = -9.81: expected a value > 0 (m/s^2)\n"


def test_write_urdf(tmp_path, capsys):
    out = tmp_path / "sub" / "uar.urdf"
    code, stdout, _ = _run(capsys, ["model", "--write-urdf", str(out)])
    assert code == 0 and out.read_text() == GOOD


def test_console_script_never_shows_a_traceback(tmp_path):
    """The installed `uar` entry point, as a user runs it."""
    beside = Path(sys.executable).parent / "uar"  # the environment running the tests, activated or not
    exe = str(beside) if beside.exists() else shutil.which("uar")
    if exe is None:
        pytest.fail("the `uar` console script is not installed (pip install -e .)")
    bad = tmp_path / "bad.urdf"
    bad.write_text(BAD["negative mass"][0])
    run = subprocess.run([exe, "model", "--check", str(bad)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 1 and "Traceback" not in run.stderr and run.stdout == ""
    assert run.stderr.count("\n") == 1
    run = subprocess.run([sys.executable, "-m", "uar_pin.cli", "model", "--check"], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0 and "check         ok" in run.stdout


def test_tune_command(tmp_path, capsys):
    assert main(["tune", "--print-config"]) == 0 and "[abc]" in capsys.readouterr().out
    cfg = tmp_path / "s.toml"
    cfg.write_text('[abc]\nfood_sources = 8\n[attitude]\nduration = 2.0\n'
                   '[[attitude.steps]]\nchannel = "roll"\ntime = 0.1\nvalue = 0.2\n')
    assert main(["tune", "--loop", "attitude", "--budget", "40", "--out", str(tmp_path / "o"),
                 "--config", str(cfg), "--no-progress"]) == 0
    assert "wrote" in capsys.readouterr().out and (tmp_path / "o" / "gains.toml").exists()
    bad = tmp_path / "b.toml"
    bad.write_text("[attitude]\nc1 = -1\n")
    assert main(["tune", "--loop", "attitude", "--out", str(tmp_path / "o2"), "--config", str(bad)]) == 1
    assert "attitude.c1 = -1: expected a weight >= 0" in capsys.readouterr().err


def test_codegen_embedded(tmp_path, capsys):
    assert main(["codegen", "--embedded", "--out", str(tmp_path), "--precision", "float"]) == 0
    assert (tmp_path / "uar_ctrl.h").read_text().count("typedef float uar_real;") == 1
    assert "wrote" in capsys.readouterr().out


def test_a_bug_is_not_a_user_error(monkeypatch, capsys):
    """Only UarError becomes `uar: error`; any other exception inside a command propagates with its traceback."""
    import uar_pin.jobs.mission as mission

    def broken(*args, **kwargs):
        return 1 / 0

    monkeypatch.setattr(mission, "run_mission", broken)
    with pytest.raises(ZeroDivisionError):
        main(["mission", "--no-gif"])
    assert "uar: error" not in capsys.readouterr().err
    monkeypatch.setattr(mission, "run_mission", lambda *a, **k: (_ for _ in ()).throw(ValueError("a plain bug")))
    with pytest.raises(ValueError, match="a plain bug"):          # a ValueError that is not a UarError, too
        main(["mission", "--no-gif"])


def test_a_urdf_only_pinocchio_refuses_is_one_line(tmp_path, capfd):
    """What validate_urdf lets through but Pinocchio's parser refuses is a ModelError naming the file."""
    joint = re.search(r'<joint name="arm_joint1".*?</joint>', GOOD, re.S).group(0)
    path = tmp_path / "robot.urdf"
    path.write_text(GOOD.replace(joint, joint.replace("</joint>", '<dynamics damping="wet"/></joint>')))
    code = main(["model", "--check", str(path)])
    out, err = capfd.readouterr()
    ours = [line for line in err.splitlines() if line.startswith("uar:")]     # urdfdom also prints to fd 2
    assert code == 1 and out == "" and len(ours) == 1, err
    assert ours[0].startswith(f"uar: error: {path}: Pinocchio's URDF parser refused it"), ours[0]


def test_help_and_argument_errors_come_before_heavy_imports():
    code = ("import sys\nfrom uar_pin.cli import main\n"
            "for argv in (['--help'], ['simulate', '--bogus']):\n"
            "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
            "print('loaded:', *(m for m in ('pinocchio', 'casadi', 'matplotlib', 'numpy') if m in sys.modules))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and "unrecognized arguments: --bogus" in run.stderr, run.stderr
    assert run.stdout.splitlines()[-1] == "loaded:", run.stdout


# --robot on every command ------------------------------------------------------------------------------------------

EXAMPLES = Path(__file__).resolve().parent.parent / "urdf"
QUAD = str(EXAMPLES / "quad_arm1.toml")
HEX = str(EXAMPLES / "hex_tilt_arm2.toml")


@pytest.mark.parametrize("argv", [
    ["model", "--check"], ["simulate", "s.toml", "--out", "o"], ["mission"], ["montecarlo", "--out", "o"],
    ["tune", "--loop", "attitude", "--out", "o"], ["codegen", "--out", "o"], ["codegen", "--embedded", "--out", "o"],
    ["bench"], ["analyze", "--out", "o"]])
def test_every_command_takes_a_robot(argv):
    from uar_pin.cli import _parser

    ns = _parser().parse_args(argv + ["--robot", QUAD])
    assert ns.robot == QUAD
    help_text = _parser()._commands.choices[argv[0]].format_help()
    assert "--robot ROBOT.toml" in help_text
    if argv[0] in ("simulate", "mission", "montecarlo"):
        assert "wins over" in help_text          # the command line beats the file's [robot] file


def test_model_robot_with_a_urdf_is_an_argument_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["model", "--check", "some.urdf", "--robot", QUAD])
    assert exc.value.code == 2 and "a robot file names its own URDF" in capsys.readouterr().err


def test_simulate_takes_a_robot_and_the_command_line_wins(tmp_path, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text(f'[robot]\nfile = "{QUAD}"\n[sim]\nduration = 0.3\n'
                   '[[reference.steps]]\nchannel = "shoulder"\ntime = 0.1\nvalue = 0.1\n')
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "quad")]) == 0
    import json
    metrics = json.loads((tmp_path / "quad" / "metrics.json").read_text())
    assert list(metrics["channels"])[6:] == ["shoulder"]                  # the file's robot
    assert main(["simulate", str(cfg), "--out", str(tmp_path / "hex"), "--robot", HEX]) == 0
    metrics = json.loads((tmp_path / "hex" / "metrics.json").read_text())
    assert list(metrics["channels"])[6:] == ["shoulder", "elbow"]         # --robot wins
    assert "simulated 0.30 s" in capsys.readouterr().out


def test_codegen_kernels_for_a_robot(tmp_path, capsys):
    assert main(["codegen", "--out", str(tmp_path), "--robot", QUAD]) == 0
    header = (tmp_path / "uar_kernels.h").read_text()
    assert "plant_step" in header and "aba" in header
    from uar_pin.export.kernels import kernel_functions
    aba = kernel_functions(uar_pin.load_robot(robot_file=QUAD))[3]
    assert aba.size1_in(0) == 7                                          # nq of a 1-joint arm
    assert capsys.readouterr().out.count("wrote") == 3


def test_tune_and_bench_get_the_robot(tmp_path, monkeypatch, capsys):
    """`uar tune` and `uar bench` hand --robot's robot to run_tuning and run_benchmark (their runs are timed and
    tested elsewhere; the tuning cost is not yet sized for other robots, see the report)."""
    import uar_pin.jobs.bench as bench
    import uar_pin.tuning.run as run

    seen = {}

    def fake_tuning(loop, **kw):
        seen["tune"] = kw["robot"]
        raise KeyboardInterrupt

    monkeypatch.setattr(run, "run_tuning", fake_tuning)
    monkeypatch.setattr(bench, "run_benchmark", lambda **kw: seen.setdefault("bench", kw["robot"]))
    assert main(["tune", "--loop", "arm", "--out", str(tmp_path), "--robot", QUAD]) == 130
    assert main(["bench", "--robot", QUAD]) == 0
    assert seen["tune"].channels[6:] == ("shoulder",) and seen["bench"].channels[6:] == ("shoulder",)


def test_a_swallowed_ctrl_c_is_not_a_success(monkeypatch, capsys):
    """A command that got to its end after a Ctrl-C whose KeyboardInterrupt a library swallowed answers 130 and
    says so (uar_pin.core.interrupt); the request does not outlive the command."""
    import uar_pin.jobs.bench as bench
    from uar_pin.core import interrupt

    monkeypatch.setattr(bench, "run_benchmark", lambda **kw: interrupt.request())
    assert main(["bench", "--no-startup"]) == 130
    assert "uar: interrupted, after the work had got to its end" in capsys.readouterr().err
    assert not interrupt.requested()
    monkeypatch.setattr(bench, "run_benchmark", lambda **kw: None)
    assert main(["bench", "--no-startup"]) == 0


def test_root_reaches_tune_montecarlo_compare_and_sweep(tmp_path, monkeypatch):
    """`--root freeflyer` is handed on by every command that flies the plant (the runs themselves are tested in
    tests/tuning/test_freeflyer_tuning.py and tests/jobs/test_compare.py); without it tune gets no robot (the
    paper's, Euler root) and the others None (the config's or the mission's root)."""
    import uar_pin.jobs.compare as compare
    import uar_pin.jobs.montecarlo as montecarlo
    import uar_pin.jobs.sweep as sweep
    import uar_pin.tuning.run as run

    seen = {}

    def fake(name):
        def call(*a, **kw):
            seen[name] = (kw["robot"] and kw["robot"].root) if name == "tune" else kw["root"]
            raise KeyboardInterrupt             # recorded; nothing to run (main answers 130)
        return call

    monkeypatch.setattr(run, "run_tuning", fake("tune"))
    monkeypatch.setattr(montecarlo, "run_campaign", fake("montecarlo"))
    monkeypatch.setattr(compare, "run_comparison", fake("compare"))
    monkeypatch.setattr(sweep, "run_sweep", fake("sweep"))
    for root in (None, "freeflyer"):
        extra = ["--root", root] if root else []
        for argv in (["tune", "--loop", "attitude", "--out", str(tmp_path)], ["montecarlo", "--out", str(tmp_path)],
                     ["compare", "--out", str(tmp_path)],
                     ["sweep", "--variable", "latency", "--levels", "0", "--out", str(tmp_path)]):
            assert main(argv + extra) == 130, argv
            assert seen.pop(argv[0]) == root, argv


def test_print_configs_for_a_robot(capsys):
    assert main(["mission", "--print-config", "--robot", QUAD]) == 0
    text = capsys.readouterr().out
    assert f'file = "{QUAD}"' in text and "shoulder_deg = " in text and "eps1" not in text
    assert main(["mission", "--print-config"]) == 0
    from uar_pin.jobs.mission import MISSION_CONFIG
    assert capsys.readouterr().out == MISSION_CONFIG
    assert main(["montecarlo", "--print-config", "--robot", QUAD]) == 0 and "[montecarlo]" in capsys.readouterr().out
    assert main(["tune", "--print-config", "--robot", QUAD]) == 0 and "[abc]" in capsys.readouterr().out


def test_an_error_never_shares_a_progress_bars_line(monkeypatch, capsys):
    """A user error raised while a bar is drawn is printed on a line of its own."""
    import uar_pin.cli as cli
    from tqdm import tqdm
    from uar_pin.core.errors import UarError

    def failing(args):
        bar = tqdm(total=10, desc="trials")
        bar.update(3)
        raise UarError("trials.jsonl:2: not a JSON object: expected one trial per line")

    monkeypatch.setattr(cli, "_mission", failing)
    monkeypatch.setitem(cli._OUTPUTS, "mission", ())
    assert cli.main(["mission"]) == 1
    err = capsys.readouterr().err
    line = [x for x in err.replace("\r", "\n").split("\n") if "uar: error" in x]
    assert line == ["uar: error: trials.jsonl:2: not a JSON object: expected one trial per line"], err
