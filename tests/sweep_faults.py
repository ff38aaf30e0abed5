"""Faults injected into a sweep at known points, through :data:`ntrailer.study.sweep.HOOKS_ENV`.

With ``NTRAILER_SWEEP_HOOKS=sweep_faults`` the sweep calls this module's observers, and
``NTRAILER_SWEEP_FAULT`` chooses the fault, so the tests of recovery are deterministic:

* ``signal:INT:K`` (or ``TERM``): the sweep sends itself the signal once ``K`` chunks
  have finished in this session;
* ``exit:I:MARKER``: the process that has just computed chunk ``I`` exits at once, if it
  can create the file ``MARKER`` (so once), as a killed Dask worker would;
* ``raise:I``: chunk ``I`` raises every time it runs;
* ``sleep:S``: every chunk takes ``S`` s more where it is computed (so that a signal
  finds chunks still queued behind those in flight).
"""

import os
import signal
import time

FAULT_ENV = "NTRAILER_SWEEP_FAULT"


def _fault(kind: str) -> list[str] | None:
    spec = os.environ.get(FAULT_ENV, "")
    parts = spec.split(":")
    return parts[1:] if spec and parts[0] == kind else None


def chunk_computed(index: int) -> None:
    """The faults of the process that has just computed chunk ``index``."""
    if f := _fault("sleep"):
        time.sleep(float(f[0]))
    if (f := _fault("raise")) and int(f[0]) == index:
        raise RuntimeError(f"{FAULT_ENV}: chunk {index} fails")
    if (f := _fault("exit")) and int(f[0]) == index:
        try:
            os.close(os.open(":".join(f[1:]), os.O_WRONLY | os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            return
        os._exit(1)


def chunks_finished(done: int) -> None:
    """The signal, once ``done`` chunks have finished in this session."""
    if (f := _fault("signal")) and int(f[1]) == done:
        os.kill(os.getpid(), getattr(signal, f"SIG{f[0]}"))
