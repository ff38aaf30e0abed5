r"""The dock's time-optimal control problem, transcribed stage-wise for fatrop or IPOPT.

:func:`ntrailer.planning.planner.plan` and the receding-horizon dock (``planner = "mpc"``,
:mod:`ntrailer.planning.mpc`) solve the same problem (``docs/dock.md``)

.. math::

   \min T \quad\text{s.t.}\quad z_{k+1} = F(z_k, v_k, T / N),\; z_0 = z(t),\;
   z_N = z_\text{goal},\; |u_0| \le u_\text{max},\; |\dot u_0| \le a_\text{max},\;
   |\varphi| \le \varphi_\text{max},\; |\dot\varphi| \le \dot\varphi_\text{max},\;
   |\beta_i| \le \beta_\text{max},

on eqs. (1)-(4) with the last trailer's slip ``δ`` of eq. (3) in the prediction, fading
as ``exp(-τ / SLIP_MEMORY)`` over the horizon (zero for an offline plan; the ``model``
estimator's ``δ̂`` for the receding horizon, which re-estimates it at every replan).
It is written the way a structure-exploiting solver wants it: the variables stage by
stage, ``w = (x_0, v_0, x_1, v_1, …, x_N)`` with ``x_k = (q, u_0, φ, T)`` (the free time
``T`` a state that stays constant, ``T_{k+1} = T_k``: it couples the stages only through
the dynamics), each gap-closing constraint ``x_{k+1} - F(x_k, v_k)`` followed by the
stage's joint bounds, the start and the goal as bounds of ``x_0`` and ``x_N``. CasADi's
fatrop interface detects that structure itself (``structure_detection`` ``auto``, its
default) and solves the KKT system by a Riccati recursion; IPOPT solves the same NLP by a
sparse factorisation. Everything is built in SX (the expanded expression graph), once per
vehicle, bounds and transcription, and cached for the process.

Units: SI, angles in radians.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError

__all__ = ["SOLVERS", "Bounds", "Solution", "Transcription", "transcription"]

FloatArray = NDArray[np.float64]

SOLVERS = ("fatrop", "ipopt")
"""The NLP solvers of the planned dock (``solver``): both ship in the casadi wheel."""

T_MIN = 0.05
"""The shortest manoeuvre (s) the transcription allows (a floor for the free time)."""

SLIP_MEMORY = 2.0
"""The slip ``δ`` of the prediction fades as ``exp(-τ / SLIP_MEMORY)`` over the horizon (s)
by default (a parameter of the NLP: :meth:`Transcription.solve`'s ``slip_memory``)."""

OPTIMISE = "-O1"
"""The C compiler's optimisation of the generated NLP functions (built once, cached)."""


@dataclass(frozen=True)
class Bounds:
    """The plan's limits: the run's limits times the planner's margin.

    Attributes
    ----------
    u_max, a_max : float
        ``|u_0|`` (m/s) and ``|du_0/dt|`` (m/s²).
    phi_max, phi_rate : float
        ``|φ|`` (rad) and ``|dφ/dt|`` (rad/s; ``inf``: unbounded).
    wheelbase : float
        The tractor's ``ℓ`` (m).
    beta_max : tuple of float
        ``|β_i|`` (rad), one per joint.
    """

    u_max: float
    a_max: float
    phi_max: float
    phi_rate: float
    wheelbase: float
    beta_max: tuple[float, ...]


@dataclass(frozen=True, eq=False)
class Solution:
    """One solve: the nodes, the solver's verdict and what warm-starts the next.

    Attributes
    ----------
    duration : float
        The manoeuvre's ``T`` (s).
    states : ndarray, shape (N + 1, n + 5)
        ``(q, u_0, φ)`` at the nodes.
    inputs : ndarray, shape (N, 2)
        ``(du_0/dt, dφ/dt)`` over each interval (m/s², rad/s).
    success : bool
        Whether the solver converged.
    status : str
        Its return status.
    iterations : int
    wall_time : float
        The solve's wall time (s).
    w, lam_w, lam_g : ndarray
        Primal and dual solution (the next solve's warm start).
    """

    duration: float
    states: FloatArray
    inputs: FloatArray
    success: bool
    status: str
    iterations: int
    wall_time: float
    w: FloatArray
    lam_w: FloatArray
    lam_g: FloatArray


def _stages(ca: Any, step: Any, X: list[Any], V: list[Any], p: Any, n: int) -> Any:
    """The constraints stage by stage: the gap ``x_{k+1} - F(x_k, v_k)``, then the joints.

    ``p = (δ_ω, δ_u, 1/τ)``: the slip of eq. (3) in the prediction, fading as
    ``exp(-t_k / τ)`` at the stage's time ``t_k = k T / N`` (``1/τ = 0``: held).
    """
    N = len(V)
    nx = X[0].shape[0]
    g = []
    for k in range(N):
        fade = ca.exp(-k * X[k][nx - 1] / N * p[2])
        nxt, inner = step(X[k], V[k], p[:2] * fade)
        g.append(X[k + 1] - nxt)  # the gap-closing constraint, fatrop's form
        g.append(ca.vertcat(*[X[k][2 + i] - X[k][3 + i] for i in range(n)], inner))
    g.append(ca.vertcat(*[X[N][2 + i] - X[N][3 + i] for i in range(n)]))
    return ca.vertcat(*g)


def _model(ca: Any, L: tuple[float, ...], Lh: tuple[float, ...], ell: float) -> Any:
    """``f(z, v, δ)``: eqs. (1)-(4) with speed and steering as states, slip of eq. (3)."""
    n = len(L)
    m = n + 3
    z = ca.SX.sym("z", m + 2)
    v = ca.SX.sym("v", 2)
    d = ca.SX.sym("d", 2)
    u = z[m]
    w = u * ca.tan(z[m + 1]) / ell
    rates = [w]
    for i in range(n):
        b = z[2 + i] - z[3 + i]
        c, sn = ca.cos(b), ca.sin(b)  # J_i of eq. (5)
        w, u = -Lh[i] / L[i] * c * w + sn / L[i] * u, Lh[i] * sn * w + c * u
        rates.append(w)
    rates[-1] = rates[-1] + d[0]  # eq. (3): the slip acts on the last trailer
    u = u + d[1]
    th = z[m - 1]
    zdot = ca.vertcat(u * ca.cos(th), u * ca.sin(th), *rates, v[0], v[1])
    return ca.Function("f", [z, v, d], [zdot])


class Transcription:
    """The stage-wise NLP of one vehicle, bounds and grid, with its solver (cached).

    Parameters
    ----------
    L, Lh : tuple of float
        The trailers' drawbars and hitch offsets (m).
    bounds : Bounds
    intervals : int
        ``N``.
    substeps : int
        RK4 steps per interval; the joint bounds hold after each.
    solver : {"fatrop", "ipopt"}
    codegen : bool
        Evaluate the NLP's functions (cost, constraints, their derivatives, the
        Lagrangian's Hessian) by C code that CasADi generates from the NLP's MX graph
        (each stage a call of the one stage function, so its code and its derivatives'
        are written once) and the system's C compiler builds at first use
        (:data:`OPTIMISE`: about 19 s of CPU for the truck's 50 stages), cached by
        vehicle and grid in ``$XDG_CACHE_HOME/ntrailer/ocp`` (default
        ``~/.cache/ntrailer``), as numba caches its code; without a compiler, or with
        ``NTRAILER_CODEGEN=0``, the expanded SX graph is interpreted (about 4 times slower).
    """

    def __init__(
        self,
        L: tuple[float, ...],
        Lh: tuple[float, ...],
        bounds: Bounds,
        intervals: int,
        substeps: int,
        solver: str,
        codegen: bool = False,
    ) -> None:
        import casadi as ca

        if solver not in SOLVERS:
            raise InputError(f"solver = {solver!r} must be one of {', '.join(SOLVERS)}")
        self.n = n = len(L)
        self.m = m = n + 3
        self.nx = nx = m + 3
        self.N = N = intervals
        self.solver_name = solver
        self.bounds = bounds
        f = _model(ca, L, Lh, bounds.wheelbase)
        x = ca.SX.sym("x", nx)
        v = ca.SX.sym("v", 2)
        d = ca.SX.sym("d", 2)
        h = x[nx - 1] / N / substeps
        z = x[: m + 2]
        joints = []
        for j in range(substeps):
            k1 = f(z, v, d)
            k2 = f(z + h / 2 * k1, v, d)
            k3 = f(z + h / 2 * k2, v, d)
            k4 = f(z + h * k3, v, d)
            z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if j < substeps - 1:
                joints += [z[2 + i] - z[3 + i] for i in range(n)]
        step = ca.Function("F", [x, v, d], [ca.vertcat(z, x[nx - 1]), ca.vertcat(*joints)])
        self.step = step
        beta = list(bounds.beta_max)
        lbg: list[float] = []
        ubg: list[float] = []
        for _ in range(N):
            lbg += [0.0] * nx + [-b for b in beta] * substeps
            ubg += [0.0] * nx + beta * substeps
        lbg += [-b for b in beta]
        ubg += beta
        self.nw = nw = N * (nx + 2) + nx
        X = [ca.SX.sym(f"x{k}", nx) for k in range(N + 1)]
        V = [ca.SX.sym(f"v{k}", 2) for k in range(N)]
        w = ca.vertcat(*[e for k in range(N) for e in (X[k], V[k])], X[N])
        p = ca.SX.sym("p", 3)
        nlp = {"x": w, "f": X[N][nx - 1], "g": _stages(ca, step, X, V, p, n), "p": p}
        # the same NLP on the MX graph, where each stage calls the one function F: its
        # generated C code holds F and its derivatives once (1.7 MB for the truck, against
        # 9 MB unrolled), so an optimising compile is affordable and 2-8 times faster
        wm = ca.MX.sym("w", nw)
        at = [k * (nx + 2) for k in range(N + 1)]
        Xm = [wm[o : o + nx] for o in at]
        Vm = [wm[o + nx : o + nx + 2] for o in at[:N]]
        pm = ca.MX.sym("p", 3)
        self._nlp_mx = {"x": wm, "f": Xm[N][nx - 1], "g": _stages(ca, step, Xm, Vm, pm, n), "p": pm}
        self.lbg = np.array(lbg)
        self.ubg = np.array(ubg)
        if solver == "fatrop":
            opts: dict[str, Any] = {
                "expand": True,
                "print_time": False,
                "structure_detection": "auto",
                "equality": [lo == hi for lo, hi in zip(lbg, ubg)],
                "fatrop": {"print_level": 0, "tol": 1e-9, "max_iter": 3000},
            }
        else:
            opts = {
                "expand": True,
                "print_time": False,
                "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-9, "max_iter": 3000},
            }
        self._ca = ca
        self._nlp = nlp
        self._opts = opts
        self.key = f"{solver}-{L}-{Lh}-{bounds.wheelbase!r}-{N}-{substeps}-mx-{OPTIMISE}"
        self._library = _compiled(self) if codegen else None
        self._solvers: dict[tuple[int, float, bool, float | None], Any] = {}
        # the variable layout: x_k at k (nx + 2), v_k after it
        self.x_at = np.array([k * (nx + 2) for k in range(N + 1)])
        lbw = np.full(nw, -np.inf)
        ubw = np.full(nw, np.inf)
        for k in range(N + 1):
            o = self.x_at[k]
            lbw[o + m], ubw[o + m] = -bounds.u_max, bounds.u_max
            lbw[o + m + 1], ubw[o + m + 1] = -bounds.phi_max, bounds.phi_max
            lbw[o + nx - 1] = T_MIN
            if k < N:
                lbw[o + nx], ubw[o + nx] = -bounds.a_max, bounds.a_max
                if math.isfinite(bounds.phi_rate):
                    lbw[o + nx + 1], ubw[o + nx + 1] = -bounds.phi_rate, bounds.phi_rate
        self._lbw, self._ubw = lbw, ubw

    def _solver(self, max_iter: int, wall: float, warm: bool, tol: float | None) -> Any:
        key = (max_iter, wall, warm, tol)
        if key not in self._solvers:
            opts = {k: (dict(v) if isinstance(v, dict) else v) for k, v in self._opts.items()}
            inner = opts[self.solver_name]
            inner["max_iter"] = max_iter
            if self.solver_name == "ipopt":
                if math.isfinite(wall):
                    inner["max_wall_time"] = wall
                if warm:
                    inner.update(
                        warm_start_init_point="yes",
                        warm_start_bound_push=1e-6,
                        warm_start_mult_bound_push=1e-6,
                        mu_init=1e-4,
                    )
            elif warm:  # fatrop warm-starts the primal only: a small barrier keeps it near
                inner.update(mu_init=1e-4, bound_push=1e-6)
            if warm:
                inner["tol"] = 1e-6  # a replan is refined by the next one
            if tol is not None:
                inner["tol"] = tol
            if self._library is not None:  # the compiled NLP functions (codegen, cached)
                opts.pop("expand")
                self._solvers[key] = self._ca.nlpsol("dock", self.solver_name, self._library, opts)
            else:
                self._solvers[key] = self._ca.nlpsol("dock", self.solver_name, self._nlp, opts)
        return self._solvers[key]

    def unpack(self, w: FloatArray) -> tuple[float, FloatArray, FloatArray]:
        """``(T, states (N + 1, m + 2), inputs (N, 2))`` of a variable vector."""
        nx, N, m = self.nx, self.N, self.m
        states = np.stack([w[o : o + m + 2] for o in self.x_at])
        inputs = np.stack([w[o + nx : o + nx + 2] for o in self.x_at[:N]])
        return float(w[nx - 1]), states, inputs

    def pack(self, T: float, states: FloatArray, inputs: FloatArray) -> FloatArray:
        """The variable vector of a guess: ``T`` (s), the nodes and the inputs."""
        w = np.empty(self.nw)
        nx, m = self.nx, self.m
        for k, o in enumerate(self.x_at):
            w[o : o + m + 2] = states[k]
            w[o + nx - 1] = T
            if k < self.N:
                w[o + nx : o + nx + 2] = inputs[k]
        return w

    def solve(
        self,
        z0: FloatArray,
        goal: tuple[float, float, float],
        guess: FloatArray,
        *,
        slip: tuple[float, float] = (0.0, 0.0),
        slip_memory: float = SLIP_MEMORY,
        t_max: float = math.inf,
        max_iter: int = 3000,
        wall: float = math.inf,
        lam: tuple[FloatArray, FloatArray] | None = None,
        warm: bool = False,
        tol: float | None = None,
    ) -> Solution:
        """Solve from ``z0 = (q, u_0, φ)`` to ``goal = (x, y, θ)`` (θ on its branch).

        ``guess`` is a variable vector (:meth:`pack`); ``slip`` the prediction's
        ``δ = (δ_ω, δ_u)`` (eq. 3), fading as ``exp(-t / slip_memory)`` over the horizon
        (``inf``: held); ``lam`` the multipliers of a
        previous solve (a warm start); ``t_max`` bounds ``T`` (s); ``max_iter`` and
        ``wall`` (s) bound the solver (IPOPT stops itself at ``wall``; fatrop is
        bounded by iterations, and a solve past ``wall`` is reported as over budget);
        ``tol`` the solver's tolerance (default 1e-9 cold, 1e-6 warm).
        """
        m, nx = self.m, self.nx
        lbw, ubw = self._lbw.copy(), self._ubw.copy()
        lbw[: m + 2] = ubw[: m + 2] = z0
        lbw[nx - 1 :: nx + 2] = T_MIN  # the T of each stage (x_k's last entry)
        ubw[nx - 1 :: nx + 2] = t_max
        o = self.x_at[-1]
        xg, yg, thg = goal
        lbw[o], ubw[o] = xg, xg
        lbw[o + 1], ubw[o + 1] = yg, yg
        lbw[o + 2 : o + m] = ubw[o + 2 : o + m] = thg
        lbw[o + m] = ubw[o + m] = 0.0
        solver = self._solver(int(max_iter), float(wall), warm or lam is not None, tol)
        args: dict[str, Any] = {
            "x0": np.clip(guess, lbw, ubw),
            "lbx": lbw,
            "ubx": ubw,
            "lbg": self.lbg,
            "ubg": self.ubg,
            "p": np.array([slip[0], slip[1], 1.0 / slip_memory]),
        }
        if lam is not None:
            args["lam_x0"], args["lam_g0"] = lam
        started = time.perf_counter()
        out = solver(**args)
        elapsed = time.perf_counter() - started
        stats = solver.stats()
        w = np.asarray(out["x"]).ravel()
        T, states, inputs = self.unpack(w)
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(w)))
        return Solution(
            duration=T,
            states=states,
            inputs=inputs,
            success=success,
            status=status,
            iterations=int(stats.get("iter_count", 0)),
            wall_time=elapsed,
            w=w,
            lam_w=np.asarray(out["lam_x"]).ravel(),
            lam_g=np.asarray(out["lam_g"]).ravel(),
        )


def _cache_dir() -> Any:
    import os
    from pathlib import Path

    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ntrailer" / "ocp"


def _compiled(tr: Transcription) -> str | None:
    """The path of the compiled NLP functions of ``tr``, built at first use; else None."""
    import hashlib
    import os
    import shutil
    import subprocess
    import tempfile

    if os.environ.get("NTRAILER_CODEGEN", "1") == "0":
        return None
    compiler = shutil.which(os.environ.get("CC", "gcc")) or shutil.which("cc")
    if compiler is None:
        return None
    key = hashlib.sha1(f"{tr.key}-{tr._ca.__version__}".encode()).hexdigest()[:16]
    folder = _cache_dir()
    path = folder / f"ocp-{key}.so"
    if path.exists():
        return str(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            opts = {k: v for k, v in tr._opts.items() if k != "expand"}
            solver = tr._ca.nlpsol("dock", tr.solver_name, tr._nlp_mx, opts)
            cwd = os.getcwd()
            os.chdir(tmp)
            try:
                solver.generate_dependencies("nlp.c")
            finally:
                os.chdir(cwd)
            out = os.path.join(tmp, "nlp.so")
            subprocess.run(
                [compiler, OPTIMISE, "-fPIC", "-shared", os.path.join(tmp, "nlp.c"), "-o", out],
                check=True,
                capture_output=True,
                timeout=900,
            )
            os.replace(out, path)  # atomic: a concurrent build writes the same file
    except (OSError, subprocess.SubprocessError):
        return None
    return str(path)


@lru_cache(maxsize=16)
def transcription(
    L: tuple[float, ...],
    Lh: tuple[float, ...],
    bounds: Bounds,
    intervals: int,
    substeps: int,
    solver: str,
    codegen: bool = False,
) -> Transcription:
    """The :class:`Transcription` of these arguments, built once per process."""
    return Transcription(L, Lh, bounds, intervals, substeps, solver, codegen)
