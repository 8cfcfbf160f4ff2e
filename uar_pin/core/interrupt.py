"""Ctrl-C that must not be lost: a request the long jobs check between their units of work.

Python answers Ctrl-C by raising ``KeyboardInterrupt`` wherever the main thread is. When that is inside
CasADi's argument conversion (its SWIG layer tries one overload after another and clears the error of a failed
attempt), the exception is swallowed and the program runs on as if nothing had happened: measured, one
``uar tune`` interrupted at start-up in ~1 of 30 tries ran its whole budget and exited 0. So the command line's
handler also records the request here (:func:`request`), the jobs call :func:`check` after every unit of work
they have saved (a tuning cycle, a Monte-Carlo batch), and the command line reports an interrupted run even when
the work got to its end.

May import: the standard library only.
"""

from __future__ import annotations

__all__ = ["request", "requested", "clear", "check"]

_STATE = {"requested": False}


def request() -> None:
    """Record a Ctrl-C (the command line's SIGINT handler calls this before it raises ``KeyboardInterrupt``)."""
    _STATE["requested"] = True


def requested() -> bool:
    """Whether Ctrl-C was pressed since the last :func:`clear`."""
    return _STATE["requested"]


def clear() -> None:
    """Forget a request (the end of a command; tests that run several commands in one process)."""
    _STATE["requested"] = False


def check() -> None:
    """Raise ``KeyboardInterrupt`` if Ctrl-C was pressed: a job calls this once its last unit of work is saved."""
    if _STATE["requested"]:
        raise KeyboardInterrupt
