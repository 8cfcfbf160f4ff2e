"""Write the generated C kernels for use outside Python (``uar codegen --out DIR``).

One C file and its header, from the same CasADi definitions the simulator
compiles: ``M``, ``C``, ``G``, ``aba`` (each with the payload mass as last
input), ``plant_step`` (one RK4 step of the plant, :mod:`uar_pin.sim.plant`) and
``plant_in_bounds`` (the divergence guard), and in ``NAME_rollout.c`` the time
loop ``uar_plant_rollout`` the simulator itself compiles around them (it stops
at the first state that fails the guard and returns its index).

Every function has CasADi's calling convention::

    int name(const double** arg, double** res, long long* iw, double* w, int mem);
    int name_work(long long* sz_arg, long long* sz_res, long long* sz_iw, long long* sz_w);

``name_work`` gives the sizes of the work arrays the caller provides; the
header lists every function with its inputs and outputs.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca

from ..sim.compile import generate_c
from ..robot.model import Robot, load_robot
from ..sim.plant import Plant, PlantOptions
from ..sim.rollout import driver_source
from ..dynamics.twin import dynamics_functions

__all__ = ["kernel_functions", "write_kernels"]


def kernel_functions(robot: Robot | None = None, options: PlantOptions | None = None) -> list[ca.Function]:
    """The CasADi functions written by :func:`write_kernels`."""
    robot = robot or load_robot()
    F = dynamics_functions(robot)
    plant = Plant.build(robot, options)
    args = plant.in_bounds.sx_in()
    bounds = ca.Function("plant_in_bounds", args, [plant.in_bounds(*args)], ["x"], ["ok"])
    return [F["M"], F["C"], F["G"], F["aba"], plant.step, bounds]


def write_kernels(out: str | Path, robot: Robot | None = None, options: PlantOptions | None = None,
                  name: str = "uar_kernels") -> list[Path]:
    """Write ``out/name.c``, ``out/name.h`` and the rollout loop ``out/name_rollout.c``; return their paths."""
    out = Path(out)
    functions = kernel_functions(robot, options)
    source = generate_c(functions, name, out, with_header=True)
    step, bounds = functions[-2], functions[-1]
    driver = out / f"{name}_rollout.c"
    driver.write_text(driver_source("uar_plant", step, bounds))
    return [source, out / f"{name}.h", driver]
