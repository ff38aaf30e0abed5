"""The compiled loop: the controller step and the kinematic plant, for B vehicles at once.

:func:`run_one` is the sampled-data loop of one vehicle: measure (with delay and
noise), step the controller (:func:`ntrailer.controller.step_into`), hold its
command over the sample and advance the plant (:func:`ntrailer.plant.advance`),
account for the summary (:mod:`ntrailer.metrics`), and record what is asked for.
:func:`run_range` runs a range of a batch's vehicles; :func:`ntrailer.batch.run_engine`
gives each thread its own (the kernels release the GIL). :func:`ntrailer.simulate` is a
batch of one, which calls :func:`run_one` itself and records everything;
:func:`ntrailer.batch.simulate_batch` records only the summaries unless asked.

Recorded columns per sample (:data:`RECORD`), after the state. With a record stride
``R`` (``run_one``'s ``R``), only the samples ``k = 0, R, 2R, ...`` before the run's end
are recorded (their state, record row and measurement), and then the final state:
``ceil(steps / R)`` record rows and one state row more. The summary is accumulated
from every sample whatever ``R``.
"""

# ruff: noqa: D103, E501

from __future__ import annotations

import numpy as np

from . import geometry as geo
from . import metrics as mt
from ._jit import jit
from ._offsets import (
    ACC_SIZE,
    P_DELAY,
    P_DT,
    P_OLU,
    P_OLW,
    P_STRAT,
    P_SUB,
    REC_EST_U,
    REC_EST_W,
    REC_PHASE,
    REC_RAW_U,
    REC_RAW_W,
    REC_SIZE,
    REC_SLIP_U,
    REC_SLIP_W,
    REC_U0,
    REC_U0_WANTED,
    REC_UN,
    REC_W0,
    REC_W0_WANTED,
    REC_WN,
    S_DU,
    S_DW,
    S_PHASE,
    S_PTIME,
    S_QPREV,
    S_RAWU,
    S_RAWW,
    S_UN,
    S_WANTU,
    S_WANTW,
    S_WN,
    STRATEGY_FOLLOW,
)
from .controller import (
    init_into,
    step_into,
    trig_offset,
)
from .layout import RECORD as RECORD_LAYOUT
from .plant import advance
from .slip import slip_value

RECORD = RECORD_LAYOUT.names
"""Columns of the per-sample record: applied and wanted tractor input, trailer command,
true slip, raw and filtered estimate, phase code."""
NREC = REC_SIZE


@jit
def run_one(
    P,
    G,
    beta_max,
    goal,
    q0,
    noise,
    noisy,
    kind,
    p,
    table,
    rec_slip,
    ol_table,
    ol_tabled,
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
    yard,
    clr,
):
    m = q0.shape[0]
    n = m - 3
    zero = m - m  # offset 0 as a run-time int: a literal 0 compiles the callee apart
    dt = P[P_DT]
    sub = int(P[P_SUB])
    h = dt / sub
    D = int(P[P_DELAY])
    tabled = kind >= 6
    work = np.empty(10 * m + 12 + 2 * n)  # controller.work_size(n)
    S = np.empty(S_QPREV + m + n + 4 * (D + 1) + 1)  # controller.state_size
    ring = np.empty((D + 1, m))
    acc = np.empty(ACC_SIZE)
    offsets = np.empty(n)
    q = q0.copy()
    qn = np.empty(m)
    qm = np.empty(m)
    init_into(P, q0, S)
    mt.start(acc, max_beta, offsets, q0)
    npts = mt.path_points(path) if P[P_STRAT] == STRATEGY_FOLLOW else 0  # strategy follow's path
    # the yard (geometry.yard_array; zeros: none): clearance accounted at every sample
    in_yard = yard.shape[0] > 0 and yard[0] != 0.0
    views = geo.yard_views(yard)
    GL, GLh = G[:, 0].copy(), G[:, 1].copy()
    geo.clearance_start(clr)
    j = 0  # recorded rows so far: samples 0, R, 2R, ...
    failed = False
    aw, au = 0.0, 0.0
    for k in range(K + 1):
        t = k * dt
        jackknifed = mt.sample(acc, max_beta, offsets, q, k, t, goal, beta_max)
        if npts >= 2:
            mt.track(acc, path, npts, q)
        if in_yard:
            geo.clearance_sample(clr, q, t, GL, GLh, views)
        if k == K:
            break
        if stop_on_jackknife and jackknifed:
            mt.stop(acc)
            break
        # 1. measure: the state of D samples ago, plus noise
        if noisy:
            nk = k if noise.shape[0] == K else 0  # a row of zeros: delay without noise
            slot = k % (D + 1)
            for i in range(m):
                ring[slot, i] = q[i]
            src = (k - D) % (D + 1)
            for i in range(m):
                base = ring[src, i] if k >= D else q0[i]
                qm[i] = base + noise[nk, i]
        else:
            for i in range(m):
                qm[i] = q[i]
        # 2. the controller
        if ol_tabled:
            olw, olu = ol_table[k, 0], ol_table[k, 1]
        else:
            olw, olu = P[P_OLW], P[P_OLU]
        w0, u0, known = step_into(P, G, S, work, t, qm, aw, au, olw, olu, path)
        aw, au = w0, u0
        mt.applied(acc, w0, u0)
        # 3. the plant over one sample, with the true slip
        advance(
            q,
            zero,
            t,
            w0,
            u0,
            G,
            kind,
            p,
            zero,
            table,
            k * sub,
            sub,
            h,
            work,
            qn,
            zero,
            known and not noisy,
            work,
            trig_offset(m),
        )
        failed = mt.check_state(acc, qn, t + dt)
        if record and k % R == 0:
            if tabled:
                sw, su = rec_slip[k, 0], rec_slip[k, 1]
            else:
                sw, su = slip_value(kind, p, zero, t + 0.5 * dt)
            rec[j, REC_W0] = w0
            rec[j, REC_U0] = u0
            rec[j, REC_W0_WANTED] = S[S_WANTW]
            rec[j, REC_U0_WANTED] = S[S_WANTU]
            rec[j, REC_WN] = S[S_WN]
            rec[j, REC_UN] = S[S_UN]
            rec[j, REC_SLIP_W] = sw
            rec[j, REC_SLIP_U] = su
            rec[j, REC_RAW_W] = S[S_RAWW]
            rec[j, REC_RAW_U] = S[S_RAWU]
            rec[j, REC_EST_W] = S[S_DW]
            rec[j, REC_EST_U] = S[S_DU]
            rec[j, REC_PHASE] = S[S_PHASE]
            if noisy:
                for i in range(m):
                    meas[j, i] = qm[i]
            for i in range(m):
                states[j, i] = q[i]
            j += 1
        if failed:
            break
        for i in range(m):
            q[i] = qn[i]
    if record:  # the last state, whatever the stride (the failing one for a failed run)
        for i in range(m):
            states[j, i] = qn[i] if failed else q[i]
    mt.finish(acc, q, goal, dt, S[S_PTIME], row)
    for i in range(m):
        final[i] = q[i]


@jit
def run_range(
    lo,
    hi,
    P,
    G,
    beta_max,
    goal,
    q0,
    noise,
    noisy,
    kind,
    p,
    table,
    rec_slip,
    ol_table,
    ol_tabled,
    K,
    R,
    stop_on_jackknife,
    record,
    states,
    rec,
    meas,
    rows,
    max_beta,
    final,
    paths,
    yards,
    clrs,
):
    """Vehicles ``lo`` to ``hi - 1`` of a batch, in turn, on the calling thread.

    An input that no vehicle of the batch uses is a single shared row (row 0);
    :func:`ntrailer.batch.run_engine` gives each thread its own range.
    """
    for v in range(lo, hi):
        z = v - v  # index 0 of v's type: the shared dummy row of an unused input
        run_one(
            P[v],
            G[v],
            beta_max[v],
            goal[v],
            q0[v],
            noise[v if noisy[v] else z],
            noisy[v],
            kind[v],
            p[v],
            table[v if kind[v] >= 6 else z],
            rec_slip[v if kind[v] >= 6 else z],
            ol_table[v if ol_tabled[v] else z],
            ol_tabled[v],
            K,
            R,
            stop_on_jackknife[v],
            record,
            states[v if record else z],
            rec[v if record else z],
            meas[v if record and noisy[v] else z],
            rows[v],
            max_beta[v],
            final[v],
            paths[v],
            yards[v],
            clrs[v],
        )
