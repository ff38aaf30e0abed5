"""Files written whole or not at all: a temporary file in the same folder, then a rename.

Every output of ``ntrailer`` (results, figures, sweep tables, summaries, animations)
goes through here, so a reader never sees half a file and a failed run leaves none.
The rename is atomic because the temporary file is in the target's own folder (one
file system). The file gets the permissions a plain ``open()`` would give it
(``0o666`` less the umask), without touching the process-wide umask.

>>> import pathlib, tempfile
>>> scratch = tempfile.TemporaryDirectory()
>>> folder = pathlib.Path(scratch.name)
>>> atomic_write(folder / "note.txt", lambda f: f.write("whole"))
>>> (folder / "note.txt").read_text()
'whole'
>>> sorted(p.name for p in folder.iterdir())  # no temporary file left behind
['note.txt']
>>> scratch.cleanup()
"""

from __future__ import annotations

import os
import secrets
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..errors import InputError

__all__ = ["atomic_path", "atomic_write"]


def _create_beside(path: Path) -> Path:
    """Create an empty, uniquely named hidden file next to ``path``; return its path."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"cannot write {str(path)!r}: folder {str(folder)!r} does not exist")
    while True:
        tmp = folder / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            # 0o666: the umask applies, as for open(); O_EXCL: never reuse a name
            os.close(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
        except FileExistsError:
            continue
        return tmp


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` that becomes ``path`` if the block ends cleanly.

    For writers that want a file name rather than a file object (an image library,
    an external encoder). The temporary file exists, empty, when the block starts.

    Parameters
    ----------
    path : str or Path
        The file to write. Its folder must exist.

    Yields
    ------
    Path
        Where to write, in the same folder (a hidden name ending in ``.tmp``).

    Raises
    ------
    InputError
        The folder of ``path`` does not exist.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> scratch = tempfile.TemporaryDirectory()
    >>> target = pathlib.Path(scratch.name) / "frames.gif"
    >>> with atomic_path(target) as tmp:
    ...     _ = tmp.write_bytes(b"GIF89a")
    ...     target.exists()
    False
    >>> target.read_bytes()
    b'GIF89a'
    >>> scratch.cleanup()
    """
    path = Path(path)
    tmp = _create_beside(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write(path: str | Path, write: Callable[[Any], object], mode: str = "w") -> None:
    """Write a file through a temporary file in the same folder, then rename it.

    Parameters
    ----------
    path : str or Path
        The file to write. Its folder must exist.
    write : callable
        ``write(fileobj)`` fills the file. If it raises, no file is left at ``path``
        (an existing file there is kept as it was) and the exception propagates.
    mode : {"w", "wb"}
        Text (UTF-8) or binary.

    Raises
    ------
    InputError
        The folder of ``path`` does not exist.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> scratch = tempfile.TemporaryDirectory()
    >>> path = pathlib.Path(scratch.name) / "data.json"
    >>> atomic_write(path, lambda f: json.dump({"ok": True}, f))
    >>> json.loads(path.read_text())
    {'ok': True}
    >>> scratch.cleanup()
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode = {mode!r}; use 'w' or 'wb'")
    with atomic_path(path) as tmp:
        if mode == "w":
            with open(tmp, "w", encoding="utf-8") as f:
                write(f)
        else:
            with open(tmp, "wb") as f:
                write(f)
