"""Tuning checkpoints: exact JSON of the optimizers' numpy state, written atomically.

A checkpoint (``checkpoint.json`` of a tuning run, :mod:`uar_pin.tuning.run`)
holds the whole state of a run after a cycle. Floats are stored exactly: JSON
floats round-trip, numpy arrays and scalars are base64 of their bytes
(:func:`encode`, :func:`decode`), non-finite floats by name. Files are written
atomically (:func:`write_atomic`: temporary file + rename), so an interruption
never leaves half a checkpoint.
"""

from __future__ import annotations

import base64
import json
import math
import os
from pathlib import Path

import numpy as np

from .cost import TuningError
from ..core.files import write_atomic

__all__ = ["CHECKPOINT_FORMAT", "encode", "decode", "write_atomic", "checkpoint_path", "write_checkpoint",
           "read_checkpoint"]

CHECKPOINT_FORMAT = "uar-pin tuning checkpoint 1"


def encode(obj):
    """JSON-ready copy of ``obj``; numpy arrays and scalars as base64 of their bytes (exact, NaN payloads too)."""
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        return {"__ndarray__": base64.b64encode(a.tobytes()).decode(), "dtype": a.dtype.str, "shape": list(a.shape)}
    if isinstance(obj, np.generic):
        return {"__npscalar__": base64.b64encode(np.asarray(obj).tobytes()).decode(), "dtype": obj.dtype.str}
    if isinstance(obj, float) and not math.isfinite(obj):
        return {"__float__": repr(obj)}
    if isinstance(obj, dict):
        return {str(k): encode(v) for k, v in obj.items()}
    if isinstance(obj, tuple):
        return {"__tuple__": [encode(v) for v in obj]}
    if isinstance(obj, list):
        return [encode(v) for v in obj]
    return obj


def decode(obj):
    """The object :func:`encode` was given, from its JSON-ready copy (arrays and scalars bit for bit)."""
    if isinstance(obj, dict):
        if "__ndarray__" in obj:
            raw = base64.b64decode(obj["__ndarray__"])
            return np.frombuffer(raw, dtype=np.dtype(obj["dtype"])).reshape(obj["shape"]).copy()
        if "__npscalar__" in obj:
            return np.frombuffer(base64.b64decode(obj["__npscalar__"]), dtype=np.dtype(obj["dtype"]))[0]
        if "__float__" in obj:
            return float(obj["__float__"])
        if "__tuple__" in obj:
            return tuple(decode(v) for v in obj["__tuple__"])
        return {k: decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [decode(v) for v in obj]
    return obj


def checkpoint_path(out) -> Path | None:
    """``out/checkpoint.json``, or ``None`` without an output folder."""
    return None if out is None else Path(out) / "checkpoint.json"


def write_checkpoint(path: Path, state: dict) -> None:
    """Write a run's ``state`` (JSON-ready; numpy state already :func:`encode`-d) atomically, with the format tag."""
    write_atomic(path, json.dumps({"format": CHECKPOINT_FORMAT, **state}))


# entries checkpoints hold since a later version, with the value an older checkpoint (without them) meant
_ADDED_LATER = {"root": "euler"}


def read_checkpoint(path: Path | None, expect: dict, config_source: str) -> dict:
    """The checkpoint at ``path``, checked to come from the run described by ``expect``.

    Parameters
    ----------
    path : Path or None
        The checkpoint file (:func:`checkpoint_path`).
    expect : dict
        Entries the checkpoint must hold with these values (loop, controller, optimizer, seed, the
        config's text under ``"config"``).
    config_source : str
        Where the config came from (for the message when it differs).

    Raises
    ------
    TuningError
        No checkpoint, or one of another run.
    """
    if path is None or not path.is_file():
        raise TuningError(f"{path}: no checkpoint to resume from (run without resume first)")
    try:
        state = json.loads(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise TuningError(f"{path}: not a checkpoint this command wrote ({type(exc).__name__}): expected the "
                          "JSON of an interrupted run") from None
    if not isinstance(state, dict):
        raise TuningError(f"{path}: not a checkpoint this command wrote: expected a JSON object")
    for key, want in {"format": CHECKPOINT_FORMAT, **expect}.items():
        if state.get(key, _ADDED_LATER.get(key)) != want:
            if key == "config":
                theirs = str(state.get(key) or "").splitlines()
                mine = str(want).splitlines()
                n = next((i for i, (x, y) in enumerate(zip(theirs, mine)) if x != y), min(len(theirs), len(mine)))
                was = theirs[n].strip() if n < len(theirs) else "(end of file)"
                now = mine[n].strip() if n < len(mine) else "(end of file)"
                raise TuningError(f"{path}: made with another tuning config than {config_source} (line {n + 1}: "
                                  f"{was!r} then, {now!r} now): expected the same config to resume")
            raise TuningError(f"{path}: {key} = {state.get(key)!r}: expected {want!r} to resume this run")
    return state
