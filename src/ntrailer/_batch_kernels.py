"""The compiled kernels of :mod:`ntrailer.batch` (numba, cached on disk).

One vehicle's sampled-data loop (:func:`run_one`) mirrors :func:`ntrailer.simulate`
line by line; :func:`run` spreads vehicles over threads. Imported only when the
batch engine is used, so that numba is not loaded otherwise.
"""

# ruff: noqa: D103

import math

import numba as nb
import numpy as np

from .control import _fit, wrap_angle
from .result import SETTLE_HEADING, SETTLE_POSITION

TWO_PI = 2.0 * math.pi
PI = math.pi
SETTLE_POS = SETTLE_POSITION
SETTLE_HEAD = SETTLE_HEADING
FloatArray = np.ndarray

jit = nb.njit(cache=True, fastmath=False, nogil=True)


# the scalar reference functions, compiled as they are: the same code, the same bits
wrap = jit(wrap_angle)
fit = jit(_fit)


@jit
def slip_at(kind: int, p: FloatArray, t: float) -> tuple[float, float]:
    if kind == 0:
        return 0.0, 0.0
    if kind == 1:
        if 0.05 <= t <= 0.2:
            return 1.0, 1.0
        return 0.0, 0.0
    if kind == 2:
        return p[0], p[1]
    if kind == 3:
        if t >= p[0]:
            return p[1], p[2]
        return 0.0, 0.0
    if kind == 4:
        if p[0] <= t <= p[1]:
            return p[2], p[3]
        return 0.0, 0.0
    s = math.sin(2.0 * PI * p[2] * t + p[3])
    return p[0] * s, p[1] * s


@jit
def rate(
    q: FloatArray, w0: float, u0: float, fc: FloatArray, dw: float, du: float, out: FloatArray
) -> None:
    n = fc.shape[0]
    out[2] = w0
    w = w0
    u = u0
    th_prev = q[2]
    for i in range(n):
        th = q[3 + i]
        b = th_prev - th
        c = math.cos(b)
        s = math.sin(b)
        w, u = -fc[i, 0] * c * w + fc[i, 1] * s * u, fc[i, 2] * s * w + c * u
        out[3 + i] = w
        th_prev = th
    w += dw
    u += du
    out[n + 2] = w
    out[0] = u * math.cos(th_prev)
    out[1] = u * math.sin(th_prev)


@jit
def last_velocity(
    q: FloatArray, w0: float, u0: float, fc: FloatArray, buf: FloatArray
) -> tuple[float, float]:
    """The last trailer's slip-free ``(ω_n, u_n)`` that the tractor input gives at ``q``."""
    m = q.shape[0]
    rate(q, w0, u0, fc, 0.0, 0.0, buf)
    return buf[m - 1], buf[0] * math.cos(q[m - 1]) + buf[1] * math.sin(q[m - 1])


@jit
def rate_known(
    q: FloatArray,
    w0: float,
    u0: float,
    fc: FloatArray,
    dw: float,
    du: float,
    out: FloatArray,
    cbeta: FloatArray,
    sbeta: FloatArray,
) -> None:
    """:func:`rate` at a state whose cos and sin of every β_i are already known."""
    n = fc.shape[0]
    out[2] = w0
    w = w0
    u = u0
    for i in range(n):
        c = cbeta[i]
        s = sbeta[i]
        w, u = -fc[i, 0] * c * w + fc[i, 1] * s * u, fc[i, 2] * s * w + c * u
        out[3 + i] = w
    w += dw
    u += du
    out[n + 2] = w
    th = q[n + 2]
    out[0] = u * math.cos(th)
    out[1] = u * math.sin(th)


@jit
def advance(
    q: FloatArray,
    t: float,
    w0: float,
    u0: float,
    fc: FloatArray,
    kind: int,
    p: FloatArray,
    sub: int,
    h: float,
    work: FloatArray,
    out: FloatArray,
    known: bool,
    cbeta: FloatArray,
    sbeta: FloatArray,
) -> None:
    m = q.shape[0]
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    x = work[4]
    cur = work[5]
    for i in range(m):
        cur[i] = q[i]
    h2 = 0.5 * h
    h6 = h / 6.0
    piecewise = kind != 5
    for j in range(sub):
        ts = t + j * h
        if piecewise:
            dw, du = slip_at(kind, p, ts + 0.5 * h)
            dw2, du2, dw4, du4 = dw, du, dw, du
        else:
            dw, du = slip_at(kind, p, ts)
            dw2, du2 = slip_at(kind, p, ts + h2)
            dw4, du4 = slip_at(kind, p, ts + h)
        if j == 0 and known:  # the sampled state: the inverse chain had its trig
            rate_known(cur, w0, u0, fc, dw, du, k1, cbeta, sbeta)
        else:
            rate(cur, w0, u0, fc, dw, du, k1)
        for i in range(m):
            x[i] = cur[i] + h2 * k1[i]
        rate(x, w0, u0, fc, dw2, du2, k2)
        for i in range(m):
            x[i] = cur[i] + h2 * k2[i]
        rate(x, w0, u0, fc, dw2, du2, k3)
        for i in range(m):
            x[i] = cur[i] + h * k3[i]
        rate(x, w0, u0, fc, dw4, du4, k4)
        for i in range(m):
            cur[i] = cur[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    for i in range(m):
        out[i] = cur[i]


@jit
def run_one(
    v: int,
    q0: FloatArray,
    fc: FloatArray,
    ic: FloatArray,
    goal: FloatArray,
    gains: FloatArray,
    law: int,
    est: int,
    kz_gain: float,
    kind: int,
    p: FloatArray,
    open_loop: bool,
    v_open: FloatArray,
    lim: FloatArray,
    scale: bool,
    beta_max: FloatArray,
    stop: bool,
    safe: bool,
    sp: FloatArray,
    Lv: FloatArray,
    Lhv: FloatArray,
    dt: float,
    K: int,
    sub: int,
    record: bool,
    states: FloatArray,
    inputs: FloatArray,
    metrics: FloatArray,
    max_beta: FloatArray,
    final: FloatArray,
) -> None:
    m = q0.shape[0]
    n = m - 3
    h = dt / sub
    work = np.empty((6, m))
    q = q0.copy()
    qn = np.empty(m)
    qp = np.empty(m)
    pred = np.empty(m)
    pw = np.empty(m)
    pu = np.empty(m)
    zero = np.zeros(4)
    unit_w = np.array([1.0, 0.0, 0.0, 0.0])
    unit_u = np.array([0.0, 1.0, 0.0, 0.0])
    offsets = np.empty(n)
    cbeta = np.empty(n)
    sbeta = np.empty(n)
    for i in range(n):
        b0 = q[2 + i] - q[3 + i]
        offsets[i] = b0 - wrap(b0)
        max_beta[i] = abs(b0 - offsets[i])
    xd, yd, thd = goal[0], goal[1], goal[2]
    cg, sg = math.cos(thd), math.sin(thd)
    rate_buf = np.empty(m)
    dh_w, dh_u = 0.0, 0.0
    aw, au = 0.0, 0.0  # applied input
    prev_w0, prev_u0 = 0.0, 0.0
    prev_wn, prev_un = 0.0, 0.0
    w_max, u_max, dw_max, du_max = lim[0], lim[1], lim[2], lim[3]
    rate_limited = (dw_max < np.inf) or (du_max < np.inf)
    max_w0, max_u0 = 0.0, 0.0
    phase = -1 if safe else 1  # -1 undecided, 0 approach, 1 park
    park_time = 0.0 if not safe else np.nan
    s_speed, s_radius, s_look, s_stage = sp[0], sp[1], sp[2], sp[3]
    s_train, s_acc, s_steer = sp[6], sp[7], sp[8]
    s_head, s_lat, s_loose = sp[9], sp[10], sp[11] > 0.5
    pk_w, pk_u = min(w_max, sp[5]), min(u_max, sp[4])
    jk_t, jk_j, jk_a = np.nan, np.nan, np.nan
    last_out = -1
    stopped = 0.0
    steps = K
    if record:
        for i in range(m):
            states[v, 0, i] = q[i]
    for k in range(K + 1):
        t = k * dt
        # summary of the state at sample k
        dx, dy = q[0] - xd, q[1] - yd
        ex, ey = cg * dx + sg * dy, -sg * dx + cg * dy
        eth = wrap(q[m - 1] - thd)
        if not (math.hypot(ex, ey) <= SETTLE_POS and abs(eth) <= SETTLE_HEAD):
            last_out = k
        if k > 0:
            for i in range(n):
                b = abs(q[2 + i] - q[3 + i] - offsets[i])
                if b > max_beta[i]:
                    max_beta[i] = b
        if math.isnan(jk_t):
            for i in range(n):
                bt = q[2 + i] - q[3 + i] - offsets[i]
                if abs(bt) > beta_max[i]:
                    jk_t, jk_j, jk_a = t, i + 1.0, bt
                    break
        if k == K:
            break
        if stop and not math.isnan(jk_t):
            stopped = 1.0
            steps = k
            break
        # estimate the slip
        raw_w, raw_u = 0.0, 0.0
        if k > 0 and est == 1:
            th0 = qp[m - 1]
            r_th = (q[m - 1] - th0) - prev_wn * dt
            r_x = (q[0] - qp[0]) - prev_un * math.cos(th0) * dt
            r_y = (q[1] - qp[1]) - prev_un * math.sin(th0) * dt
            raw_w = r_th / dt
            raw_u = (math.cos(q[m - 1]) * r_x + math.sin(q[m - 1]) * r_y) / dt
        elif k > 0 and est == 2:
            t0 = t - dt
            advance(qp, t0, prev_w0, prev_u0, fc, 2, zero, sub, h, work, pred, False, cbeta, sbeta)
            advance(qp, t0, prev_w0, prev_u0, fc, 2, unit_w, sub, h, work, pw, False, cbeta, sbeta)
            advance(qp, t0, prev_w0, prev_u0, fc, 2, unit_u, sub, h, work, pu, False, cbeta, sbeta)
            r0 = q[m - 1] - pred[m - 1]
            r1 = q[0] - pred[0]
            r2 = q[1] - pred[1]
            s0, s1, s2 = pw[m - 1] - pred[m - 1], pw[0] - pred[0], pw[1] - pred[1]
            u0_, u1, u2 = pu[m - 1] - pred[m - 1], pu[0] - pred[0], pu[1] - pred[1]
            a11 = s0 * s0 + s1 * s1 + s2 * s2
            a12 = s0 * u0_ + s1 * u1 + s2 * u2
            a22 = u0_ * u0_ + u1 * u1 + u2 * u2
            b1 = s0 * r0 + s1 * r1 + s2 * r2
            b2 = u0_ * r0 + u1 * r1 + u2 * r2
            det = a11 * a22 - a12 * a12
            if det > 0.0:
                raw_w = (a22 * b1 - a12 * b2) / det
                raw_u = (a11 * b2 - a12 * b1) / det
            else:
                raw_w = r0 / dt
                raw_u = (math.cos(q[m - 1]) * r1 + math.sin(q[m - 1]) * r2) / dt
        if kz_gain == 1.0:
            dh_w, dh_u = raw_w, raw_u
        else:
            dh_w = dh_w + kz_gain * (raw_w - dh_w)
            dh_u = dh_u + kz_gain * (raw_u - dh_u)
        # the strategy's phase (once parked, it stays)
        if safe and phase != 1:
            bmax = 0.0
            for i in range(n):
                bb = abs(q[2 + i] - q[3 + i] - offsets[i])
                if bb > bmax:
                    bmax = bb
            wide = 2.0 * abs(ey) * s_train <= ex * ex + ey * ey
            along = abs(wrap(eth - 2.0 * math.atan2(ey, ex))) <= s_head
            aligned = abs(ey) <= s_lat * ex and along and bmax <= 0.15 and wide
            if phase == -1:
                if s_loose:
                    brk = (ey * ey - ex * ex) * math.cos(eth) - 2.0 * ex * ey * math.sin(eth)
                    rev = brk < -0.1 * (ex * ex + ey * ey)
                    direct = ex > 0.0 and abs(eth) < math.pi / 3 and bmax < 0.5 and rev and wide
                else:
                    direct = ex > 0.0 and aligned
                phase = 1 if direct else 0
            elif ex >= s_stage and aligned:
                phase = 1
            if phase == 1:
                park_time = t
        a_w, a_u = (pk_w, pk_u) if safe and phase == 1 else (w_max, u_max)
        # the law and the inverse chain, or the tractor-led approach
        known = phase == 1 and not open_loop  # the inverse chain leaves cos, sin of beta
        if phase == 0:
            x0, y0 = q[0], q[1]
            for i in range(n, 0, -1):
                x0 += Lv[i - 1] * math.cos(q[2 + i]) + Lhv[i - 1] * math.cos(q[1 + i])
                y0 += Lv[i - 1] * math.sin(q[2 + i]) + Lhv[i - 1] * math.sin(q[1 + i])
            tdx, tdy = x0 - xd, y0 - yd
            tgy = -sg * tdx + cg * tdy
            tgth = wrap(q[2] - thd)
            lu = s_acc * dt
            u0 = au + max(-lu, min(lu, s_speed - au))
            ref = -math.atan2(tgy, s_look)
            w_lim = u0 / s_radius
            w0 = 2.0 * s_speed / s_look * wrap(ref - tgth)
            w0 = max(-w_lim, min(w_lim, w0))
            lw = s_steer * dt
            w0 = aw + max(-lw, min(lw, w0 - aw))
            w0 = max(-w_lim, min(w_lim, w0))
            wn, un = last_velocity(q, w0, u0, fc, rate_buf)
        elif not open_loop:
            th = eth
            c, s = math.cos(th), math.sin(th)
            sx = 1.0 if ex >= 0.0 else -1.0
            ul = gains[0] * sx * ((ey * ey - ex * ex) * c - 2.0 * ex * ey * s)
            wl = gains[1] * wrap(math.atan2(2.0 * ex * ey, ex * ex - ey * ey) - th)
            if law == 1:
                r = math.hypot(ex, ey)
                ul = ul / math.sqrt(r) if r > 0.0 else 0.0
            wn, un = wl - dh_w, ul - dh_u
            w, u = wn, un
            j = m - 1
            for i in range(n):
                b = q[j - 1] - q[j]
                cb, sb = math.cos(b), math.sin(b)
                cbeta[j - 3] = cb
                sbeta[j - 3] = sb
                w, u = -ic[i, 0] * cb * w + ic[i, 1] * sb * u, ic[i, 2] * sb * w + cb * u
                j -= 1
            w0, u0 = w, u
        else:
            w0, u0 = v_open[0], v_open[1]
            wn, un = last_velocity(q, w0, u0, fc, rate_buf)
        if (a_w < np.inf) or (a_u < np.inf) or rate_limited:
            w0, u0 = fit(w0, u0, a_w, a_u, scale)
            if rate_limited:
                dw, du = fit(w0 - aw, u0 - au, dw_max * dt, du_max * dt, scale)
                w0 = max(-a_w, min(a_w, aw + dw))
                u0 = max(-a_u, min(a_u, au + du))
        aw, au = w0, u0
        if abs(w0) > max_w0:
            max_w0 = abs(w0)
        if abs(u0) > max_u0:
            max_u0 = abs(u0)
        # the plant
        for i in range(m):
            qp[i] = q[i]
        advance(q, t, w0, u0, fc, kind, p, sub, h, work, qn, known, cbeta, sbeta)
        for i in range(m):
            q[i] = qn[i]
        prev_w0, prev_u0, prev_wn, prev_un = w0, u0, wn, un
        if record:
            inputs[v, k, 0] = w0
            inputs[v, k, 1] = u0
            for i in range(m):
                states[v, k + 1, i] = q[i]
    dx, dy = q[0] - xd, q[1] - yd
    ex, ey = cg * dx + sg * dy, -sg * dx + cg * dy
    metrics[0] = math.hypot(ex, ey)
    metrics[1] = wrap(q[m - 1] - thd)
    final_inside = metrics[0] <= SETTLE_POS and abs(metrics[1]) <= SETTLE_HEAD
    if final_inside:
        metrics[2] = 0.0 if last_out < 0 else (last_out + 1) * dt
    else:
        metrics[2] = np.nan
    metrics[3] = max_w0
    metrics[4] = max_u0
    metrics[5] = jk_t
    metrics[6] = jk_j
    metrics[7] = jk_a
    metrics[8] = stopped
    metrics[9] = steps
    metrics[10] = park_time
    for i in range(m):
        final[i] = q[i]


@nb.njit(cache=True, parallel=True, nogil=True)
def run(
    q0,
    fc,
    ic,
    goal,
    gains,
    law,
    est,
    kz_gain,
    kind,
    p,
    open_loop,
    v_open,
    lim,
    scale,
    beta_max,
    stop,
    safe,
    sp,
    Lv,
    Lhv,
    dt,
    K,
    sub,
    record,
    states,
    inputs,
    metrics,
    max_beta,
    final,
):
    B = q0.shape[0]
    for v in nb.prange(B):
        run_one(
            v,
            q0[v],
            fc[v],
            ic[v],
            goal[v],
            gains[v],
            law[v],
            est[v],
            kz_gain[v],
            kind[v],
            p[v],
            open_loop[v],
            v_open[v],
            lim[v],
            scale[v],
            beta_max[v],
            stop[v],
            safe[v],
            sp[v],
            Lv[v],
            Lhv[v],
            dt,
            K,
            sub,
            record,
            states,
            inputs,
            metrics[v],
            max_beta[v],
            final[v],
        )
