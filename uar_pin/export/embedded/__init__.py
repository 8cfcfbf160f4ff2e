"""Embedded reference build of the controller: a self-contained C99 library for a flight controller.

``write_embedded(out_dir, kind="ladrc", precision="double" | "float")`` writes

* ``uar_ctrl_casadi.c`` / ``.h`` -- CasADi's C for the *same* functions the
  Python controller and the simulator use: the three cases of
  :attr:`uar_pin.control.cascade.Cascade.cases` (position + attitude update,
  attitude update, hold) and :attr:`Cascade.init`, renamed
  ``uar_ctrl_cg_position``, ``_attitude``, ``_hold``, ``_init`` (a rename
  only: the generated bodies are those of the original functions);
* ``uar_ctrl_gains.c`` -- the parameter vector ``p = cascade.params(gains)``,
  computed here in Python, as a ``const`` struct, one commented line per
  channel;
* ``uar_ctrl.h`` / ``uar_ctrl.c`` -- the hand-written wrapper (the templates
  ``templates/uar_ctrl.h.in``, ``uar_ctrl.c.in``): a context struct with every
  array sized at generation, input validation, the case selection of
  :attr:`Cascade.step` (the rule of :class:`uar_pin.control.schedule.LoopSchedule`),
  and the fault rule;
* ``Makefile`` -- host and Cortex-M builds of ``libuar_ctrl.a`` with
  ``-std=c99 -pedantic -Wall -Wextra -Werror`` (``templates/Makefile.in``).

No ``malloc``, no recursion, no VLAs (``-Wvla``), no mutable static data (the
library's ``.data`` and ``.bss`` are empty; the embedded test checks it).

**Faults.** A step whose inputs are unusable -- a NaN or infinite entry of
``y`` or ``r``, a non-finite ``horizontal``, or a ``dt`` that is not finite,
not positive or outside ``tick * (1 +- 0.1)`` -- or whose update produced a
non-finite number, is rejected as a whole: the controller state is kept
(the step counter included: the tick is skipped as if it had not happened),
the outputs are the last valid thrusts and torques, and the returned status
has one bit per fault kind (:data:`STATUS_BITS`). Finiteness is tested on the
bit pattern, so it holds under ``-ffinite-math-only`` too.

Modules, one concept each:

==================  ==========================================================================================
``library``         :func:`write_embedded`, :func:`embedded_functions`, the status bits and targets
``postprocess``     CasADi's C made warning-free and, for ``float``, single precision throughout
``render``          the one renderer of the templates (package data ``templates/*.in``)
``trace``           :func:`write_trace` and the replay harness (package data ``harness/``: harness, start-up,
                    linker script, footprint program)
``rounding``        :class:`RoundingModel`, :func:`rounding_ensemble`: the float build's error bound by
                    discrete stochastic arithmetic (``tests/export/test_embedded.py``)
==================  ==========================================================================================

Everything the library needs at run time is package data, found with :mod:`importlib.resources`.

May import: ``uar_pin.scenario`` and everything below it, as ``uar_pin.export`` (it uses ``control`` and ``robot``).
"""

from .library import (CASE_SHIFT, DT_TOLERANCE, FAULT_MASK, PRECISIONS, SOURCES, STATUS_BITS, TARGETS,
                      embedded_functions, write_embedded)
from .rounding import RoundingModel, rounding_ensemble
from .trace import HARNESS_DIR, HARNESS_FILES, copy_harness, write_trace

__all__ = ["write_embedded", "embedded_functions", "write_trace", "RoundingModel", "rounding_ensemble",
           "STATUS_BITS", "FAULT_MASK", "CASE_SHIFT", "PRECISIONS", "DT_TOLERANCE", "TARGETS", "SOURCES",
           "HARNESS_DIR", "HARNESS_FILES", "copy_harness"]
