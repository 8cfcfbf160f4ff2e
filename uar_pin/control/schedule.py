"""The loop-update rule of the multi-rate cascade: which loops run at a plant step.

The cascade is clocked at the plant step ``dt``; its state holds a step
counter ``c`` that counts plant steps modulo ``position_divider`` (``c = k mod
position_divider`` at plant step ``k`` after ``init``, an exact small integer).
At a step with counter ``c`` the cascade runs case

* 0 -- **position + attitude**: ``c == 0``; the position loop (x, y, z), then
  the attitude and arm loops and the allocation;
* 1 -- **attitude**: ``c mod attitude_divider == 0`` (and ``c != 0``); the
  attitude and arm loops and the allocation, the tilt references held;
* 2 -- **hold**: otherwise; every command held (zero-order hold).

So the position loop runs every ``position_divider`` plant steps and the
attitude and arm loops every ``attitude_divider`` (a divisor of
``position_divider``). This module is the one definition of that rule; it is
written out in the three forms its users need -- a CasADi expression
(:meth:`LoopSchedule.case_index`: ``Cascade.step`` and the compiled closed
loop), NumPy (:meth:`LoopSchedule.case_index_numpy`: the float32 replay of the
embedded build) and C99 statements (:meth:`LoopSchedule.case_index_c`: the
embedded library's ``uar_ctrl_step``) -- which agree on every counter value
(``tests/control/test_schedule.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .gains import GainsError

__all__ = ["LoopSchedule", "CASES"]

CASES = ("position", "attitude", "hold")   # case index -> the update that runs (module docstring)


@dataclass(frozen=True)
class LoopSchedule:
    """Which loops run at a plant step, from the step counter and the two dividers.

    Attributes
    ----------
    attitude_divider : int
        The attitude and arm loops run every that many plant steps (>= 1).
    position_divider : int
        The position loop runs every that many plant steps; a multiple of
        ``attitude_divider``. The step counter runs over ``0 ..
        position_divider - 1``.

    Raises
    ------
    GainsError
        A divider that is not a positive integer, or a ``position_divider``
        that is not a multiple of ``attitude_divider``.
    """

    attitude_divider: int
    position_divider: int

    def __post_init__(self):
        for name in ("attitude_divider", "position_divider"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise GainsError(f"{name} = {value!r}: expected a positive integer")
        if self.position_divider % self.attitude_divider:
            raise GainsError(f"position_divider = {self.position_divider}: expected a multiple of "
                             f"attitude_divider = {self.attitude_divider}")

    @classmethod
    def of(cls, options) -> "LoopSchedule":
        """The schedule of anything with ``attitude_divider`` and ``position_divider`` (``CascadeOptions``)."""
        return cls(int(options.attitude_divider), int(options.position_divider))

    def counter(self, step):
        """Counter value at plant step ``step`` (int or integer array, >= 0) after ``init``: ``step mod
        position_divider`` (NumPy, same shape)."""
        return np.mod(step, self.position_divider)

    def case_index(self, counter):
        """Case index (0 position + attitude, 1 attitude, 2 hold) as a CasADi expression of ``counter``.

        Parameters
        ----------
        counter : casadi.SX, casadi.MX, casadi.DM or float
            The step counter, scalar: an exact integer in ``0 .. position_divider - 1``.

        Returns
        -------
        casadi expression, scalar, of the type of ``counter`` (DM for a float)
        """
        div = self.attitude_divider
        return ca.if_else(counter < 0.5, 0, ca.if_else(ca.fmod(counter, div) < 0.5, 1, 2))

    def case_index_numpy(self, counter) -> np.ndarray:
        """Case index (0, 1, 2; int array of the shape of ``counter``) of counter values, NumPy.

        The same arithmetic as :meth:`case_index` (``counter < 0.5``, ``fmod(counter, attitude_divider) < 0.5``),
        element-wise; ``counter`` is a float or integer array.
        """
        c = np.asarray(counter, dtype=float)
        return np.where(c < 0.5, 0, np.where(np.fmod(c, self.attitude_divider) < 0.5, 1, 2)).astype(int)

    def case_index_c(self, counter: str = "counter", result: str = "which", real: str = "UAR_R",
                     divider: str | None = None) -> str:
        """The rule as C99 statements: two lines, no indentation, that declare ``unsigned k`` and assign
        ``result``.

        Parameters
        ----------
        counter : str
            C expression of the counter (a ``real`` value holding an exact integer).
        result : str
            An ``unsigned`` lvalue: set to 0 (position + attitude), 1 (attitude) or 2 (hold).
        real : str
            Function-like macro or cast that makes a real constant (``UAR_R(0.5)``).
        divider : str, optional
            C expression of the attitude divider, ``unsigned`` (default: the literal, e.g. ``2u``; the
            embedded library passes its ``UAR_CTRL_ATTITUDE_DIVIDER`` macro).

        Returns
        -------
        str
            ``unsigned k = ...;`` and ``result = ...;``, one per line. ``k`` rounds the counter to the
            nearest integer, so for integer counters this is :meth:`case_index` exactly.
        """
        div = divider if divider is not None else f"{self.attitude_divider}u"
        return (f"unsigned k = (unsigned)({counter} + {real}(0.5));\n"
                f"{result} = ({counter} < {real}(0.5)) ? 0u : ((k % {div}) == 0u ? 1u : 2u);")
