"""The ``uar`` command.

Every failure the user can cause (a bad file, a bad value: a
:class:`~uar_pin.core.errors.UarError`) ends in one line on stderr,
``uar: error: ...``, and exit status 1 -- never a traceback. Any other
exception is a bug in uar-pin and shows as one, with its traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .control.kinds import KIND_NAMES
from .core.errors import UarError

__all__ = ["main"]


def _model(args) -> int:
    # imported here so that `uar --help` answers without loading Pinocchio
    import numpy as np
    import pinocchio as pin

    from .robot.model import load_robot, validate_urdf
    from .robot.params import load_params
    from .robot.urdf import urdf_text

    params = load_params(args.params)
    if args.write_urdf:
        out = Path(args.write_urdf)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(urdf_text(params))
        print(f"wrote {out} from {params.source}")
        if not args.check:
            return 0
    robot = load_robot(args.urdf, root=args.root, params=params)
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.neutral())
    geo = robot.rotors.geometry
    ee = data.oMf[robot.body_frame_id].actInv(data.oMf[robot.ee_frame_id]).translation
    print(f"URDF          {robot.urdf_source}")
    print(f"parameters    {params.source}")
    print(f"root          {robot.root}: nq = {model.nq}, nv = {model.nv}, q = [{', '.join(robot.coordinate_names)}]")
    masses = validate_urdf(robot.urdf_text, robot.urdf_source).link_masses
    print("link masses   " + ", ".join(f"{name} {m:.3f} kg" for name, m in masses.items() if m > 0))
    print(f"total mass    {robot.total_mass:.3f} kg (hover thrust {robot.weight:.2f} N, "
          f"{robot.nominal.hover_thrust[0]:.3f} N per rotor)")
    print("rotors        #  x [m]    y [m]    z [m]    l [m]   azimuth [deg]  spin")
    for i, (pos, l, az, s) in enumerate(zip(geo.positions, geo.arm_lengths, geo.azimuths_deg, geo.spin), start=1):
        print(f"              {i}  {pos[0]:+.4f}  {pos[1]:+.4f}  {pos[2]:+.4f}  {l:.4f}  {az:6.1f}         {int(s):+d}")
    j = robot.joints
    lims = ", ".join(f"{np.degrees(lo):.0f}..{np.degrees(hi):.0f} deg" for lo, hi in zip(j.lower, j.upper))
    print(f"arm joints    {', '.join(j.coordinates)} in {lims}; ee at [{', '.join(f'{x:+.4f}' for x in ee)}] m "
          "in body axes at q = 0")
    print("nominal b0    " + ", ".join(f"{c} {b:.4g}" for c, b in robot.nominal.b0.items()))
    print(f"check         ok ({time.perf_counter() - args.start:.2f} s)")
    return 0


def _codegen(args) -> int:
    if args.embedded:
        from .control.cascade import CascadeOptions
        from .control.gains import load_gains
        from .export.embedded import write_embedded
        from .robot.model import load_robot

        robot = load_robot()
        gains = load_gains(args.gains, robot) if args.gains else None
        paths = write_embedded(args.out, robot=robot, kind=args.kind, gains=gains, precision=args.precision,
                               options=CascadeOptions(kind=args.kind, dt=args.dt))
    else:
        from .export.kernels import write_kernels
        from .sim.plant import PlantOptions

        paths = write_kernels(args.out, options=PlantOptions(dt=args.dt))
    for path in paths:
        print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")
    return 0


def _bench(args) -> int:
    from .jobs.bench import run_benchmark

    run_benchmark(steps=args.steps, repeats=args.repeats, json_path=args.json)
    return 0


def _simulate(args) -> int:
    from .scenario.spec import DEFAULT_CONFIG, load_scenario

    if args.print_config:
        print(DEFAULT_CONFIG, end="")
        return 0
    from .scenario.run import run_scenario, write_outputs

    scn = load_scenario(args.config)
    result, metrics = run_scenario(scn)
    paths = write_outputs(result, metrics, args.out, title=f"{Path(args.config).stem} ({scn.kind})")
    worst = max(metrics["channels"].items(), key=lambda kv: kv[1]["max_error"])
    print(f"simulated {metrics['duration']:.2f} s with {scn.kind}: largest error {worst[1]['max_error']:.4g} on "
          f"{worst[0]}, saturated {100 * metrics['saturation_fraction']:.1f} %")
    print(f"wrote {len(paths)} files to {args.out}")
    failure = metrics["failure"]
    if failure is None:
        return 0
    # lost control (uar_pin.scenario.health): one line, and the status `uar mission` gives a failed criterion
    print(f"uar simulate: {args.config}: failed at t = {failure['time']:.3f} s on {failure['channel']}: "
          f"{failure['reason']} ({failure['detail']})", file=sys.stderr)
    return 3


def _mission(args) -> int:
    from .jobs.mission import MISSION_CONFIG, run_mission

    if args.print_config:
        print(MISSION_CONFIG, end="")
        return 0
    kinds = KIND_NAMES if args.compare else (args.controller,)
    runs = run_mission(args.config, kinds=kinds, out=args.out, gif=not args.no_gif)
    return 0 if all(r["success"] for r in runs.values()) else 3


def _montecarlo(args) -> int:
    from .jobs.montecarlo import MC_CONFIG, run_campaign

    if args.print_config:
        print(MC_CONFIG, end="")
        return 0
    kinds = KIND_NAMES if args.controller == "both" else (args.controller,)
    summary = run_campaign(args.trials, args.out, kinds=kinds, config=args.config, resume=args.resume,
                           scheduler=args.scheduler, workers=args.workers)
    for kind in kinds:
        s = summary[kind]
        print(f"{kind}: {s['successes']}/{s['trials']} successful = {100 * s['success_rate']:.1f} % "
              f"(95 % CI {100 * s['ci95'][0]:.1f}-{100 * s['ci95'][1]:.1f} %); median x/y/z RMSE "
              + ", ".join(f"{100 * s['rmse_median'][c]:.2f}" for c in ("x", "y", "z")) + " cm")
    print(f"the paper's real flights: 5/16 = 31.2 %; results in {args.out}")
    return 0


def _tune(args) -> int:
    from .tuning.config import DEFAULT_CONFIG

    if args.print_config:
        print(DEFAULT_CONFIG, end="")
        return 0
    from .tuning.run import run_tuning

    res = run_tuning(args.loop, controller=args.controller, budget=args.budget, seed=args.seed, out=args.out,
                     resume=args.resume, optimizer=args.optimizer, config=args.config,
                     progress=not args.no_progress)
    print(f"tuned the {res.loop} loop ({res.controller}, {res.optimizer}, seed {res.seed}): cost "
          f"{res.default_cost:.4g} (default gains) -> {res.best_cost:.4g} in {res.evaluations} evaluations, "
          f"{res.wall_time:.1f} s")
    print(f"wrote {len(res.paths)} files to {args.out} (gains for uar simulate / uar mission: {args.out}/gains.toml)")
    return 0


# what a command needs unless it is asked for --print-config (argparse cannot say "required unless")
_REQUIRED_UNLESS_PRINT_CONFIG = {
    "simulate": ("config", "--out"),
    "tune": ("--loop", "--out"),
    "montecarlo": ("--out",),
}


class _Parser(argparse.ArgumentParser):
    """The ``uar`` parser: every argument error is argparse's (usage line, exit status 2), raised while parsing.

    Parsing imports nothing heavy, so ``uar --help``, a bad choice and a missing option all answer before
    NumPy, CasADi, Pinocchio or matplotlib load. On top of argparse's own checks it enforces
    ``_REQUIRED_UNLESS_PRINT_CONFIG``.
    """

    def add_subparsers(self, **kwargs):
        self._commands = super().add_subparsers(**kwargs)
        return self._commands

    def parse_args(self, args=None, namespace=None):
        ns = super().parse_args(args, namespace)
        needs = _REQUIRED_UNLESS_PRINT_CONFIG.get(getattr(ns, "command", None), ())
        missing = [opt for opt in needs if getattr(ns, opt.lstrip("-").replace("-", "_")) is None]
        if missing and not ns.print_config:
            self._commands.choices[ns.command].error(
                f"the following arguments are required: {', '.join(missing)} (or --print-config)")
        return ns


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="uar", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=argparse.ArgumentParser)
    m = sub.add_parser("model", help="validate a URDF and print the robot's summary")
    m.add_argument("urdf", nargs="?", default=None,
                   help="URDF file (default: the robot generated from the parameters = urdf/uar.urdf)")
    m.add_argument("--check", action="store_true", help="validate and print the summary (the default action)")
    m.add_argument("--root", choices=("euler", "freeflyer"), default="euler", help="root joint (default: euler)")
    m.add_argument("--params", default=None, help="vehicle parameter TOML (default: the packaged one)")
    m.add_argument("--write-urdf", metavar="FILE", default=None, help="write the URDF generated from the parameters")
    m.set_defaults(func=_model)
    c = sub.add_parser("codegen", help="write the generated C kernels (M, C, G, ABA, plant step, rollout)")
    c.add_argument("--out", required=True, help="output folder")
    c.add_argument("--dt", type=float, default=1e-3,
                   help="plant step of plant_step and the rollout (with --embedded: the controller's tick), s")
    c.add_argument("--embedded", action="store_true",
                   help="write the controller's embedded C library instead (uar_ctrl.h/.c, gains, Makefile)")
    c.add_argument("--precision", choices=("double", "float"), default="double",
                   help="with --embedded: uar_real (default double)")
    c.add_argument("--kind", choices=KIND_NAMES, default="ladrc", help="with --embedded: controller")
    c.add_argument("--gains", default=None, help="with --embedded: gains TOML (default: the built-in gains)")
    c.set_defaults(func=_codegen)
    b = sub.add_parser("bench", help="time the compiled plant against MuJoCo and a Python+Pinocchio loop")
    b.add_argument("--json", default=None, help="also write the results to this JSON file")
    b.add_argument("--steps", type=int, default=2000, help="steps per timed rollout (default 2000)")
    b.add_argument("--repeats", type=int, default=7, help="interleaved repeats; medians are reported (default 7)")
    b.set_defaults(func=_bench)
    s = sub.add_parser("simulate", help="run a scenario file on the compiled closed loop")
    s.add_argument("config", nargs="?", help="scenario TOML (see --print-config)")
    s.add_argument("--out", help="output folder: metrics.json, trajectory.npz, PNG plots")
    s.add_argument("--print-config", action="store_true", help="print a complete default scenario with comments")
    s.set_defaults(func=_simulate)
    t = sub.add_parser("tune", help="tune one loop's gains (ABC or CMA-ES) on the IITAE cost of Eq. 41")
    t.add_argument("--loop", choices=("attitude", "position", "arm"), help="the loop whose channels are tuned")
    t.add_argument("--controller", choices=KIND_NAMES, default="ladrc", help="default: ladrc")
    t.add_argument("--budget", type=int, default=8000, help="closed-loop evaluations (default 8000)")
    t.add_argument("--seed", type=int, default=0, help="seed of the optimizer (default 0)")
    t.add_argument("--out", help="output folder: gains.toml, tuning.json, PNG plots, checkpoint.json")
    t.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.json")
    t.add_argument("--optimizer", choices=("abc", "cmaes"), default="abc", help="default: abc")
    t.add_argument("--config", default=None, help="tuning config TOML (see --print-config)")
    t.add_argument("--print-config", action="store_true", help="print the default tuning config with comments")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=_tune)
    mi = sub.add_parser("mission", help="fly the pick-and-place mission: metrics, plots, 3D replay, report")
    mi.add_argument("--config", default=None, help="mission TOML (default: the built-in mission; see --print-config)")
    mi.add_argument("--controller", choices=KIND_NAMES, default="ladrc", help="controller (default ladrc)")
    mi.add_argument("--compare", action="store_true", help="fly it with LADRC and with PID, side by side")
    mi.add_argument("--out", default="mission_out", help="output folder (default mission_out)")
    mi.add_argument("--no-gif", action="store_true", help="skip the animated 3D replay")
    mi.add_argument("--print-config", action="store_true", help="print the built-in mission config")
    mi.set_defaults(func=_mission)
    mc = sub.add_parser("montecarlo", help="the mission under random uncertainty: success rate and error spread")
    mc.add_argument("--trials", type=int, default=20, help="trials per controller (default 20)")
    mc.add_argument("--controller", choices=(*KIND_NAMES, "both"), default="both")
    mc.add_argument("--config", default=None, help="Monte-Carlo TOML (see --print-config)")
    mc.add_argument("--out", default=None, help="output folder (trials.jsonl, summary.json, distributions.png)")
    mc.add_argument("--resume", action="store_true", help="continue the campaign already in --out")
    mc.add_argument("--workers", type=int, default=None, help="threads for the compiled batches (default: all cores)")
    mc.add_argument("--scheduler", default=None, help="address of a Dask distributed scheduler to run on")
    mc.add_argument("--print-config", action="store_true", help="print the default Monte-Carlo config")
    mc.set_defaults(func=_montecarlo)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``uar`` console script; returns the exit status."""
    start = time.perf_counter()
    args = _parser().parse_args(argv)   # before any heavy import: --help and argument errors answer at once
    args.start = start
    try:
        return args.func(args)
    except UarError as exc:             # the user's to fix; anything else is a bug and keeps its traceback
        print(f"uar: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # `uar model | head`: the reader left, which is not an error
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        where = f" (the best gains so far are in {args.out}/gains.toml)" if args.command == "tune" and args.out else ""
        print(f"uar: interrupted{where}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
