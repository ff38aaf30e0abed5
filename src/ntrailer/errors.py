"""The exception for bad input, shared by every module."""

from collections.abc import Iterable

__all__ = ["InputError", "Interrupted", "did_you_mean"]


class InputError(ValueError):
    """Bad input: a one-line message that names the bad value.

    A ``ValueError``, so that callers may catch either. The command line reports it
    in one line with exit status 2; any other exception there is a bug.
    """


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
