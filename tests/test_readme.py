"""The README's Python examples run as written, its quick ``uar`` examples exit 0, and what it names exists."""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

# the `uar` examples that run for minutes (flights, campaigns, timings, tuning) are not run here;
# their --print-config forms are
LONG_JOBS = ("mission", "montecarlo", "bench", "tune", "compare", "sweep")


def _readme() -> str:
    return (REPO / "README.md").read_text()


def _readme_command_module():
    """CI's own extraction of a README command (``.ci/readme_command.py``), so CI and this test agree."""
    spec = importlib.util.spec_from_file_location("readme_command", REPO / ".ci" / "readme_command.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _readme_command(heading: str) -> str:
    """The command CI runs for ``heading``."""
    return _readme_command_module().readme_command(heading)


def _prose(text: str) -> str:
    """The README without its fenced blocks (whose backticks are not inline code)."""
    return re.sub(r"^```.*?^```[ \t]*$", "", text, flags=re.S | re.M)


def quick_uar_examples(text: str) -> list[str]:
    """The README's inline ``uar ...`` examples that are complete and take seconds.

    Left out: a command's bare name in prose (```uar tune```), an example with a placeholder
    (``DIR``, ``FILE``, ``EDITED.toml``, ``N``) or an alternative (``|``, ``[``), and the long jobs
    (``LONG_JOBS``) unless they only print their config.
    """
    found = []
    for span in re.findall(r"`(uar [^`]+)`", _prose(text)):
        cmd = " ".join(span.split())     # an inline span may wrap over two lines
        words = cmd.split()
        if len(words) < 3 or re.search(r"\b[A-Z]+\b|[|\[]", cmd):
            continue
        if words[1] in LONG_JOBS and "--print-config" not in words:
            continue
        if cmd not in found:
            found.append(cmd)
    return found


def test_readme_python_blocks_run():
    text = _readme()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "the README has no Python example"
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})


def test_readme_states_the_two_setup_commands():
    mission = _readme_command("Fly the mission")
    tests = _readme_command("Run the tests")
    # the mission as a user installs it: not editable
    assert mission == "python3 -m venv .venv && .venv/bin/pip install . && .venv/bin/uar mission"
    # the tests install what they need (cross toolchain and QEMU, then the venv), then run
    assert tests == ("bash .ci/install-debian-packages.sh && python3 -m venv .venv && "
                     ".venv/bin/pip install -e '.[test]' && .venv/bin/python -m pytest")
    assert "python3 .ci/readme_command.py \"Run the tests\"" in (REPO / ".ci" / "run").read_text()


def test_readme_command_extraction_fails_loudly():
    module = _readme_command_module()
    with pytest.raises(ValueError, match="found 0"):
        module.readme_command("Run the tests", "# Other\n\n```bash\nls\n```\n")
    with pytest.raises(ValueError, match="0 bash blocks"):
        module.readme_command("Run the tests", "### Run the tests\n\nno command\n\n### Next\n\n```bash\nls\n```\n")
    with pytest.raises(ValueError, match="2 lines"):
        module.readme_command("Run the tests", "### Run the tests\n\n```bash\nls\npwd\n```\n")
    # a line starting with # inside a fenced block is not a heading: the section goes on past it
    section = "## Run the tests\n\n```text\n# not a heading\n```\n\n```bash\nls -l\n```\n\n## Next\n"
    assert module.readme_command("Run the tests", section) == "ls -l"


def test_readme_quick_uar_examples_exit_0(tmp_path):
    examples = quick_uar_examples(_readme())
    for expected in ("uar model --check", "uar simulate --print-config > my.toml", "uar tune --print-config"):
        assert expected in examples, f"{expected!r} is no longer a README example (found {examples})"
    beside = Path(sys.executable).parent / "uar"   # the environment running the tests, activated or not
    exe = str(beside) if beside.exists() else shutil.which("uar")
    if exe is None:
        pytest.fail("the `uar` console script is not installed (pip install -e .)")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(REPO), os.environ.get("PYTHONPATH")])))
    for cmd in examples:
        run = subprocess.run(shlex.quote(exe) + cmd[len("uar"):], shell=True, cwd=tmp_path, env=env,
                             capture_output=True, text=True, timeout=120)
        assert run.returncode == 0, f"README example `{cmd}` exited {run.returncode}:\n{run.stderr}"
        target = cmd.split(">")[-1].strip() if ">" in cmd else None
        output = (tmp_path / target).read_text() if target else run.stdout
        assert output.strip(), f"README example `{cmd}` wrote nothing"


def test_readme_paths_and_names_exist():
    text = _readme()
    stale = [p for p in sorted(set(re.findall(r"(?<![\w/.])(?:uar_pin|tests|codegen|notebooks|urdf|\.ci)/[\w./-]*\w",
                                              text))) if not (REPO / p).exists()]
    assert not stale, f"README paths that do not exist: {stale}"
    unknown = [name for name in sorted(set(re.findall(r"\buar_pin(?:\.\w+)+", text))) if _resolve(name) is None]
    assert not unknown, f"README names that do not resolve: {unknown}"


def _resolve(name: str):
    """The object a dotted name such as ``uar_pin.sim.plant.STATE_INDEX`` names, or None."""
    parts = name.split(".")
    obj = importlib.import_module(parts[0])
    for i, part in enumerate(parts[1:], start=2):
        if hasattr(obj, "__path__"):      # a package: the part may be a submodule
            try:
                obj = importlib.import_module(".".join(parts[:i]))
                continue
            except ModuleNotFoundError as exc:
                if exc.name != ".".join(parts[:i]):
                    raise
        if not hasattr(obj, part):
            return None
        obj = getattr(obj, part)
    return obj
