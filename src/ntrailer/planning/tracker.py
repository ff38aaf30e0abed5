r"""The receding horizon's tracking table, compiled: the linearised RK4 step and the Riccati gains.

Each new plan of ``planner = "mpc"`` (:func:`ntrailer.planning.mpc.window_table`) needs the
plan's reference integrated at about 10 ms over its window, the linearisation
``z_{k+1} ≈ A_k z_k + B_k v_k`` of every step, and the time-varying LQ gains of the
Riccati recursion backward along it. Evaluated by CasADi one step at a time
(:func:`ntrailer.planning.planner._linearised_step`), with the conversions of each call's
arguments and results, and the recursion in numpy, that took 68-70 % of the truck task's
``simulate`` CPU and 78 % of a Gym episode's (docs/performance.md, "The receding
horizon's cost"). Here the same arithmetic is compiled (numba, :func:`ntrailer._jit.jit`):

- :func:`rates` is the model of :func:`ntrailer.planning.ocp._model` (eqs. 1-4 with the
  tractor's speed and steering as states, the slip of eq. 3 on the last trailer) and its
  Jacobian ``∂ż/∂z``, in forward mode along the chain of eq. 5;
- :func:`linearised_window` integrates the reference (each interval from its node) by
  RK4 and carries the step's sensitivities through the four stages (``A_k = ∂z⁺/∂z``,
  ``B_k = ∂z⁺/∂v``: what CasADi's ``jacobian`` of the same RK4 step gives);
- :func:`riccati_gains` is :func:`ntrailer.planning.planner.tracking_table`'s recursion,
  with its 2 × 2 solve by Gaussian elimination with partial pivoting (LAPACK's ``gesv``).

They agree with the CasADi step and the numpy recursion to round-off
(``tests/test_mpc.py``). Loops over small dense matrices, no BLAS. Units: SI, angles
in radians.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from .._jit import jit

__all__ = ["linearised_window", "rates", "riccati_gains"]

FloatArray = NDArray[np.float64]


@jit
def rates(
    z: FloatArray,
    v: FloatArray,
    d0: float,
    d1: float,
    L: FloatArray,
    Lh: FloatArray,
    ell: float,
    f: FloatArray,
    J: FloatArray,
) -> None:
    """``f = ż(z, v, δ)`` and ``J = ∂ż/∂z`` (``∂ż/∂v`` is constant: rows ``u_0``, ``φ``).

    ``z = (x_n, y_n, θ_0..θ_n, u_0, φ)``, ``v = (du_0/dt, dφ/dt)``, the slip ``δ = (d0,
    d1)`` (rad/s, m/s) on the last trailer; ``L``, ``Lh`` the drawbars and hitch offsets,
    ``ell`` the wheelbase (m). ``f`` (n + 5) and ``J`` (n + 5, n + 5) are written.
    """
    n = L.shape[0]
    m = n + 3
    nz = m + 2
    J[:, :] = 0.0
    u = z[m]
    t = math.tan(z[m + 1])
    w = u * t / ell
    # the derivatives of the chain's w and u along z (forward mode), rows J[2 + i] as they go
    dw = np.zeros(nz)
    du = np.zeros(nz)
    dw[m] = t / ell
    dw[m + 1] = u * (1.0 + t * t) / ell
    du[m] = 1.0
    f[2] = w
    J[2, :] = dw
    for i in range(n):
        b = z[2 + i] - z[3 + i]
        c, s = math.cos(b), math.sin(b)  # J_i of eq. (5)
        a = -Lh[i] / L[i]
        w_next = a * c * w + s / L[i] * u
        u_next = Lh[i] * s * w + c * u
        for j in range(nz):
            dwj = a * c * dw[j] + s / L[i] * du[j]
            duj = Lh[i] * s * dw[j] + c * du[j]
            dw[j], du[j] = dwj, duj
        # b's own derivative: +1 along θ_{i}, -1 along θ_{i+1}
        dwb = -a * s * w + c / L[i] * u
        dub = Lh[i] * c * w - s * u
        dw[2 + i] += dwb
        dw[3 + i] -= dwb
        du[2 + i] += dub
        du[3 + i] -= dub
        w, u = w_next, u_next
        f[3 + i] = w
        J[3 + i, :] = dw
    f[m - 1] += d0  # eq. (3): the slip acts on the last trailer
    u = u + d1
    th = z[m - 1]
    ct, st = math.cos(th), math.sin(th)
    f[0] = u * ct
    f[1] = u * st
    for j in range(nz):
        J[0, j] = du[j] * ct
        J[1, j] = du[j] * st
    J[0, m - 1] -= u * st
    J[1, m - 1] += u * ct
    f[m] = v[0]
    f[m + 1] = v[1]


@jit
def _stage(
    J: FloatArray,
    S: FloatArray,
    Sv: FloatArray,
    Kz: FloatArray,
    Kv: FloatArray,
    m: int,
) -> None:
    """A stage's sensitivities ``Kz = J S`` and ``Kv = J Sv + ∂ż/∂v``."""
    nz = J.shape[0]
    for i in range(nz):
        for j in range(nz):
            acc = 0.0
            for k in range(nz):
                acc += J[i, k] * S[k, j]
            Kz[i, j] = acc
        for j in range(2):
            acc = 0.0
            for k in range(nz):
                acc += J[i, k] * Sv[k, j]
            Kv[i, j] = acc
    Kv[m, 0] += 1.0
    Kv[m + 1, 1] += 1.0


@jit
def _stage_start(z, c, k, Kz, Kv, zs, S, Sv):
    """An RK4 stage's point ``zs = z + c k``, its sensitivities ``S = I + c Kz``, ``Sv = c Kv``."""
    nz = z.shape[0]
    for i in range(nz):
        zs[i] = z[i] + c * k[i]
        for j in range(nz):
            S[i, j] = c * Kz[i, j]
        S[i, i] += 1.0
        for j in range(2):
            Sv[i, j] = c * Kv[i, j]


@jit
def linearised_window(
    nodes: FloatArray,
    V: FloatArray,
    d0: float,
    d1: float,
    h: float,
    sub: int,
    L: FloatArray,
    Lh: FloatArray,
    ell: float,
    Z: FloatArray,
    A: FloatArray,
    B: FloatArray,
) -> None:
    """The reference of a window and its linearisation, by RK4 steps of ``h`` s.

    Row ``k`` of ``V`` (K, 2) is the input over step ``k``; every ``sub`` steps the
    reference restarts from the plan's node ``nodes[k // sub]`` (the reverse is unstable:
    one integration over the whole plan would drift off it). Writes ``Z[0..K]``
    (``Z[k + 1]`` the RK4 step from ``Z[k]`` under the slip ``(d0, d1)`` held), ``A[k] =
    ∂Z[k + 1]/∂Z[k]`` and ``B[k] = ∂Z[k + 1]/∂V[k]``.
    """
    K = V.shape[0]
    nz = Z.shape[1]
    m = nz - 2
    k1 = np.zeros(nz)
    k2 = np.zeros(nz)
    k3 = np.zeros(nz)
    k4 = np.zeros(nz)
    zs = np.zeros(nz)
    J = np.zeros((nz, nz))
    S = np.zeros((nz, nz))
    Sv = np.zeros((nz, 2))
    K1z = np.zeros((nz, nz))
    K2z = np.zeros((nz, nz))
    K3z = np.zeros((nz, nz))
    K4z = np.zeros((nz, nz))
    K1v = np.zeros((nz, 2))
    K2v = np.zeros((nz, 2))
    K3v = np.zeros((nz, 2))
    K4v = np.zeros((nz, 2))
    K1v[m, 0] = 1.0
    K1v[m + 1, 1] = 1.0
    h2 = h / 2.0
    h6 = h / 6.0
    for k in range(K):
        if k % sub == 0:
            Z[k, :] = nodes[k // sub]
        z = Z[k]
        v = V[k]
        rates(z, v, d0, d1, L, Lh, ell, k1, K1z)
        # stage 2 from z + h/2 k1 (S = I + h/2 K1z, Sv = h/2 K1v), then 3 and 4 alike
        _stage_start(z, h2, k1, K1z, K1v, zs, S, Sv)
        rates(zs, v, d0, d1, L, Lh, ell, k2, J)
        _stage(J, S, Sv, K2z, K2v, m)
        _stage_start(z, h2, k2, K2z, K2v, zs, S, Sv)
        rates(zs, v, d0, d1, L, Lh, ell, k3, J)
        _stage(J, S, Sv, K3z, K3v, m)
        _stage_start(z, h, k3, K3z, K3v, zs, S, Sv)
        rates(zs, v, d0, d1, L, Lh, ell, k4, J)
        _stage(J, S, Sv, K4z, K4v, m)
        for i in range(nz):
            Z[k + 1, i] = z[i] + h6 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            for j in range(nz):
                A[k, i, j] = h6 * (K1z[i, j] + 2.0 * K2z[i, j] + 2.0 * K3z[i, j] + K4z[i, j])
            A[k, i, i] += 1.0
            for j in range(2):
                B[k, i, j] = h6 * (K1v[i, j] + 2.0 * K2v[i, j] + 2.0 * K3v[i, j] + K4v[i, j])


@jit
def riccati_gains(
    A: FloatArray, B: FloatArray, Q: FloatArray, R: FloatArray, P_end: FloatArray, gains: FloatArray
) -> None:
    """The TVLQR gains ``K_k`` of ``v = v_ref - K_k (z - z_ref)`` along ``A``, ``B``.

    The discrete Riccati recursion backward from ``P_end``: ``K_k = (R + B_kᵀ P B_k)⁻¹
    B_kᵀ P A_k``, ``P ← Q + A_kᵀ P (A_k - B_k K_k)``, symmetrised. Writes ``gains[k]``
    (2, n + 5) for ``k < K`` and ``gains[K] = gains[K - 1]``.
    """
    K = A.shape[0]
    nz = A.shape[1]
    P = P_end.copy()
    BtP = np.zeros((2, nz))
    N = np.zeros((2, nz))
    C = np.zeros((nz, nz))
    AtP = np.zeros((nz, nz))
    Pn = np.zeros((nz, nz))
    for k in range(K - 1, -1, -1):
        Ak = A[k]
        Bk = B[k]
        for a in range(2):
            for j in range(nz):
                acc = 0.0
                for i in range(nz):
                    acc += Bk[i, a] * P[i, j]
                BtP[a, j] = acc
        m00 = R[0, 0]
        m01 = R[0, 1]
        m10 = R[1, 0]
        m11 = R[1, 1]
        for i in range(nz):
            m00 += BtP[0, i] * Bk[i, 0]
            m01 += BtP[0, i] * Bk[i, 1]
            m10 += BtP[1, i] * Bk[i, 0]
            m11 += BtP[1, i] * Bk[i, 1]
        for a in range(2):
            for j in range(nz):
                acc = 0.0
                for i in range(nz):
                    acc += BtP[a, i] * Ak[i, j]
                N[a, j] = acc
        # (m00 m01; m10 m11) x = N: partial pivoting on the first column, as gesv
        if abs(m10) > abs(m00):
            m00, m01, m10, m11 = m10, m11, m00, m01
            for j in range(nz):
                N[0, j], N[1, j] = N[1, j], N[0, j]
        piv = m10 / m00
        u11 = m11 - piv * m01
        for j in range(nz):
            x1 = (N[1, j] - piv * N[0, j]) / u11
            gains[k, 1, j] = x1
            gains[k, 0, j] = (N[0, j] - m01 * x1) / m00
        G = gains[k]
        for i in range(nz):
            for j in range(nz):
                C[i, j] = Ak[i, j] - (Bk[i, 0] * G[0, j] + Bk[i, 1] * G[1, j])
        for i in range(nz):
            for j in range(nz):
                acc = 0.0
                for r in range(nz):
                    acc += Ak[r, i] * P[r, j]
                AtP[i, j] = acc
        for i in range(nz):
            for j in range(nz):
                acc = 0.0
                for r in range(nz):
                    acc += AtP[i, r] * C[r, j]
                Pn[i, j] = Q[i, j] + acc
        for i in range(nz):
            for j in range(nz):
                P[i, j] = 0.5 * (Pn[i, j] + Pn[j, i])
    if K > 0:
        gains[K] = gains[K - 1]
