"""The compiled loop of a run with sensor faults (:mod:`ntrailer.faults`; issue 24).

:func:`run_faulted` is :func:`ntrailer._engine.run_one` with the samples at their own
times ``tau[k]`` (jitter, late samples) and the injected faults added to the
measurement (NaN: missing; an outlier's offset). The summary is accounted on the
``k dt`` grid as in :func:`run_one`, and the plant holds each command from its sample's
time to the next stepped one's, so it is advanced in pieces between the grid's points
and the samples. A sample whose time does not follow the last stepped one is refused
(the controller's rule), the command held. The loop also accounts what the faults
did: the worst command step and its ratio to the rate limits over the real elapsed
time, commands outside the limits, and each controlled stop (start, standstill,
resumption, the last trailer's distance, the speed it began at).

Without faults the engine runs :func:`run_one` instead, bit for bit today's rows.
"""

# ruff: noqa: D103, E501

from __future__ import annotations

import math

import numpy as np

from . import faults as fl
from . import metrics as mt
from ._jit import jit
from ._offsets import (
    P_DT,
    P_DUMAX,
    P_DWMAX,
    P_OLU,
    P_OLW,
    P_STRAT,
    P_SUB,
    P_UMAX,
    P_WMAX,
    S_DU,
    S_DW,
    S_MEAS,
    S_NDROP,
    S_NPRED,
    S_NREJ,
    S_NSTOP,
    S_PHASE,
    S_PTIME,
    S_QPREV,
    S_RAWU,
    S_RAWW,
    S_REJ,
    S_TPRED,
    S_UN,
    S_WANTU,
    S_WANTW,
    S_WN,
)
from .controller import (
    TIME_SNAP,
    init_into,
    step_into,
)
from .plant import advance
from .slip import slip_value

RATIO_TOL = 1e-6  # a rate ratio above 1 + this is a command outside the limits


@jit
def _hold(q, qn, t0, t1, w, u, G, kind, p, table, dt, sub, work, stops, fout, stopping, acc):
    """The plant from ``t0`` to ``t1`` under ``(w, u)``; ``q`` becomes the end state.

    Returns True if the state failed (``qn`` holds it). While ``stopping``, the last
    trailer's distance is added to the current stop's.
    """
    m = q.shape[0]
    zero = m - m
    if not t1 > t0:
        return False
    span = t1 - t0
    if abs(span - dt) <= TIME_SNAP:  # a whole sample: exactly dt, as run_one steps it
        span = dt
    advance(
        q,
        zero,
        t0,
        w,
        u,
        G,
        kind,
        p,
        zero,
        table,
        zero,
        sub,
        span / sub,
        work,
        qn,
        zero,
        zero > 0,
        work,
        zero,
    )
    if mt.check_state(acc, qn, t1):
        return True
    if stopping:
        c = int(fout[fl.F_NSTOPS]) - 1
        if 0 <= c < stops.shape[0]:
            stops[c, 3] += math.hypot(qn[0] - q[0], qn[1] - q[1])
    for i in range(m):
        q[i] = qn[i]
    return False


@jit
def run_faulted(
    P,
    G,
    beta_max,
    goal,
    q0,
    noise,
    noisy,
    kind,
    p,
    K,
    R,
    stop_on_jackknife,
    record,
    states,
    rec,
    meas,
    row,
    max_beta,
    final,
    path,
    tau,
    add,
    frec,
    fout,
    stops,
):
    m = q0.shape[0]
    n = m - 3
    dt = P[P_DT]
    sub = int(P[P_SUB])
    work = np.empty(10 * m + 12 + 2 * n)  # controller.work_size(n)
    S = np.empty(S_QPREV + m + n + 4 + 2 * m + 1)  # controller.state_size(n, 0)
    acc = np.empty(mt.ACCUMULATOR)
    offsets = np.empty(n)
    table = np.zeros((1, 3, 2))
    q = q0.copy()
    qk = np.empty(m)
    qn = np.empty(m)
    qm = np.empty(m)
    init_into(P, q0, S)
    mt.start(acc, max_beta, offsets, q0)
    for i in range(fout.shape[0]):
        fout[i] = 0.0
    npts = mt.path_points(path) if P[P_STRAT] == 3.0 else 0
    j = 0
    failed = False
    w_cmd, u_cmd = 0.0, 0.0  # the command the plant holds
    last_t = 0.0
    stepped = False
    ev = 0  # the next sample to step
    mode = 0.0
    for k in range(K + 1):
        t = k * dt
        jackknifed = mt.sample(acc, max_beta, offsets, q, k, t, goal, beta_max)
        if npts >= 2:
            mt.track(acc, path, npts, q)
        if k == K:
            break
        if stop_on_jackknife and jackknifed:
            mt.stop(acc)
            break
        for i in range(m):
            qk[i] = q[i]
        tp = t
        t_end = (k + 1) * dt
        rejected, refused = 0.0, 0.0
        while ev < K and tau[ev] < t_end:
            te = tau[ev]
            if stepped and not te > last_t:  # overtaken: the controller refuses it
                refused += 1.0
                ev += 1
                continue
            if te > tp:
                failed = _hold(
                    q,
                    qn,
                    tp,
                    te,
                    w_cmd,
                    u_cmd,
                    G,
                    kind,
                    p,
                    table,
                    dt,
                    sub,
                    work,
                    stops,
                    fout,
                    mode == 2.0,
                    acc,
                )
                if failed:
                    break
                tp = te
            for i in range(m):
                qm[i] = q[i] + add[ev, i] + (noise[ev, i] if noisy else 0.0)
            w0, u0, _ = step_into(P, G, S, work, te, qm, w_cmd, u_cmd, P[P_OLW], P[P_OLU], path)
            # what the command did: its step against the limits over the real elapsed time
            span = te - last_t if stepped else dt
            dw, du = abs(w0 - w_cmd), abs(u0 - u_cmd)
            fout[fl.F_DW] = max(fout[fl.F_DW], dw)
            fout[fl.F_DU] = max(fout[fl.F_DU], du)
            ratio = 0.0
            if P[P_DWMAX] < math.inf:
                ratio = max(ratio, dw / (P[P_DWMAX] * span))
            if P[P_DUMAX] < math.inf:
                ratio = max(ratio, du / (P[P_DUMAX] * span))
            fout[fl.F_RATIO] = max(fout[fl.F_RATIO], ratio)
            fout[fl.F_WMAX] = max(fout[fl.F_WMAX], abs(w0))
            fout[fl.F_UMAX] = max(fout[fl.F_UMAX], abs(u0))
            if ratio > 1.0 + RATIO_TOL or abs(w0) > P[P_WMAX] or abs(u0) > P[P_UMAX]:
                fout[fl.F_OUTSIDE] += 1.0
            fout[fl.F_STEPS] += 1.0
            # the controlled stops: start, standstill, resumption
            before, mode = mode, S[S_MEAS]
            c = int(fout[fl.F_NSTOPS]) - 1
            if mode == 2.0 and before != 2.0:
                c += 1
                fout[fl.F_NSTOPS] = c + 1
                if c < stops.shape[0]:
                    stops[c, 0], stops[c, 1], stops[c, 2] = te, np.nan, np.nan
                    stops[c, 3], stops[c, 4] = 0.0, abs(u_cmd)
            if 0 <= c < stops.shape[0]:
                if mode == 2.0 and w0 == 0.0 and u0 == 0.0 and math.isnan(stops[c, 1]):
                    stops[c, 1] = te
                if mode != 2.0 and before == 2.0:
                    stops[c, 2] = te
            rejected += S[S_REJ]
            w_cmd, u_cmd = w0, u0
            last_t = te
            stepped = True
            ev += 1
        if not failed:
            failed = _hold(
                q,
                qn,
                tp,
                t_end,
                w_cmd,
                u_cmd,
                G,
                kind,
                p,
                table,
                dt,
                sub,
                work,
                stops,
                fout,
                mode == 2.0,
                acc,
            )
        fout[fl.F_REFUSED] += refused
        mt.applied(acc, w_cmd, u_cmd)
        if record and k % R == 0:
            sw, su = slip_value(kind, p, 0, t + 0.5 * dt)
            rec[j, 0] = w_cmd
            rec[j, 1] = u_cmd
            rec[j, 2] = S[S_WANTW]
            rec[j, 3] = S[S_WANTU]
            rec[j, 4] = S[S_WN]
            rec[j, 5] = S[S_UN]
            rec[j, 6] = sw
            rec[j, 7] = su
            rec[j, 8] = S[S_RAWW]
            rec[j, 9] = S[S_RAWU]
            rec[j, 10] = S[S_DW]
            rec[j, 11] = S[S_DU]
            rec[j, 12] = S[S_PHASE]
            frec[j, 0] = mode
            frec[j, 1] = rejected
            frec[j, 2] = refused
            if noisy:
                for i in range(m):
                    meas[j, i] = qm[i]
            for i in range(m):
                states[j, i] = qk[i]
            j += 1
        if failed:
            break
    if record:
        for i in range(m):
            states[j, i] = qn[i] if failed else q[i]
    mt.finish(acc, q, goal, dt, S[S_PTIME], row)
    for i in range(m):
        final[i] = q[i]
    fout[fl.F_NPRED] = S[S_NPRED]
    fout[fl.F_TPRED] = S[S_TPRED]
    fout[fl.F_NREJ] = S[S_NREJ]
    fout[fl.F_NDROP] = S[S_NDROP]
    fout[fl.F_NSTOP] = S[S_NSTOP]
