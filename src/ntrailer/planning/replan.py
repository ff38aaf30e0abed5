r"""Replanning a searched dock in the run (``planner = "search"``, issue 23).

The search (:mod:`ntrailer.planning.searchplan`) plans once, from the start; the dock's
time-varying LQ tracker (:func:`ntrailer.control.controller.plan_command`) follows the plan.
When the train leaves it (a slip pulse of eq. 26, noise, a plant that is not the
model) the dock on an empty plane would stage, which in a yard drives into the
walls. :class:`PlanKeeper` wraps the compiled controller step instead:

1. **The trigger** (:class:`ReplanTrigger`), checked at every sample against the
   plan's reference at the sample's time into the plan: the last trailer's position
   error in the reference's own frame (``longitudinal`` along its heading,
   ``lateral`` across it), its heading error, and every joint angle's error
   ``β_i − β_i^ref`` (``β_i = θ_{i−1} − θ_i``). Also the step's own end checks: the
   plan over with the train standing off the goal (the dock's 1 cm, 0.01 rad), or the
   step's coarser :data:`ntrailer.control.controller.PLAN_LOST`. A bound trips the trigger when it
   is broken :data:`PERSIST` samples in a row (measurement noise alone does not).
2. **A controlled stop.** The new plan starts at rest, so the train first stops:
   the command is ``(0, 0)`` through the limits (``|du_0/dt| <= du_max`` and the
   steering rate; phase ``stop``), the estimators running on, until the measurement
   stands still (:data:`STILL`; a slip that still pushes the standing trailer is
   waited out) or :data:`SETTLE` s have passed standing.
3. **A new plan from the measured state**, in the same yard, with the same goal and
   limits (:func:`ntrailer.planning.searchplan.plan_search`). A state already closer to an
   obstacle than ``clearance`` (pushed there by a slip) is planned from with the
   clearance it still has, or, if every manoeuvre from it comes closer at once,
   :data:`RECOVERY` of it; a state in contact has no plan. The tracker switches to it
   (a new reference table, the plan's clock restarted); the controller's state (slip
   estimate, steering angle, the estimators' memory) is kept.
4. **No new plan**: the tractor stands (commands ``(0, 0)``) and the reason is kept.

In simulation the search runs synchronously at its sample (the train waits, standing,
as a driver would); its wall time is recorded (``replan_time``).

Units: SI, angles in radians.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control._offsets import (
    P_PLANH,
    P_PLANK,
    PHASE_PLAN,
    PHASE_STOP,
    PHASE_UNDECIDED,
    S_OUTU,
    S_OUTW,
    S_PHASE,
    S_PTIME,
)

__all__ = ["PERSIST", "RECOVERY", "PlanKeeper", "ReplanTrigger", "tracking_errors"]

FloatArray = NDArray[np.float64]

PERSIST = 5
"""Samples in a row a bound must be broken to trip the trigger (a noise spike does not)."""

STILL = 1e-4
"""A halted train stands still when it moved less than this (m, rad) over one sample."""

SETTLE = 1.0
"""A halted train that stands this long (s) plans again even if its measurement moves."""

RECOVERY = 0.5
"""A replan from a state pushed closer than ``clearance`` that cannot leave it keeping
all the distance it has keeps this share of it (:meth:`PlanKeeper._search`)."""


@dataclass(frozen=True)
class ReplanTrigger:
    """How far off its plan the train may be before the dock plans again.

    Attributes
    ----------
    lateral : float
        The last trailer's position error across the reference's heading (m).
    longitudinal : float
        Along it (m): a lag along the path moves the footprints along their own swept
        path, so it is allowed twice the lateral error.
    heading : float
        The last trailer's heading error (rad).
    joint : float
        Any joint angle's error (rad).
    """

    lateral: float
    longitudinal: float
    heading: float
    joint: float

    @classmethod
    def for_config(cls, config: Any) -> ReplanTrigger:
        """The trigger of a run: a quarter of its ``clearance``, in [0.02, 0.1] m.

        ``lateral = clip(clearance / 4, 0.02, 0.1)`` (0.1 m with no clearance),
        ``longitudinal = 2 lateral``; ``heading = clip(lateral / ρ, 0.01, 0.1)`` rad with
        ``ρ`` the farthest footprint corner from its axle (a heading error that moves
        no corner more than the lateral bound), ``joint = 2 heading``. The kinematic
        plant tracks a plan to about 1 mm, 1 mrad and 3 mrad of joint angle
        (docs/yards-planner.md), well inside every bound.
        """
        yard = config.yard
        c = 0.0 if yard is None else float(yard.clearance)
        lateral = min(max(0.25 * c, 0.02), 0.1) if c > 0.0 else 0.1
        fp = config.footprint
        rho = 0.0
        if fp is not None:
            W, F, R = (np.asarray(a, dtype=float) for a in fp.arrays())
            rho = float(np.max(np.hypot(np.maximum(F, R), 0.5 * W)))
        heading = min(max(lateral / rho, 0.01), 0.1) if rho > 0.0 else 0.1
        return cls(lateral, 2.0 * lateral, heading, 2.0 * heading)


def tracking_errors(qm: FloatArray, ref: FloatArray) -> tuple[float, float, float, float]:
    """The errors of the trigger: ``(longitudinal, lateral, heading, max joint)`` (m, m, rad, rad).

    Parameters
    ----------
    qm, ref : ndarray, shape (n + 3,)
        The measured state and the reference's ``(x_n, y_n, θ_0..θ_n)``.
    """
    m = qm.shape[0]
    dx, dy = qm[0] - ref[0], qm[1] - ref[1]
    c, s = math.cos(ref[m - 1]), math.sin(ref[m - 1])
    lon, lat = c * dx + s * dy, -s * dx + c * dy
    head = _wrap(qm[m - 1] - ref[m - 1])
    joint = 0.0
    for i in range(2, m - 1):
        e = _wrap((qm[i] - qm[i + 1]) - (ref[i] - ref[i + 1]))
        joint = max(joint, abs(e))
    return lon, lat, head, joint


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class PlanKeeper:
    """Track a searched plan and plan again from where the train is when it leaves it.

    Wraps :func:`ntrailer.control.controller.step_into` for ``planner = "search"`` (module
    docstring); used by :class:`ntrailer.Controller` and
    :func:`ntrailer.engine.simulate.plant_loop`.

    Parameters
    ----------
    config : RunConfig
        The run (its yard, goal, limits and first plan, ``config.dock_plan``).
    P : ndarray
        The controller's parameters of the first plan (:func:`ntrailer.control.controller.params`).
    T : ndarray
        The first plan's reference table.
    trigger : ReplanTrigger, optional
        Default :meth:`ReplanTrigger.for_config`.

    Attributes
    ----------
    replans : list of (float, str or None)
        Each replanning: its time (s) and None, or why no plan was found.
    replan_times : list of float
        Each search's wall time (s).
    P, T : ndarray
        The parameters and reference table of the plan being tracked.
    """

    def __init__(
        self, config: Any, P: FloatArray, T: FloatArray, trigger: ReplanTrigger | None = None
    ):
        self.config = config
        self.trigger = trigger if trigger is not None else ReplanTrigger.for_config(config)
        self.P, self.T = P, T
        self.replans: list[tuple[float, str | None]] = []
        self.replan_times: list[float] = []
        self.halting = False  # stopping before a replan
        self.triggers: list[tuple[float, str]] = []  # each trigger's time and what tripped it
        self._m = config.vehicle.n + 3
        self._off = 0  # consecutive samples off the plan
        self._standing: float | None = None  # since when the halted train stands (s)
        self._last = np.zeros(self._m)  # the previous measurement while standing

    @property
    def standing_failed(self) -> bool:
        """The last replan found no plan: the tractor stands."""
        return bool(self.replans) and self.replans[-1][1] is not None

    def off_plan(self, t: float, qm: FloatArray, S: FloatArray) -> str | None:
        """What the measurement ``qm`` at ``t`` breaks of the trigger (None: on the plan)."""
        if S[S_PHASE] != PHASE_PLAN:
            return None
        P, T, m = self.P, self.T, self._m
        k = min(max(int(round((t - S[S_PTIME]) / P[P_PLANH])), 0), int(P[P_PLANK]))
        lon, lat, head, joint = tracking_errors(qm, T[k, :m])
        g = self.trigger
        if abs(lat) > g.lateral:
            return f"lateral {lat:+.3g} m"
        if abs(lon) > g.longitudinal:
            return f"longitudinal {lon:+.3g} m"
        if abs(head) > g.heading:
            return f"heading {head:+.3g} rad"
        if joint > g.joint:
            return f"joint {joint:.3g} rad"
        return None

    def step(
        self,
        step_into: Any,
        G: FloatArray,
        S: FloatArray,
        W: FloatArray,
        t: float,
        qm: FloatArray,
        aw: float,
        au: float,
        olw: float,
        olu: float,
    ) -> tuple[float, float]:
        """One controller step (``S`` changed in place), replanning when it is time.

        Returns the tractor command ``(ω_0, u_0)`` after the limits.
        """
        if self.standing_failed:
            S[S_OUTW] = S[S_OUTU] = 0.0
            return 0.0, 0.0
        if self.halting and self._still(t, qm, S, aw, au):
            self._replan(t, qm, S)  # stopped: plan from here
            if self.standing_failed:
                S[S_OUTW] = S[S_OUTU] = 0.0
                return 0.0, 0.0
        if not self.halting:
            why = self.off_plan(t, qm, S)
            self._off = self._off + 1 if why is not None else 0
            if why is not None and self._off >= PERSIST:
                self._halt(t, why, S)
        before = S.copy() if not self.halting else None
        w0, u0, _ = step_into(self.P, G, S, W, t, qm, aw, au, olw, olu, self.T)
        if (
            before is not None
            and before[S_PHASE] == PHASE_PLAN
            and S[S_PHASE]
            not in (
                PHASE_PLAN,
                PHASE_STOP,
            )
        ):  # the step's own checks: the plan ended off the goal, or PLAN_LOST
            S[:] = before
            ended = t - S[S_PTIME] >= self.P[P_PLANK] * self.P[P_PLANH]
            self._halt(t, "the plan ended off the goal" if ended else "plan lost", S)
            w0, u0, _ = step_into(self.P, G, S, W, t, qm, aw, au, olw, olu, self.T)
        return w0, u0

    def _still(self, t: float, qm: FloatArray, S: FloatArray, aw: float, au: float) -> bool:
        """Whether the halted train stands: no command, and the measurement at rest.

        At rest means moved less than :data:`STILL` (m, and rad) since the last sample
        (a slip that still pushes the standing trailer is waited out), or standing for
        :data:`SETTLE` s whatever the measurement does (noise).
        """
        if not (S[S_OUTU] == 0.0 and S[S_OUTW] == 0.0 and au == 0.0 and aw == 0.0):
            self._standing = None
            return False
        prev, self._last = self._last, np.array(qm, dtype=float)
        if self._standing is None:
            self._standing = t
            return False
        moved = float(np.max(np.abs(qm - prev)))
        return moved < STILL or t - self._standing >= SETTLE

    def _halt(self, t: float, why: str, S: FloatArray) -> None:
        """Stop the train (phase ``stop`` through the limits) before planning again."""
        self.triggers.append((t, why))
        self.halting = True
        self._standing = None
        S[S_PHASE] = PHASE_STOP

    def _replan(self, t: float, qm: FloatArray, S: FloatArray) -> None:
        """Plan from ``qm`` (standing) and switch the tracker to the new plan."""
        from .planner import PlanError
        from .searchplan import reference_table

        self.halting = False
        self.replans.append((t, None))
        started = time.perf_counter()
        try:
            found = self._search(qm)
            table, h = reference_table(found.plan, self.config)
        except PlanError as e:
            self.replan_times.append(time.perf_counter() - started)
            self.replans[-1] = (t, str(e))
            return
        self.replan_times.append(time.perf_counter() - started)
        table.setflags(write=False)
        P = self.P.copy()
        P[P_PLANH] = h
        P[P_PLANK] = table.shape[0] - 1
        P.setflags(write=False)
        self.P, self.T = P, table
        S[S_PHASE] = PHASE_UNDECIDED  # the step starts the plan (its clock) at this sample

    def _search(self, qm: FloatArray) -> Any:
        """The search from ``qm``; closer than ``clearance`` already, with what is left.

        A state that a disturbance pushed closer than ``clearance`` (``d`` from the
        yard, ``d > 0``) is planned from keeping all of ``d``; if no manoeuvre leaves
        it within that (every first step comes closer: start boxed in), keeping
        :data:`RECOVERY` of it. A state in contact (``d = 0``) has no plan.
        """
        from dataclasses import replace

        from ..model.geometry import train_clearance
        from .searchplan import NoPlan, plan_search, time_budget

        config = self.config
        yard = config.yard
        ladder = [yard]
        if yard is not None and yard.clearance > 0.0:
            fp = np.ascontiguousarray(np.array(config.footprint.arrays()))
            veh = config.vehicle
            L, Lh = np.array(veh.L, dtype=float), np.array(veh.Lh, dtype=float)
            d = train_clearance(np.asarray(qm, float), L, Lh, fp[0], fp[1], fp[2], yard.pack())[0]
            if 0.0 < d < yard.clearance:
                keep = (float(d) * (1.0 - 1e-9), float(d) * RECOVERY)
                ladder = [replace(yard, clearance=c) for c in keep]
        lim = config.limits
        for i, y in enumerate(ladder):
            try:
                return plan_search(
                    config.vehicle,
                    np.asarray(qm, dtype=float),
                    tuple(config.goal),
                    drive=config.drive,
                    u_max=lim.u_max,
                    du_max=lim.du_max,
                    beta_max=config.beta_max,
                    yard=y,
                    footprint=config.footprint,
                    time_max=time_budget(config),
                )
            except NoPlan as e:
                if i == len(ladder) - 1 or not str(e).startswith("start boxed in"):
                    raise
        raise AssertionError("unreachable: the ladder's last search raises or returns")

    def summary(self) -> dict[str, Any]:
        """``replans`` (how many), ``replan_failures``, and the searches' wall times (s)."""
        times = np.asarray(self.replan_times, dtype=float)
        return {
            "replans": len(self.replans),
            "replan_failures": sum(1 for _, why in self.replans if why is not None),
            "replan_time": (
                {"median": float(np.median(times)), "max": float(times.max())}
                if times.size
                else None
            ),
            "replan_at": [t for t, _ in self.replans],
            "replan_reasons": [why for _, why in self.triggers],
            "no_plan": next((why for _, why in self.replans if why is not None), None),
        }
