"""The exceptions shared by every module: bad input, and a missing optional extra."""

from __future__ import annotations

import sys
from collections.abc import Iterable
from types import TracebackType
from typing import NoReturn

__all__ = ["InputError", "Interrupted", "MissingExtra", "did_you_mean"]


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


class Interrupted(KeyboardInterrupt):
    """A command stopped at once by a signal (SIGINT or SIGTERM) it could not finish under.

    The command line reports it in one line with exit status ``128 + signum`` (130 for
    SIGINT, 143 for SIGTERM).

    Attributes
    ----------
    signum : int
        The signal's number.
    """

    def __init__(self, message: str, signum: int) -> None:
        super().__init__(message)
        self.signum = signum


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the known name closest to ``name``, or ``""``.

    >>> did_you_mean("gian", ["gains", "goal"])
    "; did you mean 'gains'?"
    """
    import difflib

    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f"; did you mean {close[0]!r}?" if close else ""
