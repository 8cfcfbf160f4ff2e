"""`uar codegen`: the written C compiles alone and computes what the CasADi functions compute."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

import uar_pin
from uar_pin.cli import main
from uar_pin.export.kernels import kernel_functions
from uar_pin.sim.compile import CFunction, find_compiler

from conftest import assert_rel, random_configuration

ERRORS: dict[str, float] = {}


@pytest.fixture(scope="module")
def kernels(tmp_path_factory):
    out = tmp_path_factory.mktemp("kernels")
    assert main(["codegen", "--out", str(out)]) == 0
    lib = out / "libuar_kernels.so"
    cc = find_compiler()
    subprocess.run([cc, "-std=c99", "-O2", "-fPIC", "-shared", str(out / "uar_kernels.c"),
                    str(out / "uar_kernels_rollout.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    return out, lib, {f.name(): f for f in kernel_functions()}


def test_header_declares_every_kernel(kernels):
    out, _, functions = kernels
    header = (out / "uar_kernels.h").read_text()
    for name in functions:
        assert f"int {name}(const casadi_real** arg, casadi_real** res" in header


def test_written_c_matches_casadi(kernels, rng):
    """Generated C vs the CasADi (SX virtual machine) evaluation, relative 1e-12, seeded states."""
    _, lib, functions = kernels
    model = uar_pin.load_robot().model
    for name in ("M", "C", "G", "aba", "plant_step"):
        f = functions[name]
        c = CFunction(lib, f)
        for _ in range(50):
            q = random_configuration(model, rng)
            args = {"M": (q, 0.3), "C": (q, rng.normal(size=8), 0.3), "G": (q, 0.3),
                    "aba": (q, rng.normal(size=8), rng.normal(size=8), 0.3),
                    "plant_step": (np.concatenate([q, rng.normal(size=8), rng.uniform(0, 15, 6)]),
                                   np.concatenate([rng.uniform(0, 15, 6), rng.normal(size=13), [0.3],
                                                   rng.uniform(0.7, 1.4, 2)]))}[name]
            (from_c,) = c(*[np.atleast_1d(a) for a in args])
            expected = np.asarray(f(*args))
            key = f"codegen {name}: C vs CasADi"
            ERRORS[key] = max(ERRORS.get(key, 0.0),
                              assert_rel(from_c.reshape(expected.shape[::-1]).T, expected, rtol=1e-12, what=name))


def test_written_c_is_c99(kernels):
    out, _, _ = kernels
    for source in ("uar_kernels.c", "uar_kernels_rollout.c"):
        run = subprocess.run([find_compiler(), "-std=c99", "-pedantic", "-Wall", "-c", str(out / source),
                              "-o", str(out / "k.o")], capture_output=True, text=True)
        assert run.returncode == 0, run.stderr


def test_bench_smoke(tmp_path, capsys):
    """`uar bench` runs end to end and writes the documented keys (timings are not asserted)."""
    path = tmp_path / "bench.json"
    # --no-startup: the whole-process timings fly the mission several times (uar_pin/jobs/startup_bench.py)
    assert main(["bench", "--json", str(path), "--steps", "1000", "--repeats", "1", "--no-startup", "--batch", "16",
                 "--tune-evaluations", "40", "--montecarlo-trials", "2"]) == 0
    out = json.loads(path.read_text())
    assert "mission_wall_s" not in out and "startup" not in out
    for key in ("speedup_vs_mujoco_rk4", "speedup_vs_python_pinocchio", "plant_step_us", "forward_dynamics",
                "batched_env_steps_per_s", "closed_loop_speedup_vs_mujoco_rk4", "tune_evaluations_per_s",
                "plant_step_operations", "batched_speedup_vs_mujoco_rk4"):
        assert key in out
    assert out["montecarlo_trials_per_s"] > 0 and out["montecarlo_batch"] == 2
    for label in ("plant", "closed_loop"):
        for kind in ("float64_1_rollout", "float64_16_rollouts", "float32_1_rollout", "float32_16_rollouts",
                     "scalar_16_rollouts"):
            assert out["batched_env_steps_per_s"][f"{label}_{kind}"] > 0
    assert out["mujoco_model_check_relative"] < 1e-9
    assert out["forward_dynamics"]["relative_difference"] < 1e-9
    # the fastest turns beside the medians: never slower than the median turn, and the ratios theirs
    fast, median = out["plant_step_us_fastest"], out["plant_step_us"]
    for key in ("uar_compiled_rk4_with_allocation", "uar_closed_loop_ladrc", "mujoco_rk4_nstep"):
        assert 0 < fast[key] <= median[key]
    assert out["closed_loop_speedup_vs_mujoco_rk4_fastest"] == pytest.approx(
        fast["mujoco_rk4_nstep"] / fast["uar_closed_loop_ladrc"], rel=1e-12)
    assert out["speedup_vs_mujoco_rk4_fastest"] == pytest.approx(
        fast["mujoco_rk4_nstep"] / fast["uar_compiled_rk4_with_allocation"], rel=1e-12)
    assert "faster than MuJoCo RK4" in capsys.readouterr().out
