"""What a tuning run found: :class:`TuningResult` (its own module, so that the run and its figures share it)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..control.gains import CascadeGains
from .cost import TuningProblem

__all__ = ["TuningResult"]


@dataclass
class TuningResult:
    """What :func:`run_tuning` found (also written to ``tuning.json``)."""

    loop: str
    controller: str
    optimizer: str
    seed: int
    budget: int
    gains: CascadeGains
    best_cost: float
    default_cost: float
    best_point: np.ndarray
    values: dict
    history: dict          # per cycle: "cycle", "evaluations", "best_cost", "best_point"
    evaluations: int
    cycles: int
    wall_time: float
    finished: bool
    interrupted: bool = False
    paths: list = field(default_factory=list)
    problem: TuningProblem | None = field(default=None, repr=False)   # or a MissionProblem (cost "mission")
    cost: str = "step"     # "step" (Eq. 41) or "mission" (uar_pin.tuning.mission_cost)

    def best_values_per_cycle(self) -> dict:
        """Best gains after every cycle, in their units: ``{"roll.wc": [...], ...}`` (parameter evolution)."""
        out = {}
        for u in self.history["best_point"]:
            for c, vals in self.problem.space.values(np.asarray(u)).items():
                for k, v in vals.items():
                    out.setdefault(f"{c}.{k}", []).append(v)
        return out
