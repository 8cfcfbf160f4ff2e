"""The ``uar`` command.

Exit status, one rule for every command:

====  =====================================================================
0     success
1     user error: a bad file, value or output location (a
      :class:`~uar_pin.core.errors.UarError`), one line on stderr,
      ``uar: error: FILE: key = value: expected ...``, before any work
2     usage error: argparse's usage line and one line naming the missing or
      bad option (``uar CMD: error: argument --dt: ...``)
3     ``uar mission``: a success criterion failed; ``uar simulate``: the run
      lost control (one line naming the time, the channel and the reason)
130   interrupted (Ctrl-C): resumable state is kept, one line on stderr
====  =====================================================================

Messages go to stderr, on a line of their own (a progress bar's line is ended
first), never with a traceback. Any other exception is a bug in uar-pin and
shows as one, with its traceback. ``tests/test_bad_inputs.py`` holds this
rule to a table of bad inputs across every command and file format.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from .control.kinds import KIND_NAMES
from .core.errors import UarError
from .core.files import write_atomic

__all__ = ["main"]


# where each command writes: checked before any work (uar_pin.core.files), so a bad location costs no compile
_OUTPUTS = {"simulate": (("out", "dir"),), "mission": (("out", "dir"),), "montecarlo": (("out", "dir"),),
            "tune": (("out", "dir"),), "codegen": (("out", "dir"),), "bench": (("json", "file"),),
            "analyze": (("out", "dir"),), "compare": (("out", "dir"),), "sweep": (("out", "dir"),),
            "model": (("write_urdf", "file"), ("write_robot", "file"))}


def _check_outputs(args) -> None:
    """Reject a bad output location of ``args``'s command in one line, before anything heavy is imported."""
    if getattr(args, "print_config", False) or getattr(args, "print_robot", False):
        return
    from .core.files import check_output_dir, check_output_file

    for attr, kind in _OUTPUTS.get(args.command, ()):
        value = getattr(args, attr, None)
        if value is not None:
            (check_output_dir if kind == "dir" else check_output_file)(value, "--" + attr.replace("_", "-"))


def _number(kind, lo, what):
    """An argparse type: ``kind`` (int or float), finite, >= ``lo`` (> 0 when ``lo`` is None)."""
    def parse(text: str):
        import math

        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}") from None
        if not math.isfinite(value) or (value <= 0 if lo is None else value < lo):
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}")
        return value
    parse.__name__ = kind.__name__
    return parse


_POSITIVE_INT = _number(int, 1, "an integer >= 1")
_COUNT = _number(int, 0, "an integer >= 0")
_POSITIVE_S = _number(float, None, "a finite time > 0 s")


def _close_progress_bars() -> None:
    """End any progress bar's line, so that a message never shares it (tqdm only if a command loaded it)."""
    tqdm = sys.modules.get("tqdm")
    if tqdm is not None:
        for bar in list(getattr(tqdm.tqdm, "_instances", ())):
            bar.close()


def _scheduler_options(parser, what: str) -> None:
    """``--scheduler`` and ``--scheduler-timeout`` of a command whose batches may run on a Dask cluster."""
    parser.add_argument("--scheduler", default=None,
                        help=f"address of a Dask distributed scheduler: {what} run on its cluster")
    parser.add_argument("--scheduler-timeout", type=_POSITIVE_S, default=None,
                        help="seconds the scheduler may take to answer before it is an error (default 10)")


def _load_robot(args, **kwargs):
    """The robot of ``--robot`` (a robot file), or the paper's; imported here so that parsing stays light."""
    from .robot.model import load_robot

    return load_robot(robot_file=args.robot, **kwargs) if args.robot else load_robot(**kwargs)


def _model(args) -> int:
    # imported here so that `uar --help` answers without loading Pinocchio
    if args.print_robot:
        from .robot.robotfile import ROBOT_TEMPLATE

        print(ROBOT_TEMPLATE, end="")
        return 0
    from .robot.params import load_params
    from .robot.urdf import urdf_text

    params = load_params(args.params)
    wrote = False
    if args.write_urdf:
        out = Path(args.write_urdf)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(out, urdf_text(params))
        print(f"wrote {out} from {params.source}")
        wrote = True
    if args.write_robot:
        from .robot.robotfile import paper_robot_file_text

        out = Path(args.write_robot)
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(out, paper_robot_file_text(params))
        print(f"wrote {out} from {params.source}")
        wrote = True
    if wrote and not args.check:
        return 0
    from .robot.meshes import missing_meshes
    from .robot.model import load_robot

    if args.robot:
        robot = load_robot(robot_file=args.robot, root=args.root)
    else:
        robot = load_robot(args.urdf, root=args.root, params=params)
    urdf_path = robot.spec.urdf if robot.spec.urdf is not None else args.urdf
    for mesh, where in missing_meshes(robot.urdf_text, urdf_path):
        print(f"uar: warning: {robot.urdf_source}: {where}: mesh {mesh!r} not found (the dynamics do not need "
              "it; visual tools will)", file=sys.stderr)
    _print_check(robot, params if robot.params is not None else None, time.perf_counter() - args.start)
    return 0


def _print_check(robot, params, elapsed: float) -> None:
    """``uar model --check``: every number of the robot's description with where it came from."""
    import numpy as np
    import pinocchio as pin

    from .control.gains import default_bandwidths
    from .robot.model import validate_urdf

    model, spec, r, j, nom = robot.model, robot.spec, robot.rotors, robot.joints, robot.nominal
    origin = robot.origins
    numbers = "robot file" if params is None else "parameters"       # rotor numbers, gravity, limit springs
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.neutral())
    ee = data.oMf[robot.body_frame_id].actInv(data.oMf[robot.ee_frame_id]).translation
    fmt = lambda v, d=4: "[" + ", ".join(f"{x:+.{d}f}" for x in v) + "]"  # noqa: E731
    paper = f"(none: the paper's robot, {params.source})" if params is not None else ""
    print(f"robot file    {paper or spec.source}")
    print(f"URDF          {robot.urdf_source}")
    print(f"frames        hub {spec.hub}, end effector {spec.end_effector}, payload {spec.payload_frame} "
          f"[{'robot file' if params is None else 'parameters'}]")
    print(f"root          {robot.root}: nq = {model.nq}, nv = {model.nv}, q = [{', '.join(robot.coordinate_names)}]")
    print(f"counts        {r.count} rotors, {j.count} arm joints, {len(robot.channels)} channels [URDF + "
          f"{'robot file' if params is None else 'parameters'}]")
    print(f"channels      {', '.join(robot.channels)}")
    masses = validate_urdf(robot.urdf_text, robot.urdf_source, require_uar=False).link_masses
    print("link masses   " + ", ".join(f"{name} {m:.3f} kg" for name, m in masses.items() if m > 0) + " [URDF]")
    print(f"total mass    {robot.total_mass:.3f} kg, weight {robot.weight:.2f} N, gravity {robot.gravity:g} m/s^2 "
          f"[URDF; gravity: {numbers}]")
    geo_from = origin.get("rotor geometry", "URDF")
    print(f"rotors        position [m] and thrust axis in {spec.hub} axes [{geo_from}]; spin, thrust limits [N], "
          f"drag/thrust [m], lag [s], k_f [N/(rad/s)^2] [{origin.get('rotors', numbers)}]")
    print("              #  x [m]    y [m]    z [m]    l [m]   azimuth [deg]  spin")
    geo = r.geometry
    for i, (pos, l, az, s) in enumerate(zip(geo.positions, geo.arm_lengths, geo.azimuths_deg, geo.spin), start=1):
        print(f"              {i}  {pos[0]:+.4f}  {pos[1]:+.4f}  {pos[2]:+.4f}  {l:.4f}  {az:6.1f}         {int(s):+d}")
    print("              #  name              thrust axis               f_min [N]  f_max [N]  k_m/k_f [m]  "
          "lag [s]  k_f")
    for i, name in enumerate(r.names):
        print(f"              {i + 1}  {name:16s}  {fmt(geo.axes[i], 3):24s}  {r.thrust_min[i]:9.3f}  "
              f"{r.thrust_max[i]:9.3f}  {r.drag_to_thrust[i]:11.4f}  {r.motor_time_constant[i]:7.3f}  "
              f"{r.thrust_coefficient[i]:.3g}")
    sv = np.linalg.svd(r.mixer, compute_uv=False)
    rank = int(np.sum(sv > 1e-9 * sv[0]))
    lateral = np.abs(r.wrench[0:2] @ nom.hover_thrust).max()
    print(f"mixer         rank {rank} of 4 ([F, tau_x, tau_y, tau_z] from {r.count} thrusts), singular values "
          f"{', '.join(f'{s:.4g}' for s in sv)}; lateral force at hover {lateral:.3g} N")
    print(f"hover thrust  {', '.join(f'{f:.3f}' for f in nom.hover_thrust)} N (sum {nom.hover_thrust.sum():.3f} N; "
          f"thrust-to-weight {r.total_thrust_max / nom.weight:.2f})")
    print("arm joints    #  joint             channel     lower [deg]  upper [deg]  effort [N m]  velocity [rad/s]")
    for k, (name, chan) in enumerate(zip(j.names, j.coordinates)):
        src = {key: origin.get(f"{name}.{key}", "URDF") for key in ("lower", "upper", "effort", "velocity")}
        srcs = sorted(set(src.values()))
        print(f"              {k + 1}  {name:16s}  {chan:10s}  {np.degrees(j.lower[k]):+11.1f}  "
              f"{np.degrees(j.upper[k]):+11.1f}  {j.effort[k]:12.3f}  {j.velocity[k]:16.3f}  "
              f"[{', '.join(f'{key}: {v}' for key, v in src.items()) if len(srcs) > 1 else srcs[0]}]")
    print(f"joint stops   {j.limit_stiffness:g} N m/rad, {j.limit_damping:g} N m s/rad [{numbers}]")
    steps = ", ".join(f"{s.joint} {s.value:+g} rad at {s.time:g} s" for s in robot.arm_tuning.steps)
    print(f"arm tuning    {steps}; {robot.arm_tuning.duration:g} s (uar tune --loop arm) [{origin['arm.tuning']}]")
    pose = lambda p: ", ".join(f"{c} {np.degrees(x):+.4g}" for c, x in zip(j.coordinates, p))  # noqa: E731
    poses = robot.arm_poses
    print(f"arm poses     rest {pose(poses.rest)} deg; grasp {pose(poses.grasp)} deg (uar mission) "
          f"[{origin['arm.mission']}{': ' + poses.note if poses.note else ''}]")
    print(f"end effector  {fmt(ee)} m in {spec.hub} axes at q = 0 [URDF]")
    print("nominal b0    " + ", ".join(f"{c} {b:.4g}" for c, b in nom.b0.items()) + " [nominal model at hover]")
    wc = default_bandwidths(robot)
    print("default wc    " + ", ".join(f"{c} {w:.3g}" for c, w in wc.items()) + " rad/s [uar_pin.control.gains]")
    print(f"check         ok ({elapsed:.2f} s)")


def _codegen(args) -> int:
    robot = _load_robot(args)
    if args.embedded:
        from .control.cascade import CascadeOptions
        from .control.gains import load_gains
        from .export.embedded import write_embedded

        gains = load_gains(args.gains, robot) if args.gains else None
        paths = write_embedded(args.out, robot=robot, kind=args.kind, gains=gains, precision=args.precision,
                               options=CascadeOptions(kind=args.kind, dt=args.dt))
    else:
        from .export.kernels import write_kernels
        from .sim.plant import PlantOptions

        paths = write_kernels(args.out, robot=robot, options=PlantOptions(dt=args.dt))
    for path in paths:
        print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")
    return 0


def _bench(args) -> int:
    from .jobs.bench import run_benchmark

    run_benchmark(steps=args.steps, repeats=args.repeats, json_path=args.json, robot=_load_robot(args),
                  startup=not args.no_startup, batch=args.batch, tune_evaluations=args.tune_evaluations,
                  montecarlo_trials=args.montecarlo_trials)
    return 0


def _analyze(args) -> int:
    from .control.gains import load_gains
    from .control.kinds import GainsError, kind_names
    from .jobs.analyze import run_analysis

    robot = _load_robot(args)
    kinds = kind_names() if args.kind == "all" else (args.kind,)
    gains = load_gains(args.gains, robot) if args.gains else None
    if gains is not None and gains.kind not in kinds:
        raise GainsError(f"{args.gains}: kind = {gains.kind!r}: expected {args.kind!r} (--kind {args.kind}), or "
                         "--kind all")
    res = run_analysis(args.out, robot, kinds=kinds, gains=gains, gains_source=args.gains, delay=args.delay,
                       observer_lag=args.observer_lag)
    for path in res["paths"]:
        print(f"wrote {path}")
    unstable = [f"{r['kind']} {r['channel']}" for r in res["rows"] if not r["stable"]]
    if unstable:
        print(f"uar analyze: unstable sampled loops: {', '.join(unstable)}", file=sys.stderr)
    return 0


def _simulate(args) -> int:
    from .scenario.spec import DEFAULT_CONFIG, load_scenario, with_conditions

    if args.print_config:
        print(DEFAULT_CONFIG, end="")
        return 0
    from .scenario.run import run_scenario, write_outputs

    robot = _load_robot(args) if args.robot else None     # --robot wins over the scenario's [robot] file
    scn = with_conditions(load_scenario(args.config, robot=robot), args.conditions)
    result, metrics = run_scenario(scn, robot)
    paths = write_outputs(result, metrics, args.out, title=f"{Path(args.config).stem} ({scn.kind})",
                          replay=args.replay, scn=scn, report=True)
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


# uar_pin.scenario.replay3d.REPLAY_CHOICES, not imported so that parsing stays light (a test holds them equal)
_REPLAYS = ("html", "gif", "both", "none")


def _replay(args) -> str:
    """``--replay``, with the deprecated ``--no-gif`` (mission) meaning "no GIF": html stays html, both becomes
    html, gif becomes none."""
    replay = args.replay
    if getattr(args, "no_gif", False):
        print("uar: warning: --no-gif is deprecated: --replay html (the default) writes no GIF", file=sys.stderr)
        replay = {"both": "html", "gif": "none"}.get(replay, replay)
    return replay


def _mission(args) -> int:
    if args.print_config:
        from .jobs.mission import mission_config

        print(mission_config(_load_robot(args) if args.robot else None), end="")
        return 0
    from .jobs.mission import run_mission

    kinds = KIND_NAMES if args.compare else (args.controller,)
    runs = run_mission(args.config, kinds=kinds, out=args.out, replay=_replay(args),
                       robot=_load_robot(args) if args.robot else None, conditions=args.conditions, root=args.root)
    return 0 if all(r["success"] for r in runs.values()) else 3


def _gains_files(given) -> dict | None:
    """``--gains KIND=FILE`` (repeatable) as ``{kind: file}``."""
    if not given:
        return None
    out = {}
    for item in given:
        kind, sep, path = item.partition("=")
        if not sep or kind not in KIND_NAMES or not path:
            raise UarError(f"--gains {item!r}: expected KIND=FILE with KIND one of {', '.join(KIND_NAMES)}")
        if kind in out:
            raise UarError(f"--gains {item!r}: {kind} given twice: expected one gains file per controller")
        out[kind] = path
    return out


def _montecarlo(args) -> int:
    from .jobs.montecarlo import MC_CONFIG, run_campaign

    if args.print_config:
        print(MC_CONFIG, end="")
        return 0
    kinds = KIND_NAMES if args.controller in ("all", "both") else (args.controller,)
    summary = run_campaign(args.trials, args.out, kinds=kinds, config=args.config, resume=args.resume,
                           scheduler=args.scheduler, workers=args.workers, robot=args.robot,
                           scheduler_timeout=args.scheduler_timeout, replay_trial=args.replay_trial,
                           conditions=args.conditions, gains=_gains_files(args.gains), root=args.root)
    for kind in kinds:
        s = summary[kind]
        print(f"{kind}: {s['successes']}/{s['trials']} successful = {100 * s['success_rate']:.1f} % "
              f"(95 % CI {100 * s['ci95'][0]:.1f}-{100 * s['ci95'][1]:.1f} %); median x/y/z RMSE "
              + ", ".join(f"{100 * s['rmse_median'][c]:.2f}" for c in ("x", "y", "z")) + " cm")
    print(f"the paper's real flights: 5/16 = 31.2 %; results in {args.out} (report.html)")
    if args.replay_trial is not None:
        print("replay of trial " + str(args.replay_trial) + ": " + ", ".join(
            str(Path(args.out) / f"replay_trial{args.replay_trial}_{kind}.html") for kind in kinds))
    return 0


def _list_option(kind, what):
    """An argparse type: a comma-separated list of ``kind`` values (e.g. ``ideal,lab`` or ``0,0.1,0.2``)."""
    def parse(text: str):
        items = [t.strip() for t in text.split(",")]
        if not all(items):
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}, separated by commas")
        if kind is str:
            return items
        import math

        try:
            values = [float(t) for t in items]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}, separated by commas") from None
        if not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"{text!r}: expected {what}, separated by commas")
        return values
    parse.__name__ = "list"
    return parse


def _compare(args) -> int:
    from .jobs.compare import run_comparison

    res = run_comparison(args.trials, args.out, profiles=args.profiles, kinds=args.kinds, seed=args.seed,
                         tune_budget=args.tune_budget, tune_trials=args.tune_trials, tune_loop=args.tune_loop,
                         resume=args.resume, workers=args.workers, progress=not args.no_progress, robot=args.robot,
                         tune_config=args.tune_config, root=args.root)
    print(f"{res['tuning']}; {res['trials']} paired trials per kind per profile")
    for name, prof in res["profiles"].items():
        print(f"{name}: " + "; ".join(
            f"{k} {s['successes']}/{s['trials']} = {100 * s['success_rate']:.1f} % "
            f"({100 * s['ci95'][0]:.1f}-{100 * s['ci95'][1]:.1f} %)" for k, s in prof["kinds"].items())
            + "; McNemar p " + ", ".join(f"{p['a']}-{p['b']} {p['success']['p']:.3g}" for p in prof["pairs"]))
    print(f"results in {args.out} (comparison.md, comparison.json, report.html)")
    return 0


def _sweep(args) -> int:
    from .jobs.sweep import run_sweep

    res = run_sweep(args.variable, args.levels, args.trials, args.out, kinds=args.kinds, base=args.base,
                    seed=args.seed, resume=args.resume, workers=args.workers, progress=not args.no_progress,
                    robot=args.robot, gains=_gains_files(args.gains), root=args.root)
    unit = "" if res["unit"] == "1" else f" {res['unit']}"          # a ratio has no unit to print

    def level(v, top):
        return "no level" if v is None else f"{args.variable} = {v:g}{unit}" + (
            " (the largest level swept)" if top else "")

    for k, v in res["limits"].items():
        print(f"{k}: success >= {100 * res['target']:g} % up to {level(v['limit'], v['limit_at_top'])} (Wilson "
              f"lower bound >= {100 * res['target']:g} % up to {level(v['strict_limit'], v['strict_limit_at_top'])})")
    print(f"results in {args.out} (sweep.md, sweep.json, sweep.png)")
    return 0


def _tune(args) -> int:
    from .tuning.config import config_text

    if args.print_config:
        print(config_text(_load_robot(args) if args.robot else None), end="")
        return 0
    from .tuning.run import run_tuning

    res = run_tuning(args.loop, controller=args.controller, budget=args.budget, seed=args.seed, out=args.out,
                     resume=args.resume, optimizer=args.optimizer, config=args.config,
                     progress=not args.no_progress,
                     robot=_load_robot(args, root=args.root or "euler") if args.robot or args.root else None,
                     scheduler=args.scheduler, scheduler_timeout=args.scheduler_timeout, cost=args.cost,
                     mission=args.mission, conditions=args.conditions, trials=args.trials,
                     trial_seed=args.trial_seed)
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
        if ns.command == "model" and ns.robot and (ns.urdf or ns.params):
            self._commands.choices["model"].error(
                f"--robot {ns.robot}: a robot file names its own URDF and numbers: expected no URDF argument "
                "and no --params with it")
        return ns


def _root_option(parser: argparse.ArgumentParser, what: str, beats: str | None = None) -> None:
    wins = f"; wins over {beats}" if beats else ""
    parser.add_argument("--root", choices=("euler", "freeflyer"), default=None,
                        help=f"the plant's root joint {what}: euler (the paper's ZYX coordinates) or freeflyer (the "
                             "quaternion on SE(3), no attitude singularity; the controllers and the scores read its "
                             f"Euler view){wins} (default: euler)")


def _robot_option(parser: argparse.ArgumentParser, what: str, beats: str | None = None) -> None:
    wins = f"; it wins over {beats}" if beats else ""
    parser.add_argument("--robot", metavar="ROBOT.toml", default=None,
                        help=f"{what}: a robot file (uar model --print-robot; examples in urdf/*.toml){wins} "
                        "(default: the paper's hexarotor)")


def _replay_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--replay", choices=_REPLAYS, default="html",
                        help="the 3D replay: replay.html, a self-contained page (MeshCat, opens offline; default), "
                        "replay.gif (matplotlib, slower), both, or none")


def _conditions_option(parser: argparse.ArgumentParser, beats: str) -> None:
    """``--conditions NAME|FILE``: a flight-conditions profile (uar_pin.scenario.conditions)."""
    parser.add_argument("--conditions", metavar="NAME|FILE", default=None,
                        help="flight conditions: ideal, lab, outdoor, or a profile TOML (README \"Flight "
                             f"conditions\"); wins over {beats}")


def _paired_campaign_options(parser, what: str, seeds: str, outputs: str) -> None:
    """The options ``uar compare`` and ``uar sweep`` share: kinds, seed, output, resume, threads, progress, robot."""
    parser.add_argument("--kinds", type=_list_option(str, "controller kinds"), default=None,
                        help="comma-separated controller kinds (default: every registered kind)")
    parser.add_argument("--seed", type=_COUNT, default=0, help=f"seed of {seeds} (default 0)")
    parser.add_argument("--out", required=True, help=f"output folder ({outputs})")
    parser.add_argument("--resume", action="store_true", help=f"continue the {what} already in --out")
    parser.add_argument("--workers", type=_POSITIVE_INT, default=None, help="threads for the compiled batches")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    _robot_option(parser, "the robot to fly")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="uar", description=__doc__.splitlines()[0] if __doc__ else None)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=argparse.ArgumentParser)
    m = sub.add_parser("model", help="validate a robot and print every number of its description, with its source")
    m.add_argument("urdf", nargs="?", default=None,
                   help="the paper's robot from this URDF file (default: the one generated from the parameters = "
                   "urdf/uar.urdf); for any other robot use --robot")
    _robot_option(m, "the robot to check")
    m.add_argument("--check", action="store_true", help="validate and print the summary (the default action)")
    m.add_argument("--root", choices=("euler", "freeflyer"), default="euler", help="root joint (default: euler)")
    m.add_argument("--params", default=None, help="vehicle parameter TOML of the paper's robot (default: the "
                   "packaged one)")
    m.add_argument("--write-urdf", metavar="FILE", default=None, help="write the URDF generated from the parameters")
    m.add_argument("--write-robot", metavar="FILE", default=None,
                   help="write the paper's robot file from the parameters (urdf/uar.toml, beside urdf/uar.urdf)")
    m.add_argument("--print-robot", action="store_true", help="print the documented robot-file template")
    m.set_defaults(func=_model)
    c = sub.add_parser("codegen", help="write the generated C kernels (M, C, G, ABA, plant step, rollout)")
    c.add_argument("--out", required=True, help="output folder")
    c.add_argument("--dt", type=_POSITIVE_S, default=1e-3,
                   help="plant step of plant_step and the rollout (with --embedded: the controller's tick), s")
    c.add_argument("--embedded", action="store_true",
                   help="write the controller's embedded C library instead (uar_ctrl.h/.c, gains, Makefile)")
    c.add_argument("--precision", choices=("double", "float"), default="double",
                   help="with --embedded: uar_real (default double)")
    c.add_argument("--kind", choices=KIND_NAMES, default="ladrc", help="with --embedded: controller")
    c.add_argument("--gains", default=None, help="with --embedded: gains TOML (default: the built-in gains)")
    _robot_option(c, "the robot whose kernels (or controller library) are generated")
    c.set_defaults(func=_codegen)
    b = sub.add_parser("bench", help="time the compiled plant against MuJoCo and a Python+Pinocchio loop")
    b.add_argument("--json", default=None, help="also write the results to this JSON file")
    b.add_argument("--steps", type=_POSITIVE_INT, default=2000, help="steps per timed rollout (default 2000)")
    b.add_argument("--repeats", type=_POSITIVE_INT, default=7, help="interleaved repeats; medians are reported (default 7)")
    b.add_argument("--no-startup", action="store_true",
                   help="skip the whole-process timings (uar mission warm and on a fresh cache, uar --help: ~40 s)")
    b.add_argument("--batch", type=_POSITIVE_INT, default=1000, help="rollouts of the batched measurements (default 1000)")
    b.add_argument("--tune-evaluations", type=_COUNT, default=8000,
                   help="tuning cost evaluations timed, as `uar tune` does them (default 8000; 0: skip)")
    b.add_argument("--montecarlo-trials", type=_COUNT, default=16,
                   help="Monte-Carlo trials per timed batch, the paper's robot flying the mission (default 16; 0: skip)")
    _robot_option(b, "the robot whose plant is timed")
    b.set_defaults(func=_bench)
    an = sub.add_parser("analyze", help="loop margins of every channel (gain, phase, delay margin, Ms, bandwidth), "
                        "Bode and Nyquist plots")
    an.add_argument("--out", required=True, help="output folder: margins.json, margins.md, bode_*.png, nyquist_*.png")
    an.add_argument("--kind", choices=(*KIND_NAMES, "all"), default="all",
                    help="controller kind to analyse (default: all)")
    an.add_argument("--gains", default=None,
                    help="gains TOML analysed for its own kind (default: the built-in gains; other kinds keep theirs)")
    an.add_argument("--delay", type=_COUNT, default=0, metavar="SAMPLES",
                    help="samples between a measurement and the command it gives (default 0: the compiled loop "
                    "applies a command in the step it was computed; a flight controller that applies it at its "
                    "next tick has 1)")
    an.add_argument("--observer-lag", action="store_true",
                    help="observers told the thrust a model of the rotors' lag says they make ([controller] "
                    "observer_lag; LADRC only)")
    _robot_option(an, "the robot whose loops are analysed")
    an.set_defaults(func=_analyze)
    s = sub.add_parser("simulate", help="run a scenario file on the compiled closed loop")
    s.add_argument("config", nargs="?", help="scenario TOML (see --print-config)")
    s.add_argument("--out", help="output folder: metrics.json, trajectory.npz, PNG plots")
    s.add_argument("--print-config", action="store_true", help="print a complete default scenario with comments")
    _replay_option(s)
    _conditions_option(s, "the scenario's [conditions]")
    _robot_option(s, "the robot to fly", "the scenario's [robot] file")
    s.set_defaults(func=_simulate)
    t = sub.add_parser("tune", help="tune one loop's gains (ABC or CMA-ES) on the IITAE cost of Eq. 41")
    t.add_argument("--loop", choices=("attitude", "position", "arm", "all"),
                   help="the loop whose channels are tuned (all: every loop's, with --cost mission)")
    t.add_argument("--cost", choices=("step", "mission"), default="step",
                   help="step: Eq. 41 on the loop's steps (default, the paper's); mission: the mission under "
                        "--conditions, averaged over --trials sampled trials (the same for every gain set)")
    t.add_argument("--mission", default=None, metavar="FILE",
                   help="mission TOML of --cost mission (default: the config's [mission] file, or the built-in)")
    t.add_argument("--trials", type=_POSITIVE_INT, default=None, metavar="K",
                   help="trials per gain set of --cost mission (default: the config's, 4)")
    t.add_argument("--trial-seed", type=_COUNT, default=None, metavar="S",
                   help="seed of those trials' draws (default: the config's, 1000)")
    t.add_argument("--controller", choices=KIND_NAMES, default="ladrc", help="default: ladrc")
    t.add_argument("--budget", type=_POSITIVE_INT, default=8000, help="closed-loop evaluations (default 8000)")
    t.add_argument("--seed", type=_COUNT, default=0, help="seed of the optimizer (default 0)")
    t.add_argument("--out", help="output folder: gains.toml, tuning.json, PNG plots, checkpoint.json")
    t.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.json")
    t.add_argument("--optimizer", choices=("abc", "cmaes"), default="abc", help="default: abc")
    t.add_argument("--config", default=None, help="tuning config TOML (see --print-config)")
    t.add_argument("--print-config", action="store_true", help="print the default tuning config with comments")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    _scheduler_options(t, "the colony's batches (same results as a local run)")
    _robot_option(t, "the robot to tune")
    _conditions_option(t, "the config's [mission] conditions, for --cost mission")
    _root_option(t, "the loop is tuned on")
    t.set_defaults(func=_tune)
    mi = sub.add_parser("mission", help="fly the pick-and-place mission: metrics, plots, 3D replay, report")
    mi.add_argument("--config", default=None, help="mission TOML (default: the built-in mission; see --print-config)")
    mi.add_argument("--controller", choices=KIND_NAMES, default="ladrc", help="controller (default ladrc)")
    mi.add_argument("--compare", action="store_true", help="fly it with every controller (LADRC, PID, geometric SE(3)), side by side")
    mi.add_argument("--out", default="mission_out", help="output folder (default mission_out)")
    _replay_option(mi)
    mi.add_argument("--no-gif", action="store_true", help="deprecated: write no GIF (--replay html, the default, "
                    "writes none)")
    mi.add_argument("--print-config", action="store_true",
                    help="print the built-in mission config (for --robot's robot, if given)")
    _robot_option(mi, "the robot to fly (the built-in mission is derived from its arm's reach)",
                  "the mission file's [robot] file")
    _conditions_option(mi, "the mission file's [conditions]")
    mi.add_argument("--root", choices=("euler", "freeflyer"), default=None,
                    help="the plant's root joint: euler (the paper's ZYX coordinates) or freeflyer (the quaternion "
                    "integrated on SE(3), no attitude singularity; the controllers read its Euler view); wins over "
                    "the mission file's [robot] root (default: the file's, else euler)")
    mi.set_defaults(func=_mission)
    mc = sub.add_parser("montecarlo", help="the mission under random uncertainty: success rate and error spread")
    mc.add_argument("--trials", type=_POSITIVE_INT, default=20, help="trials per controller (default 20)")
    mc.add_argument("--controller", choices=(*KIND_NAMES, "all", "both"), default="all",
                    help="one controller, or all of them (default; 'both' is the old name of 'all')")
    mc.add_argument("--config", default=None, help="Monte-Carlo TOML (see --print-config)")
    mc.add_argument("--out", default=None, help="output folder (trials.jsonl, summary.json, distributions.png)")
    mc.add_argument("--resume", action="store_true", help="continue the campaign already in --out")
    mc.add_argument("--workers", type=_POSITIVE_INT, default=None, help="threads for the compiled batches (default: all cores)")
    _scheduler_options(mc, "the trials' batches")
    mc.add_argument("--print-config", action="store_true", help="print the default Monte-Carlo config")
    mc.add_argument("--replay-trial", type=_COUNT, default=None, metavar="N",
                    help="also fly trial N again from its seed and write its 3D replay (replay_trialN_KIND.html)")
    _robot_option(mc, "the robot to fly", "the mission file's [robot] file")
    _conditions_option(mc, "the config's conditions and the mission's [conditions]")
    _root_option(mc, "every trial flies", "the config's root and the mission's [robot] root")
    mc.add_argument("--gains", action="append", default=None, metavar="KIND=FILE",
                    help="fly controller KIND with the gains in FILE (e.g. a uar tune gains.toml); repeatable")
    mc.set_defaults(func=_montecarlo)
    cp = sub.add_parser("compare", help="paired comparison of the controller kinds per conditions profile: success "
                        "with Wilson intervals, McNemar and Wilcoxon tests")
    cp.add_argument("--profiles", type=_list_option(str, "conditions profiles (names or files)"),
                    default=["ideal", "lab", "outdoor"], help="comma-separated profiles (default ideal,lab,outdoor)")
    cp.add_argument("--trials", type=_POSITIVE_INT, default=500, help="paired trials per kind per profile (default 500)")
    cp.add_argument("--tune-budget", type=_POSITIVE_INT, default=None,
                    help="tune each kind per profile with this many evaluations of the mission cost first "
                    "(default: fly the built-in gains)")
    cp.add_argument("--tune-trials", type=_POSITIVE_INT, default=4, help="trials the robust cost averages (default 4)")
    cp.add_argument("--tune-loop", choices=("attitude", "position", "arm", "all"), default="position",
                    help="the loop tuned (all: every loop's channels; default position)")
    cp.add_argument("--tune-config", default=None, metavar="FILE",
                    help="tuning config TOML every kind is tuned with (its [abc] colony and [mission] weights; "
                    "uar tune --print-config; default: the built-in config)")
    _paired_campaign_options(cp, "comparison", "the campaigns and the tuners",
                             "comparison.json, comparison.md, report.html")
    _root_option(cp, "every trial and every tuner flies")
    cp.set_defaults(func=_compare)
    sw = sub.add_parser("sweep", help="where each controller breaks: success rate over a stress variable's levels")
    sw.add_argument("--variable", required=True, choices=("mass_error", "turbulence", "latency"),
                    help="mass_error (true mass / nominal - 1), turbulence (Dryden W20, m/s), latency (position "
                    "sensor, s)")
    sw.add_argument("--levels", required=True, type=_list_option(float, "numbers"),
                    help="comma-separated levels in the variable's unit, each >= 0")
    sw.add_argument("--trials", type=_POSITIVE_INT, default=100, help="paired trials per kind per level (default 100)")
    sw.add_argument("--base", default="lab", help="conditions profile every level starts from (default lab)")
    _paired_campaign_options(sw, "sweep", "the campaigns, the same at every level", "sweep.json, sweep.md, sweep.png")
    sw.add_argument("--gains", action="append", default=None, metavar="KIND=FILE",
                    help="fly controller KIND with the gains in FILE at every level (e.g. a uar tune gains.toml); "
                    "repeatable")
    _root_option(sw, "every trial flies")
    sw.set_defaults(func=_sweep)
    return parser


def _on_sigint(signum, frame):
    """Python's own Ctrl-C (KeyboardInterrupt), remembered (:mod:`uar_pin.core.interrupt`): a library that turns
    the KeyboardInterrupt into another exception (CasADi's array conversion makes it a TypeError) must not make
    Ctrl-C a traceback, and one that swallows it (CasADi's overload resolution) must not make it a success."""
    from .core import interrupt

    interrupt.request()
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``uar`` console script; returns the exit status."""
    start = time.perf_counter()
    args = _parser().parse_args(argv)   # before any heavy import: --help and argument errors answer at once
    args.start = start
    import signal
    import threading

    previous = signal.getsignal(signal.SIGINT)
    ours = threading.current_thread() is threading.main_thread() and previous is signal.default_int_handler
    if ours:
        signal.signal(signal.SIGINT, _on_sigint)
    try:
        return _main(args)
    finally:
        if ours:
            signal.signal(signal.SIGINT, previous)
            from .core import interrupt

            interrupt.clear()


def _main(args) -> int:
    """Run the command of ``args``; every ending (error, Ctrl-C, closed pipe) as its exit status."""
    from .core import interrupt

    try:
        try:
            _check_outputs(args)
            status = args.func(args)
        except Exception:
            if interrupt.requested():   # Ctrl-C, whatever a library made of it
                raise KeyboardInterrupt from None
            raise
        if interrupt.requested():       # Ctrl-C that a library swallowed, the work done all the same: not a success
            _close_progress_bars()
            print("uar: interrupted, after the work had got to its end (its outputs are complete)", file=sys.stderr)
            return 130
        return status
    except UarError as exc:             # the user's to fix; anything else is a bug and keeps its traceback
        _close_progress_bars()
        print(f"uar: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # `uar model | head`: the reader left, which is not an error
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        _close_progress_bars()
        where = f" (the best gains so far are in {args.out}/gains.toml)" if args.command == "tune" and args.out else ""
        print(f"uar: interrupted{where}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
