"""Run one piece of work in a forked copy of the process while the process does another (the second core).

The mission draws a dozen matplotlib figures and compresses its trajectory after the flight: all of it
single-threaded Python, independent, and reading only what the flight left in memory. :func:`alongside`
forks the process (the child sees every array as it is, nothing is pickled) and lets the child draw one
half while the parent goes on with the other; leaving the ``with`` block waits for the child and raises
its exception in the parent, so a failure reads as if the work had run in line.

Drawing needs matplotlib, and matplotlib needs about half a second to import and to draw its first figure
(fonts, the PNG writer): work that does not depend on the flight. :class:`Worker` forks a process *before*
the flight, lets it make itself ready on the other core while this one builds the closed loop and flies, and
then runs the calls it is sent (their arguments pickled: the flight's arrays, nothing compiled); a call may
split itself further with :func:`alongside`, whose children start warm.

Where the operating system has no ``fork`` (Windows) or the machine has one core, the work runs in line,
in the parent, when the ``with`` block ends: the same outputs, one after the other.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import threading
import traceback

__all__ = ["alongside", "can_fork", "Worker", "ChildTraceback"]


def can_fork() -> bool:
    """Whether :func:`alongside` runs its work in a forked child (``fork`` exists and there are two cores)."""
    return "fork" in multiprocessing.get_all_start_methods() and (os.cpu_count() or 1) > 1


def _failure(exc: BaseException) -> tuple:
    """``(exception, traceback text)`` of the exception being handled, the exception replaced by a
    RuntimeError of its last line when it does not pickle (what goes back to the parent)."""
    import pickle

    text = traceback.format_exc()
    try:
        pickle.dumps(exc)
    except Exception:                                   # an exception that does not pickle: its text
        exc = RuntimeError(text.strip().splitlines()[-1])
    return exc, text


def _child(work, conn) -> None:
    try:
        work()
    except BaseException as exc:                        # noqa: BLE001 -- every failure goes back to the parent
        conn.send(_failure(exc))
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


def _serve(prepare, jobs, answers) -> None:
    """The worker's loop: ``prepare()`` (and the steps of the iterator it returns, while no call is waiting),
    then each call received, one answer (None or a failure) per call; a failed ``prepare`` is every call's
    answer. Ends at ``None`` or when the parent's end of the pipe closes."""
    broken = None
    try:
        ahead = prepare() if prepare is not None else None
        for _ in ahead if ahead is not None else ():
            if jobs.poll():                             # a call is waiting: it goes first, the rest is dropped
                break
    except BaseException as exc:                        # noqa: BLE001 -- it goes back with the first call
        broken = _failure(exc)
    while True:
        try:
            call = jobs.recv()
        except EOFError:
            break
        if call is None:
            break
        if broken is not None:
            answers.send(broken)
            continue
        try:
            call()
            answers.send(None)
        except BaseException as exc:                    # noqa: BLE001
            answers.send(_failure(exc))
    answers.close()


def _send(conn, payload: bytes) -> None:
    """Write ``payload`` to ``conn``; a worker that died meanwhile is reported by :meth:`Worker.close`."""
    try:
        conn.send_bytes(payload)
    except OSError:                                     # BrokenPipeError: no one reads any more
        pass


class Worker:
    """A forked process that makes itself ready now and runs the calls it is sent later, one after the other.

    ``with Worker(prepare, what) as worker: ... worker.submit(call) ...``: the process is forked when the
    object is made (before the work whose results it will be sent, so that ``prepare`` -- imports, a first
    draw -- runs on the other core meanwhile); :meth:`submit` pickles ``call`` (a module-level function, e.g.
    in a :func:`functools.partial`, with its arguments) and hands it over without waiting for the worker;
    leaving the ``with`` block waits for every call and raises the first failure in the parent (the
    exception the call raised, its traceback text as the cause), or a RuntimeError naming ``what`` when the
    worker died without a word. A failed ``prepare`` fails every call with its exception. An exception in
    the block wins, after the calls already sent have finished (no file is left half written).

    Where :func:`can_fork` is False, ``prepare`` and the calls run in line, in the parent, when the block ends
    (the iterator it returns is dropped: it could only make the calls faster).

    Parameters
    ----------
    prepare : callable, optional
        Run first in the worker (no arguments). It may return an iterator of optional steps (work that makes
        the calls faster, e.g. figures made ahead): the worker runs them one by one until a call arrives, and
        drops the rest.
    what : str
        What the calls do, named in the error of a worker that stopped without an answer.
    """

    def __init__(self, prepare=None, what: str = "the work"):
        self.what = what
        self._prepare = prepare
        self._calls: list = []                          # in line: the calls, run when the block ends
        self._sent = 0
        self._sender: threading.Thread | None = None
        self._process = None
        if not can_fork():
            return
        ctx = multiprocessing.get_context("fork")
        jobs, self._jobs = ctx.Pipe(duplex=False)
        self._answers, answers = ctx.Pipe(duplex=False)
        self._process = ctx.Process(target=_serve, args=(prepare, jobs, answers), name=f"worker: {what}")
        # not a daemon: its calls fork children of their own (alongside); the with block always ends it
        self._process.start()
        jobs.close()
        answers.close()

    def __enter__(self) -> "Worker":
        return self

    def submit(self, call) -> None:
        """Send ``call()`` (no arguments, picklable) to the worker; return at once (the bytes go from a thread)."""
        if self._process is None:
            self._calls.append(call)
            return
        from multiprocessing.reduction import ForkingPickler

        payload = bytes(ForkingPickler.dumps(call))     # pickled here: an error names the call, in the parent
        if self._sender is not None:
            self._sender.join()                         # one message after the other on the pipe
        self._sender = threading.Thread(target=_send, args=(self._jobs, payload), daemon=True,
                                        name=f"send to {self.what}")
        self._sender.start()
        self._sent += 1

    def close(self) -> None:
        """Wait for every call sent; raise the first failure (see the class docstring)."""
        if self._process is None:
            calls, self._calls = self._calls, []
            if calls and self._prepare is not None:
                self._prepare()
            for call in calls:
                call()
            return
        if self._sent == 0:                             # nothing to wait for: it only made itself ready
            self._process.terminate()
            self._process.join()
            self._jobs.close()
            self._answers.close()
            return
        failure = None
        try:
            if self._sender is not None:
                self._sender.join()
            try:
                self._jobs.send(None)                   # no more calls
            except (BrokenPipeError, OSError):          # it died already: the answers below say so
                pass
            self._jobs.close()
            for _ in range(self._sent):
                try:
                    outcome = self._answers.recv()
                except EOFError:
                    outcome = (RuntimeError(f"{self.what} stopped (in a forked process) without an answer"), "")
                if outcome is not None and failure is None:
                    failure = outcome
                if isinstance(outcome, tuple) and not outcome[1]:
                    break                               # the pipe is gone: no more answers to wait for
        finally:
            self._process.join()
            self._answers.close()
            self._sent = 0
        if failure is not None:
            exc = failure[0]
            if hasattr(exc, "add_note"):                # Python >= 3.11: the traceback says where it happened
                exc.add_note(f"(raised in the forked process {self.what})")
            raise exc from (ChildTraceback(failure[1]) if failure[1] else None)

    def __exit__(self, kind, exc, tb) -> None:
        if kind is None:
            self.close()
            return
        try:                                            # the block's exception wins: wait, then let it go on
            self.close()
        except BaseException:                           # noqa: BLE001
            pass
