"""Run one piece of work in a forked copy of the process while the process does another (the second core).

The mission draws a dozen matplotlib figures and compresses its trajectory after the flight: all of it
single-threaded Python, independent, and reading only what the flight left in memory. :func:`alongside`
forks the process (the child sees every array as it is, nothing is pickled) and lets the child draw one
half while the parent goes on with the other; leaving the ``with`` block waits for the child and raises
its exception in the parent, so a failure reads as if the work had run in line.

Where the operating system has no ``fork`` (Windows) or the machine has one core, the work runs in line,
in the parent, when the ``with`` block ends: the same outputs, one after the other.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import traceback

__all__ = ["alongside", "can_fork"]


def can_fork() -> bool:
    """Whether :func:`alongside` runs its work in a forked child (``fork`` exists and there are two cores)."""
    return "fork" in multiprocessing.get_all_start_methods() and (os.cpu_count() or 1) > 1


def _child(work, conn) -> None:
    try:
        work()
    except BaseException as exc:                        # noqa: BLE001 -- every failure goes back to the parent
        text = traceback.format_exc()
        try:
            conn.send((exc, text))
        except Exception:                               # an exception that does not pickle: its text
            conn.send((RuntimeError(text.strip().splitlines()[-1]), text))
        raise SystemExit(1)
    conn.send(None)


@contextlib.contextmanager
def alongside(work, what: str = "the work"):
    """Run ``work()`` (no arguments) in a forked child during the ``with`` block; re-raise its exception.

    Parameters
    ----------
    work : callable
        What the child does; its return value is dropped (it writes files).
    what : str
        Named in the error when the child dies without a word (killed, out of memory).
    """
    if not can_fork():
        yield
        work()
        return
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_child, args=(work, send), daemon=True)
    child.start()
    send.close()
    try:
        yield
    finally:                                            # the child is waited for, whatever the block did
        try:
            outcome = receive.recv()                    # None, or (exception, traceback text)
        except EOFError:                                # it died without a word
            outcome = (RuntimeError(f"{what} stopped (in a forked process) without an answer"), "")
        child.join()
        receive.close()
    if outcome is not None:
        raise outcome[0] from (ChildTraceback(outcome[1]) if outcome[1] else None)


class ChildTraceback(Exception):
    """The traceback of an exception raised in the child, as text (the cause of the one raised again)."""
