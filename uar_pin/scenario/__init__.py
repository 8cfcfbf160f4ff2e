"""Scenarios: the scenario file and its validation (``spec``), its closed-loop inputs (``inputs``),
flight conditions (``conditions``: the ``--conditions`` profiles and the series they draw),
reference trajectories (``trajectory``: Table 4 cubics, minimum-jerk moves), running one on the
closed loop (``run``), metrics (``metrics``: RMSE, ITAE, settling, overshoot), when a run lost control
(``health``), a run's metrics and verdict accumulated inside the compiled rollout (``summary``: the Monte-Carlo
trials, no trajectory kept), campaign statistics (``stats``: Wilson intervals, McNemar and Wilcoxon paired
tests), figures (``figures``), the 3D
replay page (``replay3d``: Pinocchio's MeshCat visualizer, one self-contained HTML file), the run's report
(``report``: report.md and a self-contained report.html), the pick-and-place mission and its success criteria
(``mission``) and a Monte-Carlo trial of it (``trials``: its draws, flying a batch of trials).

May import: ``uar_pin.sim`` and everything below it.
"""

from ..core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "Scenario": ".spec", "load_scenario": ".spec", "parse_scenario": ".spec", "ScenarioError": ".spec",
    "load_conditions": ".conditions", "Conditions": ".conditions",
    "run_scenario": ".run", "write_outputs": ".run", "scenario_metrics": ".metrics",
    "write_replay": ".replay3d", "write_run_replay": ".replay3d", "Report": ".report",
    "mission_scenario": ".mission", "evaluate_mission": ".mission", "fly_trials": ".trials",
})
