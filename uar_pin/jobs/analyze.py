"""``uar analyze``: the margins of every channel's sampled loop, for every controller kind, with their plots.

For each kind asked for (LADRC, PID, any registered kind) and each channel of the robot, the loop of
:mod:`uar_pin.control.margins` -- the kind's own update law linearised, the channel's ZOH plant ``b / s^2``
with the rotors' lag where they drive it, the loop's own rate, the compiled loop's delay -- gives the gain
margins (up and down), phase margin, delay margin, sensitivity peak ``Ms`` and the closed-loop bandwidth.
Written to the output folder, each file whole or not at all:

* ``margins.json``: every number per channel and kind, with the model's assumptions (``null`` where there is
  no crossover: an infinite margin);
* ``margins.md``: the table -- channel, kind, loop rate, GM up and down (dB), PM (deg), delay margin (ms),
  Ms, bandwidth (rad/s and Hz);
* ``bode_<loop>.png``: per channel of the loop (position, attitude, arm), ``|L|`` and ``|S|`` (dB) and the
  phase of ``L`` against frequency up to the loop's Nyquist frequency, every kind overlaid;
* ``nyquist_<loop>.png``: per channel, ``L(e^{j w h})`` around ``-1`` with the circle ``|1 + L| = 1/Ms``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..control.cascade import CascadeOptions
from ..control.gains import CascadeGains, default_gains
from ..control.kinds import controller_kind
from ..control.margins import COMPUTATION_DELAY, channel_loop, channel_margins, response
from ..core.files import write_atomic
from ..scenario.figures import new_figure, save_figure

__all__ = ["run_analysis", "analysis_gains", "margins_table"]

_COLOURS = ("tab:blue", "tab:red", "tab:green", "tab:purple", "tab:orange")


def analysis_gains(robot, kinds, gains: CascadeGains | None = None) -> dict[str, CascadeGains]:
    """The gain set analysed per kind: ``gains`` for its own kind, the defaults (``default_gains``) for the others.

    ``kinds``: registered kind names (checked); ``gains`` (from ``load_gains``), if given, must be of one of them.
    """
    for kind in kinds:
        controller_kind(kind)
    if gains is not None and gains.kind not in kinds:
        raise ValueError(f"gains of kind {gains.kind!r} for kinds {list(kinds)}")
    return {kind: gains if gains is not None and gains.kind == kind else default_gains(robot, kind) for kind in kinds}


def _finite(value):
    """``value`` for JSON: a non-finite float as None (no crossover: an infinite margin), lists element-wise."""
    if isinstance(value, list):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _fmt(value: float, digits: int = 1) -> str:
    return ("inf" if value > 0 else "-inf") if math.isinf(value) else f"{value:.{digits}f}"


def margins_table(rows: list[dict]) -> str:
    """The Markdown table of :func:`~uar_pin.control.margins.channel_margins` rows."""
    lines = ["| channel | kind | loop rate (Hz) | GM up (dB) | GM down (dB) | PM (deg) | delay margin (ms) | Ms "
             "| bandwidth (rad/s) | bandwidth (Hz) | stable |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|"]
    for r in rows:
        lines.append(f"| {r['channel']} | {r['kind']} | {r['rate_hz']:.0f} | {_fmt(r['gain_margin_db'])} | "
                     f"{_fmt(r['gain_reduction_margin_db'])} | {_fmt(r['phase_margin_deg'])} | "
                     f"{_fmt(1e3 * r['delay_margin_s'])} | {r['sensitivity_peak']:.2f} | "
                     f"{_fmt(r['bandwidth_rad_s'])} | {_fmt(r['bandwidth_hz'], 2)} | {'yes' if r['stable'] else 'NO'} |")
    return "\n".join(lines) + "\n"


def _markdown(robot, rows: list[dict], gains: dict, loops: dict, delay: int, observer_lag: bool = False) -> str:
    lags = {r["channel"]: r["lag_s"] for r in rows if r["lag_s"] > 0}
    lag_text = (f"the rotors' first-order lag ({max(lags.values()) * 1e3:g} ms) on {', '.join(lags)}" if lags
                else "no actuator lag (the plant has none)")
    head = [f"# Loop margins: {robot.spec.source}", "",
            "Each channel's sampled loop (`uar_pin.control.margins`): the controller's own update law linearised "
            "at rest (a discrete system at the loop's rate), the plant channel `b / s^2` with `b = 1 / M_jj` of the "
            f"nominal model at hover, {lag_text}, ZOH, and {delay} samples of delay (the compiled loop has "
            f"{COMPUTATION_DELAY}: it applies a command in the step it was computed). x and y take the attitude "
            "loop as ideal; the arm's torques act at once. GM down: the gain *reduction* that destabilises (the observer's and the "
            "integrator's phase lag make these loops conditionally stable). Delay margin: the smallest "
            "PM / crossover frequency. Bandwidth: -3 dB of T = L / (1 + L).", "",
            "Gains: " + ", ".join(f"{kind}: {src}" for kind, src in gains.items()), "",
            "Loop rates: " + ", ".join(f"{loop} {rate:g} Hz" for loop, rate in loops.items()), "",
            "Observers: " + ("told the thrust a model of the rotors' lag says they make (`observer_lag`)"
                             if observer_lag else "told the command (the paper's)"), "", ""]
    return "\n".join(head) + margins_table(rows)


def _bode(loops_by_kind: dict, channels, loop_name: str, path: Path) -> Path:
    fig = new_figure(figsize=(11, 2.6 * len(channels) + 0.6))
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.5 / (2.6 * len(channels) + 0.6) + 0.04,
                        top=1 - 0.45 / (2.6 * len(channels) + 0.6), hspace=0.3, wspace=0.22)
    axes = np.atleast_2d(fig.subplots(len(channels), 2, squeeze=False))
    for row, c in enumerate(channels):
        a_mag, a_ph = axes[row]
        for k, (kind, by_channel) in enumerate(loops_by_kind.items()):
            lp, m = by_channel[c]
            w = np.logspace(-1, np.log10(np.pi / lp.period * (1 - 1e-6)), 600)
            L = response(lp.loop_gain(), w)
            S = 1.0 / (1.0 + L)
            colour = _COLOURS[k % len(_COLOURS)]
            a_mag.semilogx(w, 20 * np.log10(np.abs(L)), color=colour, lw=1.4, label=f"{kind} |L|")
            a_mag.semilogx(w, 20 * np.log10(np.abs(S)), "--", color=colour, lw=1.0,
                           label=f"{kind} |S| (Ms {m['sensitivity_peak']:.2f})")
            phase = np.degrees(np.unwrap(np.angle(L)))
            phase -= 360.0 * np.round((phase[np.argmin(np.abs(w - m['gain_crossover_rad_s']))] + 180) / 360) \
                if math.isfinite(m["gain_crossover_rad_s"]) else 0.0
            a_ph.semilogx(w, phase, color=colour, lw=1.4,
                          label=f"{kind}: PM {_fmt(m['phase_margin_deg'])} deg at {m['gain_crossover_rad_s']:.3g} rad/s")
        a_mag.axhline(0.0, color="k", lw=0.7)
        a_ph.axhline(-180.0, color="k", lw=0.7)
        a_mag.set_ylim(-40, 40)
        a_mag.set_ylabel(f"{c}: dB")
        a_ph.set_ylabel(f"{c}: phase of L (deg)")
        a_ph.set_ylim(-360, 0)
        for a in (a_mag, a_ph):
            a.minorticks_off()       # (matplotlib makes minor ticks of a log axis one by one: most of the time)
            a.grid(alpha=0.3)
            a.legend(fontsize=7, loc="lower left")
    for a in axes[-1]:
        a.set_xlabel("frequency (rad/s), up to the loop's Nyquist frequency")
    fig.suptitle(f"{loop_name} loop: loop gain L, sensitivity S (Bode)", fontsize=11)
    return save_figure(fig, path)


def _nyquist(loops_by_kind: dict, channels, loop_name: str, path: Path) -> Path:
    fig = new_figure(figsize=(4.2 * len(channels), 4.4))
    fig.subplots_adjust(left=0.35 / len(channels), right=0.99, bottom=0.12, top=0.88, wspace=0.25)
    axes = np.atleast_1d(fig.subplots(1, len(channels), squeeze=False)[0])
    circle = np.exp(1j * np.linspace(0, 2 * np.pi, 300))
    for ax, c in zip(axes, channels):
        for k, (kind, by_channel) in enumerate(loops_by_kind.items()):
            lp, m = by_channel[c]
            w = np.logspace(-2, np.log10(np.pi / lp.period * (1 - 1e-6)), 1500)
            L = response(lp.loop_gain(), w)
            colour = _COLOURS[k % len(_COLOURS)]
            ax.plot(L.real, L.imag, color=colour, lw=1.4, label=f"{kind}")
            ax.plot(L.real, -L.imag, ":", color=colour, lw=0.8)
            ring = -1 + circle / m["sensitivity_peak"]
            ax.plot(ring.real, ring.imag, "--", color=colour, lw=0.8, label=f"|1+L| = 1/Ms ({kind})")
        ax.plot(circle.real, circle.imag, color="0.6", lw=0.7)
        ax.plot([-1], [0], "k+", ms=12, mew=2)
        ax.set_xlim(-3, 1)
        ax.set_ylim(-2, 2)
        ax.set_aspect("equal")
        ax.set_title(c, fontsize=10)
        ax.set_xlabel("Re L")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel("Im L")
    fig.suptitle(f"{loop_name} loop: Nyquist, L(e^(j w h)) for w up to pi/h (dotted: negative w)", fontsize=11)
    return save_figure(fig, path)


def run_analysis(out: str | Path, robot, kinds=None, gains: CascadeGains | None = None,
                 gains_source: str | None = None, delay: int = COMPUTATION_DELAY, plots: bool = True,
                 progress=print, observer_lag: bool = False) -> dict:
    """Margins of every channel of ``robot`` for each of ``kinds``; writes the files of the module docstring.

    Parameters
    ----------
    out : path
        Output folder (made if missing; checked by the caller before the work).
    robot : Robot
    kinds : sequence of str, optional
        Registered controller kinds (default: every registered kind, as ``uar analyze --kind all``).
    gains : CascadeGains, optional
        Analysed for its own kind (the others take the defaults).
    gains_source : str, optional
        Where ``gains`` came from (for the report).
    delay : int
        Samples of delay between a measurement and its command (default: the compiled loop's,
        :data:`~uar_pin.control.margins.COMPUTATION_DELAY`).
    plots : bool
        Write the Bode and Nyquist figures.
    progress : callable or None
        Called with one line per kind analysed.
    observer_lag : bool
        Analyse the loops with ``CascadeOptions.observer_lag`` (observers told the rotors' modelled thrust).

    Returns
    -------
    dict
        ``rows`` (the margins, kinds in order, channels in ``robot.channels`` order) and ``paths`` (written).
    """
    out = Path(out)
    if kinds is None:
        from ..control.kinds import kind_names

        kinds = kind_names()
    sets = analysis_gains(robot, tuple(kinds), gains)
    rows, loops_by_kind = [], {}
    for kind, g in sets.items():
        options = CascadeOptions(kind=kind, observer_lag=observer_lag)
        loops_by_kind[kind] = {}
        for c in robot.channels:
            lp = channel_loop(robot, g, c, options, delay=delay)
            m = channel_margins(lp)
            rows.append(m)
            loops_by_kind[kind][c] = (lp, m)
        if progress:
            worst = min((m for m in rows if m["kind"] == kind), key=lambda m: m["phase_margin_deg"])
            progress(f"{kind}: {len(robot.channels)} channels analysed; smallest phase margin "
                     f"{worst['phase_margin_deg']:.1f} deg on {worst['channel']}")
    rates = {loop: 1.0 / CascadeOptions(kind=kinds[0]).period(chans[0]) for loop, chans in robot.loops.items() if chans}
    sources = {kind: gains_source if gains is not None and gains.kind == kind and gains_source else "defaults"
               for kind in sets}
    out.mkdir(parents=True, exist_ok=True)
    doc = {"robot": robot.spec.source, "delay_samples": delay, "gains": sources,
           "loop_rates_hz": rates, "gain_sets": {kind: {c: vars(gs) for c, gs in g.channels.items()}
                                                  for kind, g in sets.items()},
           "channels": [{k: _finite(v) for k, v in r.items()} for r in rows]}
    paths = [write_atomic(out / "margins.json", json.dumps(doc, indent=2, allow_nan=False) + "\n"),
             write_atomic(out / "margins.md", _markdown(robot, rows, sources, rates, delay, observer_lag))]
    if plots:
        for loop, chans in robot.loops.items():
            if chans:
                paths.append(_bode(loops_by_kind, chans, loop, out / f"bode_{loop}.png"))
                paths.append(_nyquist(loops_by_kind, chans, loop, out / f"nyquist_{loop}.png"))
    return {"rows": rows, "paths": [Path(p) for p in paths]}
