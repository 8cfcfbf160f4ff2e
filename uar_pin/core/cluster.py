"""A Dask distributed cluster for the batches of a job (``--scheduler ADDRESS``): connecting, in one place.

``uar montecarlo`` and ``uar tune`` both send their batches of compiled rollouts to a cluster when given a
scheduler's address; both connect through :func:`connect`, so a wrong address is the same one line, with
the same wait, for either. ``distributed`` is an optional dependency (the ``cluster`` extra); it is imported
only when a scheduler is asked for.
"""

from __future__ import annotations

from .errors import UarError

__all__ = ["SCHEDULER_TIMEOUT", "connect"]

SCHEDULER_TIMEOUT = 10.0   # s: how long a --scheduler address may take to answer before it is an error


def connect(scheduler: str, timeout: float | None = None, error: type[UarError] = UarError):
    """A ``distributed.Client`` of ``scheduler``, or ``error`` in one line within ``timeout`` s
    (:data:`SCHEDULER_TIMEOUT`) when none answers.

    Parameters
    ----------
    scheduler : str
        The scheduler's address (``tcp://host:port``).
    timeout : float, optional
        s; default :data:`SCHEDULER_TIMEOUT`.
    error : type
        The :class:`~uar_pin.core.errors.UarError` subclass of the calling job (its callers catch that).
    """
    from distributed import Client

    timeout = SCHEDULER_TIMEOUT if timeout is None else float(timeout)
    try:
        return Client(scheduler, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        raise error(f"--scheduler = {scheduler!r}: no Dask scheduler answered within {timeout:g} s "
                    f"({type(exc).__name__}): expected the address of a running scheduler") from None
