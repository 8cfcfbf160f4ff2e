"""Reading and checking the TOML files a user writes: one reader, one checker.

Every file the toolkit reads from a user -- vehicle parameters, gains, a
scenario or mission, a tuning config, a Monte-Carlo config -- goes through
:func:`read_toml` (or :func:`parse_toml` for text in hand) and is checked with a
:class:`Checker`. A problem ends in one line, raised as the caller's subclass of
:class:`~uar_pin.core.errors.UarError`::

    FILE: key = value: expected ...

Unknown keys are errors (a typo never becomes a silent default), numbers are
finite unless a time may be ``inf``, and ranges say whether their ends are
included: ``(0, 1)``, ``[0, 1]``, ``> 0``, ``>= 0``.

Naming keys. A caller names each value as the user would find it in the file:
``sim.duration``, ``reference.steps[0].time`` (dotted), or ``[roll] wo`` (a key
of the section ``[roll]``). :meth:`Checker.keys` names the keys of a table
``where`` the same way: ``where.key`` when ``where`` is a dotted name,
``[where] key`` when ``where`` is written ``"[where]"``.
"""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path
from typing import Any, Callable, Iterable, NoReturn

from .errors import UarError

__all__ = ["read_text", "parse_toml", "read_toml", "range_phrase", "Checker"]


def read_text(path, what: str, error: type[UarError] = UarError, source: str | None = None) -> str:
    """The UTF-8 text of the file ``path``, or one line naming the file.

    Parameters
    ----------
    path : str, os.PathLike or importlib.resources.abc.Traversable
        File to read (a packaged resource works too).
    what : str
        What the file is, for the message: ``"gains file"`` gives
        ``FILE: cannot read the gains file: No such file or directory``.
    error : type of UarError
        The exception raised.
    source : str, optional
        Name of the file in the message; ``str(path)`` by default.

    Returns
    -------
    str
        The file's text.

    Raises
    ------
    UarError
        (as ``error``) Missing or unreadable file (a folder, no permission), or not UTF-8 text.
    """
    name = str(path) if source is None else source
    target = path if hasattr(path, "read_bytes") else Path(os.fspath(path))
    try:
        return target.read_bytes().decode("utf-8")
    except OSError as exc:
        raise error(f"{name}: cannot read the {what}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise error(f"{name}: cannot read the {what}: not UTF-8 text") from None


def parse_toml(text: str, source: str, error: type[UarError] = UarError) -> dict:
    """The table of TOML ``text``, or one line ``SOURCE: not valid TOML: ...`` (with line and column)."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from None


def read_toml(path, what: str, error: type[UarError] = UarError, source: str | None = None) -> dict:
    """The table of the TOML file ``path``: :func:`read_text`, then :func:`parse_toml`.

    Parameters
    ----------
    path : str, os.PathLike or Traversable
        TOML file.
    what : str
        What the file is (``"parameter file"``, ``"scenario"``, ...), for the message.
    error : type of UarError
        The exception raised.
    source : str, optional
        Name of the file in messages; ``str(path)`` by default.

    Returns
    -------
    dict
        The file's top-level table.

    Raises
    ------
    UarError
        (as ``error``) Unreadable file, not UTF-8, or not valid TOML; the message names the file.
    """
    name = str(path) if source is None else source
    return parse_toml(read_text(path, what, error, name), name, error)


def _g(x: float) -> str:
    return f"{x:g}"


def range_phrase(lo: float | None = None, hi: float | None = None, lo_open: bool = False, hi_open: bool = False,
                 noun: str = "a number", inf: bool = False) -> str:
    """What a number in a range is, in words: ``a number > 0``, ``a number in [0, 1)``, ``a finite number``.

    Parameters
    ----------
    lo, hi : float, optional
        Bounds (``None``: unbounded on that side).
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    noun : str
        What the value is (``"a number"``, ``"a value"``, ``"a weight"``).
    inf : bool
        Whether ``inf`` is also allowed (adds ``" (or inf)"``).
    """
    if lo is None and hi is None:
        return f"{noun} (or inf)" if inf else "a finite number" if noun == "a number" else noun
    if lo is not None and hi is not None:
        text = f"{noun} in {'(' if lo_open else '['}{_g(lo)}, {_g(hi)}{')' if hi_open else ']'}"
    elif lo is not None:
        text = f"{noun} {'>' if lo_open else '>='} {_g(lo)}"
    else:
        text = f"{noun} {'<' if hi_open else '<='} {_g(hi)}"
    return text + (" (or inf)" if inf else "")


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


class Checker:
    """Checks the values of one file, raising ``error`` with ``SOURCE: key = value: expected ...``.

    Every check takes the key as the user would find it (``sim.duration``,
    ``[roll] wo``), the raw value, and optionally ``expected``, the words
    after ``expected`` (each check has a default); it returns the value
    converted (``float``, ``int``, ``tuple``), or raises.

    Parameters
    ----------
    error : type of UarError
        The exception raised (``ScenarioError``, ``GainsError``, ...).
    source : str
        The file, first in every message; ``""`` for values not from a file (no prefix).

    Examples
    --------
    >>> chk = Checker(UarError, "s.toml")
    >>> chk.number("sim.dt", 0.001, lo=0.0, lo_open=True)
    0.001
    >>> chk.number("sim.dt", -1.0, lo=0.0, lo_open=True)
    Traceback (most recent call last):
    uar_pin.core.errors.UarError: s.toml: sim.dt = -1.0: expected a number > 0
    """

    def __init__(self, error: type[UarError], source: str):
        self.error = error
        self.source = source

    # -- raising ---------------------------------------------------------------------------------------------------
    def error_at(self, message: str) -> NoReturn:
        """Raise ``SOURCE: message`` (for rules that involve more than one key)."""
        raise self.error(f"{self.source}: {message}" if self.source else message)

    def fail(self, key: str, value: Any, expected: str) -> NoReturn:
        """Raise ``SOURCE: key = value: expected EXPECTED``."""
        self.error_at(f"{key} = {value!r}: expected {expected}")

    # -- structure -------------------------------------------------------------------------------------------------
    @staticmethod
    def name(where: str, key: str) -> str:
        """How key ``key`` of table ``where`` is named: ``where.key``, ``[where] key`` or ``key`` (module docstring)."""
        if not where:
            return key
        return f"{where} {key}" if where.startswith("[") else f"{where}.{key}"

    def keys(self, table: dict, allowed: Iterable[str], where: str = "", *, required: Iterable[str] = (),
             unknown: str = "key", section: str = "section",
             missing: Callable[[str], str] | None = None) -> dict:
        """Check that ``table`` holds only ``allowed`` keys and every ``required`` one; return it.

        Parameters
        ----------
        table : dict
            The table (already checked to be one, :meth:`table`).
        allowed : iterable of str
            Every key the table may hold, in the order the message lists them.
        where : str
            The table's name (``""``: the file's top level).
        required : iterable of str
            Keys that must be present.
        unknown, section : str
            What an unknown key is called (``"key"``, ``"key for ladrc"``); an unknown key holding a table
            is an unknown ``section`` (``"section"``, ``"channel"``) and is shown as ``[name]``.
        missing : callable, optional
            ``missing(key)``: what a missing key should have been (default: ``all of [required]``).

        Raises
        ------
        UarError
            (as the checker's error) ``SOURCE: [where] key = value: unknown key: expected one of [...]``,
            ``SOURCE: [name]: unknown section: expected one of [...]`` or
            ``SOURCE: where.key is missing: expected ...``.
        """
        allowed, required = list(allowed), list(required)
        extra = [k for k in table if k not in allowed]
        if extra:
            key = extra[0]
            value = table[key]
            if isinstance(value, dict):
                inner = where.strip("[]")
                self.error_at(f"[{f'{inner}.{key}' if inner else key}]: unknown {section}: expected one of {allowed}")
            self.error_at(f"{self.name(where, key)} = {value!r}: unknown {unknown}: expected one of {allowed}")
        for key in required:
            self.present(table, key, where, missing(key) if missing else f"all of {required}")
        return table

    def present(self, table: dict, key: str, where: str = "", expected: str = "a value") -> Any:
        """``table[key]``, or ``SOURCE: where.key is missing: expected EXPECTED``."""
        if key not in table:
            self.error_at(f"{self.name(where, key)} is missing: expected {expected}")
        return table[key]

    def table(self, key: str, value: Any, expected: str | None = None) -> dict:
        """``value`` if it is a table, else ``key = value: expected a table [key]``."""
        if not isinstance(value, dict):
            self.fail(key, value, expected or f"a table [{key}]")
        return value

    def tables(self, key: str, value: Any, *, nonempty: bool = False) -> list:
        """``value`` if it is a list of tables (``[[key]]`` entries; at least one when ``nonempty``)."""
        if not isinstance(value, list) or not all(isinstance(e, dict) for e in value) or (nonempty and not value):
            self.fail(key, value, f"at least one [[{key}]] table" if nonempty else f"[[{key}]] tables")
        return value

    # -- values ----------------------------------------------------------------------------------------------------
    def string(self, key: str, value: Any, expected: str | None = None) -> str:
        """``value`` if it is a string."""
        if not isinstance(value, str):
            self.fail(key, value, expected or "a string")
        return value

    def choice(self, key: str, value: Any, choices: Iterable, expected: str | None = None):
        """``value`` if it is one of ``choices``."""
        choices = list(choices)
        if not any(type(value) is type(c) and value == c for c in choices):    # True is not 1, nor 1.0 "1"
            self.fail(key, value, expected or f"one of {choices}")
        return value

    def boolean(self, key: str, value: Any, expected: str | None = None) -> bool:
        """``value`` if it is ``true`` or ``false``."""
        if not isinstance(value, bool):
            self.fail(key, value, expected or "true or false")
        return value

    def integer(self, key: str, value: Any, lo: int | None = None, hi: int | None = None,
                expected: str | None = None) -> int:
        """``value`` if it is an integer in ``[lo, hi]`` (a float such as ``2.0`` is not: a count is written as one)."""
        if (isinstance(value, bool) or not isinstance(value, int) or (lo is not None and value < lo)
                or (hi is not None and value > hi)):
            self.fail(key, value, expected or range_phrase(lo, hi, noun="an integer"))
        return int(value)

    def number(self, key: str, value: Any, *, lo: float | None = None, hi: float | None = None,
               lo_open: bool = False, hi_open: bool = False, inf: bool = False, expected: str | None = None) -> float:
        """``float(value)`` if it is a finite number in the range (``inf`` too when ``inf``; NaN never).

        Parameters
        ----------
        key : str
            The value's name.
        value : object
            The raw value (``true``/``false`` are not numbers).
        lo, hi : float, optional
            Bounds; ``lo_open``/``hi_open`` exclude them.
        inf : bool
            Accept ``+inf`` (a time that never comes: ``grasp_time = inf``).
        expected : str, optional
            The words after ``expected``; default :func:`range_phrase` of the bounds.
        """
        ok = _is_number(value) and not math.isnan(value) and (math.isfinite(value) or (inf and value > 0))
        if ok:
            v = float(value)
            ok = ((lo is None or v > lo or (v == lo and not lo_open))
                  and (hi is None or v < hi or (v == hi and not hi_open)))
        if not ok:
            self.fail(key, value, expected or range_phrase(lo, hi, lo_open, hi_open, inf=inf))
        return float(value)

    def vector(self, key: str, value: Any, size: int, *, integer: bool = False, lo: float | None = None,
               lo_open: bool = False, unit: str = "", expected: str | None = None) -> tuple:
        """``value`` as a tuple if it is a list of ``size`` finite numbers (integers when ``integer``; beyond ``lo``).

        ``unit`` is added to the message (``a list of 3 numbers (kg m^2)``). A list of the wrong length
        is "a list of N numbers", one with a bad entry "a list of N finite numbers" (or "integers",
        "numbers > 0"). An integer entry may be written ``1.0``.
        """
        suffix = f" ({unit})" if unit else ""
        if not isinstance(value, list) or len(value) != size:
            self.fail(key, value, expected or f"a list of {size} {'integers' if integer else 'numbers'}{suffix}")
        if not all(_is_number(x) and math.isfinite(x) and (not integer or x == int(x)) for x in value):
            what = "integers" if integer else "finite numbers"
            self.fail(key, value, expected or f"a list of {size} {what}{suffix}")
        if lo is not None and not all(x > lo or (x == lo and not lo_open) for x in value):
            self.fail(key, value, expected or f"a list of {size} numbers {'>' if lo_open else '>='} {_g(lo)}{suffix}")
        return tuple(int(x) for x in value) if integer else tuple(float(x) for x in value)

    def interval(self, key: str, value: Any, *, lo: float | None = None, lo_open: bool = False,
                 names: tuple[str, str] = ("low", "high"), noun: str = "numbers") -> tuple[float, float]:
        """``(low, high)`` if ``value`` is ``[low, high]``: two finite numbers (beyond ``lo``) with low <= high.

        ``names`` and ``noun`` word the message: ``[low, high]: two finite numbers >= 0``, then
        ``[low, high] with low <= high (1.2 > 0.8)``.
        """
        a, b = names
        bound = "" if lo is None else f" {'>' if lo_open else '>='} {_g(lo)}"
        if not (isinstance(value, list) and len(value) == 2 and all(
                _is_number(x) and math.isfinite(x) and (lo is None or x > lo or (x == lo and not lo_open))
                for x in value)):
            self.fail(key, value, f"[{a}, {b}]: two finite {noun}{bound}")
        if value[0] > value[1]:
            self.fail(key, value, f"[{a}, {b}] with {a} <= {b} ({value[0]!r} > {value[1]!r})")
        return float(value[0]), float(value[1])
