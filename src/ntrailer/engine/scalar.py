"""The compiled loop: the controller step and the kinematic plant, for B vehicles at once.

:func:`run_one` is the sampled-data loop of one vehicle: measure (with delay and
noise), step the controller (:func:`ntrailer.control.controller.step_into`), hold its
command over the sample and advance the plant (:func:`ntrailer.plants.kinematic.advance`),
account for the summary (:mod:`ntrailer.engine.metrics`), and record what is asked for.
:data:`run_faulted` is the same loop with sensor faults plugged in (issue 24,
:func:`faulted_sample`): the code of :func:`run_one` compiled with :data:`FAULTS` true.
:func:`run_range` runs a range of a batch's vehicles; :func:`ntrailer.engine.batch.run_engine`
gives each thread its own (the kernels release the GIL). :func:`ntrailer.simulate` is a
batch of one, which calls :func:`run_one` itself and records everything;
:func:`ntrailer.engine.batch.simulate_batch` records only the summaries unless asked.

Recorded columns per sample (:data:`RECORD`), after the state. With a record stride
``R`` (``run_one``'s ``R``), only the samples ``k = 0, R, 2R, ...`` before the run's end
are recorded (their state, record row and measurement), and then the final state:
``ceil(steps / R)`` record rows and one state row more. The summary is accumulated
from every sample whatever ``R``.
"""

# ruff: noqa: D103, E501

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._jit import jit, variant
from ..control import faults as fl
from ..control._offsets import (
    ACC_SIZE,
    P_DELAY,
    P_DT,
    P_DUMAX,
    P_DWMAX,
    P_OLU,
    P_OLW,
    P_STRAT,
    P_SUB,
    P_UMAX,
    P_WMAX,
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
    STRATEGY_FOLLOW,
)
from ..control.controller import (
    TIME_SNAP,
    init_into,
    step_into,
    trig_offset,
)
from ..control.layout import RECORD as RECORD_LAYOUT
from ..model import geometry as geo
from ..model.slip import slip_value
from ..plants.kinematic import advance
from . import metrics as mt

RECORD = RECORD_LAYOUT.names
"""Columns of the per-sample record: applied and wanted tractor input, trailer command,
true slip, raw and filtered estimate, phase code."""
NREC = REC_SIZE

RATIO_TOL = 1e-6  # a rate ratio above 1 + this is a command outside the limits

FAULTS = False
"""Whether :func:`run_one` takes its samples at their own times with injected faults
(:func:`faulted_sample`): a compile-time constant, true in :data:`run_faulted` only, so
that numba drops the faults' code from the loop every fault-free run compiles."""

YARD = True
"""Whether :func:`run_one` accounts a yard's clearance (:mod:`ntrailer.model.geometry`): a
compile-time constant, false in :data:`run_open` (a run on an empty plane, and the
faulted loop: faults and yards are not run together), so that numba leaves the
clearance's code out of the loop a first ``ntrailer simulate`` compiles."""


def no_faults(m: int) -> tuple[np.ndarray, ...]:
    """:func:`run_one`'s fault inputs and outputs for a run without faults (``tau`` empty)."""
    return (
        np.zeros(0),
        np.zeros((1, m)),
        np.zeros((1, fl.FREC)),
        np.zeros(fl.FOUT),
        np.zeros((1, fl.STOP_COLUMNS)),
    )


@jit
def run_one(v, batch, K, R, record, tau, add, frec, fout, stops):
    """The sampled-data loop of one vehicle (see the module docstring).

    With :data:`FAULTS`, its samples are :func:`faulted_sample`'s (``tau``, ``add``: the
    schedule of :func:`ntrailer.control.faults.schedule`; ``frec``, ``fout``, ``stops``: what the
    faults did); else ``tau`` ... ``stops`` are unused (:func:`no_faults`). The run is
    row ``v`` of ``batch`` (:class:`ntrailer.engine.arrays.BatchArrays`: its inputs,
    and its outputs, written here; an input the run does not use is the shared row 0);
    ``K`` samples, every ``R``-th recorded if ``record``.
    """
    b = batch
    z = v - v  # row 0 of an input the run does not use, typed as v
    noisy, kind, ol_tabled = b.noisy[v], b.kind[v], b.ol_tabled[v]
    stop_on_jackknife = b.stop_on_jackknife[v]
    P, G, beta_max, goal, q0, p = b.P[v], b.G[v], b.beta_max[v], b.goal[v], b.q0[v], b.p[v]
    noise = b.noise[v if noisy else z]
    table, rec_slip = b.table[v if kind >= 6 else z], b.rec_slip[v if kind >= 6 else z]
    ol_table = b.ol_table[v if ol_tabled else z]
    states, rec = b.states[v if record else z], b.rec[v if record else z]
    meas = b.meas[v if record and noisy else z]
    row, max_beta, final, clr = b.rows[v], b.max_beta[v], b.final[v], b.clrs[v]
    path, yard = b.paths[v], b.yards[v]
    m = q0.shape[0]
    n = m - 3
    zero = m - m  # offset 0 as a run-time int: a literal 0 compiles the callee apart
    dt = P[P_DT]
    sub = int(P[P_SUB])
    h = dt / sub
    D = int(P[P_DELAY])
    tabled = kind >= 6
    work = np.empty(10 * m + 12 + 2 * n)  # controller.work_size(n)
    S = np.empty(S_QPREV + m + n + 4 * (D + 1) + 2 * m + 1)  # controller.state_size
    ring = np.empty((D + 1, m))
    acc = np.empty(ACC_SIZE)
    offsets = np.empty(n)
    q = q0.copy()
    qk = np.empty(m)  # the state at the sample (the faulted loop advances q in pieces)
    qn = np.empty(m)
    qm = np.empty(m)
    init_into(P, q0, S)
    mt.start(acc, max_beta, offsets, q0)
    npts = mt.path_points(path) if P[P_STRAT] == STRATEGY_FOLLOW else 0  # strategy follow's path
    # the yard (geometry.yard_array; zeros: none): clearance accounted at every sample
    in_yard = YARD and yard.shape[0] > 0 and yard[0] != 0.0
    if YARD:
        views = geo.yard_views(yard)
    GL, GLh = G[:, 0].copy(), G[:, 1].copy()
    geo.clearance_start(clr)
    j = 0  # recorded rows so far: samples 0, R, 2R, ...
    failed = False
    aw, au = 0.0, 0.0  # the command the plant holds
    if FAULTS:
        for i in range(fout.shape[0]):
            fout[i] = 0.0
    ev = 0  # the faulted loop's next sample to step
    last_t = 0.0  # ... the time of its last stepped one
    stepped = False
    mode = rejected = refused = 0.0  # ... measurement status, rejected, refused samples
    for k in range(K + 1):
        t = k * dt
        # account(...) and record_row(...) below, written out: called every sample, even as
        # twins numba inlines, they made simulate(duration=20) 1.11-1.14x slower than the
        # previous main in turn (bench/bench_against.py), where this loop measured 0.89x
        jackknifed = mt.sample(acc, max_beta, offsets, q, k, t, goal, beta_max)
        if npts >= 2:
            mt.track(acc, path, npts, q)
        if YARD:
            if in_yard:
                geo.clearance_sample(clr, q, t, GL, GLh, views)
        if k == K:
            break
        if stop_on_jackknife and jackknifed:
            mt.stop(acc)
            break
        if FAULTS:
            for i in range(m):
                qk[i] = q[i]
            ev, last_t, stepped, mode, w0, u0, failed, rejected, refused = faulted_sample(
                P,
                G,
                S,
                work,
                q,
                qn,
                qm,
                k,
                K,
                aw,
                au,
                kind,
                p,
                table,
                noise,
                noisy,
                path,
                tau,
                add,
                fout,
                stops,
                acc,
                ev,
                last_t,
                stepped,
                mode,
            )
            mt.applied(acc, w0, u0)
        else:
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
        aw, au = w0, u0
        if record and k % R == 0:
            if tabled:
                sw, su = rec_slip[k, 0], rec_slip[k, 1]
            else:
                sw, su = slip_value(kind, p, zero, t + 0.5 * dt)
            rec[j, REC_W0] = w0  # record_row(rec, j, w0, u0, sw, su, S), written out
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
            if FAULTS:
                frec[j, fl.FREC_MODE] = mode
                frec[j, fl.FREC_REJECTED] = rejected
                frec[j, fl.FREC_REFUSED] = refused
            if noisy:
                for i in range(m):
                    meas[j, i] = qm[i]
            for i in range(m):
                states[j, i] = qk[i] if FAULTS else q[i]
            j += 1
        if failed:
            break
        if not FAULTS:  # the faulted sample has advanced q itself
            for i in range(m):
                q[i] = qn[i]
    if record:  # the last state, whatever the stride (the failing one for a failed run)
        for i in range(m):
            states[j, i] = qn[i] if failed else q[i]
    mt.finish(acc, q, goal, dt, S[S_PTIME], row)
    for i in range(m):
        final[i] = q[i]
    if FAULTS:
        fout[fl.F_NPRED] = S[S_NPRED]
        fout[fl.F_TPRED] = S[S_TPRED]
        fout[fl.F_NREJ] = S[S_NREJ]
        fout[fl.F_NDROP] = S[S_NDROP]
        fout[fl.F_NSTOP] = S[S_NSTOP]


@jit
def account(
    acc, max_beta, offsets, q, k, t, goal, beta_max, path, npts, clr, GL, GLh, views, in_yard
):
    """Sample ``k``'s accounting at time ``t``; whether a joint has jackknifed.

    The summary (:func:`ntrailer.engine.metrics.sample`), the follower's distance from its
    path (``npts`` points of ``path``, when 2 or more) and, ``in_yard``, the clearance
    (:func:`ntrailer.model.geometry.clearance_sample` with the hitch lengths ``GL, GLh``): the
    engine's loop and the plant's (:func:`ntrailer.engine.simulate.plant_loop`) both call it.
    """
    jackknifed = mt.sample(acc, max_beta, offsets, q, k, t, goal, beta_max)
    if npts >= 2:
        mt.track(acc, path, npts, q)
    if in_yard:
        geo.clearance_sample(clr, q, t, GL, GLh, views)
    return jackknifed


@jit
def record_row(rec, j, w0, u0, sw, su, S):
    """Record row ``j`` (:data:`RECORD`): the applied input, the controller state ``S``, the slip."""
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


def measurement_noise(config: Any) -> np.ndarray | None:
    """A run's measurement noise at every sample, ``(K, n + 3)``, from its seed (None: none)."""
    if config.noise == (0.0, 0.0):
        return None
    n = config.vehicle.n
    sp, sa = config.noise
    sigma = np.array([sp, sp] + [sa] * (n + 1))
    return np.random.default_rng(config.seed).standard_normal((config.samples, n + 3)) * sigma


def goal_row(target: Any) -> np.ndarray:
    """The goal as the loops take it: ``x, y, θ, cos θ, sin θ``."""
    return np.array([*target, math.cos(target[2]), math.sin(target[2])], dtype=float)


@jit
def faulted_sample(
    P,
    G,
    S,
    work,
    q,
    qn,
    qm,
    k,
    K,
    w_cmd,
    u_cmd,
    kind,
    p,
    table,
    noise,
    noisy,
    path,
    tau,
    add,
    fout,
    stops,
    acc,
    ev,
    last_t,
    stepped,
    mode,
):
    """Sample ``k`` of :data:`run_faulted`: the samples ``tau[ev] < (k + 1) dt`` stepped.

    The controller steps at each sample's own time ``tau[ev]`` (jitter, late samples)
    on the state plus the injected faults ``add[ev]`` (NaN: missing; an outlier's
    offset); the plant holds each command from its sample's time to the next stepped
    one's (:func:`hold`), in place on ``q``. A sample whose time does not follow the
    last stepped one is refused (the controller's rule), the command held. Also
    accounts what the faults did in ``fout`` and ``stops``: the worst command step and
    its ratio to the rate limits over the real elapsed time, commands outside the
    limits, and each controlled stop (start, standstill, resumption, the last
    trailer's distance, the speed it began at).

    Returns ``ev, last_t, stepped, mode`` (the loop's state for the next sample), the
    command held at the sample's end, whether the state failed (``qn`` holds it), and
    the entries rejected and samples refused in this sample.
    """
    m = q.shape[0]
    dt = P[P_DT]
    sub = int(P[P_SUB])
    t = k * dt
    tp = t
    t_end = (k + 1) * dt
    rejected, refused = 0.0, 0.0
    failed = False
    while ev < K and tau[ev] < t_end:
        te = tau[ev]
        if stepped and not te > last_t:  # overtaken: the controller refuses it
            refused += 1.0
            ev += 1
            continue
        if te > tp:
            failed = hold(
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
        failed = hold(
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
    return ev, last_t, stepped, mode, w_cmd, u_cmd, failed, rejected, refused


@jit
def hold(q, qn, t0, t1, w, u, G, kind, p, table, dt, sub, work, stops, fout, stopping, acc):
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
def run_range(lo, hi, batch, K, R, record):
    """Vehicles ``lo`` to ``hi - 1`` of a batch, in turn, on the calling thread (no faults).

    ``batch``: :class:`ntrailer.engine.arrays.BatchArrays`, whose inputs that no vehicle
    uses are a single shared row (row 0); :func:`ntrailer.engine.batch.run_engine` gives
    each thread its own range.
    """
    m = batch.q0.shape[1]
    tau, add = np.zeros(0), np.zeros((1, m))  # no_faults(m)
    frec, fout, stops = np.zeros((1, fl.FREC)), np.zeros(fl.FOUT), np.zeros((1, fl.STOP_COLUMNS))
    for v in range(lo, hi):
        run_one(v, batch, K, R, record, tau, add, frec, fout, stops)


run_faulted = variant(run_one, "faulted", FAULTS=True, YARD=False)
""":func:`run_one` with sensor faults plugged in (:func:`faulted_sample`): the same code
with :data:`FAULTS` true (and :data:`YARD` false: a run with faults has no yard).
Without faults the engine runs :func:`run_one` or :data:`run_open`, whose compiles leave
the faults' code out."""

run_open = variant(run_one, "open", YARD=False)
""":func:`run_one` for a run with no yard: the same code with :data:`YARD` false, its
clearance's code left out of the compile (the numbers are :func:`run_one`'s, bit for bit:
its clearance row stays as :func:`ntrailer.model.geometry.clearance_start` leaves it)."""

run_range_open = variant(run_range, "open", run_one=run_open)
""":func:`run_range` of a batch with no yard: its vehicles in :data:`run_open`."""
