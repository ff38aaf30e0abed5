"""Every output of a command, checked before the work and written all or none.

A command declares its outputs first (:meth:`Outputs.file`, :meth:`Outputs.folder`):
each path is checked at once for a sane suffix, an existing folder to write in and the
right to write there, so bad paths are refused before any work. Writers then write to
staged paths (:meth:`Outputs.stage`, :meth:`Outputs.stage_folder`): hidden temporary
files beside their targets, each written atomically. Only :meth:`Outputs.commit`, when
every output has been written, renames them into place; leaving the ``with`` block
without a commit (an error, Ctrl-C) removes every staged file, so no output appears. A
commit that fails half-way puts back what it had replaced.
"""

from __future__ import annotations

import os
import secrets
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

from ..errors import InputError

__all__ = ["Outputs", "check_file", "check_folder"]


def _probe(folder: Path, what: str) -> None:
    """Refuse a folder this process cannot create files in (tried, not guessed)."""
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=".ntrailer-probe-")
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        if isinstance(exc, FileNotFoundError):  # the folder exists, yet takes no new files
            reason = "it takes no new files"
        raise InputError(f"{what}: cannot write in folder {str(folder)!r} ({reason})") from None
    os.close(fd)
    os.unlink(name)


def check_file(flag: str, path: str | Path, suffixes: Sequence[str]) -> Path:
    """Check an output file before any work: its suffix, its folder, the right to write.

    Parameters
    ----------
    flag : str
        The option that named it, for the messages (``"--json"``).
    path : str or Path
    suffixes : sequence of str
        Accepted suffixes, lower case with the dot (``(".json",)``).

    Returns
    -------
    Path

    Raises
    ------
    InputError
        A wrong suffix, a folder standing at the path, a missing or unwritable folder.
    """
    text = str(path)
    p = Path(path)
    if not text or text.endswith(("/", os.sep)):
        raise InputError(f"{flag} {text!r} is not a file name")
    if p.suffix.lower() not in suffixes:
        raise InputError(f"output {text!r} must end in {' or '.join(suffixes)}")
    if p.is_dir():
        raise InputError(f"{flag} {text!r} is a folder; give a file name")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.exists():
        raise InputError(f"cannot write {text!r}: folder {str(folder)!r} does not exist")
    if not folder.is_dir():
        raise InputError(f"cannot write {text!r}: {str(folder)!r} is not a folder")
    _probe(folder, f"{flag} {text!r}")
    return p


def check_folder(flag: str, path: str | Path) -> Path:
    """Check an output folder before any work: a folder (or creatable), writable.

    A missing folder is fine when its nearest existing parent is a writable folder
    (the missing levels are created at the commit).

    Parameters
    ----------
    flag : str
        The option that named it (``"--out"``).
    path : str or Path

    Returns
    -------
    Path

    Raises
    ------
    InputError
    """
    text = str(path)
    p = Path(path)
    if not text:
        raise InputError(f"{flag} '' is not a folder name")
    if p.exists():
        if not p.is_dir():
            raise InputError(f"{flag} {text!r} exists and is not a folder")
        _probe(p, f"{flag} {text!r}")
        return p
    parent = p.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"{flag} {text!r}: {str(parent)!r} is not a folder")
    _probe(parent, f"{flag} {text!r}")
    return p


class Outputs:
    """The outputs of one command: checked when declared, renamed into place together.

    Use it as a context manager; call :meth:`commit` once everything is written.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> scratch = tempfile.TemporaryDirectory()
    >>> folder = pathlib.Path(scratch.name)
    >>> with Outputs() as out:
    ...     a = out.file("--json", folder / "a.json", (".json",))
    ...     b = out.file("--plot", folder / "b.png", (".png",))
    ...     _ = out.stage(a).write_text("{}")
    ...     _ = out.stage(b).write_bytes(b"PNG")
    ...     out.commit()
    >>> sorted(p.name for p in folder.iterdir())
    ['a.json', 'b.png']
    >>> with Outputs() as out:  # a failure before the commit: nothing is written
    ...     c = out.file("--json", folder / "c.json", (".json",))
    ...     _ = out.stage(c).write_text("{}")
    ...     raise RuntimeError("the plot failed")
    Traceback (most recent call last):
    ...
    RuntimeError: the plot failed
    >>> sorted(p.name for p in folder.iterdir())
    ['a.json', 'b.png']
    >>> scratch.cleanup()
    """

    def __init__(self) -> None:
        self._targets: list[Path] = []
        self._staged: list[tuple[Path, Path]] = []  # (staged, target)
        self._folders: list[tuple[Path, Path]] = []  # (staging folder, target folder)
        self._committed = False

    def __enter__(self) -> Outputs:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if not self._committed:
            self.discard()

    def _claim(self, flag: str, p: Path) -> None:
        key = p.absolute()
        if key in self._targets:
            raise InputError(f"{flag} {str(p)!r} is named by another output too")
        self._targets.append(key)

    def file(self, flag: str, path: str | Path | None, suffixes: Sequence[str]) -> Path | None:
        """Declare (and check now) an output file; None passes through.

        Parameters
        ----------
        flag : str
        path : str, Path or None
        suffixes : sequence of str

        Returns
        -------
        Path or None
        """
        if path is None:
            return None
        p = check_file(flag, path, suffixes)
        self._claim(flag, p)
        return p

    def folder(self, flag: str, path: str | Path) -> Path:
        """Declare (and check now) an output folder.

        Parameters
        ----------
        flag : str
        path : str or Path

        Returns
        -------
        Path
        """
        p = check_folder(flag, path)
        self._claim(flag, p)
        return p

    def stage(self, target: Path) -> Path:
        """A hidden temporary path beside ``target`` (same suffix) for a writer to fill.

        Parameters
        ----------
        target : Path
            A declared output file.

        Returns
        -------
        Path
            Renamed to ``target`` by :meth:`commit`, removed by :meth:`discard`.
        """
        folder = target.parent if str(target.parent) else Path(".")
        while True:
            staged = folder / f".{target.name}.{secrets.token_hex(4)}.partial{target.suffix}"
            try:  # 0o666: the umask applies, as for open(); O_EXCL: never reuse a name
                os.close(os.open(staged, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666))
            except FileExistsError:
                continue
            break
        self._staged.append((staged, target))
        return staged

    def stage_folder(self, target: Path) -> Path:
        """A hidden temporary folder to fill with the files of the output folder ``target``.

        Parameters
        ----------
        target : Path
            A declared output folder.

        Returns
        -------
        Path
            Its files are moved into ``target`` by :meth:`commit` (``target`` and missing
            parents created); it is removed by :meth:`discard`.
        """
        if target.is_dir():
            where = target
        else:
            where = target.absolute().parent
            while not where.exists():
                where = where.parent
        staging = Path(tempfile.mkdtemp(dir=where, prefix=f".{target.name}.partial-"))
        self._folders.append((staging, target))
        return staging

    def discard(self) -> None:
        """Remove every staged file and folder (nothing is written)."""
        for staged, _ in self._staged:
            try:
                staged.unlink()
            except FileNotFoundError:
                pass
        for staging, _ in self._folders:
            shutil.rmtree(staging, ignore_errors=True)
        self._staged.clear()
        self._folders.clear()

    def commit(self) -> None:
        """Rename every staged output into place; on a failure, undo the renames done."""
        moves: list[tuple[Path, Path]] = list(self._staged)
        made: list[Path] = []  # the top folders this commit creates
        done: list[tuple[Path, Path | None]] = []  # (target, backup of what it replaced)
        try:
            for staging, target in self._folders:
                if not target.exists():
                    top = target.absolute()
                    while not top.parent.exists():
                        top = top.parent
                    target.mkdir(parents=True)
                    made.append(top)
                elif not target.is_dir():
                    raise InputError(f"--out {str(target)!r} exists and is not a folder")
                moves += [(f, target / f.name) for f in sorted(staging.iterdir())]
            for staged, target in moves:
                backup = None
                if target.is_file() or target.is_symlink():
                    fd, name = tempfile.mkstemp(
                        dir=target.parent, prefix=f".{target.name}.", suffix=".old"
                    )
                    os.close(fd)
                    backup = Path(name)
                    os.replace(target, backup)
                try:
                    os.replace(staged, target)
                except BaseException:
                    if backup is not None:
                        os.replace(backup, target)
                    raise
                done.append((target, backup))
        except BaseException:
            for target, backup in reversed(done):
                if backup is not None:
                    os.replace(backup, target)
                else:
                    target.unlink(missing_ok=True)
            for d in reversed(made):
                shutil.rmtree(d, ignore_errors=True)
            raise
        for _, backup in done:
            if backup is not None:
                backup.unlink(missing_ok=True)
        for staging, _ in self._folders:
            shutil.rmtree(staging, ignore_errors=True)
        self._staged.clear()
        self._folders.clear()
        self._committed = True
