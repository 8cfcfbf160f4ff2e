"""Output locations, checked before the work starts.

A command that writes results checks where it will write them first -- before
anything is compiled or simulated -- and rejects a bad location in one line
naming the option, the path and what was expected: an ``--out`` that is a
file, a folder under a file, a folder it cannot write in, a name longer than
the file system allows; a ``--json`` or ``--write-urdf`` that is a folder. The
checks create nothing (a failed command leaves no empty result folder): they
probe the nearest existing folder with a temporary file that is removed at
once.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import UarError

__all__ = ["OutputError", "check_output_dir", "check_output_file", "write_atomic", "savez_atomic",
           "check_resumed_settings"]


class OutputError(UarError):
    """An output location that cannot be written; the message names the option, the path and the reason."""


def _existing_ancestor(path: Path, option: str, raw) -> Path:
    anc = path
    while not anc.exists():
        if anc.parent == anc:
            break
        anc = anc.parent
    if anc.exists() and not anc.is_dir():
        raise OutputError(f"{option} = {str(raw)!r}: expected a path under a folder ({anc} is a file)")
    return anc


def _check_name_lengths(path: Path, option: str, raw) -> None:
    """Every name of ``path`` within the file system's limit (checked before the path is touched: a name too
    long makes even ``exists()`` fail)."""
    try:
        limit = os.pathconf(Path(path.anchor or "."), "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    for part in path.parts:
        if len(os.fsencode(part)) > limit:
            raise OutputError(f"{option} = {str(raw)[:60]!r}...: expected names of at most {limit} bytes "
                              f"(one has {len(os.fsencode(part))})")


def _probe(folder: Path, option: str, raw) -> None:
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise OutputError(f"{option} = {str(raw)!r}: cannot write in {folder}: {exc.strerror}: expected a "
                          "folder this user may write") from None


def check_output_dir(path, option: str = "--out") -> Path:
    """``path`` as a Path if it is, or can be made, a folder this process can write in; else an OutputError.

    Creates nothing.
    """
    p = Path(path)
    if not str(path):
        raise OutputError(f"{option} = '': expected a folder")
    _check_name_lengths(p, option, path)
    if p.exists() and not p.is_dir():
        raise OutputError(f"{option} = {str(path)!r}: expected a folder (it is a file)")
    _probe(_existing_ancestor(p, option, path), option, path)
    return p


def check_output_file(path, option: str) -> Path:
    """``path`` as a Path if a file can be written there (its folder exists or can be made); else an OutputError."""
    p = Path(path)
    if not str(path):
        raise OutputError(f"{option} = '': expected a file name")
    _check_name_lengths(p, option, path)
    if p.is_dir():
        raise OutputError(f"{option} = {str(path)!r}: expected a file (it is a folder)")
    _probe(_existing_ancestor(p.parent, option, path), option, path)
    return p


def _replace_atomic(path, write, mode: str) -> Path:
    """Call ``write(fh)`` on a temporary file beside ``path`` (opened with ``mode``), sync it, rename it over
    ``path``: a crash or a kill never leaves a half-written file. Returns the path."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, mode) as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_atomic(path, text: str) -> Path:
    """Write ``text`` to ``path`` whole or not at all: a temporary file in the same folder, synced, then renamed
    over ``path`` -- a crash or a kill never leaves a half-written file. Returns the path."""
    return _replace_atomic(path, lambda fh: fh.write(text), "w")


def savez_atomic(path, **arrays) -> Path:
    """``numpy.savez_compressed(path, **arrays)`` whole or not at all (as :func:`write_atomic`). Returns the path.

    The compression runs in zlib, which lets other Python threads run meanwhile (the mission draws its
    figures while its trajectory is written).
    """
    import numpy as np

    return _replace_atomic(path, lambda fh: np.savez_compressed(fh, **arrays), "wb")


def check_resumed_settings(path: Path, mine: dict, what: str, error, label=str, missing=None,
                           may_grow=()) -> None:
    """Refuse to resume the job recorded in ``path`` (a JSON object of its settings) with other settings.

    ``mine`` maps each setting to its value now (compared after a JSON round trip, as it was recorded); the first
    that differs raises ``error`` naming ``label(key)``, both values and what was expected. ``missing(key)`` is
    the value of a setting a record predates (default None); a setting in ``may_grow`` is a list that may have
    gained items (e.g. kinds added to a finished comparison). A file that is not such a JSON object is refused.
    """
    import json

    try:
        theirs = json.loads(Path(path).read_text())
    except (UnicodeDecodeError, json.JSONDecodeError):
        raise error(f"{path}: not the JSON this command writes: expected the {what}'s settings") from None
    if not isinstance(theirs, dict):
        raise error(f"{path}: expected the {what}'s settings (a JSON object)")
    for key, value in mine.items():
        recorded = theirs.get(key, None if missing is None else missing(key))
        if key in may_grow and isinstance(recorded, list) and set(recorded) <= set(value):
            continue
        if json.loads(json.dumps(value, default=float)) != recorded:
            raise error(f"{path}: {label(key)} = {recorded!r} in the {what} being resumed, {value!r} now: "
                        "expected the same settings to resume it (or another --out)")
