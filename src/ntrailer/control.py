r"""The paper's discontinuous Lyapunov-based law for the last trailer (eqs. (12)-(16), (21)).

Everything is computed in the **goal frame**: the last trailer's pose relative to
a goal pose ``(x_d, y_d, θ_d)``, so that any goal works, not only the origin.
Two departures from a literal reading of the paper (``docs/paper-notes.md``):

* the sign function is ``s(x) = +1`` for ``x >= 0`` and ``-1`` for ``x < 0``
  (eq. (14) sets it to 0 for ``x < 0``, which stalls the trailer on that half-plane);
* the heading error is wrapped to ``(-π, π]`` (otherwise ``θ`` winds up).

Velocities are ordered ``(ω, u)``: angular first, then linear.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputError
from .vehicle import Vehicle, tractor_velocity

__all__ = [
    "Gains",
    "Limits",
    "limit_input",
    "controller_step",
    "goal_frame",
    "LAWS",
    "lyapunov",
    "normalized_law",
    "paper_law",
    "sign",
    "wrap_angle",
]

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Gains:
    """Gains of the law of eq. (16).

    Parameters
    ----------
    alpha_u : float
        ``α_u`` (1/(m·s)): gain of the linear velocity ``u_n``; the paper's ``k_u = 10``.
    alpha_w : float
        ``α_ω`` (1/s): gain of the angular velocity ``ω_n``; the paper's ``k_ω = 3``.
    """

    alpha_u: float = 10.0  # 1/(m s)
    alpha_w: float = 3.0  # 1/s

    def __post_init__(self) -> None:
        for name in ("alpha_u", "alpha_w"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"{name} = {value!r} must be a number")
            if not math.isfinite(value) or value <= 0.0:
                raise InputError(f"{name} = {value!r} must be a finite number > 0")
            object.__setattr__(self, name, float(value))


def wrap_angle(a: float) -> float:
    """Wrap an angle (rad) to ``(-π, π]``.

    ``a`` itself if it is in range, else ``π - ((π - a) mod 2π)``, written with
    ``floor`` so that the compiled batch engine computes the same bits.
    """
    if -math.pi < a <= math.pi:
        return a
    b = math.pi - a
    return math.pi - (b - TWO_PI * math.floor(b / TWO_PI))


def sign(x: float) -> float:
    """The sign used by eqs. (15)-(16): ``+1`` for ``x >= 0``, ``-1`` for ``x < 0``."""
    return 1.0 if x >= 0.0 else -1.0


def goal_frame(
    x: float, y: float, theta: float, goal: tuple[float, float, float]
) -> tuple[float, float, float]:
    """Pose ``(x, y, θ)`` (m, m, rad) of the last trailer in the frame of ``goal``.

    Returns ``(x', y', θ')`` with ``θ'`` wrapped to ``(-π, π]``.
    """
    xd, yd, thd = goal
    c, s = math.cos(thd), math.sin(thd)
    dx, dy = x - xd, y - yd
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(theta - thd)


def paper_law(x: float, y: float, theta: float, gains: Gains = Gains()) -> tuple[float, float]:
    r"""The last trailer's command of eq. (16), in the goal frame.

    .. math::

        u_n = \alpha_u\, s(x)\,\big[(y^2 - x^2)\cos\theta - 2xy\sin\theta\big], \qquad
        \omega_n = \alpha_\omega\, \mathrm{wrap}\big(\operatorname{atan2}(2xy, x^2 - y^2)
        - \theta\big)

    With the sign ``s`` of :func:`sign`, ``u_n = -α'(∂V/∂x cos θ + ∂V/∂y sin θ)``
    with ``α' = α_u r⁴ / V > 0`` for the ``V`` of :func:`lyapunov`, so ``V`` never
    increases along the slip-free motion (eq. (15)).

    Parameters
    ----------
    x, y : float
        Position (m) of the last trailer's axle midpoint in the goal frame.
    theta : float
        Heading (rad) in the goal frame.
    gains : Gains

    Returns
    -------
    (omega_n, u_n) : tuple of float
        Angular (rad/s) and linear (m/s) velocity of the last trailer.
    """
    c, s = math.cos(theta), math.sin(theta)
    u = gains.alpha_u * sign(x) * ((y * y - x * x) * c - 2.0 * x * y * s)
    w = gains.alpha_w * wrap_angle(math.atan2(2.0 * x * y, x * x - y * y) - theta)
    return w, u


def normalized_law(x: float, y: float, theta: float, gains: Gains = Gains()) -> tuple[float, float]:
    r"""A faster law: eq. (16) with ``u_n`` divided by ``√(r / 1 m)``.

    .. math::

        u_n = \frac{u_n^{(16)}}{\sqrt{r / r_0}}, \quad r_0 = 1\,\mathrm{m}, \qquad
        \omega_n = \omega_n^{(16)}

    The paper's ``u_n`` is quadratic in the distance ``r``, so ``r`` falls like
    ``1/(α_u t)``. Here ``u_n ∝ r^{3/2}``, so ``r`` falls like ``1/t²``. Since
    ``u_n`` is the paper's times a positive factor, ``dV/dt`` keeps its sign: ``V``
    still never increases (eq. 15). The law agrees with the paper's at 1 m.

    Dividing by ``r`` itself (``u_n ∝ r``, exponential in position) is too fast
    for the heading: the trailer's angular rate about the goal, ``u_n / r``, then
    stays finite, ``ω_n`` (gain ``α_ω``) cannot keep up, and the trailer arrives
    with a heading error of about 0.9 rad. With ``√r`` that rate, ``∝ √r``, goes
    to zero and the heading converges (``docs/controllers.md``).

    Parameters and returns as :func:`paper_law`.
    """
    w, u = paper_law(x, y, theta, gains)
    r = math.hypot(x, y)
    return (w, u / math.sqrt(r)) if r > 0.0 else (w, 0.0)


def lyapunov(x: ArrayLike, y: ArrayLike) -> NDArray[np.float64]:
    r"""The Lyapunov function of eq. (15) with the sign fixed.

    .. math::

        V(x, y) = \exp\!\left(-\frac{|x|}{x^2 + y^2}\right), \qquad V(0, 0) := 0

    ``0 <= V <= 1``; ``V = 1`` on the goal's ``y`` axis and ``V -> 0`` at the goal.

    Parameters
    ----------
    x, y : array_like
        Position (m) of the last trailer in the goal frame.

    Returns
    -------
    V : ndarray
        Same shape as the broadcast of ``x`` and ``y``; dimensionless.
    """
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    r2 = x * x + y * y
    out = np.zeros(x.shape)
    nz = r2 > 0.0
    out[nz] = np.exp(-np.abs(x[nz]) / r2[nz])
    return out


LAWS = {"paper": paper_law, "normalized": normalized_law}
"""The laws by name (``--law``); each maps a goal-frame pose to ``(ω_n, u_n)``."""


@dataclass(frozen=True)
class Limits:
    """Actuator limits on the tractor input ``(ω_0, u_0)``; ``inf`` means none.

    Parameters
    ----------
    w_max : float
        ``|ω_0|`` limit (rad/s).
    u_max : float
        ``|u_0|`` limit (m/s).
    dw_max : float
        ``|dω_0/dt|`` limit (rad/s²).
    du_max : float
        ``|du_0/dt|`` limit (m/s²).
    mode : {"scale", "clip"}
        ``scale``: one common factor for both components; ``clip``: each on its own.
    """

    w_max: float = math.inf  # rad/s
    u_max: float = math.inf  # m/s
    dw_max: float = math.inf  # rad/s^2
    du_max: float = math.inf  # m/s^2
    mode: str = "scale"

    @property
    def active(self) -> bool:
        """True when some limit is finite."""
        return any(math.isfinite(v) for v in (self.w_max, self.u_max, self.dw_max, self.du_max))


def _fit(a: float, b: float, a_max: float, b_max: float, scale: bool) -> tuple[float, float]:
    """Bring ``(a, b)`` inside ``|a| <= a_max, |b| <= b_max`` (by one factor if ``scale``).

    Also compiled, as it is, into the batch kernel (:mod:`ntrailer._batch_kernels`).
    """
    if scale:
        c = 1.0
        if abs(a) > a_max:
            c = a_max / abs(a)
        if abs(b) * c > b_max:
            c = b_max / abs(b)
        if c == 1.0:
            return a, b
        # the clip only removes round-off (a * (a_max / |a|) can exceed a_max by 1 ulp)
        return max(-a_max, min(a_max, a * c)), max(-b_max, min(b_max, b * c))
    return max(-a_max, min(a_max, a)), max(-b_max, min(b_max, b))


def limit_input(
    w: float, u: float, w_prev: float, u_prev: float, limits: Limits, dt: float
) -> tuple[float, float]:
    r"""The tractor input actually applied, given the commanded one and the limits.

    First the magnitudes: with ``mode="scale"``,

    .. math::

        (\omega_0, u_0) \leftarrow c\,(\omega_0, u_0), \qquad
        c = \min\big(1, \tfrac{\omega_{max}}{|\omega_0|}, \tfrac{u_{max}}{|u_0|}\big).

    Every ``J_i`` is linear in the velocities, so every unit's velocity, the last
    trailer's included, is scaled by the same ``c > 0``: the last trailer keeps
    its direction of motion and ``dV/dt = c · dV/dt|_{unlimited} <= 0`` (eq. 15).
    With ``mode="clip"`` each component is clipped, which turns the direction.

    Then the rates: the change from the previous applied input is brought within
    ``(dω_max dt, du_max dt)`` the same way. The result stays within the magnitude
    limits, being between two inputs that are. Rate limits can let ``V`` increase.

    Parameters
    ----------
    w, u : float
        Commanded ``(ω_0, u_0)`` (rad/s, m/s).
    w_prev, u_prev : float
        Input applied over the previous sample (the vehicle starts at rest: 0, 0).
    limits : Limits
    dt : float
        Sample time (s).
    """
    scale = limits.mode == "scale"
    w, u = _fit(w, u, limits.w_max, limits.u_max, scale)
    if math.isfinite(limits.dw_max) or math.isfinite(limits.du_max):
        dw, du = _fit(w - w_prev, u - u_prev, limits.dw_max * dt, limits.du_max * dt, scale)
        w = max(-limits.w_max, min(limits.w_max, w_prev + dw))  # exact, despite round-off
        u = max(-limits.u_max, min(limits.u_max, u_prev + du))
    return w, u


def controller_step(
    q: Sequence[float],
    vehicle: Vehicle,
    goal: tuple[float, float, float] = (0.0, 0.0, 0.0),
    gains: Gains = Gains(),
    law: str = "paper",
    slip_estimate: tuple[float, float] = (0.0, 0.0),
) -> tuple[float, float]:
    """One controller step: measured state in, tractor command ``(ω_0, u_0)`` out.

    The goal-frame law (eq. 16, or the normalized one), the compensation of eq. (21)
    and the inverse chain of eq. (9), exactly as the simulator computes them; no
    limits. For a robot's control loop in Python (about 5 µs a call here; see
    ``docs/performance.md``).

    Parameters
    ----------
    q : sequence of float, length n + 3
        Measured ``(x_n, y_n, θ_0..θ_n)`` (m, m, rad...).
    vehicle : Vehicle
        Every ``Lh_i != 0``.
    goal : (x_d, y_d, θ_d)
    gains : Gains
    law : {"paper", "normalized"}
    slip_estimate : (δ̂_ω, δ̂_u)
        Subtracted from the last trailer's command (eq. 21).

    Returns
    -------
    (omega_0, u_0) : tuple of float
        rad/s, m/s.
    """
    x, y, th = goal_frame(q[0], q[1], q[-1], goal)
    w, u = LAWS[law](x, y, th, gains)
    return tractor_velocity(
        q, w - slip_estimate[0], u - slip_estimate[1], vehicle.inverse_coefficients
    )


# --- The safe strategy: drive tractor-led to a staging pose, then reverse in ---------


@dataclass(frozen=True)
class SafeStrategy:
    """Parameters of ``--strategy safe``, derived from the geometry and the limits.

    Where the paper's law would pull the last trailer forward (its internal dynamics
    are then unstable and the joints fold), the tractor first drives forward,
    leading the train along the goal's x axis with bounded curvature, until the
    last trailer is straight on the goal's +x side (the *staging* pose); then the
    paper's law reverses it in, under a speed bound.

    Attributes
    ----------
    speed : float
        Top forward speed of the tractor in the approach (m/s).
    radius : float
        Smallest turning radius of the tractor in the approach (m).
    lookahead : float
        Distance (m) over which the tractor steers back onto the goal's axis.
    x_stage : float
        The approach ends once the last trailer is at least this far (m) on the
        goal's +x side, nearly straight and aligned.
    park_u_max, park_w_max : float
        Speed bounds of the reversing phase (m/s, rad/s), applied by scaling.
    train_radius : float
        Smallest radius (m) of the law's circle that the train may be asked to follow.
    accel, steer_rate : float
        Rate limits of the approach's ``u_0`` (m/s²) and ``ω_0`` (rad/s²).
    stage_heading, stage_lateral : float
        Staging: the last trailer within ``stage_heading`` (rad) of the law's circle
        and ``|y| <= stage_lateral x``.
    loose_direct : bool
        Park a start directly on the looser test of :meth:`direct` (trains whose
        ``L_i / Lh_i <= 0.5``, like the paper's); otherwise only if already staged.
    """

    speed: float = 1.0  # m/s
    radius: float = 0.5  # m
    lookahead: float = 1.0  # m
    x_stage: float = 0.6  # m
    park_u_max: float = 2.0  # m/s
    park_w_max: float = 4.0  # rad/s
    train_radius: float = 0.44  # m
    accel: float = 1.0  # m/s^2
    steer_rate: float = 4.0  # rad/s^2
    stage_heading: float = 0.3  # rad
    stage_lateral: float = 0.8
    loose_direct: bool = True

    # a start is parked directly (no approach) when the last trailer is ...
    DIRECT_X = 0.0  # ... on the goal's +x side (goal frame, m),
    DIRECT_HEADING = math.pi / 3  # ... heading within this of the goal's (rad),
    DIRECT_BETA = 0.5  # ... no joint is bent more than this (rad),
    DIRECT_REVERSE = 0.1  # ... and the law reverses it: u_n < -this alpha_u r^2.
    # the approach hands over when the last trailer is past x_stage, aligned within
    # stage_heading with the law's circle, |y| <= stage_lateral x, and ...
    STAGE_BETA = 0.15  # ... every joint is within this of straight (rad).
    # in both cases the law's circle (tangent to the goal's axis at the goal, through
    # the last trailer) must have a radius of at least train_radius.

    @classmethod
    def for_vehicle(
        cls, vehicle: Vehicle, u_max: float = math.inf, w_max: float = math.inf
    ) -> SafeStrategy:
        """Scale the strategy to a vehicle and fit it within the actuator limits.

        With ``ℓ`` the longest unit (``L_i + |Lh_i|``) and ``Λ`` the train's length:
        the approach turns with a radius of at least ``2ℓ`` (0.5 m at least), which
        keeps the joints of a steady turn small, at up to 1 m/s; it ramps its speed
        at 1 m/s² and its turn rate at ``min(4, 340 / Π(1 + Lh_i/L_i))`` rad/s², since
        a forward-moving train amplifies a change of ``ω_0`` by about ``1 + Lh_i/L_i``
        at every joint before the joints catch up; it stages at least
        ``Λ`` (0.6 m at least) out. The law's circle must have a radius of at least
        ``2ℓ``. Every speed respects ``u_max`` and ``w_max``.
        """
        for i, lh in enumerate(vehicle.Lh, start=1):
            if lh <= 0.0:
                raise InputError(
                    f"strategy 'safe' needs every Lh_i > 0, but Lh_{i} = {lh:g}: with a hitch "
                    "on or in front of an axle, reversing is unstable in that joint "
                    "(docs/strategy.md)"
                )
        if vehicle.n:
            longest = max(L + abs(lh) for L, lh in zip(vehicle.L, vehicle.Lh))
            length = sum(L + abs(lh) for L, lh in zip(vehicle.L, vehicle.Lh))
        else:
            longest = length = 0.2
        radius = max(0.5, 2.0 * longest)
        speed = min(1.0, u_max, w_max * radius)
        # a forward-moving train amplifies a change of omega_0 by about 1 + Lh_i/L_i at
        # every joint before the joints catch up: steer the more slowly, the larger the
        # product (measured: 4 rad/s^2 is clean for the paper's n = 3, gain 85, but folds
        # n = 5, gain 1650, which needs 0.25 rad/s^2)
        gain = math.prod(1.0 + lh / L for L, lh in zip(vehicle.L, vehicle.Lh))
        steer_rate = min(4.0, 340.0 / gain) if vehicle.n else 4.0
        # reversing at low speed, a heading correction of the last trailer bends its
        # joint by about 1 + L_n/Lh_n times as much: trains with long drawbars must be
        # aligned more closely before the law takes over (measured on 11 x 11 x 2 grids:
        # n = 1, L = 0.3, Lh = 0.2 is clean from 48 % of starts with the loose staging
        # and 95 % with (0.3, 0.1); L = 0.5, Lh = 0.3 from 63 % with (0.3, 0.1) and
        # 100 % with (0.1, 0.03))
        ratio = max((L / lh for L, lh in zip(vehicle.L, vehicle.Lh)), default=0.0)
        tight = ratio > 0.5
        stage_heading, stage_lateral = (0.3, 0.8) if not tight else (0.1, 0.3)
        if ratio > 1.0:
            stage_heading, stage_lateral = 0.03, 0.1
        return cls(
            speed=speed,
            radius=radius,
            # steering can only change by steer_rate: look far enough ahead that the
            # line following does not overshoot into a limit cycle
            lookahead=max(1.0, 2.0 * radius, 0.5 * speed * speed / radius / steer_rate),
            x_stage=max(0.6, length),
            park_u_max=min(2.0, u_max),
            park_w_max=min(4.0, w_max),
            train_radius=2.0 * longest,
            accel=1.0,
            steer_rate=steer_rate,
            stage_heading=stage_heading,
            stage_lateral=stage_lateral,
            loose_direct=not tight,
        )

    def _wide_circle(self, x: float, y: float) -> bool:
        return 2.0 * abs(y) * self.train_radius <= x * x + y * y

    def direct(self, x: float, y: float, theta: float, beta_abs_max: float) -> bool:
        """Whether a start (last trailer in the goal frame) is parked without approach.

        It must be on the goal's +x side, roughly aligned, not folded, on a law's
        circle wide enough for the train, and the paper's law must start by reversing
        it clearly (``u_n < -0.1 α_u r²``, eq. 16; at heading 0 that is
        ``|y| < 0.9 x``): where the law pulls it forward, the joints fold (measured:
        |β| up to 3.4 rad from (0.5, 1.5, 0) under a 1 m/s bound; unbounded, the
        1 kHz sampling hides it). For trains with long drawbars (``loose_direct``
        false) it must already be aligned as a staging pose would be.
        """
        if not self.loose_direct:
            return x > self.DIRECT_X and self._aligned(x, y, theta, beta_abs_max)
        bracket = (y * y - x * x) * math.cos(theta) - 2.0 * x * y * math.sin(theta)
        reverses = bracket < -self.DIRECT_REVERSE * (x * x + y * y)
        return (
            x > self.DIRECT_X
            and abs(theta) < self.DIRECT_HEADING
            and beta_abs_max < self.DIRECT_BETA
            and reverses
            and self._wide_circle(x, y)
        )

    def staged(self, x: float, y: float, theta: float, beta_abs_max: float) -> bool:
        """Whether the approach has reached the staging pose."""
        return x >= self.x_stage and self._aligned(x, y, theta, beta_abs_max)

    def _aligned(self, x: float, y: float, theta: float, beta_abs_max: float) -> bool:
        """Straight, on the law's circle and near enough to the goal's axis to reverse in."""
        return (
            abs(y) <= self.stage_lateral * x
            and abs(wrap_angle(theta - 2.0 * math.atan2(y, x))) <= self.stage_heading
            and beta_abs_max <= self.STAGE_BETA
            and self._wide_circle(x, y)
        )


def tractor_pose(q: Sequence[float], vehicle: Vehicle) -> tuple[float, float, float]:
    """The tractor's axle midpoint and heading ``(x_0, y_0, θ_0)`` from the state."""
    x, y = q[0], q[1]
    n = vehicle.n
    for i in range(n, 0, -1):
        th_i, th_prev = q[2 + i], q[1 + i]
        x += vehicle.L[i - 1] * math.cos(th_i) + vehicle.Lh[i - 1] * math.cos(th_prev)
        y += vehicle.L[i - 1] * math.sin(th_i) + vehicle.Lh[i - 1] * math.sin(th_prev)
    return x, y, q[2]


def approach_input(
    q: Sequence[float],
    vehicle: Vehicle,
    goal: tuple[float, float, float],
    strategy: SafeStrategy,
    applied: tuple[float, float] = (0.0, 0.0),
    dt: float = 1e-3,
) -> tuple[float, float]:
    r"""The tractor-led approach: drive forward onto the goal's x axis, heading +x.

    .. math::

        u_0 \to v, \qquad
        \theta_{ref} = -\operatorname{atan2}(y_0, \ell), \qquad
        \omega_0 \to \operatorname{clip}\!\Big(\frac{2v}{\ell}\,
                   \mathrm{wrap}(\theta_{ref} - \theta_0), \pm\frac{u_0}{R}\Big)

    with the tractor's pose ``(x_0, y_0, θ_0)`` in the goal frame, look-ahead ``ℓ``,
    top speed ``v`` and smallest radius ``R`` of ``strategy``; ``u_0`` and ``ω_0`` move
    from the previous ``applied`` input at most by ``accel dt`` and ``steer_rate dt``,
    and the turn never gets tighter than ``R`` at the current speed. In forward
    motion the trailers follow the tractor stably.

    Parameters
    ----------
    q : sequence of float
        Measured state.
    vehicle : Vehicle
    goal : (x_d, y_d, θ_d)
    strategy : SafeStrategy
    applied : (ω_0, u_0)
        The input applied over the previous sample (rad/s, m/s).
    dt : float
        Sample time (s).

    Returns
    -------
    (omega_0, u_0) : tuple of float
    """
    x0, y0, th0 = tractor_pose(q, vehicle)
    gx, gy, gth = goal_frame(x0, y0, th0, goal)
    lu = strategy.accel * dt
    u = applied[1] + max(-lu, min(lu, strategy.speed - applied[1]))
    ref = -math.atan2(gy, strategy.lookahead)
    w_lim = u / strategy.radius
    w = 2.0 * strategy.speed / strategy.lookahead * wrap_angle(ref - gth)
    w = max(-w_lim, min(w_lim, w))
    lw = strategy.steer_rate * dt
    w = applied[0] + max(-lw, min(lw, w - applied[0]))
    return max(-w_lim, min(w_lim, w)), u
