"""The exceptions shared by every module: bad input, and a missing optional extra."""

from __future__ import annotations

import sys
from types import TracebackType
from typing import NoReturn

__all__ = ["InputError", "MissingExtra"]


class InputError(ValueError):
    """Bad input: a one-line message that names the bad value.

    A ``ValueError``, so that callers may catch either. The command line reports it
    in one line with exit status 2; any other exception there is a bug.
    """


class MissingExtra(ImportError):
    """An optional dependency is not installed: the message says what to install.

    An ``ImportError``, so that a program may catch it and do without. Raised through
    :meth:`raise_`, which makes sure that, if nothing catches it, the interpreter
    prints only its one line (``MissingExtra: ... pip install 'ntrailer[gym]'``)
    instead of a traceback through the import machinery; every other exception is
    reported as before.
    """

    @classmethod
    def raise_(cls, message: str) -> NoReturn:
        """Raise ``cls(message)``, reported in one line if it reaches the top level."""
        previous = sys.excepthook
        if not getattr(previous, "_ntrailer_one_line", False):

            def hook(
                kind: type[BaseException],
                value: BaseException,
                tb: TracebackType | None,
            ) -> None:
                if isinstance(value, MissingExtra):
                    print(f"{kind.__name__}: {value}", file=sys.stderr)
                else:
                    previous(kind, value, tb)

            hook._ntrailer_one_line = True  # type: ignore[attr-defined]
            sys.excepthook = hook
        raise cls(message) from None
