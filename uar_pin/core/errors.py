"""One base class for every error a user can cause.

A :class:`UarError` is a bad input -- a file, a field, a value, an option --
and its message says which, and what was expected, in one line:
``FILE: key = value: expected ...``. The ``uar`` command catches this class
alone and prints the message; any other exception is a bug and shows as one
(with its traceback).

Each layer keeps its own subclass (``ParameterError``, ``ModelError``,
``GainsError``, ...) so that callers can catch one kind, and every subclass
is also a ``ValueError`` (it is a bad value) -- except where noted.
"""

from __future__ import annotations

__all__ = ["UarError"]


class UarError(ValueError):
    """A bad input the user can fix; the message names the file, the field, the value and what was expected."""
