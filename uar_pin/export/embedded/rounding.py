"""The float build's error bound: the cascade's operation sequence replayed under discrete stochastic arithmetic.

:class:`RoundingModel` runs a CasADi function's SX algorithm -- the very operation sequence CasADi writes as C,
one rounding per statement -- at float32 with every inexact operation rounded up or down at random (the
CESTAC method of Vignes, as in CADNA); :func:`rounding_ensemble` replays a recorded trace through the cascade
that way, giving possible float32 runs of the embedded controller. ``tests/export/test_embedded.py`` derives
the float build's tolerance from them.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from ...control.cascade import Cascade
from ...control.schedule import LoopSchedule

__all__ = ["RoundingModel", "rounding_ensemble"]

_EXACT = {"OP_NEG": "(-{0})", "OP_FABS": "np.abs({0})", "OP_TWICE": "(2.0 * {0})", "OP_LT": "1.0 * ({0} < {1})",
          "OP_LE": "1.0 * ({0} <= {1})", "OP_EQ": "1.0 * ({0} == {1})", "OP_NE": "1.0 * ({0} != {1})",
          "OP_NOT": "1.0 * ({0} == 0)", "OP_AND": "1.0 * (({0} != 0) & ({1} != 0))",
          "OP_OR": "1.0 * (({0} != 0) | ({1} != 0))", "OP_IF_ELSE_ZERO": "np.where({0} != 0, {1}, 0.0)",
          "OP_FMOD": "np.fmod({0}, {1})", "OP_ASSIGN": "(1.0 * {0})", "OP_FLOOR": "np.floor({0})",
          "OP_CEIL": "np.ceil({0})"}
_ROUNDED = {"OP_ADD": "({0} + {1})", "OP_SUB": "({0} - {1})", "OP_MUL": "({0} * {1})", "OP_DIV": "({0} / {1})",
            "OP_SQ": "({0} * {0})", "OP_SQRT": "np.sqrt({0})", "OP_COS": "np.cos({0})", "OP_SIN": "np.sin({0})",
            "OP_TAN": "np.tan({0})", "OP_EXP": "np.exp({0})", "OP_LOG": "np.log({0})",
            "OP_ATAN2": "np.arctan2({0}, {1})"}


class RoundingModel:
    """``f``'s SX algorithm -- the operation sequence CasADi writes as C, one rounding per statement -- run with
    discrete stochastic arithmetic at float32 (the CESTAC method of Vignes, as in CADNA): every value is a
    float32; every operation whose exact result is not a float32 is rounded up or down at random (a given
    ``s_i = +-1`` per operation and run) instead of to nearest, so it errs by up to 1 ulp (round to nearest: up
    to 1/2 ulp; libm functions: within 1 ulp); exact results stay exact (``x + 0``, comparisons, selections,
    ``fmod``, negation). Operations are evaluated in double and then rounded to float32, which is the float32
    result for + - * and, to within 2^-53 of the exact value, for / and the libm functions.

    Called on float32-valued inputs of shape ``(n_i, K)`` and signs ``s`` of shape ``(n_rounded, K)``: K runs.
    """

    def __init__(self, f: ca.Function):
        names = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}
        tiny = float(np.finfo(np.float32).tiny)
        self.n_out = [f.nnz_out(i) for i in range(f.n_out())]
        lines = [f"def run({', '.join(f'I{i}' for i in range(f.n_in()))}, S, O, _r):"]
        n_rounded = 0
        for k in range(f.n_instructions()):
            name = names.get(f.instruction_id(k), str(f.instruction_id(k)))
            i_in, i_out = f.instruction_input(k), f.instruction_output(k)
            w = [f"w{j}" for j in i_in]
            if name == "OP_INPUT":
                lines.append(f"    w{i_out[0]} = I{i_in[0]}[{i_in[1]}]")
            elif name == "OP_OUTPUT":
                lines.append(f"    O[{i_out[0]}][{i_out[1]}] = w{i_out[0] * 0 + i_in[0]}")
            elif name == "OP_CONST":
                c = f.instruction_constant(k)
                rc = float(np.float32(c))
                lines.append(f"    w{i_out[0]} = {tiny if (c > 0 and rc < tiny) else rc!r}")
            elif name in _EXACT:
                lines.append(f"    w{i_out[0]} = {_EXACT[name].format(*w)}")
            elif name in _ROUNDED:
                lines.append(f"    w{i_out[0]} = _r({_ROUNDED[name].format(*w)}, S[{n_rounded}])")
                n_rounded += 1
            else:
                raise ValueError(f"{f.name()}: operation {name} has no rounding rule in uar_pin.export.embedded")
        scope = {"np": np}
        exec(compile("\n".join(lines), f"<rounding model of {f.name()}>", "exec"), scope)  # noqa: S102
        self._run = scope["run"]
        self.n_rounded = n_rounded

    @staticmethod
    def _round(v, s):
        v = np.asarray(v, dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):
            f = v.astype(np.float32)
            near = f.astype(float)
            err = v - near
            other = np.nextafter(f, np.where(err > 0, np.float32(np.inf), np.float32(-np.inf))).astype(float)
        return np.where(s * err > 0, other, near)

    def __call__(self, *inputs, s):
        K = s.shape[1]
        out = [np.zeros((n, K)) for n in self.n_out]
        self._run(*[np.broadcast_to(np.asarray(x, dtype=float).reshape(len(x), -1), (len(x), K))
                    for x in inputs], s, out, self._round)
        return out


def rounding_ensemble(cascade: Cascade, p, y0, Y, R, H, n_samples: int = 16, n_coherent: int = 16,
                      seed: int = 0) -> np.ndarray:
    """Replay a trace through the cascade under :class:`RoundingModel`: possible float32 runs of the controller.

    Inputs and parameters are rounded to float32 (as the embedded build receives them). The first
    ``n_samples`` runs draw the rounding directions afresh at every tick (rounding errors uncorrelated in
    time); the next ``n_coherent`` draw them once for the whole run (the same rounding at every tick: the worst
    case for errors that accumulate, as in the observers' disturbance estimates, whose LADRC loop has a pole at
    1). All runs go in one pass. The case of each tick is the loop-update rule's
    (:meth:`uar_pin.control.schedule.LoopSchedule.case_index_numpy`).

    Parameters
    ----------
    cascade : Cascade
        The controller (its :attr:`~Cascade.cases` and :attr:`~Cascade.init` are replayed).
    p : array_like (N_PARAM,)
        Parameter vector, ``cascade.parameters(gains)``.
    y0 : array_like (channels,)
        Measurement at initialisation (m, rad), one per channel of the cascade.
    Y, R, H : array_like (n, channels), (n, nr), (n,)
        Measurement, ``r`` input and horizontal flag of every tick (as :func:`uar_pin.export.embedded.write_trace`).
    n_samples, n_coherent : int
        Runs with rounding directions drawn every tick, and once per run.
    seed : int
        Seed of the generator of the rounding directions.

    Returns
    -------
    ndarray (n_samples + n_coherent, n, 1 + 6 + 2 + 24)
        Per tick: saturated flag, thrust, torque, observer states -- the harness's columns.
    """
    rnd = lambda a: np.asarray(a, dtype=float).astype(np.float32).astype(float)  # noqa: E731
    rng = np.random.default_rng(seed)
    K = n_samples + n_coherent
    models = [RoundingModel(f) for f in cascade.cases]
    init = RoundingModel(cascade.init)
    p32, y032 = rnd(p), rnd(y0)
    Y, R, H = rnd(Y), rnd(R), rnd(np.ravel(H))

    def signs(m, k):
        return rng.choice((-1.0, 1.0), size=(m.n_rounded, k))

    (xc,) = init(y032, p32, s=signs(init, K))
    fixed = [signs(m, n_coherent) for m in models]
    schedule = LoopSchedule.of(cascade.options)
    cnt = cascade.index["counter"].start
    obs = cascade.index["obs"]
    out = np.empty((K, Y.shape[0], 33))
    for t in range(Y.shape[0]):
        which = int(schedule.case_index_numpy(xc[cnt, 0]))
        m = models[which]
        xc, f, tau, sat = m(xc, Y[t], R[t], [H[t]], p32, s=np.hstack([signs(m, n_samples), fixed[which]]))
        out[:, t, 0] = sat[0]
        out[:, t, 1:7] = f.T
        out[:, t, 7:9] = tau.T
        out[:, t, 9:33] = xc[obs].T
    return out
