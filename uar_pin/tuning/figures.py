"""Figures of a tuning run (PNG, drawn on their own Agg canvases: no pyplot, no backend switch).

``convergence.png`` (Fig. 5: best cost against evaluations), ``parameters.png``
(Fig. 6: best gains against cycle) and ``responses.png`` (Fig. 4: the loop's
step responses before and after tuning).
"""

from __future__ import annotations

import math
from pathlib import Path

from ..control.kinds import controller_kind
from ..scenario.figures import new_figure, save_figure
from ..scenario.metrics import tracked_reference
from .cost import TuningProblem
from .result import TuningResult

__all__ = ["tuning_figures", "step_response_figure"]


def tuning_figures(result: TuningResult, out) -> list[Path]:
    """``convergence.png`` (Fig. 5), ``parameters.png`` (Fig. 6), ``responses.png`` (Fig. 4; the step cost's
    scenario only) into ``out``."""
    out = Path(out)
    problem, space = result.problem, result.problem.space
    paths = []
    h = result.history
    title = f"{result.loop} loop, {result.controller}, {result.optimizer}, seed {result.seed}"

    fig = new_figure(figsize=(7, 4))
    ax = fig.subplots()
    ax.step(h["evaluations"], h["best_cost"], where="post", lw=1.5, label=f"{result.optimizer} best")
    ax.axhline(result.default_cost, color="k", ls="--", lw=1, label="default gains")
    ax.set_xlabel("closed-loop evaluations")
    ax.set_ylabel("best cost F (Eq. 41)" if result.cost == "step" else
                  f"best cost F (mission, {len(problem.indices)} trials)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    ax.set_title(f"Convergence: {title}", fontsize=10)
    fig.tight_layout()
    paths.append(out / "convergence.png")
    save_figure(fig, paths[-1])

    per = result.best_values_per_cycle()
    keys = controller_kind(result.controller).tuned_gains
    units = {"wo": "rad/s", "wc": "rad/s", "b0": "", "kp": "", "ki": "", "kd": ""}
    fig = new_figure(figsize=(10, 2.4 * len(space.channels)))
    axes = fig.subplots(len(space.channels), len(keys), squeeze=False, sharex=True)
    for r, c in enumerate(space.channels):
        for k, key in enumerate(keys):
            a = axes[r, k]
            a.plot(h["cycle"], per[f"{c}.{key}"], lw=1.3)
            a.axhline(getattr(problem.defaults.channels[c], key), color="k", ls="--", lw=0.8)
            a.set_ylabel(f"{c} {key} {units[key]}".strip(), fontsize=9)
            a.grid(alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("cycle")
    fig.suptitle(f"Best gains per cycle (dashed: default): {title}", fontsize=10)
    fig.tight_layout()
    paths.append(out / "parameters.png")
    save_figure(fig, paths[-1])

    if isinstance(problem, TuningProblem):     # the step cost's scenario (the mission cost's is the mission)
        paths.append(step_response_figure(problem, {"default": problem.defaults, "tuned": result.gains},
                                          out / "responses.png", title))
    return paths


def step_response_figure(problem: TuningProblem, gain_sets: dict, path, title: str = "", fig=None):
    """The loop's step responses (Fig. 4) for each of ``gain_sets`` (``{label: CascadeGains}``)."""
    chans = problem.robot.loops[problem.loop_name]
    deg = problem.loop_name != "position"
    scale = 180.0 / math.pi if deg else 1.0
    own = fig is None
    fig = fig or new_figure(figsize=(8, 2.2 * len(chans)))
    axes = fig.subplots(len(chans), 1, sharex=True, squeeze=False)[:, 0]
    for k, (label, g) in enumerate(gain_sets.items()):
        res = problem.simulate(g)
        ref = tracked_reference(res)
        for a, c in zip(axes, chans):
            i = problem.channels.index(c)
            if k == 0:
                a.plot(res.t, ref[:, i] * scale, "k--", lw=1, label="reference")
            a.plot(res.t, res.q[:, i] * scale, lw=1.3, label=label)
    for a, c in zip(axes, chans):
        a.set_ylabel(f"{c} [{'deg' if deg else 'm'}]")
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Step responses: {title}", fontsize=10)
    fig.tight_layout()
    if own and path is not None:
        save_figure(fig, path)
    return Path(path) if path is not None else fig
