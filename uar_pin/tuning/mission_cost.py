"""The robust tuning cost: the mission under a conditions profile, averaged over K Monte-Carlo trials.

Eq. 41 (:mod:`uar_pin.tuning.cost`) scores a loop on its own step sequence, noise-free: a tuner can then
win on the steps and lose on the flight (issue 14: the position loop tuned on its steps flew the Monte-Carlo
mission *worse*, its observer ratio cut to wo / wc ~ 2.2). This cost is the job the user cares about: every
gain set flies the mission (:mod:`uar_pin.scenario.mission`, or any mission file) under a conditions profile
(``lab`` by default: sensor noise, latency and bias walks on, :mod:`uar_pin.scenario.conditions`) on the same
``K`` sampled trials -- the Monte-Carlo draws of :func:`uar_pin.scenario.trials.trial_scenario` with seed
``trial_seed``: masses, inertia, payload, gusts, noise seed, the conditions' own draws -- and its cost is the
mean of a per-trial score. Every gain set of a run sees the same ``K`` trial seeds (common random numbers:
two gain sets differ in cost only through their gains, not through luck).

**Score of one trial** (dimensionless)::

    s = tau / (1 + tau)  +  K * sum_{c failed} (2 - t_c / T)

    tau = [ mean_{x,y,z} RMSE_c / p  +  w_att mean_{attitude} RMSE_c / a  +  w_arm mean_{joints} RMSE_c / a
            +  w_margin mean_{criteria} (m_c / b_c)^2 ] / (1 + w_att + w_arm + w_margin)

* ``RMSE_c``: the channel's tracking RMSE over the whole flight (m or rad; against
  :func:`uar_pin.scenario.metrics.tracked_reference`: pitch and roll against the position loop's commands);
  ``p`` = ``position_scale`` (0.01 m), ``a`` = ``angle_scale_deg`` (1 deg); ``w_att`` = ``w_arm`` = 0.3: an end
  effector ~0.2 m from the hub moves ~0.35 cm per degree, so a degree weighs about a third of a centimetre.
  ``m_c / b_c``: how close each criterion came to its bound in the trial -- grasp distance / tolerance,
  release distance / drop radius, landing height error / tolerance, landing speed / limit, largest tilt /
  limit (1 where it was not reached); ``w_margin`` = ``margin_weight`` (0 by default: off): near-misses of
  trials that passed, which K trials see long before they see a failure.
  A robot without an arm drops its term (and its weight). ``tau / (1 + tau)`` keeps the order of tau (and a
  slope, ``1 / (1 + tau)^2``) and lies in ``[0, 1)``; a non-finite tau (a trial that diverged, which fails
  ``in_control``: a trial that flies has finite errors) scores 1.
* ``c failed``: each of the mission's criteria (grasp, release, landed, attitude, in_control) that did not hold;
  ``t_c`` the time it failed, s: the time it is judged (grasp: the grasp time, release: the release time,
  landed and attitude: the end ``T``), or the time the flight was lost (``in_control``'s failure) if earlier.
  A criterion failed at ``t_c`` adds ``2 - t_c / T`` in ``[1, 2]``: graded by how early it failed, so that an
  optimizer among failing gain sets still sees a slope towards flying longer.

**Cost of a gain set**: ``F = mean_k s_k = mean_k tau_k / (1 + tau_k) + sum_k sum_{c failed in k} (2 - t_c / T)``.
The factor ``K`` makes every failed criterion of any trial add at least 1 to the mean while the tracking
terms of trials that all flew average below 1: a gain set that fails a criterion in any trial never beats one that flies all of
them. Units: none (RMSE in units of ``p`` and ``a``).

The trials fly through :func:`uar_pin.scenario.trials.fly_trials` -- the Monte-Carlo campaign's own batch, each
row with its own gain set -- in batches of ``batch`` rollouts (gain sets x trials). A trial's flight does not
depend on its batch or its place in it, so a gain set's cost is the same bit for bit wherever it is evaluated.
The search space is :class:`uar_pin.tuning.cost.SearchSpace` around the mission's gains (what the mission flies
without tuning; the built-in defaults, with the grasped payload in the nominal model), over the tuned loop's
channels -- or every loop's (``loop = "all"``).
"""

from __future__ import annotations

import math

import numpy as np

from ..control.gains import CascadeGains
from ..scenario.mission import CRITERIA
from .config import TuningConfig, TuningError
from .cost import SearchSpace

__all__ = ["MissionProblem", "trial_score", "mission_problem", "ALL_LOOPS"]

ALL_LOOPS = "all"          # --loop all: every loop's channels at once


def trial_score(row: dict, trials: int, timeline: dict, groups: dict, settings) -> float:
    """The score ``s`` of one trial (module docstring) from its row (:func:`uar_pin.scenario.trials.trial_row`).

    Parameters
    ----------
    row : dict
        The trial's result: ``tracking_rmse`` (every channel, m or rad), ``failed`` and ``lost_control_at`` (s).
    trials : int
        K, the trials every gain set flies.
    timeline : dict
        s: ``duration`` (T), ``grasp`` and ``release`` (when those criteria are judged); ``bounds``: the
        criteria's bounds by the row's key of their measure (m, m/s, deg).
    groups : dict
        ``{"position": channels, "attitude": channels, "arm": channels}`` (the robot's loops).
    settings : MissionCostConfig
        Scales (m, rad) and weights.
    """
    T = float(timeline["duration"])
    rmse = row["tracking_rmse"]
    total = weight = 0.0
    for loop, w, scale in (("position", 1.0, settings.position_scale),
                           ("attitude", settings.attitude_weight, settings.angle_scale),
                           ("arm", settings.arm_weight, settings.angle_scale)):
        chans = groups.get(loop) or ()
        if not chans or w == 0.0:
            continue
        total += w * sum(float(rmse[c]) / scale for c in chans) / len(chans)
        weight += w
    if settings.margin_weight > 0.0:
        b = timeline["bounds"]
        ratios = [(row[k] / b[k]) if row.get(k) is not None else 1.0 for k in b]
        total += settings.margin_weight * sum(r * r for r in ratios) / len(ratios)
        weight += settings.margin_weight
    tau = total / weight
    tracking = tau / (1.0 + tau) if math.isfinite(tau) else 1.0
    lost = row.get("lost_control_at")
    judged = {"grasp": timeline["grasp"], "release": timeline["release"], "landed": T, "attitude": T,
              "in_control": T if lost is None else lost}
    penalty = 0.0
    for c in row["failed"]:
        t_c = judged[c] if lost is None else min(judged[c], lost)
        penalty += 2.0 - min(max(float(t_c), 0.0), T) / T
    return tracking + trials * penalty


class MissionProblem:
    """The mission cost's problem: the trials, the search space and the batched cost (module docstring).

    Build with :func:`mission_problem`. :meth:`evaluate` takes a batch of unit-cube points and returns their
    costs, like :meth:`uar_pin.tuning.cost.TuningProblem.evaluate`.
    """

    def __init__(self, loop_name: str, controller: str, config: TuningConfig, robot):
        from ..scenario.spec import check_gains
        from ..scenario.trials import campaign_mission, load_mc_config

        self.loop_name, self.kind, self.config, self.robot = loop_name, controller, config, robot
        self.settings = s = config.mission
        mc = load_mc_config(s.montecarlo or None)
        mc["seed"] = s.trial_seed
        if s.file:
            mc["mission"] = s.file
        if s.conditions:
            mc["conditions"] = s.conditions
        mc["robot"], mc["gains"], mc["workers"] = "", None, None
        self.mc = mc
        self.base = campaign_mission(mc, controller, robot)     # a bad mission file or profile fails here
        self.defaults = check_gains(self.base, robot)
        from ..scenario.run import closed_loop

        self.setup = (robot, self.base, self.defaults, closed_loop(robot, controller, self.base.dt,
                                                                   self.base.conditions, self.base.observer_lag))
        if loop_name == ALL_LOOPS:
            loops = [n for n in robot.loops if robot.loops[n]]
        else:
            loops = [loop_name]
        channels = [c for n in loops for c in config.loops[n].channels]
        box = {c: config.loops[n].box[controller] for n in loops for c in config.loops[n].channels}
        self.space = SearchSpace(self.defaults, tuple(channels), box)
        self.indices = list(range(s.trials))
        self.groups = {n: tuple(robot.loops[n]) for n in ("position", "attitude", "arm")}
        m = self.base.mission
        self.timeline = {"duration": self.base.n_steps * self.base.dt, "grasp": self.base.grasp_time,
                         "release": self.base.release_time,
                         "bounds": {"grasp_distance_m": m["grasp_tolerance"], "release_distance_m": m["drop_radius"],
                                    "landing_height_error_m": m["landing_tolerance"],
                                    "landing_speed_m_s": m["landing_speed"], "max_tilt_deg": m["max_tilt_deg"]}}

    def rows_of_gains(self, gain_sets: list) -> list[list[dict]]:
        """Every gain set's ``K`` trial rows (:func:`uar_pin.scenario.trials.fly_trials`), gain set by gain set."""
        from ..scenario.trials import fly_trials

        pairs = [(g, i) for g in gain_sets for i in self.indices]
        rows = []
        for a in range(0, len(pairs), self.settings.batch):
            chunk = pairs[a:a + self.settings.batch]
            rows += fly_trials(self.kind, [i for _, i in chunk], self.mc, gains=[g for g, _ in chunk],
                               setup=self.setup)
        k = len(self.indices)
        return [rows[b * k:(b + 1) * k] for b in range(len(gain_sets))]

    def cost_of_rows(self, rows: list[dict]) -> dict:
        """The cost of one gain set from its trial rows: ``{"cost", "scores", "failed", "successes",
        "rmse_median"}`` (``failed``: criteria failed per trial; ``rmse_median``: m, x, y, z over the trials)."""
        scores = [trial_score(r, len(self.indices), self.timeline, self.groups, self.settings) for r in rows]
        return {"cost": float(np.mean(scores)), "scores": scores, "failed": [list(r["failed"]) for r in rows],
                "successes": int(sum(r["success"] for r in rows)),
                "rmse_median": {c: float(np.median([r["rmse"][c] for r in rows])) for c in ("x", "y", "z")}}

    def cost_of_gains(self, gain_sets: list) -> list[dict]:
        """:meth:`cost_of_rows` of each gain set (list of :class:`CascadeGains`), flown as batches."""
        return [self.cost_of_rows(r) for r in self.rows_of_gains(gain_sets)]

    def evaluate(self, U: np.ndarray) -> np.ndarray:
        """Costs (b,) of unit-cube points ``U`` (b, D); always finite."""
        U = np.atleast_2d(np.asarray(U, dtype=float))
        return np.array([r["cost"] for r in self.cost_of_gains([self.space.gains(u) for u in U])])

    def evaluate_gains(self, gains: CascadeGains) -> dict:
        """Cost and its terms (:meth:`cost_of_rows`) of one full gain set."""
        return self.cost_of_gains([gains])[0]

    def describe(self) -> dict:
        """What the cost flies, for ``tuning.json``."""
        s = self.settings
        return {"cost": "mission", "mission": self.mc["mission"] or "<built-in>", "conditions": self.base.conditions.name,
                "trials": s.trials, "trial_seed": s.trial_seed, "criteria": list(CRITERIA),
                "position_scale_m": s.position_scale, "angle_scale_deg": math.degrees(s.angle_scale),
                "attitude_weight": s.attitude_weight, "arm_weight": s.arm_weight, "margin_weight": s.margin_weight,
                "timeline_s": self.timeline,
                "draws": {k: self.mc[k] for k in ("mass_scale", "inertia_scale", "payload_mass", "gusts",
                                                  "gust_force", "gust_duration")}}


def mission_problem(loop_name: str, controller: str, config: TuningConfig, robot) -> MissionProblem:
    """The mission cost's problem for ``loop_name`` (a loop, or ``"all"``) and ``controller``; bad mission files,
    profiles or Monte-Carlo configs are refused here, before any flight."""
    if loop_name != ALL_LOOPS and loop_name not in robot.loops:
        raise TuningError(f"loop = {loop_name!r}: expected one of {[*robot.loops, ALL_LOOPS]}")
    return MissionProblem(loop_name, controller, config, robot)
