"""A sweep's checkpoints: every finished chunk on disk, so a long sweep loses nothing.

``ntrailer sweep --out DIR`` keeps, while it runs, a hidden folder ``DIR/.chunks``:

* ``plan.json``: the sweep's plan (:func:`sweep_plan`) and its hash. The plan is what
  decides the results: the base config, the varied columns and every run's values,
  the chunk size (which runs form a chunk), and the versions of ntrailer (with a
  digest of its source files), numpy and numba;
* ``chunk-000012.npz``, one per finished chunk (:meth:`Checkpoints.write`): its run
  indices, its metrics rows, largest ``|β_i|``, final and initial states, and the plan's
  hash. Each is written whole or not at all (a temporary file, flushed to disk, then
  renamed), so an interrupted or killed sweep leaves only whole chunks.

``--resume`` reads them back (:meth:`Checkpoints.finished`), runs only the missing
chunks, and assembles ``runs.csv``, ``summary.json`` and ``roa.png`` from all of them,
in run order: the bytes of an uninterrupted sweep's. Once those are written the
``.chunks`` folder is removed. A stored plan other than the new one is refused in one
line naming what changed (:func:`plan_changes`).
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..io.files import atomic_path, atomic_write

__all__ = [
    "CHUNKS",
    "PLAN_SCHEMA",
    "Checkpoints",
    "Part",
    "plan_changes",
    "read_plan",
    "sweep_plan",
]

CHUNKS = ".chunks"
"""The checkpoint folder inside a sweep's output folder."""

PLAN_SCHEMA = "ntrailer.study.sweep-plan/1"

ARRAYS = ("metrics", "max_beta", "final", "initial")
"""What a chunk gives back, in :data:`ntrailer.study.sweep.Chunk`'s order."""


@dataclass(frozen=True)
class Part:
    """A finished chunk read back from disk.

    Attributes
    ----------
    arrays : tuple of ndarray
        Metrics rows, largest ``|β_i|``, final and initial states (one row per run).
    session : str
        The sweep session that computed it.
    at : float
        Seconds from that session's start to the chunk's end (s).
    """

    arrays: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    session: str
    at: float


def _code_digest() -> str:
    """A digest of the package's Python sources: any change to the code changes it."""
    root = Path(__file__).resolve().parents[1]  # the package
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


def _values_digest(values: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(values, dtype="<f8").tobytes()).hexdigest()[:16]


def sweep_plan(
    base: Mapping[str, Any], columns: Sequence[str], rows: np.ndarray, chunk: int
) -> dict[str, Any]:
    """The plan of a sweep: everything that decides its results, and its hash.

    Parameters
    ----------
    base : mapping
        The base run's config (:meth:`RunConfig.to_dict <ntrailer.RunConfig.to_dict>`).
    columns : sequence of str
        The varied columns.
    rows : ndarray, shape (runs, len(columns))
        Every run's values.
    chunk : int
        Runs per chunk.

    Returns
    -------
    dict
        JSON-ready; ``"hash"`` is the SHA-256 of the rest.
    """
    import numba

    from .. import __version__

    rows = np.asarray(rows, dtype=float)
    values = {}
    for j, c in enumerate(columns):
        u = np.unique(rows[:, j])
        values[c] = {
            "count": len(u),
            "min": float(u[0]),
            "max": float(u[-1]),
            "digest": _values_digest(u),
        }
    plan: dict[str, Any] = {
        "schema": PLAN_SCHEMA,
        "base": dict(base),
        "columns": list(columns),
        "values": values,
        "runs": len(rows),
        "rows_digest": _values_digest(rows),
        "chunk": int(chunk),
        "versions": {
            "ntrailer": __version__,
            "code": _code_digest(),
            "numpy": np.__version__,
            "numba": numba.__version__,
        },
    }
    plan["hash"] = _hash(plan)
    return plan


def _hash(plan: Mapping[str, Any]) -> str:
    body = {k: v for k, v in plan.items() if k != "hash"}
    text = json.dumps(body, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _show(v: Any) -> str:
    if isinstance(v, list):
        return ",".join(_show(x) for x in v)
    if isinstance(v, float):
        return f"{v:g}"
    return "none" if v is None else str(v)


def plan_changes(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    """What differs between two sweep plans, in words (empty if their hashes agree).

    Parameters
    ----------
    old, new : mapping
        Plans of :func:`sweep_plan`.

    Returns
    -------
    list of str
        e.g. ``["duration 4 -> 5", "x: 5 values in [-1.5, 1.5] -> 3 values in [-1, 1]"]``.
    """
    if _hash(old) == _hash(new):  # recomputed: a stored hash is not trusted
        return []
    out: list[str] = []
    if old.get("schema") != new.get("schema"):
        return [f"the plan's format ({old.get('schema')} -> {new.get('schema')})"]
    ob, nb = old.get("base", {}), new.get("base", {})
    for key in [*nb, *(k for k in ob if k not in nb)]:
        if ob.get(key) != nb.get(key):
            out.append(f"{key} {_show(ob.get(key))} -> {_show(nb.get(key))}")
    if old.get("columns") != new.get("columns"):
        out.append(
            f"varied columns {_show(old.get('columns')) or 'none'} -> "
            f"{_show(new.get('columns')) or 'none'}"
        )
    else:
        for c, nv in new.get("values", {}).items():
            ov = old.get("values", {}).get(c, {})
            if ov != nv:
                out.append(
                    f"{c}: {ov.get('count')} values in [{_show(ov.get('min'))}, "
                    f"{_show(ov.get('max'))}] -> {nv['count']} values in "
                    f"[{_show(nv['min'])}, {_show(nv['max'])}]"
                    + (
                        " (others in between)"
                        if (ov.get("count"), ov.get("min"), ov.get("max"))
                        == (nv["count"], nv["min"], nv["max"])
                        else ""
                    )
                )
    if not out and old.get("runs") != new.get("runs"):
        out.append(f"runs {old.get('runs')} -> {new.get('runs')}")
    if not out and old.get("rows_digest") != new.get("rows_digest"):
        out.append("the runs' values (the same values, in other runs)")
    if old.get("chunk") != new.get("chunk"):
        out.append(
            f"--chunk {old.get('chunk')} -> {new.get('chunk')} (leave --chunk out to resume)"
        )
    ov, nv = old.get("versions", {}), new.get("versions", {})
    for key in ("ntrailer", "numpy", "numba"):
        if ov.get(key) != nv.get(key):
            out.append(f"{key} {ov.get(key)} -> {nv.get(key)}")
    if ov.get("code") != nv.get("code") and ov.get("ntrailer") == nv.get("ntrailer"):
        out.append("ntrailer's code (its source files changed)")
    return out or ["the plan (its hash differs)"]


def read_plan(folder: Path) -> dict[str, Any] | None:
    """The plan stored in ``folder/.chunks/plan.json``; None without a ``.chunks`` folder.

    Parameters
    ----------
    folder : Path
        A sweep's output folder.

    Returns
    -------
    dict or None

    Raises
    ------
    InputError
        ``.chunks`` exists but holds no readable plan (or one whose hash, recomputed,
        differs from the stored one), or is not a folder.
    """
    path = Path(folder) / CHUNKS
    if path.exists() and not path.is_dir():
        raise InputError(
            f"--out {str(folder)!r}: {str(path)!r} is a file, where the sweep keeps its "
            "checkpoints; remove it or give another folder"
        )
    if not path.is_dir():
        return None
    try:
        with open(path / "plan.json", encoding="utf-8") as f:
            plan = json.load(f)
        if not isinstance(plan, dict) or plan.get("schema") != PLAN_SCHEMA:
            raise ValueError("not a sweep plan")
        if plan.get("hash") != _hash(plan):
            raise ValueError("its hash does not match its content: it was changed")
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise InputError(
            f"--out {str(folder)!r}: {str(path)!r} holds no readable sweep plan ({reason}); "
            "remove it or give another folder"
        ) from None
    return plan


def _fsync_folder(folder: Path) -> None:
    """Make a rename in ``folder`` durable (where the system allows it)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


class Checkpoints:
    """The ``.chunks`` folder of one sweep: its plan and its finished chunks.

    Parameters
    ----------
    folder : Path
        The sweep's output folder (``--out``); it may not exist yet.
    plan : dict
        The sweep's plan (:func:`sweep_plan`).
    """

    def __init__(self, folder: Path, plan: Mapping[str, Any]) -> None:
        self.folder = Path(folder)
        self.path = self.folder / CHUNKS
        self.plan = dict(plan)
        self.session = secrets.token_hex(6)
        self.created: list[Path] = []  # folders this sweep created (removed if it keeps nothing)

    @property
    def hash(self) -> str:
        """The plan's hash."""
        return str(self.plan["hash"])

    def check(self, stored: Mapping[str, Any] | None, resume: bool) -> None:
        """Check the output folder's stored plan against this one, before any work.

        Parameters
        ----------
        stored : mapping or None
            The plan stored there (:func:`read_plan`), if any.
        resume : bool
            ``--resume``: continue the sweep stored there (same plan).

        Raises
        ------
        InputError
            Chunks there without ``--resume``, or a stored plan other than this one.
        """
        if self.path.is_dir():
            for p in sorted(self.path.iterdir()):
                if p.name.startswith("chunk-") and not p.is_file():
                    raise InputError(
                        f"--out {str(self.folder)!r}: {str(p)!r} is not a file, where a "
                        "chunk's checkpoint goes; remove it or give another folder"
                    )
        if stored is None:
            return
        if not resume:
            total = -(-int(stored.get("runs", 0)) // max(1, int(stored.get("chunk", 1))))
            raise InputError(
                f"--out {str(self.folder)!r} holds an unfinished sweep "
                f"({len(self._chunk_files())} of {total} chunks done); add --resume to "
                "continue it, or give another folder"
            )
        changes = plan_changes(stored, self.plan)
        if changes:
            raise InputError(
                f"--resume: the sweep in {str(self.folder)!r} has another plan: "
                + "; ".join(changes[:4])
                + ("; ..." if len(changes) > 4 else "")
                + "; give its flags again, or another folder"
            )

    def start(self) -> None:
        """Create ``.chunks`` (and the output folder) and write the plan, if not there."""
        if (self.path / "plan.json").is_file():
            return
        for p in (self.folder, self.path):
            if not p.is_dir():
                top = p.absolute()
                while not top.parent.exists():
                    top = top.parent
                p.mkdir(parents=True, exist_ok=True)
                self.created.append(top)
        atomic_write(self.path / "plan.json", lambda f: json.dump(self.plan, f, indent=1))
        _fsync_folder(self.path)

    def _chunk_files(self) -> list[Path]:
        return sorted(self.path.glob("chunk-*.npz")) if self.path.is_dir() else []

    def _file(self, index: int) -> Path:
        return self.path / f"chunk-{index:06d}.npz"

    def write(self, index: int, runs: range, arrays: Sequence[np.ndarray], at: float) -> None:
        """Write one finished chunk, whole or not at all, flushed to disk.

        Parameters
        ----------
        index : int
            The chunk's number.
        runs : range
            Its run indices.
        arrays : sequence of ndarray
            Its metrics rows, largest ``|β_i|``, final and initial states.
        at : float
            Seconds since this session started (s).
        """
        data: dict[str, Any] = dict(zip(ARRAYS, (np.asarray(a, dtype=float) for a in arrays)))
        data.update(
            plan=np.array(self.hash),
            index=np.array(index),
            runs=np.array([runs.start, runs.stop]),
            session=np.array(self.session),
            at=np.array(float(at)),
        )
        with atomic_path(self._file(index)) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **data)
                f.flush()
                os.fsync(f.fileno())
        _fsync_folder(self.path)

    def finished(self, spans: Sequence[range]) -> dict[int, Part]:
        """The finished chunks on disk that belong to this plan, by chunk number.

        A file that cannot be read, or that belongs to another plan or other runs, does
        not count (its chunk runs again).

        Parameters
        ----------
        spans : sequence of range
            Every chunk's run indices.

        Returns
        -------
        dict of int to Part
        """
        out: dict[int, Part] = {}
        for index, runs in enumerate(spans):
            part = self.read(index, runs)
            if part is not None:
                out[index] = part
        return out

    def read(self, index: int, runs: range) -> Part | None:
        """Chunk ``index`` read back and checked, or None if missing or not this plan's."""
        path = self._file(index)
        if not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                if str(z["plan"]) != self.hash or int(z["index"]) != index:
                    return None
                if [int(v) for v in z["runs"]] != [runs.start, runs.stop]:
                    return None
                arrays = tuple(np.array(z[name]) for name in ARRAYS)
                session, at = str(z["session"]), float(z["at"])
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None  # damaged: its chunk runs again
        if any(len(a) != len(runs) for a in arrays):
            return None
        return Part(arrays, session, at)  # type: ignore[arg-type]

    def discard_if_empty(self) -> None:
        """Remove what :meth:`start` created when no chunk was kept (no output at all)."""
        if self._chunk_files():
            return
        for top in reversed(self.created):
            shutil.rmtree(top, ignore_errors=True)
        self.created.clear()

    def remove(self) -> None:
        """Remove ``.chunks`` (its chunks are in the assembled outputs now)."""
        shutil.rmtree(self.path, ignore_errors=True)
