"""A result as NumPy's NPZ: the arrays in binary, for runs too long for JSON.

``simulate --npz PATH`` writes it and ``animate --from PATH.npz`` reads it. It holds the
arrays of :class:`~ntrailer.io.result.Result` under their names in the JSON form (``t``,
``state``, ``tractor_input``, ...; float64, the same shapes, see
``docs/result-schema.md``) and the entries ``schema``, ``config``, ``summary``,
``phases`` and ``plant`` as JSON text (``plant`` read as ``"kinematic"`` when
absent), and ``record_stride`` (a 0-d integer array; read as 1 when absent). It needs
no pickle: ``np.load(path)`` reads it, and about 8
bytes a number instead of the JSON text's 20 (and no lists of Python floats in memory
while writing). The derived arrays (``axles``, ``lyapunov``, ``drive``) are not stored.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from .files import atomic_write
from .result import Result

__all__ = ["ARRAYS", "read_npz", "write_npz"]

ARRAYS = (
    "t",
    "state",
    "tractor_input",
    "trailer_command",
    "slip",
    "slip_estimate",
    "slip_estimate_raw",
    "tractor_command",
    "measured_state",
    "reference_path",
)
"""The arrays an NPZ result holds (``measured_state`` only with noise or delay,
``reference_path`` only for strategy ``follow``)."""

_TEXT = ("schema", "config", "summary", "phases", "plant")


def write_npz(result: Result, path: str | Path) -> None:
    """Write ``result`` as an NPZ file, atomically.

    Parameters
    ----------
    result : Result
    path : str or Path
        Ends in ``.npz``.
    """
    entries: dict[str, Any] = {}
    for name in ARRAYS:
        value = getattr(result, name)
        if value is not None:
            entries[name] = np.asarray(value, dtype=np.float64)
    texts = {
        "schema": "ntrailer.io.result/1",
        "config": result.config,
        "summary": result.summary,
        "phases": list(result.phases),
        "plant": result.plant,
    }
    for name, value in texts.items():
        entries[name] = np.array(json.dumps(value, allow_nan=False))
    entries["record_stride"] = np.array(result.record_stride, dtype=np.int64)
    atomic_write(path, lambda f: np.savez(f, **entries), mode="wb")


def read_npz(path: str | Path) -> Result:
    """Read an NPZ result, checked as :meth:`Result.from_dict` checks a JSON one.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Result

    Raises
    ------
    InputError
        A missing or unreadable file, or one that fails the checks.
    """
    where = f"result file {str(path)!r}"
    data: dict[str, Any] = {}
    try:
        with open(path, "rb") as f:
            magic = f.read(4)
        if magic != b"PK\x03\x04":
            raise InputError(f"{where} is not an NPZ file (no zip header)")
        with np.load(path, allow_pickle=False) as z:
            names = set(z.files)
            for name in (*ARRAYS, *_TEXT, "record_stride"):
                if name in names:
                    data[name] = z[name]
    except FileNotFoundError:
        raise InputError(f"{where} does not exist") from None
    except InputError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        reason = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
        raise InputError(f"{where} is not a readable NPZ file: {reason}") from None
    try:
        for name in _TEXT:
            if name in data:
                value = data[name]
                if value.dtype.kind != "U" or value.shape != ():
                    raise InputError(f"{name} must be JSON text")
                data[name] = json.loads(str(value))
        return Result.from_dict(data)
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: bad JSON text: {exc}") from None
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
