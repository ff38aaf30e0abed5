"""The compiled loop of :func:`ntrailer.io.replay.replay`: the controller on every sample of a log.

One call runs what :meth:`ntrailer.Controller.step` does at each measured sample (the
heading check and unwrap, then :func:`ntrailer.control.controller.step_into`), holds the last
command over the samples without a measurement, and accounts every sample in the
summary's accumulators (:mod:`ntrailer.engine.metrics`), as :func:`ntrailer.simulate` does.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._jit import jit
from ..control.controller import check_and_unwrap, step_into
from ..engine.metrics import applied, sample

__all__ = ["replay_loop"]

FloatArray = NDArray[np.float64]


@jit
def replay_loop(
    P: FloatArray,
    G: FloatArray,
    S: FloatArray,
    W: FloatArray,
    T: FloatArray,
    states: FloatArray,
    present: NDArray[np.bool_],
    held: FloatArray,
    use_log: bool,
    olw: float,
    olu: float,
    dt: float,
    no_estimator: bool,
    acc: FloatArray,
    max_beta: FloatArray,
    offsets: FloatArray,
    goal: FloatArray,
    beta_max: FloatArray,
    snap: FloatArray,
    outs: FloatArray,
) -> Any:
    """Step the controller (state ``S``) on every present sample of ``states``; compiled.

    ``held[k]`` is the input applied over the sample before ``k`` when ``use_log``;
    otherwise the controller's own last command is. After the call, ``snap[k]`` is the
    controller's state after sample ``k`` (the last one's over a gap) and ``outs[k]``
    the command held over sample ``k``. Returns the number of steps taken.
    """
    K = states.shape[0] - 1
    q = np.empty(states.shape[1])
    w0 = 0.0
    u0 = 0.0
    stepped = 0
    last = -1
    for k in range(K + 1):
        t = k * dt
        sample(acc, max_beta, offsets, states[k], k, t, goal, beta_max)
        if k == K:
            break
        if present[k]:
            if use_log:
                aw = held[k, 0]
                au = held[k, 1]
            else:
                aw = w0
                au = u0
            q[:] = states[k]
            check_and_unwrap(q, S, True, no_estimator)
            w0, u0, _ = step_into(P, G, S, W, t, q, aw, au, olw, olu, T)
            snap[k, :] = S
            stepped += 1
            last = k
        elif last >= 0:
            snap[k, :] = snap[last, :]
        outs[k, 0] = w0
        outs[k, 1] = u0
        applied(acc, w0, u0)
    return stepped
