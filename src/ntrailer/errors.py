"""The exception for bad input, shared by every module."""

__all__ = ["InputError"]


class InputError(ValueError):
    """Bad input: a one-line message that names the bad value.

    A ``ValueError``, so that callers may catch either. The command line reports it
    in one line with exit status 2; any other exception there is a bug.
    """
