"""Figures of a closed-loop run (PNG and GIF, drawn by matplotlib's Agg renderer: no display needed).

Every figure is a :class:`matplotlib.figure.Figure` with its own Agg canvas
(:func:`new_figure`): nothing here goes through pyplot, so making figures
neither selects a backend for the process nor leaves figures open in
pyplot's registry; importing this module has no side effect.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..control.kinds import controller_kind
from .metrics import tracked_reference
from ..sim.plant import Q_INDEX

__all__ = ["import_matplotlib", "warm_up", "new_figure", "fixed_layout", "save_figure", "envelope", "envelope_index",
           "FlightRecord", "flight_record", "prebuild", "scenario_figures", "mission_figures", "conditions_figure", "replay_gif",
           "SCENARIO_FIGURES", "MISSION_FIGURES"]

SCENARIO_FIGURES = ("position.png", "attitude.png", "arm.png", "actuators.png", "observer.png")
"""What :func:`scenario_figures` draws (``observer.png``: for a controller with a disturbance estimate)."""
MISSION_FIGURES = ("position.png", "attitude.png", "velocity.png", "angular_velocity.png", "joints.png", "path3d.png")
"""What :func:`mission_figures` draws, besides its GIF."""

POS, ATT = Q_INDEX["position"], Q_INDEX["attitude"]
PLOT_POINTS = 2000      # samples drawn per line at most (:func:`envelope`): about two per pixel column at 110 dpi


def envelope_index(y: np.ndarray, points: int = PLOT_POINTS) -> np.ndarray:
    """Sorted sample indices of ``y`` (n,) or (n, k) that draw the same line(s) at a figure's resolution.

    The samples are cut into ``points // 2`` consecutive buckets (each narrower than a pixel column of a
    figure 8 in wide at 110 dpi); each bucket keeps, for every column of ``y``, the sample of its smallest
    and of its largest value, and the first and last samples are kept: every peak, every step and the
    whole range are drawn, while matplotlib no longer walks 50,000 vertices per line (drawing, legend
    placement, layout). A NaN (a diverged run) is its bucket's extreme, so the gap it makes stays.
    At most ``points`` indices per column (plus the ends); a series of at most ``points`` samples keeps all.
    """
    y = np.asarray(y)
    n = len(y)
    if n <= points:
        return np.arange(n)
    width = -(-n // (points // 2))                 # samples per bucket (ceiling division)
    full = n // width * width
    buckets = y[:full].reshape(full // width, width, -1)
    base = np.arange(0, full, width)[:, None]
    keep = np.concatenate([[0, n - 1], (base + buckets.argmin(axis=1)).ravel(),
                           (base + buckets.argmax(axis=1)).ravel(), np.arange(full, n)])
    return np.unique(keep)                          # sorted: time order


def envelope(t: np.ndarray, y: np.ndarray, points: int = PLOT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """``(t, y)`` at the samples :func:`envelope_index` keeps: the line ``plot(t, y)`` draws, in fewer vertices."""
    keep = envelope_index(y, points)
    return t[keep], y[keep]


def import_matplotlib() -> None:
    """Import the part of matplotlib every figure needs (Agg canvas, Figure): called before a fork, the child
    and the parent share it instead of each importing it."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401


def warm_up() -> None:
    """Import matplotlib (:func:`import_matplotlib`, and the 3D axes) and draw a small figure with lines, text, a
    legend and a 3D panel to a PNG in memory: what a process's first figure pays once (the font list and the
    font files, the PNG writer), paid before the figures are asked for (:class:`uar_pin.core.forked.Worker`)."""
    import io

    import_matplotlib()
    import mpl_toolkits.mplot3d  # noqa: F401

    fig = new_figure(figsize=(2, 2))
    ax = fig.add_subplot(1, 2, 1)
    ax.plot([0.0, 1.0], [0.0, 1.0], "k--", lw=1, label="warm-up")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8, loc="best")
    ax.grid(alpha=0.3)
    fig.add_subplot(1, 2, 2, projection="3d").plot([0.0, 1.0], [0.0, 1.0], [0.0, 1.0])
    fig.suptitle("warm-up")
    fig.savefig(io.BytesIO(), format="png", dpi=20)


def new_figure(**kwargs):
    """A :class:`matplotlib.figure.Figure` (``kwargs``: its arguments, e.g. ``figsize`` in inches) on its own
    Agg canvas, outside pyplot's global state (the backend of the process is left as it is)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _layouts(channels, arm) -> dict:
    """File name -> ``(figsize in inches, rows, columns, projection)`` of each figure this module draws from a
    run, for a robot with these controlled ``channels`` and ``arm`` loop channels (what :func:`_panels` is asked
    for, and :func:`prebuild` makes ahead)."""
    observer_rows = (len(channels) + 1) // 2
    joints = max(1, len(arm))
    return {**{name: _series_layout(3) for name in ("position.png", "attitude.png", "velocity.png",
                                                    "angular_velocity.png")},    # x, y, z; yaw, pitch, roll
            "arm.png": _series_layout(len(arm)), "actuators.png": ((8, 5), 2, 1, None),
            "observer.png": ((9, 2 * observer_rows), observer_rows, 2, None),
            "joints.png": ((5 * joints, 5), 2, joints, None), "conditions.png": ((9, 8), 3, 1, None),
            "path3d.png": ((7, 6), 1, 1, "3d")}


def _series_layout(n: int) -> tuple:
    """:func:`_series`'s figure of ``n`` panels, one above the other."""
    return (8, 2.2 * n), n, 1, None


_READY: dict = {}       # layout -> figures (with their axes) made ahead by prebuild, taken by _panels
_TICKS = 8              # ticks made ahead per axis: what the locators place on these figures, at most


def prebuild(names, channels, arm):
    """Make the figures ``names`` (file names, :func:`_layouts`) of a run ahead, empty, one per step of this
    generator (it yields each name when its figure is made): the figure, its axes (x shared between panels)
    and their ticks -- a third of the time a figure takes, spent before the run's data are there (the
    mission's figure process, while the flight is computed, :class:`uar_pin.core.forked.Worker`). The figure
    functions take them (:func:`_panels`); what is not taken is never drawn, what was not made ahead is made
    when asked for."""
    layouts = _layouts(channels, arm)
    for name in names:
        layout = layouts[name]
        fig, axes = _make_panels(*layout)
        for ax in axes.ravel():
            for axis in (ax.xaxis, ax.yaxis, *([ax.zaxis] if layout[3] == "3d" else [])):
                axis.get_major_ticks(_TICKS)           # the ticks a first draw would create
        _READY.setdefault(layout, []).append((fig, axes))
        yield name


def _make_panels(figsize, rows, cols, projection):
    fig = new_figure(figsize=figsize)
    if projection is not None:
        return fig, np.array([[fig.add_subplot(projection=projection)]])
    return fig, fig.subplots(rows, cols, sharex=True, squeeze=False)


def _panels(figsize, rows: int, cols: int = 1, projection=None):
    """A new figure ``figsize`` (in inches) with ``rows`` x ``cols`` axes sharing x, as a (rows, cols) array --
    or one axes of ``projection`` ("3d") -- made ahead by :func:`prebuild` when there is one of this layout."""
    ready = _READY.get((figsize, rows, cols, projection))
    return ready.pop() if ready else _make_panels(figsize, rows, cols, projection)


def fixed_layout(fig, left: float = 0.85, right: float = 0.2, top: float = 0.5, bottom: float = 0.5,
                 hgap: float = 0.3, wgap: float = 0.95) -> None:
    """Place ``fig``'s subplots with fixed margins, in inches (``hgap``/``wgap``: between rows/columns).

    What ``tight_layout`` would find for these figures (a tick label of a few digits and a one-line axis
    label at the left, the x labels at the bottom, a one-line title on top), without the trial draw of
    every text and line it does to measure them -- half of the time a figure took.
    """
    w, h = fig.get_size_inches()
    rows, cols = fig.axes[0].get_subplotspec().get_gridspec().get_geometry()
    axes_h = (h - top - bottom - (rows - 1) * hgap) / rows
    axes_w = (w - left - right - (cols - 1) * wgap) / cols
    fig.subplots_adjust(left=left / w, right=1 - right / w, top=1 - top / h, bottom=bottom / h,
                        hspace=hgap / axes_h, wspace=wgap / axes_w)


def save_figure(fig, path, dpi: int = 110) -> Path:
    """Write ``fig`` to ``path`` (PNG) whole or not at all: a temporary file beside it, then a rename.

    The PNG is deflated at zlib's fastest level (1): the same pixels, a file about 15 % larger, written in
    half the time (a tenth of a figure's)."""
    import os

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    png = path.suffix.lower() == ".png"
    try:
        fig.savefig(tmp, dpi=dpi, **({"pil_kwargs": {"compress_level": 1}} if png else {}))
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


@dataclass(frozen=True)
class FlightRecord:
    """What the figures draw of a closed-loop run, as plain arrays: picklable, so that a figure process
    forked before the flight (:class:`uar_pin.core.forked.Worker`) can be sent it. :func:`flight_record`
    makes one from a :class:`~uar_pin.sim.closedloop.ClosedLoopResult`; every figure function takes either.

    Attributes
    ----------
    t : ndarray (n,)
        Time, s.
    q, v : ndarray (n, nq), (n, nv)
        Configurations and velocities (the robot's coordinates: m, rad; m/s, rad/s).
    reference : ndarray (n, channels)
        The reference each channel tracked (:func:`uar_pin.scenario.metrics.tracked_reference`).
    thrust : ndarray (n, rotors)
        Rotor thrusts, N.
    arm_torque : ndarray (n, joints)
        Joint torque commands, N m.
    disturbance : ndarray (n, channels) or None
        The observer's disturbance estimate per channel (LADRC's ``z3``, channel acceleration units); None for a
        controller without one.
    channels, rotors, arm : tuple of str
        The controlled channels (in ``q``'s order), the rotors' names, the arm loop's channels.
    saturation_fraction : float
        Fraction of attitude updates at which a limit acted.
    measured : ndarray (n, channels) or None
        What the controller read, with a sensor model (flight conditions); else None.
    wind : ndarray (n - 1, 3) or None
        Air velocity at the hub over each step, m/s, when the loop has wind; else None.
    thrust_scale : ndarray (n - 1, rotors) or None
        Each rotor's thrust over its nominal over each step, when the loop scales them; else None.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    reference: np.ndarray
    thrust: np.ndarray
    arm_torque: np.ndarray
    disturbance: np.ndarray | None
    channels: tuple
    rotors: tuple
    arm: tuple
    saturation_fraction: float
    measured: np.ndarray | None = None
    wind: np.ndarray | None = None
    thrust_scale: np.ndarray | None = None


def flight_record(result) -> FlightRecord:
    """The :class:`FlightRecord` of a :class:`~uar_pin.sim.closedloop.ClosedLoopResult` (a record: itself)."""
    if isinstance(result, FlightRecord):
        return result
    loop = result.loop
    state = controller_kind(loop.kind).disturbance_state
    W = result.W[:max(len(result.t) - 1, 1)]
    return FlightRecord(
        t=result.t, q=result.q, v=result.v, reference=tracked_reference(result), thrust=result.thrust,
        arm_torque=result.arm_torque, disturbance=None if state is None else result.observer[:, :, state],
        channels=tuple(loop.channels), rotors=tuple(loop.plant.robot.rotors.names),
        arm=tuple(loop.plant.robot.loops["arm"]), saturation_fraction=float(result.saturation_fraction),
        measured=None if loop.sensing is None else result.measured,
        wind=W[:, loop.w_index["wind_velocity"]] if "wind_velocity" in loop.w_index else None,
        thrust_scale=W[:, loop.w_index["thrust_scale"]] if "thrust_scale" in loop.w_index else None)


_UNITS = {"x": "m", "y": "m", "z": "m"}


def _grid(rec: FlightRecord, channels, title, path, degrees):
    """One panel per channel: the coordinate against the reference it tracked."""
    scale = np.degrees(1.0) if degrees else 1.0
    idx = [rec.channels.index(c) for c in channels]
    unit = "deg" if degrees else ("m" if channels[0] in _UNITS else "rad")
    return _series(rec.t, rec.q[:, idx].T * scale, channels, unit, title, path, rec.reference[:, idx].T * scale)


def scenario_figures(result, out: str | Path, title: str = "", skip=()) -> list[Path]:
    """Write position, attitude, arm, actuator and observer figures (:data:`SCENARIO_FIGURES`) of ``result`` (a
    closed-loop result or its :class:`FlightRecord`) into ``out``; return the paths.

    ``skip``: file names not to draw (the mission draws its own ``position.png`` and ``attitude.png``).
    """
    rec = flight_record(result)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    arm = rec.arm
    paths = [_grid(rec, channels, f"{title}: {what}", out / name, degrees)
             for channels, what, name, degrees in ((("x", "y", "z"), "position", "position.png", False),
                                                   (("yaw", "pitch", "roll"), "attitude", "attitude.png", True),
                                                   (arm, "arm joints", "arm.png", True))
             if channels and name not in skip]
    if "actuators.png" not in skip:
        paths.append(_actuators(rec, out / "actuators.png", title))
    if rec.disturbance is not None and "observer.png" not in skip:
        paths.append(_observer(rec, out / "observer.png", title))
    return paths


def _actuators(rec: FlightRecord, path: Path, title: str) -> Path:
    """``actuators.png``: each rotor's thrust and each joint's torque command."""
    arm = rec.arm
    fig, axes = _panels(*_layouts(rec.channels, arm)["actuators.png"])
    a1, a2 = axes[:, 0]
    for k, name in enumerate(rec.rotors):
        a1.plot(*envelope(rec.t, rec.thrust[:, k]), lw=1, label=name)
    a1.set_ylabel("rotor thrust [N]")
    a1.legend(ncol=3, fontsize=8)
    a1.grid(alpha=0.3)
    for k, c in enumerate(arm):
        a2.plot(*envelope(rec.t, rec.arm_torque[:, k]), lw=1, label=f"{c} torque")
    a2.set_ylabel("joint torque [N m]")
    a2.set_xlabel("t [s]")
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    fig.suptitle(f"{title}: actuators (saturated {100 * rec.saturation_fraction:.1f} % of attitude updates)")
    fixed_layout(fig)
    return save_figure(fig, path)


def _observer(rec: FlightRecord, path: Path, title: str) -> Path:
    """``observer.png``: the disturbance estimate of every channel's observer."""
    channels = rec.channels
    fig, axes = _panels(*_layouts(channels, rec.arm)["observer.png"])
    for ax, (i, c) in zip(axes.T.ravel(), enumerate(channels)):
        ax.plot(*envelope(rec.t, rec.disturbance[:, i]), lw=1)
        ax.set_ylabel(f"z3 {c}")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{title}: LESO disturbance estimates z3 (channel accel. units: m/s^2, rad/s^2)")
    fixed_layout(fig)
    return save_figure(fig, path)


def _series(t, ys, labels, ylabel, title, path, refs=None):
    fig, axes = _panels(*_series_layout(len(ys)))
    for k, (ax, y, label) in enumerate(zip(axes[:, 0], ys, labels)):
        if refs is not None:
            ax.plot(*envelope(t, refs[k]), "k--", lw=1, label="reference")
        ax.plot(*envelope(t, y), lw=1.2, label=label)
        ax.set_ylabel(f"{label} [{ylabel}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    fixed_layout(fig)
    save_figure(fig, path)
    return path


def _robot_points(robot, q):
    """Hub centre, rotor centres (rotors, 3) and the arm polyline (its joints, then ee) in world coordinates."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    hub = data.oMf[robot.body_frame_id].translation.copy()
    rotors = np.array([data.oMf[robot.body_frame_id].act(p) for p in robot.rotors.geometry.positions])
    arm = np.array([*(data.oMi[model.getJointId(name)].translation for name in robot.joints.names),
                    data.oMf[robot.ee_frame_id].translation])
    return hub, rotors, arm


def mission_figures(result, scn, robot, ee: np.ndarray, out, title: str = "", gif: bool = True, skip=()) -> list:
    """Figs. 13-17 of the paper for a mission run (a closed-loop result or its :class:`FlightRecord`), the 3D
    path, and a 3D replay (animated GIF); ``scn``: the mission's scenario or its ``mission`` dict; ``ee``: the
    end effector's path (n, 3), m; ``skip``: file names of :data:`MISSION_FIGURES` not to draw."""
    rec = flight_record(result)
    out = Path(out)
    t, q, v = rec.t, rec.q, rec.v
    ref = rec.reference
    deg = np.degrees(1.0)
    paths = [_series(t, y, labels, unit, f"{title}: {what}", out / name, r)
             for name, y, labels, unit, what, r in (
                 ("position.png", q[:, POS].T, ("x", "y", "z"), "m", "position (Fig. 13)", ref[:, POS].T),
                 ("attitude.png", q[:, ATT].T * deg, ("yaw", "pitch", "roll"), "deg", "attitude (Fig. 14)",
                  ref[:, ATT].T * deg),
                 ("velocity.png", v[:, POS].T, ("dx/dt", "dy/dt", "dz/dt"), "m/s", "linear velocity (Fig. 15)",
                  None),
                 ("angular_velocity.png", v[:, ATT].T * deg, ("dyaw/dt", "dpitch/dt", "droll/dt"), "deg/s",
                  "angular velocity (Fig. 16)", None))
             if name not in skip]
    m = scn if isinstance(scn, dict) else scn.mission
    if "joints.png" not in skip:
        paths.append(_joints(rec, out / "joints.png", title))
    if "path3d.png" not in skip:
        paths.append(_path3d(rec, ee, m, out / "path3d.png", title))
    if gif:
        paths.append(replay_gif(robot, t, q, ee, m, out / "replay.gif", title))
    return paths


def _joints(rec: FlightRecord, path: Path, title: str) -> Path:
    """``joints.png`` (Fig. 17): each arm joint against its reference, and its torque."""
    t, q, ref = rec.t, rec.q, rec.reference
    deg = np.degrees(1.0)
    arm = rec.arm
    fig, axes = _panels(*_layouts(rec.channels, arm)["joints.png"])
    first = len(rec.channels) - len(arm)
    for k, c in enumerate(arm):
        axes[0, k].plot(*envelope(t, ref[:, first + k] * deg), "k--", lw=1, label="reference (the knots)")
        axes[0, k].plot(*envelope(t, q[:, first + k] * deg), lw=1.2, label=c)
        axes[0, k].set_ylabel(f"{c} [deg]")
        axes[0, k].legend(fontsize=8)
        axes[1, k].plot(*envelope(t, rec.arm_torque[:, k]), lw=1)
        axes[1, k].set_ylabel(f"{c} torque [N m]")
        axes[1, k].set_xlabel("t [s]")
        for ax in axes[:, k]:
            ax.grid(alpha=0.3)
    fig.suptitle(f"{title}: joints (Fig. 17)")
    fixed_layout(fig)
    return save_figure(fig, path)


def _path3d(rec: FlightRecord, ee: np.ndarray, m: dict, path: Path, title: str) -> Path:
    """``path3d.png``: the hub's and the end effector's paths in 3D with the reference, the bottle and the
    drop area (``m``: the mission's floor plan)."""
    q, ref = rec.q, rec.reference
    fig, axes = _panels(*_layouts(rec.channels, rec.arm)["path3d.png"])
    ax = axes[0, 0]
    ax.plot(*q[envelope_index(q[:, POS]), POS].T, lw=1.5, label="hub")
    ax.plot(*ee[envelope_index(ee)].T, lw=1, label="end effector")
    ax.plot(*ref[envelope_index(ref[:, POS]), POS].T, "k--", lw=0.8, label="reference")
    ax.scatter(*m["bottle"], color="tab:green", s=40, label="bottle")
    a = np.linspace(0, 2 * np.pi, 60)
    ax.plot(m["drop_center"][0] + m["drop_radius"] * np.cos(a), m["drop_center"][1] + m["drop_radius"] * np.sin(a),
            np.zeros_like(a), color="tab:red", label="drop area")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax.set_title(f"{title}: 3D path")
    fig.tight_layout()
    return save_figure(fig, path)


def replay_gif(robot, t, q, ee, mission, path, title: str = "", frames: int = 60) -> Path:
    """An animated GIF of the robot flying (hub, rotors coloured by spin, arm, the bottle while carried)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    picks = np.linspace(0, len(t) - 1, frames).astype(int)
    spin = robot.rotors.spin
    fig = new_figure(figsize=(6, 5))
    ax = fig.add_subplot(projection="3d")
    lo = np.minimum(q[:, POS].min(axis=0), ee.min(axis=0)) - 0.4
    hi = np.maximum(q[:, POS].max(axis=0), ee.max(axis=0)) + 0.4
    span = (hi - lo).max()
    centre = (hi + lo) / 2

    def draw(k):
        ax.cla()
        i = picks[k]
        hub, rotors, arm = _robot_points(robot, q[i])
        for r, s in zip(rotors, spin):
            ax.plot(*np.c_[hub, r], color="0.3", lw=1.5)
            ax.scatter(*r, color="tab:blue" if s > 0 else "tab:red", s=25)
        ax.plot(*np.vstack([hub, arm]).T, color="tab:orange", lw=2.5)
        ax.plot(*q[:i + 1, POS].T, color="tab:blue", lw=0.8, alpha=0.6)
        if mission is not None:             # a mission's bottle (a plain scenario has none)
            ax.scatter(*mission["bottle"], color="tab:green", s=30)
        ax.set_xlim(centre[0] - span / 2, centre[0] + span / 2)
        ax.set_ylim(centre[1] - span / 2, centre[1] + span / 2)
        ax.set_zlim(max(0.0, centre[2] - span / 2), centre[2] + span / 2)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        ax.set_title(f"{title}  t = {t[i]:.1f} s")

    anim = FuncAnimation(fig, draw, frames=frames)
    import os

    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")      # whole or not at all, as save_figure
    try:
        anim.save(tmp, writer=PillowWriter(fps=8))
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return Path(path)


def conditions_figure(result, out: str | Path, title: str = "") -> Path | None:
    """``conditions.png``: what the flight conditions did (:mod:`uar_pin.scenario.conditions`) -- the measured
    x and roll against the true ones (the sensors' latency, rate, noise and bias), the air's velocity at the
    hub (mean wind and turbulence) and each rotor's thrust scale; None for a loop without conditions.
    ``result``: a closed-loop result or its :class:`FlightRecord`."""
    rec = flight_record(result)
    if rec.measured is None and rec.wind is None:
        return None
    channels = rec.channels
    out = Path(out)
    fig, axes = _panels(*_layouts(channels, rec.arm)["conditions.png"])
    axes = axes[:, 0]
    n = len(rec.t)
    tw = rec.t[:max(n - 1, 1)]
    ax = axes[0]
    for c, scale, unit in (("x", 100.0, "cm"), ("roll", np.degrees(1.0), "deg")):
        i = channels.index(c)
        ax.plot(rec.t, rec.q[:, i] * scale, lw=1, label=f"{c} true [{unit}]")
        if rec.measured is not None:
            ax.step(rec.t, rec.measured[:, i] * scale, where="post", lw=0.8, label=f"{c} read [{unit}]")
    ax.set_ylabel("true and read")
    ax.legend(fontsize=8, ncol=2, loc="upper right")
    ax.grid(alpha=0.3)
    ax = axes[1]
    if rec.wind is not None:
        for k, c in enumerate("xyz"):
            ax.plot(tw, rec.wind[:, k], lw=0.8, label=f"air velocity {c}")
        ax.legend(fontsize=8, ncol=3, loc="upper right")
    ax.set_ylabel("wind [m/s]")
    ax.grid(alpha=0.3)
    ax = axes[2]
    if rec.thrust_scale is not None:
        for k, name in enumerate(rec.rotors):
            ax.plot(tw, rec.thrust_scale[:, k], lw=1, label=name)
        ax.legend(fontsize=8, ncol=3, loc="lower left")
    ax.set_ylabel("thrust / nominal [1]")
    ax.set_xlabel("t [s]")
    ax.grid(alpha=0.3)
    fig.suptitle(f"{title}: flight conditions")
    fig.tight_layout()
    return save_figure(fig, out / "conditions.png")
