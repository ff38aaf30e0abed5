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

    Closest by :mod:`difflib`, and only if it is a typo's distance away: at most two
    edits (a letter wrong, missing, extra, or two swapped), or one for every three
    letters of a longer ``name`` (``bogus`` is not a typo of ``bounds``: three edits).

    >>> did_you_mean("gian", ["gains", "goal"])
    "; did you mean 'gains'?"
    >>> did_you_mean("bogus", ["bounds", "gains"])
    ''
    """
    close = nearest_name(name, known)
    return f"; did you mean {close!r}?" if close else ""


def nearest_name(name: str, known: Iterable[str], cutoff: float = 0.6) -> str | None:
    """The known name ``name`` is a typo of (:func:`did_you_mean`'s rule), or None."""
    import difflib

    close = difflib.get_close_matches(name, list(known), n=3, cutoff=cutoff)
    typos = [c for c in close if typo_distance(name, c) <= max(2, len(name) // 3)]
    return typos[0] if typos else None


def typo_distance(a: str, b: str) -> int:
    """Edits from ``a`` to ``b``: letters changed, inserted, deleted or swapped with the next.

    The optimal string alignment distance (Damerau-Levenshtein without editing a
    substring twice), case-insensitive.

    >>> typo_distance("duraton", "duration"), typo_distance("initail", "initial")
    (1, 1)
    """
    a, b = a.lower(), b.lower()
    d = [[i + j if i * j == 0 else 0 for j in range(len(b) + 1)] for i in range(len(a) + 1)]
    for i in range(1, len(a) + 1):
        for j in range(1, len(b) + 1):
            cost = a[i - 1] != b[j - 1]
            d[i][j] = min(d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost)
            if i > 1 and j > 1 and a[i - 1] == b[j - 2] and a[i - 2] == b[j - 1]:
                d[i][j] = min(d[i][j], d[i - 2][j - 2] + 1)
    return d[len(a)][len(b)]
