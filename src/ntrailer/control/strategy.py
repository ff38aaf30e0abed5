r"""The safe strategy: drive tractor-led to a staging pose, then reverse in with the law.

Where the paper's law would pull the last trailer forward (its internal dynamics
are then unstable and the joints fold), the tractor first drives forward, leading
the train onto the goal's x axis with bounded curvature, until the last trailer is
straight on the goal's +x side (the *staging* pose); then the paper's law reverses
it in under a speed bound (``docs/strategy.md``).

A start is parked directly (no approach) when the last trailer is on the goal's
+x side (goal frame, x > :data:`DIRECT_X`), heading within :data:`DIRECT_HEADING`
of the goal's, no joint bent more than :data:`DIRECT_BETA`, and the law reverses
it (``u_n < -DIRECT_REVERSE α_u r²``). The approach hands over when the last
trailer is past ``x_stage``, aligned within ``stage_heading`` with the law's
circle, ``|y| <= stage_lateral x``, and every joint within :data:`STAGE_BETA` of
straight. In both cases the law's circle (tangent to the goal's axis at the goal,
through the last trailer) must have a radius of at least ``train_radius``.

The decisions (:func:`direct`, :func:`staged`, :func:`phase_after`) and the
approach (:func:`approach`) are compiled scalar functions, the ones the controller
step calls; :class:`SafeStrategy` holds their parameters. Phases are coded
:data:`PHASES`.

Why one module, over 800 lines: the safe and dock strategies share the staging approach,
its phase decisions and the reverse's Riccati gains, and each piece is compiled into the
one controller step; split, they would import each other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._jit import jit
from ..errors import InputError
from ..model.vehicle import Vehicle
from ._offsets import (
    DOCKING_ACCEL,
    DOCKING_BETA,
    DOCKING_DECEL,
    DOCKING_HEADING,
    DOCKING_K_HEADING,
    DOCKING_K_LATERAL,
    DOCKING_LATERAL,
    DOCKING_SPEED,
    DOCKING_X_DIRECT,
    DOCKING_X_STAGE,
    PHASE_APPROACH,
    PHASE_PARK,
    PHASE_REVERSE,
    PHASE_STOP,
    PHASE_UNDECIDED,
    SAFE_ACCEL,
    SAFE_LOOKAHEAD,
    SAFE_LOOSE_DIRECT,
    SAFE_RADIUS,
    SAFE_STAGE_HEADING,
    SAFE_STAGE_LATERAL,
    SAFE_STEER_RATE,
    SAFE_TRAIN_RADIUS,
    SAFE_X_STAGE,
)
from .law import to_goal_frame, wrap_angle
from .layout import DOCK, SAFE, names_of

__all__ = [
    "DIRECT_BETA",
    "DIRECT_HEADING",
    "DIRECT_REVERSE",
    "DIRECT_X",
    "DOCK_FIELDS",
    "DockStrategy",
    "FIELDS",
    "PHASES",
    "STAGE_BETA",
    "SafeStrategy",
    "STRATEGIES",
    "approach",
    "approach_from_pose",
    "approach_input",
    "direct",
    "dock_phase_after",
    "stop_resumes",
    "phase_after",
    "reverse_command",
    "pose_of_tractor",
    "staged",
    "tractor_pose",
]

STRATEGIES = names_of("STRATEGY_")
"""The strategies by name (``--strategy``): the law alone; approach then park with the
law; approach, reverse along the goal's axis and stop (the whole train straight); follow
a path with the last trailer (reversing), stopping at each cusp and at its end."""

PHASES = names_of("PHASE_")
"""Phase names by code (0..5); -1 is "not decided yet" (before the first sample)."""

DIRECT_X = 0.0  # m: parked directly only on the goal's +x side (goal frame),
DIRECT_HEADING = math.pi / 3  # rad: heading within this of the goal's,
DIRECT_BETA = 0.5  # rad: no joint bent more than this,
DIRECT_REVERSE = 0.1  # and the law reverses it: u_n < -DIRECT_REVERSE alpha_u r^2.
STAGE_BETA = 0.15  # rad: staged only with every joint within this of straight.
DOCK_RESUME = 0.02  # m: a stopped dock measured this far short of the goal's line
DOCK_RESUME_TIME = 0.05  # s: for this long reverses again (stop_resumes)

FIELDS = SAFE.names
"""The order of :meth:`SafeStrategy.as_array`, which the compiled functions index."""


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

    # the thresholds of the decisions, module constants so that the compiled
    # functions read the same numbers (see the module docstring)
    DIRECT_X = DIRECT_X
    DIRECT_HEADING = DIRECT_HEADING
    DIRECT_BETA = DIRECT_BETA
    DIRECT_REVERSE = DIRECT_REVERSE
    STAGE_BETA = STAGE_BETA

    @classmethod
    def for_vehicle(
        cls,
        vehicle: Vehicle,
        u_max: float = math.inf,
        w_max: float = math.inf,
        min_radius: float = 0.0,
    ) -> SafeStrategy:
        """Scale the strategy to a vehicle and fit it within the actuator limits.

        With ``ℓ`` the longest unit (``L_i + |Lh_i|``) and ``Λ`` the train's length:
        the approach turns with a radius of at least ``2ℓ`` (0.5 m at least), which
        keeps the joints of a steady turn small, at up to 1 m/s; it ramps its speed
        at 1 m/s² and its turn rate at ``min(4, 340 / Π(1 + Lh_i/L_i))`` rad/s², since
        a forward-moving train amplifies a change of ``ω_0`` by about ``1 + Lh_i/L_i``
        at every joint before the joints catch up; it stages at least
        ``Λ`` (0.6 m at least) out. The law's circle must have a radius of at least
        ``2ℓ``. Every speed respects ``u_max`` and ``w_max``; a car-like tractor's
        turning radius (``min_radius``, m) bounds the approach's turns too.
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
        radius = max(0.5, 2.0 * longest, min_radius)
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

    def as_array(self) -> NDArray[np.float64]:
        """The parameters in the order the compiled functions read them (:data:`FIELDS`)."""
        return np.array([float(getattr(self, f)) for f in FIELDS])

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
        return bool(direct(x, y, theta, beta_abs_max, self.as_array(), 0))

    def staged(self, x: float, y: float, theta: float, beta_abs_max: float) -> bool:
        """Whether the approach has reached the staging pose."""
        return bool(staged(x, y, theta, beta_abs_max, self.as_array(), 0))


@jit
def _wide_circle(x: float, y: float, sp: NDArray[np.float64], so: int) -> bool:
    return 2.0 * abs(y) * sp[so + SAFE_TRAIN_RADIUS] <= x * x + y * y


@jit
def _aligned(
    x: float, y: float, theta: float, beta_abs_max: float, sp: NDArray[np.float64], so: int
) -> bool:
    """Straight, on the law's circle and near enough to the goal's axis to reverse in."""
    return (
        abs(y) <= sp[so + SAFE_STAGE_LATERAL] * x
        and abs(wrap_angle(theta - 2.0 * math.atan2(y, x))) <= sp[so + SAFE_STAGE_HEADING]
        and beta_abs_max <= STAGE_BETA
        and _wide_circle(x, y, sp, so)
    )


@jit
def direct(
    x: float, y: float, theta: float, beta_abs_max: float, sp: NDArray[np.float64], so: int
) -> bool:
    """:meth:`SafeStrategy.direct` with the parameters ``sp`` of :meth:`SafeStrategy.as_array`."""
    if sp[so + SAFE_LOOSE_DIRECT] <= 0.5:
        return x > DIRECT_X and _aligned(x, y, theta, beta_abs_max, sp, so)
    bracket = (y * y - x * x) * math.cos(theta) - 2.0 * x * y * math.sin(theta)
    reverses = bracket < -DIRECT_REVERSE * (x * x + y * y)
    return (
        x > DIRECT_X
        and abs(theta) < DIRECT_HEADING
        and beta_abs_max < DIRECT_BETA
        and reverses
        and _wide_circle(x, y, sp, so)
    )


@jit
def staged(
    x: float, y: float, theta: float, beta_abs_max: float, sp: NDArray[np.float64], so: int
) -> bool:
    """:meth:`SafeStrategy.staged` with the parameters ``sp`` of :meth:`SafeStrategy.as_array`."""
    return x >= sp[so + SAFE_X_STAGE] and _aligned(x, y, theta, beta_abs_max, sp, so)


@jit
def phase_after(
    phase: int,
    x: float,
    y: float,
    theta: float,
    beta_abs_max: float,
    sp: NDArray[np.float64],
    so: int,
) -> int:
    """The phase (:data:`PHASES`) after a measurement, given the phase before it.

    ``-1`` (undecided, the first sample): park directly if :func:`direct`, else
    approach. ``0`` (approach): park once :func:`staged`. ``1`` (park) stays.
    """
    if phase == PHASE_UNDECIDED:
        return PHASE_PARK if direct(x, y, theta, beta_abs_max, sp, so) else PHASE_APPROACH
    if phase == PHASE_APPROACH and staged(x, y, theta, beta_abs_max, sp, so):
        return PHASE_PARK
    return phase


@jit
def pose_of_tractor(
    X: NDArray[np.float64], xo: int, G: NDArray[np.float64]
) -> tuple[float, float, float]:
    """:func:`tractor_pose` of the state ``X[xo:]``, lengths from ``G`` (compiled)."""
    x, y = X[xo], X[xo + 1]
    n = G.shape[0]
    c, s = math.cos(X[xo + 2 + n]), math.sin(X[xo + 2 + n])
    for i in range(n, 0, -1):  # each heading's cosine and sine once (the same bits)
        th_prev = X[xo + 1 + i]
        cp, sp = math.cos(th_prev), math.sin(th_prev)
        x += G[i - 1, 0] * c + G[i - 1, 1] * cp
        y += G[i - 1, 0] * s + G[i - 1, 1] * sp
        c, s = cp, sp
    return x, y, X[xo + 2]


@jit
def approach(
    X: NDArray[np.float64],
    xo: int,
    G: NDArray[np.float64],
    xd: float,
    yd: float,
    thd: float,
    cg: float,
    sg: float,
    sp: NDArray[np.float64],
    so: int,
    speed: float,
    w_prev: float,
    u_prev: float,
    dt: float,
) -> tuple[float, float]:
    r"""The tractor-led approach: drive forward onto the goal's x axis, heading +x.

    .. math::

        u_0 \to v, \qquad
        \theta_{ref} = -\operatorname{atan2}(y_0, \ell), \qquad
        \omega_0 \to \operatorname{clip}\!\Big(\frac{2v}{\ell}\,
                   \mathrm{wrap}(\theta_{ref} - \theta_0), \pm\frac{u_0}{R}\Big)

    with the tractor's pose ``(x_0, y_0, θ_0)`` in the goal frame, look-ahead ``ℓ``,
    top speed ``v`` (``speed``; 0 brakes along the line) and smallest radius ``R``
    (``sp``, :meth:`SafeStrategy.as_array`);
    ``u_0`` and ``ω_0`` move from the previous applied input ``(w_prev, u_prev)`` at
    most by ``accel dt`` and ``steer_rate dt``, and the turn never gets tighter than
    ``R`` at the current speed. In forward motion the trailers follow stably.

    Returns
    -------
    (omega_0, u_0) : tuple of float
        rad/s, m/s.
    """
    x0, y0, th0 = pose_of_tractor(X, xo, G)
    radius, look = sp[so + SAFE_RADIUS], sp[so + SAFE_LOOKAHEAD]
    accel, steer_rate = sp[so + SAFE_ACCEL], sp[so + SAFE_STEER_RATE]
    return approach_from_pose(
        x0, y0, th0, xd, yd, thd, cg, sg, radius, look, accel, steer_rate, speed, w_prev, u_prev, dt
    )


@jit
def approach_from_pose(
    x0: float,
    y0: float,
    th0: float,
    xd: float,
    yd: float,
    thd: float,
    cg: float,
    sg: float,
    radius: float,
    look: float,
    accel: float,
    steer_rate: float,
    speed: float,
    w_prev: float,
    u_prev: float,
    dt: float,
) -> tuple[float, float]:
    """:func:`approach` from the tractor's pose ``(x_0, y_0, θ_0)`` and its parameters as numbers.

    Scalars only, so that a loop over many vehicles calls it without the reference
    counting of arrays (:func:`ntrailer.engine.lanes.approach_lanes`).
    """
    _, gy, gth = to_goal_frame(x0, y0, th0, xd, yd, thd, cg, sg)
    lu = accel * dt
    u = u_prev + max(-lu, min(lu, speed - u_prev))
    ref = -math.atan2(gy, look)
    w_lim = u / radius
    w = 2.0 * max(speed, u) / look * wrap_angle(ref - gth)
    w = max(-w_lim, min(w_lim, w))
    lw = steer_rate * dt
    w = w_prev + max(-lw, min(lw, w - w_prev))
    return max(-w_lim, min(w_lim, w)), u


def tractor_pose(q: NDArray[np.float64], vehicle: Vehicle) -> tuple[float, float, float]:
    """The tractor's axle midpoint and heading ``(x_0, y_0, θ_0)`` (m, m, rad) from ``q``.

    Walks the hitch relations forward from the last trailer's axle midpoint:
    ``P_{i-1} = P_i + L_i e(θ_i) + Lh_i e(θ_{i-1})``.
    """
    return pose_of_tractor(np.asarray(q, dtype=float), 0, vehicle.coefficients)


def approach_input(
    q: NDArray[np.float64],
    vehicle: Vehicle,
    goal: tuple[float, float, float],
    strategy: SafeStrategy,
    applied: tuple[float, float] = (0.0, 0.0),
    dt: float = 1e-3,
) -> tuple[float, float]:
    """:func:`approach` for a vehicle, a goal and a :class:`SafeStrategy` (a convenience).

    Parameters
    ----------
    q : array_like, shape (n + 3,)
        Measured state.
    vehicle : Vehicle
    goal : (x_d, y_d, θ_d)
    strategy : SafeStrategy
    applied : (ω_0, u_0)
        The input applied over the previous sample (rad/s, m/s).
    dt : float
        Sample time (s).
    """
    xd, yd, thd = goal
    return approach(
        np.asarray(q, dtype=float),
        0,
        vehicle.coefficients,
        xd,
        yd,
        thd,
        math.cos(thd),
        math.sin(thd),
        strategy.as_array(),
        0,
        strategy.speed,
        applied[0],
        applied[1],
        dt,
    )


# --- The dock strategy: approach, reverse along the goal's axis, stop ------------------

DOCK_FIELDS = DOCK.names
"""The order of :meth:`DockStrategy.as_array`, which the compiled functions index."""


@dataclass(frozen=True)
class DockStrategy:
    r"""Parameters of ``--strategy dock``: the whole train straight and stopped at the goal.

    What a driver does. Unless the train already stands straight on the goal's +x
    axis far enough out, the tractor first drives forward, leading the train onto
    the axis (the approach of :class:`SafeStrategy`), until the last trailer is at
    least ``x_stage`` out, within ``lateral`` of the axis and ``heading`` of its
    direction, with every joint within ``beta`` of straight (*staged*). Then the
    last trailer reverses along the axis with a path-following law mapped to the
    tractor through the inverse chain (eq. 9),

    .. math::

        u_n \to -\min\big(v,\ \sqrt{2 a x}\big), \qquad
        \omega_n = k_\theta\, |u_n|\,\big(\theta_d - \theta\big), \quad
        \theta_d = -\operatorname{sign}(u_n) \arctan(k_y\, y),

    (goal frame; ``u_n`` moves towards its target at most by ``accel dt``), whose
    errors decay with the distance travelled, not with time, and whose speed
    profile stops the last trailer exactly at the goal in finite time. Reversing
    with ``Lh_i > 0`` is the stable direction of the joints (``docs/paper-notes.md``,
    internal dynamics), so the train straightens on the way. At the goal the tractor
    stops, ``(ω_0, u_0) = (0, 0)``, and holds it.

    Attributes
    ----------
    x_stage : float
        Staging distance (m) of the last trailer from the goal, along its axis.
    lateral, heading, beta : float
        Staging tolerances: lateral offset (m), heading (rad), joint angles (rad).
    speed : float
        Top reversing speed of the last trailer (m/s).
    decel, accel : float
        Deceleration of the stopping profile and acceleration limit (m/s²).
    k_heading : float
        ``k_θ`` (1/m): heading gain per metre travelled.
    k_lateral : float
        ``k_y`` (1/m): lateral gain.
    x_direct : float
        A start already staged but nearer than ``x_stage`` reverses directly if it is
        at least this far out (m).
    """

    x_stage: float = 1.0  # m
    lateral: float = 0.02  # m
    heading: float = 0.05  # rad
    beta: float = 0.05  # rad
    speed: float = 1.0  # m/s
    decel: float = 0.5  # m/s^2
    accel: float = 1.0  # m/s^2
    k_heading: float = 24.0  # 1/m
    k_lateral: float = 3.0  # 1/m
    x_direct: float = 0.6  # m

    @classmethod
    def for_vehicle(
        cls,
        vehicle: Vehicle,
        u_max: float = math.inf,
        du_max: float = math.inf,
    ) -> DockStrategy:
        """Scale the dock to a vehicle and fit it within the actuator limits.

        With the train's length ``Λ = Σ (L_i + |Lh_i|)``: the last trailer stages
        ``max(1, 1.5 Λ)`` out, which leaves the path follower (critically damped, a
        decay length of ``2 / k_θ``) enough distance to bring 2 cm and 0.05 rad to
        well under 1 mm and 1°. It reverses at up to ``min(1, u_max)`` m/s and
        brakes at ``min(0.5, du_max / 2)`` m/s².
        """
        for i, lh in enumerate(vehicle.Lh, start=1):
            if lh <= 0.0:
                raise InputError(
                    f"strategy 'dock' needs every Lh_i > 0, but Lh_{i} = {lh:g}: with a hitch "
                    "on or in front of an axle, reversing is unstable in that joint "
                    "(docs/strategy.md)"
                )
        length = sum(L + abs(lh) for L, lh in zip(vehicle.L, vehicle.Lh))
        return cls(
            x_stage=max(1.0, 1.5 * length),
            speed=min(1.0, u_max),
            decel=min(0.5, 0.5 * du_max),
            accel=min(1.0, du_max),
            x_direct=max(0.6, 0.75 * length),
        )

    def as_array(self) -> NDArray[np.float64]:
        """The parameters in the order the compiled functions read them (:data:`DOCK_FIELDS`)."""
        return np.array([float(getattr(self, f)) for f in DOCK_FIELDS])


@jit
def _dock_aligned(
    x: float, y: float, theta: float, beta_abs_max: float, dp: NDArray[np.float64], do: int
) -> bool:
    lateral = abs(y) <= dp[do + DOCKING_LATERAL]
    heading = abs(theta) <= dp[do + DOCKING_HEADING]
    return lateral and heading and beta_abs_max <= dp[do + DOCKING_BETA]


@jit
def dock_phase_after(
    phase: int,
    x: float,
    y: float,
    theta: float,
    beta_abs_max: float,
    dp: NDArray[np.float64],
    do: int,
) -> int:
    """The dock's phase (:data:`PHASES`) after a measurement, given the phase before it.

    ``-1``: reverse directly if the train stands staged at least ``x_direct`` out,
    else approach. ``0`` (approach): reverse once staged ``x_stage`` out. ``2``
    (reverse): stop once the last trailer has reached the goal's line (``x <= 0``).
    ``3`` (stop) stays (but see :func:`stop_resumes`).
    """
    if phase == PHASE_UNDECIDED:
        if x >= dp[do + DOCKING_X_DIRECT] and _dock_aligned(x, y, theta, beta_abs_max, dp, do):
            return PHASE_REVERSE
        return PHASE_APPROACH
    if phase == PHASE_APPROACH:
        if x >= dp[do + DOCKING_X_STAGE] and _dock_aligned(x, y, theta, beta_abs_max, dp, do):
            return PHASE_REVERSE
        return PHASE_APPROACH
    if phase == PHASE_REVERSE and x <= 0.0:
        return PHASE_STOP
    return phase


@jit
def stop_resumes(x: float, short: float, dt: float) -> tuple[bool, float]:
    """Whether the dock's stop reverses again, and the time it has been short of the line.

    The reverse stops on the first measurement at the goal's line (``x <= 0``). An
    outlier within the measurement gate can fake it (``docs/faults.md``: 7-10 cm short
    in the fault study), so a stopped dock whose measurements find the last trailer more
    than :data:`DOCK_RESUME` short of the line for :data:`DOCK_RESUME_TIME` reverses
    again. A stop taken on true measurements stands on the line and never resumes;
    one outlier at a docked train does not move it either.

    Parameters
    ----------
    x : float
        The last trailer's measured position along the goal's axis (m; goal frame).
    short : float
        How long it has been short so far (s; the state's ``short``).
    dt : float
        The sample time (s).
    """
    short = short + dt if x > DOCK_RESUME else 0.0
    return short >= DOCK_RESUME_TIME * (1.0 - 1e-9), short


@jit
def reverse_command(
    x: float, y: float, theta: float, un_prev: float, dp: NDArray[np.float64], do: int, dt: float
) -> tuple[float, float]:
    """The last trailer's ``(ω_n, u_n)`` of the dock's reverse phase (:class:`DockStrategy`).

    ``x, y, θ``: the last trailer in the goal frame; ``un_prev``: its previous
    commanded ``u_n`` (m/s), from which ``u_n`` moves by at most ``accel dt``.
    """
    target = -min(dp[do + DOCKING_SPEED], math.sqrt(2.0 * dp[do + DOCKING_DECEL] * max(x, 0.0)))
    step = dp[do + DOCKING_ACCEL] * dt
    u = un_prev + max(-step, min(step, target - un_prev))
    if x <= 0.0:
        u = 0.0
    s = 1.0 if u < 0.0 else -1.0  # theta_d = -sign(u) atan(k_y y)
    theta_d = s * math.atan(dp[do + DOCKING_K_LATERAL] * y)
    w = dp[do + DOCKING_K_HEADING] * abs(u) * wrap_angle(theta_d - theta)
    return w, u


def care(
    A: NDArray[np.float64], B: NDArray[np.float64], Q: NDArray[np.float64], R: NDArray[np.float64]
) -> NDArray[np.float64]:
    r"""The stabilising solution ``X`` of ``AᵀX + XA - XBR⁻¹BᵀX + Q = 0``.

    By the stable invariant subspace of the Hamiltonian matrix
    ``[[A, -BR⁻¹Bᵀ], [-Q, -Aᵀ]]`` (its eigenvectors ``[U₁; U₂]`` of the eigenvalues
    with negative real part give ``X = U₂ U₁⁻¹``), in numpy. scipy's
    ``solve_continuous_are`` does the same more robustly (by a Schur form), but
    with scipy installed every ``ntrailer`` command starts 0.2-0.3 s slower
    (numba imports it to look for BLAS; ``docs/performance.md``), a high price
    for the few small systems (``n + 3`` states) solved here. ``tests/test_dock.py``
    compares the two. The solution is checked: a residual above 1e-8 of the
    equation's largest term raises ``ValueError``.
    """
    size = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    H = np.block([[A, -G], [-Q, -A.T]])
    w, V = np.linalg.eig(H)
    stable = V[:, w.real < 0.0]
    if stable.shape[1] != size:
        raise ValueError("the Riccati equation has no stabilising solution (not stabilisable)")
    try:
        X = np.real(stable[size:] @ np.linalg.inv(stable[:size]))
    except np.linalg.LinAlgError:
        raise ValueError("the Riccati equation has no stabilising solution") from None
    X = 0.5 * (X + X.T)
    XA, XGX = X @ A, X @ G @ X
    error = float(np.abs(XA.T + XA - XGX + Q).max())
    scale = max(float(np.abs(XA).max()), float(np.abs(XGX).max()), float(np.abs(Q).max()))
    if not error <= 1e-8 * scale:
        raise ValueError(f"inaccurate Riccati solution: residual {error:.1e} of {scale:.1e}")
    return X


def reverse_gains(
    vehicle: Vehicle,
    wheelbase: float,
    steer_max: float,
    steer_rate: float = math.inf,
    speed: float = 1.0,
) -> tuple[NDArray[np.float64], float]:
    r"""LQ state feedback of the dock's reverse with a car-like tractor: gains and decay rate.

    A car-like tractor reverses only along curves of its steering, ``ω_0 = u_0 \tan φ / ℓ``
    with ``|φ| <= φ_max``, and steers no faster than ``dφ/dt``. The inverse chain
    (eq. 9) asks it, from a straight train, to turn by ``Π L_i / Lh_i`` times the rate
    it wants of the last trailer (44 times for the truck of fatrop's example): the
    steering limit cuts that, the joints leave the chain's assumption and the train
    folds (docs/dock.md, "A car-like tractor"). So for a car-like tractor the reverse
    is a state feedback on the steering instead, designed on the linearization of
    eqs. (1)-(4) about reversing straight along the goal's axis, per metre the
    tractor travels (the gains then hold at any speed):

    .. math::

        z = (y_n,\ θ_0 - θ_d, …, θ_n - θ_d,\ κ), \qquad
        \frac{dz}{ds} = A z + B \frac{dκ}{ds},

    with ``κ = ω_0 / |u_0|`` the tractor's turn per metre (the steering's state, so
    that the design knows how fast it can change) and ``s`` the tractor's distance.
    The gains minimise ``∫ zᵀ Q z + r (dκ/ds)² ds`` (the continuous-time algebraic
    Riccati equation, :func:`care`), with Bryson's scales: 5 cm lateral, 0.05 rad per
    heading, the steering's ``κ_max = \tan φ_max / ℓ``, and for ``dκ/ds`` the
    steering rate at the reversing speed, ``dφ/dt / (ℓ v)`` (``4 κ_max`` per metre
    without a rate limit).

    Parameters
    ----------
    vehicle : Vehicle
    wheelbase, steer_max, steer_rate : float
        ``ℓ`` (m), ``φ_max`` (rad), ``dφ/dt`` limit (rad/s, ``inf``: none).
    speed : float
        Reversing speed (m/s) the rate scale is taken at.

    Returns
    -------
    gains : ndarray, shape (n + 3,)
        ``K``: the steering changes by ``dκ/ds = -K z``.
    decay : float
        The slowest closed-loop decay rate (1/m): errors shrink at least as
        ``exp(-decay s)``.
    """
    from ..model.vehicle import state_rate

    n = vehicle.n
    size = n + 2

    def f(z: NDArray[np.float64], kappa: float) -> NDArray[np.float64]:
        return state_rate(np.r_[0.0, z], kappa, -1.0, vehicle)[1:]

    eps = 1e-6
    A = np.zeros((size + 1, size + 1))
    for j in range(size):
        e = np.zeros(size)
        e[j] = eps
        A[:size, j] = (f(e, 0.0) - f(-e, 0.0)) / (2.0 * eps)
    zero = np.zeros(size)
    A[:size, size] = (f(zero, eps) - f(zero, -eps)) / (2.0 * eps)
    B = np.zeros((size + 1, 1))
    B[size, 0] = 1.0
    k_max = math.tan(steer_max) / wheelbase
    rate = steer_rate / (wheelbase * speed) if math.isfinite(steer_rate) else 4.0 * k_max
    Q = np.diag([1.0 / 0.05**2] + [1.0 / 0.05**2] * (n + 1) + [1.0 / k_max**2])
    R = np.array([[1.0 / rate**2]])
    X = care(A, B, Q, R)
    K = (R[0, 0] ** -1 * (B.T @ X))[0]
    decay = float(-np.max(np.linalg.eigvals(A - B @ K[None, :]).real))
    return K, decay


# --- The follow strategy: the last trailer along a path ---------------------------------

FOLLOW_COLUMNS = 5
"""Columns of the follower's path table: x, y (m), arc length s (m), direction of the
segment from this point (+1 forward, -1 reverse) and the index of its section's last point."""


def follow_table(path: Any) -> NDArray[np.float64]:
    """The table the compiled follower reads, from a :class:`ntrailer.model.path.Path`."""
    table = np.zeros((len(path.points), FOLLOW_COLUMNS))
    table[:, :4] = path.table
    for first, last in path.sections:
        table[first:last, 4] = last
    table[-1, 4] = len(path.points) - 1
    return table


@jit
def _segment_frame(T: NDArray[np.float64], i: int) -> tuple[float, float, float, float]:
    """Segment ``i``'s start point, its heading ``ψ`` (rad) and its length (m)."""
    dx = T[i + 1, 0] - T[i, 0]
    dy = T[i + 1, 1] - T[i, 1]
    return T[i, 0], T[i, 1], math.atan2(dy, dx), math.hypot(dx, dy)


@jit
def follow_segment(T: NDArray[np.float64], i: int, x: float, y: float) -> int:
    """Move from segment ``i`` along its section while the point has passed its end."""
    last = int(T[i, 4])
    while i + 1 < last:
        x0, y0, psi, length = _segment_frame(T, i)
        tau = ((x - x0) * math.cos(psi) + (y - y0) * math.sin(psi)) / length
        if tau <= 1.0:
            break
        i += 1
    return i


@jit
def follow_frame(
    T: NDArray[np.float64], i: int, x: float, y: float, theta: float
) -> tuple[float, float, float, float]:
    """The last trailer in the frame of its path segment ``i``.

    Returns ``(d, y_l, θ_l, κ)``: the distance left to the end of the section (m),
    the lateral offset (m) and heading (rad) in the frame whose x axis is the heading
    the trailer should have there (along the segment forward, against it reversing),
    and the path's curvature at the segment (1/m, positive to the left of travel).
    """
    x0, y0, psi, length = _segment_frame(T, i)
    reverse = T[i, 3] < 0.0
    heading = psi + math.pi if reverse else psi
    c, s = math.cos(heading), math.sin(heading)
    dx, dy = x - x0, y - y0
    y_l = -s * dx + c * dy
    theta_l = wrap_angle(theta - heading)
    tau = (dx * math.cos(psi) + dy * math.sin(psi)) / length
    last = int(T[i, 4])
    d = T[last, 2] - (T[i, 2] + tau * length)
    kappa = 0.0
    if i + 2 <= last:
        _, _, psi2, length2 = _segment_frame(T, i + 1)
        kappa = wrap_angle(psi2 - psi) / (0.5 * (length + length2))
    return d, y_l, theta_l, kappa


@jit
def follow_tractor(T: NDArray[np.float64], i: int, x0: float, y0: float) -> int:
    """The segment of ``i``'s section (from ``i`` on) nearest to the tractor at ``(x0, y0)``."""
    last = int(T[i, 4])
    best, found = math.inf, i
    for j in range(i, last):
        xa, ya, psi, length = _segment_frame(T, j)
        c, s = math.cos(psi), math.sin(psi)
        dx, dy = x0 - xa, y0 - ya
        tau = min(1.0, max(0.0, (dx * c + dy * s) / length))
        dist = math.hypot(dx - tau * length * c, dy - tau * length * s)
        if dist < best:
            best, found = dist, j
    return found
