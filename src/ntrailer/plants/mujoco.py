r"""A physics plant: the tractor and its trailers as rigid bodies on wheels, in MuJoCo.

Every other plant of the package integrates the kinematic model the controller was
designed on (eqs. 1-4). This one does not: each unit is a rigid body with its axle's
two wheels, the hitches are hinges, and the wheels touch the ground through MuJoCo's
frictional contacts, so a wheel asked for more force than ``μ`` times its load gives
can spin, lock or skid sideways. The slip of eq. (3) is then not a profile handed to
the plant but what the ground does; :meth:`MujocoPlant.true_slip` measures it.

Needs the extra ``physics``: ``pip install 'ntrailer[physics]'`` (``mujoco``). The
module imports without it; building a plant without it raises
:class:`~ntrailer.errors.InputError` saying so.

The model (:func:`mjcf`), generated from a :class:`~ntrailer.model.vehicle.Vehicle`:

* **Bodies.** Unit ``i`` is a body whose frame sits at its axle midpoint ``P_i`` at
  axle height (the wheel radius ``ρ``), x forward along ``e(θ_i)``. The tractor
  (unit 0) has a free joint; unit ``i >= 1`` is a child of unit ``i - 1``, joined by a
  hinge about the vertical at the hitch ``H_i`` (``Lh_i`` behind ``P_{i-1}``, ``L_i``
  ahead of ``P_i``), with stops at ``±(β_max,i + margin)`` when ``β_max,i`` is finite.
  The hinge angle is ``θ_i - θ_{i-1} = -β_i``.
* **Wheels.** Each unit has two wheels at ``(0, ±b/2)``, spheres of radius ``ρ`` on
  hinges about the axle (a sphere touches the ground in one point, so the wheel
  neither scrubs nor resists turning about the vertical). The tractor's wheels are
  driven by velocity servos (torque ``k_v (ω_ref - ω)``, optionally limited); the
  trailers' spin freely (a small viscous damping). The tractor also carries a
  frictionless caster ahead of its axle, so that it stands alone (``n = 0``).
* **Ground.** A plane of friction ``μ`` and axis-aligned patches (:class:`Patch`):
  thin boxes, each with its own ``μ``, the ``j``-th (from 0) with its top
  ``(j + 1)`` :data:`PATCH_HEIGHT` above the plane, so that where patches overlap the
  last listed is on top and its ``μ`` applies (a wheel there touches it alone). Each
  wheel-ground contact is an explicit pair whose friction is the smaller of the
  surface's ``μ`` and the unit's own (:attr:`PhysicsParams.wheel_friction`), sliding
  friction only (``condim = 3``), elliptic cones.
* **Mass.** :class:`PhysicsParams` documents the defaults; a unit's chassis is a
  uniform box from its axle to its hitch (the tractor: centred ``b/4`` ahead of its
  axle), which sets its inertia.

Measurement (what a vehicle's sensors give): ``q = (x_n, y_n, θ_0..θ_n)`` from the
bodies' poses, the headings unwrapped continuously. Time: the physics steps at
:attr:`PhysicsParams.timestep`, a whole fraction of the controller's ``dt``.

**Failure.** The plant checks every physics step and every sample, and ends the run
(:meth:`MujocoPlant.failure`: the time and the reason; the run's status
``unstable``) at the first of: a warning of MuJoCo's (a non-finite or huge position,
velocity, acceleration or control, a full contact buffer), a chassis acceleration past
:attr:`PhysicsParams.acceleration_max`, a unit tilted past :data:`TILT_MAX` (tipped
over), a unit that turned more than :data:`TURN_PER_SAMPLE_MAX` in one sample (faster
than the measurement can follow), or a hitch past its stop by more than
``joint_margin`` (past a full turn when it has no stop). MuJoCo's automatic reset on a
bad state is off (the run ends instead), and its own messages are caught: nothing
reaches the terminal, and no ``MUJOCO_LOG.TXT`` is written.

Why one module, over 800 lines: the model's generation (:func:`mjcf`), the plant that
steps it and the measures of its slip share the body and joint indexing of one MuJoCo
model, which no other module needs; a quarter of it is documentation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputError
from ..model.vehicle import Vehicle, positions

__all__ = [
    "INSTALL",
    "PATCH_HEIGHT",
    "TILT_MAX",
    "TURN_PER_SAMPLE_MAX",
    "MujocoPlant",
    "Patch",
    "PhysicsParams",
    "config_mjcf",
    "config_params",
    "mjcf",
    "parse_patch",
    "require_mujoco",
]

FloatArray = NDArray[np.float64]

INSTALL = "the physics plant needs MuJoCo: pip install 'ntrailer[physics]'"
"""The one-line message when ``mujoco`` is missing."""
PATCH_HEIGHT = 0.0005
"""Height (m) of the first patch's top above the ground plane, a 0.5 mm step; each
further patch is one more step higher (the last listed is on top where they overlap)."""
CAP = 1e6
TILT_MAX = math.radians(60.0)
"""A unit tilted further than this (rad) from upright has tipped over: the run fails."""
TURN_PER_SAMPLE_MAX = 0.5 * math.pi
"""A unit that turns more than this (rad) in one sample fails the run: the headings are
unwrapped from sample to sample, which needs less than half a turn."""


def require_mujoco() -> Any:
    """Import and return ``mujoco``, or raise :class:`InputError` saying how to install it."""
    try:
        import mujoco
    except ImportError:
        raise InputError(INSTALL) from None
    return mujoco


def _positive(name: str, value: Any, unit: str, lo: float = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} = {value!r} must be a number ({unit})")
    v = float(value)
    if not (lo < v <= CAP):
        raise InputError(f"{name} = {v:g} {unit} must be > {lo:g} and <= 1e6")
    return v


@dataclass(frozen=True)
class Patch:
    """An axis-aligned patch of ground with its own friction (ice, wet grass).

    Parameters
    ----------
    x0, x1, y0, y1 : float
        Its extent (m), world frame, ``x0 < x1``, ``y0 < y1``.
    mu : float
        Its friction coefficient, ``> 0``.

    Examples
    --------
    >>> Patch(0.0, 1.0, -2.0, 2.0, 0.1).contains(0.5, 0.0)
    True
    """

    x0: float
    x1: float
    y0: float
    y1: float
    mu: float

    def __post_init__(self) -> None:
        for name in ("x0", "x1", "y0", "y1"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not abs(v) <= CAP:
                raise InputError(f"patch {name} = {v!r} must be a finite number of metres")
            object.__setattr__(self, name, float(v))
        if not self.x1 > self.x0:
            raise InputError(f"patch x1 = {self.x1:g} m must be > x0 = {self.x0:g} m")
        if not self.y1 > self.y0:
            raise InputError(f"patch y1 = {self.y1:g} m must be > y0 = {self.y0:g} m")
        object.__setattr__(self, "mu", _friction("patch mu", self.mu))

    def contains(self, x: float, y: float) -> bool:
        """True when the point ``(x, y)`` (m) lies on the patch."""
        return self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        """``(x0, x1, y0, y1, mu)``, the form of ``--patch`` and of the TOML key."""
        return (self.x0, self.x1, self.y0, self.y1, self.mu)


def _friction(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InputError(f"{name} = {value!r} must be a number")
    v = float(value)
    if not (0.0 < v <= 100.0):
        raise InputError(f"{name} = {v:g} must be > 0 and <= 100 (a friction coefficient)")
    return v


def parse_patch(value: Any) -> Patch:
    """A :class:`Patch` from ``"X0,X1,Y0,Y1,MU"``, a sequence of five numbers, or a Patch.

    >>> parse_patch("0,1,-2,2,0.1").mu
    0.1
    """
    if isinstance(value, Patch):
        return value
    if isinstance(value, str):
        try:
            items: list[Any] = [float(s) for s in value.split(",")]
        except ValueError:
            raise InputError(
                f"patch {value!r} must be five numbers X0,X1,Y0,Y1,MU (m, m, m, m, -)"
            ) from None
    else:
        try:
            items = list(value)
        except TypeError:
            raise InputError(f"patch {value!r} must be five numbers X0,X1,Y0,Y1,MU") from None
    if len(items) != 5:
        raise InputError(f"patch {value!r} has {len(items)} values; give X0,X1,Y0,Y1,MU")
    return Patch(*items)


@dataclass(frozen=True)
class PhysicsParams:
    """Everything of the physics that the vehicle's geometry does not say. SI units.

    Parameters
    ----------
    friction : float
        ``μ`` of the ground (dimensionless), ``> 0``. 0.9: dry asphalt or a rubber
        wheel on concrete.
    patches : tuple of Patch
        Patches of other friction; where they overlap, the last listed applies (it
        lies on top, :data:`PATCH_HEIGHT` higher than the one before).
    wheel_friction : tuple of float
        Empty, or one ``μ`` per unit ``0..n``: that unit's tyres (a contact takes the
        smaller of the tyre's and the surface's ``μ``). Empty: the surface decides.
    tractor_mass, trailer_mass : float
        Chassis mass (kg) of the tractor (20) and of each trailer (10), without wheels.
    masses : tuple of float
        Empty, or one chassis mass (kg) per unit ``0..n``, overriding the two above.
    wheel_mass : float
        Mass of each wheel (kg), 0.5; its inertia is a uniform disc's.
    chassis_height : float
        Height (m) of the chassis box that sets the inertia, 0.1.
    track, wheel_radius : float or None
        Wheel track ``b`` and radius ``ρ`` (m) of every unit. ``None``: the run's
        ``track`` and ``wheel_radius`` (:class:`~ntrailer.config.run.Drive`), else 0.45 m
        and 0.08 m (the ``agv`` preset's).
    timestep : float
        Physics step (s), 0.001; a whole fraction of the controller's ``dt``.
    kv : float
        Gain of the tractor's wheel velocity servos (N·m·s/rad), 20.
    torque_max : float or None
        Limit on each tractor wheel's torque (N·m); ``None``: none.
    wheel_damping : float
        Viscous damping of the trailers' free wheels (N·m·s/rad), 1e-4.
    joint_margin : float
        The hitch stops sit at ``β_max + joint_margin`` (rad), 0.1.
    solref : tuple of float
        Contact ``(time constant (s), damping ratio)``, (0.005, 1): stiffer than
        MuJoCo's default 0.02 s, so a wheel sinks well under :data:`PATCH_HEIGHT`.
    impratio : float
        Ratio of frictional to normal constraint impedance, 10 (less creep).
    noslip_iterations : int
        MuJoCo's no-slip post-solver iterations, 0 (measured: not needed, see
        ``docs/physics.md``).
    acceleration_max : float
        A chassis acceleration (m/s² along, rad/s² about any axis; the tractor's free
        joint and the hitches) past this ends the run as unstable, 1e5: about 130 times
        the largest measured in the shipped runs (750 m/s² on the default system's
        first samples, where the kinematic tractor's input steps).
    """

    friction: float = 0.9
    patches: tuple[Patch, ...] = ()
    wheel_friction: tuple[float, ...] = ()
    tractor_mass: float = 20.0  # kg
    trailer_mass: float = 10.0  # kg
    masses: tuple[float, ...] = ()  # kg
    wheel_mass: float = 0.5  # kg
    chassis_height: float = 0.1  # m
    track: float | None = None  # m
    wheel_radius: float | None = None  # m
    timestep: float = 0.001  # s
    kv: float = 20.0  # N m s / rad
    torque_max: float | None = None  # N m
    wheel_damping: float = 1e-4  # N m s / rad
    joint_margin: float = 0.1  # rad
    solref: tuple[float, float] = (0.005, 1.0)  # s, -
    impratio: float = 10.0
    noslip_iterations: int = 0
    acceleration_max: float = 1e5  # m/s^2, rad/s^2

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "friction", _friction("friction", self.friction))
        set_(self, "patches", tuple(parse_patch(p) for p in self.patches))
        set_(
            self,
            "wheel_friction",
            tuple(_friction(f"wheel_friction[{i}]", v) for i, v in enumerate(self.wheel_friction)),
        )
        for name in ("tractor_mass", "trailer_mass", "wheel_mass"):
            set_(self, name, _positive(name, getattr(self, name), "kg"))
        set_(
            self,
            "masses",
            tuple(_positive(f"masses[{i}]", v, "kg") for i, v in enumerate(self.masses)),
        )
        set_(self, "chassis_height", _positive("chassis_height", self.chassis_height, "m"))
        for name in ("track", "wheel_radius", "torque_max"):
            v = getattr(self, name)
            if v is not None:
                set_(self, name, _positive(name, v, "N m" if name == "torque_max" else "m"))
        set_(self, "timestep", _positive("timestep", self.timestep, "s"))
        if self.timestep > 0.1:
            raise InputError(f"timestep = {self.timestep:g} s must be <= 0.1 s")
        set_(self, "kv", _positive("kv", self.kv, "N m s/rad"))
        wd = self.wheel_damping
        if isinstance(wd, bool) or not isinstance(wd, (int, float)) or not 0.0 <= wd <= CAP:
            raise InputError(f"wheel_damping = {wd!r} N m s/rad must be >= 0")
        jm = self.joint_margin
        if isinstance(jm, bool) or not isinstance(jm, (int, float)) or not 0.0 <= jm <= 1.0:
            raise InputError(f"joint_margin = {jm!r} rad must be in [0, 1]")
        if len(self.solref) != 2:
            raise InputError(f"solref = {self.solref!r} must be (time constant s, damping ratio)")
        set_(
            self,
            "solref",
            (
                _positive("solref time constant", self.solref[0], "s"),
                _positive("solref damping ratio", self.solref[1], ""),
            ),
        )
        set_(self, "impratio", _positive("impratio", self.impratio, ""))
        it = self.noslip_iterations
        if isinstance(it, bool) or not isinstance(it, int) or not 0 <= it <= 1000:
            raise InputError(f"noslip_iterations = {it!r} must be an integer in [0, 1000]")
        am = self.acceleration_max
        if isinstance(am, bool) or not isinstance(am, (int, float)) or not 0.0 < am <= 1e10:
            raise InputError(f"acceleration_max = {am!r} (m/s^2, rad/s^2) must be > 0 and <= 1e10")
        set_(self, "acceleration_max", float(am))
        if 2.0 * self.timestep > self.solref[0]:
            raise InputError(
                f"timestep = {self.timestep:g} s must be at most half the contact time "
                f"constant solref[0] = {self.solref[0]:g} s (else the contacts are unstable)"
            )

    def for_vehicle(self, vehicle: Vehicle) -> None:
        """Check the per-unit tuples against a vehicle of ``n`` trailers."""
        units = vehicle.n + 1
        for name in ("wheel_friction", "masses"):
            v = getattr(self, name)
            if v and len(v) != units:
                raise InputError(
                    f"{name} has {len(v)} values; give none or one per unit "
                    f"(n + 1 = {units}: the tractor, then each trailer)"
                )

    def unit_mass(self, i: int) -> float:
        """Chassis mass (kg) of unit ``i``."""
        if self.masses:
            return self.masses[i]
        return self.tractor_mass if i == 0 else self.trailer_mass

    def geometry(self, track: float | None, wheel_radius: float | None) -> tuple[float, float]:
        """``(b, ρ)``: these params' own, else the given (the run's drive), else the agv's."""
        b = self.track if self.track is not None else track
        r = self.wheel_radius if self.wheel_radius is not None else wheel_radius
        return (0.45 if b is None else float(b)), (0.08 if r is None else float(r))


def _f(x: float) -> str:
    return repr(float(x))


def _v(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _box_inertia(m: float, a: float, b: float, c: float) -> tuple[float, float, float]:
    return (m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0)


def _limits(beta_max: float | Sequence[float], n: int) -> list[float]:
    if isinstance(beta_max, (int, float)):
        return [float(beta_max)] * n
    b = [float(x) for x in beta_max]
    return b * n if len(b) == 1 else b


def mjcf(
    vehicle: Vehicle,
    params: PhysicsParams | None = None,
    *,
    beta_max: float | Sequence[float] = math.inf,
    track: float | None = None,
    wheel_radius: float | None = None,
) -> str:
    """The MJCF (MuJoCo XML) model of a vehicle on its ground (see the module docstring).

    Parameters
    ----------
    vehicle : Vehicle
        Any ``n >= 0``, per-joint ``L_i > 0`` and ``Lh_i`` of either sign.
    params : PhysicsParams, optional
        Masses, friction, patches, solver; default :class:`PhysicsParams()`.
    beta_max : float or sequence of float
        Joint limits (rad); the hinge stops are ``β_max,i + joint_margin`` (none where
        infinite).
    track, wheel_radius : float, optional
        The run's drive geometry (m), used where ``params`` leaves them unset.

    Returns
    -------
    str
        A complete model; ``mujoco.MjModel.from_xml_string`` reads it and MuJoCo's
        viewer opens it (``python -m mujoco.viewer --mjcf FILE``).

    Examples
    --------
    >>> xml = mjcf(Vehicle.uniform(2, L=0.5, Lh=[0.25, -0.2]))
    >>> xml.count('<body name="unit'), xml.count('type="hinge"'), xml.count("<pair ")
    (3, 8, 7)
    """
    # Imported here: xml.sax.saxutils brings urllib.request, http.client and email
    # (about 0.03 s), which every other command would pay for at start.
    from xml.sax.saxutils import quoteattr

    p = PhysicsParams() if params is None else params
    p.for_vehicle(vehicle)
    n = vehicle.n
    b, rho = p.geometry(track, wheel_radius)
    limits = _limits(beta_max, n)
    if len(limits) != n:
        raise InputError(f"beta_max has {len(limits)} values; give 1 or n = {n}")
    h = p.chassis_height
    wm = p.wheel_mass
    wi = (wm * rho * rho / 4.0, wm * rho * rho / 2.0, wm * rho * rho / 4.0)
    caster_r = 0.5 * rho
    out: list[str] = []
    w = out.append
    w('<mujoco model="ntrailer">')
    w(f"  <!-- generated by ntrailer.plants.mujoco.mjcf: n = {n}, L = {list(vehicle.L)} m, ")
    w(f"       Lh = {list(vehicle.Lh)} m, track {b:g} m, wheel radius {rho:g} m -->")
    w('  <compiler angle="radian" autolimits="true"/>')
    w(
        f'  <option timestep="{_f(p.timestep)}" integrator="implicitfast" cone="elliptic" '
        f'impratio="{_f(p.impratio)}" noslip_iterations="{p.noslip_iterations}" '
        'gravity="0 0 -9.81"/>'
    )
    w('  <visual><global offwidth="1280" offheight="720"/></visual>')
    w("  <asset>")
    w(
        '    <texture name="grid" type="2d" builtin="checker" rgb1=".35 .4 .35" '
        'rgb2=".3 .35 .3" width="512" height="512"/>'
    )
    w('    <material name="grid" texture="grid" texrepeat="1 1" texuniform="true"/>')
    w("  </asset>")
    w("  <worldbody>")
    w('    <light pos="0 0 10" dir="0 0 -1" directional="true"/>')
    w(
        '    <geom name="ground" type="plane" size="0 0 1" material="grid" '
        f'friction="{_v(p.friction, 0, 0)}" contype="0" conaffinity="0"/>'
    )
    for j, patch in enumerate(p.patches):
        cx, cy = 0.5 * (patch.x0 + patch.x1), 0.5 * (patch.y0 + patch.y1)
        hx, hy = 0.5 * (patch.x1 - patch.x0), 0.5 * (patch.y1 - patch.y0)
        hz = 0.5 * (j + 1) * PATCH_HEIGHT  # stacked: on an overlap the last listed is on top
        w(
            f'    <geom name="patch{j}" type="box" pos="{_v(cx, cy, hz)}" '
            f'size="{_v(hx, hy, hz)}" rgba=".6 .8 1 1" friction="{_v(patch.mu, 0, 0)}" '
            f'contype="0" conaffinity="0"/>  <!-- mu = {patch.mu:g} -->'
        )
    indent = "    "
    for i in range(n + 1):
        m = p.unit_mass(i)
        if i == 0:
            length = max(b, 0.5 * abs(vehicle.Lh[0]) if n else 0.0, 2.0 * rho)
            com = 0.25 * b
            w(f'{indent}<body name="unit0" pos="{_v(0, 0, rho)}">')
            w(f'{indent}  <freejoint name="tractor"/>')
        else:
            L, Lh = vehicle.L[i - 1], vehicle.Lh[i - 1]
            length = L
            com = 0.5 * L
            w(f'{indent}<body name="unit{i}" pos="{_v(-Lh - L, 0, 0)}">')
            lim = limits[i - 1]
            rng = ""
            if math.isfinite(lim):
                stop = lim + p.joint_margin
                rng = f' range="{_v(-stop, stop)}"'
            w(
                f'{indent}  <joint name="hitch{i}" type="hinge" pos="{_v(L, 0, 0)}" '
                f'axis="0 0 1"{rng}/>'
            )
        ix, iy, iz = _box_inertia(m, length, 0.8 * b, h)
        colour = ".9 .5 .2 1" if i == 0 else ".3 .5 .9 1"
        w(
            f'{indent}  <inertial pos="{_v(com, 0, h / 2)}" mass="{_f(m)}" '
            f'diaginertia="{_v(ix, iy, iz)}"/>'
        )
        w(
            f'{indent}  <geom name="chassis{i}" type="box" pos="{_v(com, 0, h / 2)}" '
            f'size="{_v(length / 2, 0.4 * b, h / 2)}" rgba="{colour}" '
            'contype="0" conaffinity="0" mass="0"/>'
        )
        if i == 0:
            w(
                f'{indent}  <geom name="caster" type="sphere" size="{_f(caster_r)}" '
                f'pos="{_v(0.5 * b, 0, caster_r - rho)}" contype="0" conaffinity="0" mass="0" '
                'rgba=".2 .2 .2 1"/>'
            )
        for side, y in (("left", 0.5 * b), ("right", -0.5 * b)):
            w(f'{indent}  <body name="wheel{i}_{side}" pos="{_v(0, y, 0)}">')
            damp = "" if i == 0 else f' damping="{_f(p.wheel_damping)}"'
            w(f'{indent}    <joint name="spin{i}_{side}" type="hinge" axis="0 1 0"{damp}/>')
            w(f'{indent}    <inertial pos="0 0 0" mass="{_f(wm)}" diaginertia="{_v(*wi)}"/>')
            w(
                f'{indent}    <geom name="tyre{i}_{side}" type="sphere" size="{_f(rho)}" '
                'rgba=".1 .1 .1 1" contype="0" conaffinity="0" mass="0"/>'
            )
            w(f"{indent}  </body>")
        indent += "  "
    for _ in range(n + 1):
        indent = indent[:-2]
        w(f"{indent}</body>")
    w("  </worldbody>")
    w("  <contact>")
    sr = f'solref="{_v(*p.solref)}"'
    surfaces = [("ground", p.friction)] + [
        (f"patch{j}", patch.mu) for j, patch in enumerate(p.patches)
    ]
    for i in range(n + 1):
        tyre = p.wheel_friction[i] if p.wheel_friction else math.inf
        for side in ("left", "right"):
            for name, mu in surfaces:
                mu_c = min(mu, tyre)
                w(
                    f'    <pair geom1="tyre{i}_{side}" geom2={quoteattr(name)} condim="3" '
                    f'friction="{_v(mu_c, mu_c, 0, 0, 0)}" {sr}/>'
                )
    for name, _ in surfaces:
        w(f'    <pair geom1="caster" geom2={quoteattr(name)} condim="1" {sr}/>')
    w("  </contact>")
    w("  <actuator>")
    tl = ""
    if p.torque_max is not None:
        tl = f' forcerange="{_v(-p.torque_max, p.torque_max)}"'
    for side in ("left", "right"):
        w(f'    <velocity name="motor_{side}" joint="spin0_{side}" kv="{_f(p.kv)}"{tl}/>')
    w("  </actuator>")
    w("</mujoco>")
    return "\n".join(out) + "\n"


def config_params(config: Any) -> PhysicsParams:
    """The :class:`PhysicsParams` of a run: its ``friction`` and ``patch``, the rest default."""
    return PhysicsParams(
        friction=getattr(config, "friction", 0.9), patches=tuple(getattr(config, "patch", ()))
    )


def config_mjcf(config: Any, params: PhysicsParams | None = None) -> str:
    """The MJCF model of a :class:`~ntrailer.config.run.RunConfig` (``--write-mjcf``).

    Needs no MuJoCo: the model is text. ``params`` default: :func:`config_params`.
    """
    return mjcf(
        config.vehicle,
        config_params(config) if params is None else params,
        beta_max=config.beta_max,
        track=config.track,
        wheel_radius=config.wheel_radius,
    )


class _Quiet:
    """While in use, MuJoCo's warnings are kept here instead of printed and logged.

    MuJoCo's default prints each warning on the standard output and appends it to
    ``MUJOCO_LOG.TXT`` in the working folder; the plant reads its warning counters
    instead (:meth:`MujocoPlant.failure`). The previous handler is put back on exit.
    """

    def __init__(self, mujoco: Any) -> None:
        self._mj = mujoco
        self.messages: list[str] = []
        self._previous: Any = None

    def __enter__(self) -> _Quiet:
        self._previous = self._mj.get_mju_user_warning()
        self._mj.set_mju_user_warning(self._keep)
        return self

    def __exit__(self, *exc: object) -> None:
        self._mj.set_mju_user_warning(self._previous)

    def _keep(self, message: str) -> None:
        # MuJoCo warns once per kind until its counters are reset (MujocoPlant.reset)
        if len(self.messages) < 100:
            self.messages.append(message)


def _yaw(mat: FloatArray) -> float:
    """Heading of a body from its rotation matrix (row-major 3x3, flattened)."""
    return math.atan2(mat[3], mat[0])


class MujocoPlant:
    """The tractor and its trailers on wheels and friction, simulated by MuJoCo.

    A :class:`~ntrailer.plants.kinematic.Plant`: ``nt.simulate(config, plant=MujocoPlant(...))``.
    The controller's ``(ω_0, u_0)`` becomes the references of the tractor's wheel
    servos (:func:`ntrailer.model.drive.differential_drive`), held over each sample while
    the physics takes ``dt / timestep`` steps. The ``slip`` argument of
    :meth:`advance` is ignored: the slip comes from the ground.

    Parameters
    ----------
    vehicle : Vehicle
    params : PhysicsParams, optional
    beta_max : float or sequence of float
        The run's joint limits (rad): the hitch stops are ``β_max + margin``.
    track, wheel_radius : float, optional
        The run's drive geometry (m); see :attr:`PhysicsParams.track`.

    Examples
    --------
    >>> import ntrailer as nt
    >>> cfg = nt.RunConfig(vehicle=nt.Vehicle.uniform(1, L=0.5, Lh=0.2),
    ...                    initial=(0.0, 0.0, 0.0, 0.0), open_loop=(0.0, 0.2),
    ...                    dt=0.01, duration=1.0)
    >>> r = nt.simulate(cfg, plant=MujocoPlant.from_config(cfg))
    >>> r.plant, round(float(r.state[-1, 0]), 2)
    ('mujoco', 0.2)
    """

    name = "mujoco"

    def __init__(
        self,
        vehicle: Vehicle,
        params: PhysicsParams | None = None,
        *,
        beta_max: float | Sequence[float] = math.inf,
        track: float | None = None,
        wheel_radius: float | None = None,
    ) -> None:
        mujoco = require_mujoco()
        self._mj = mujoco
        self.vehicle = vehicle
        self.params = PhysicsParams() if params is None else params
        self.track, self.wheel_radius = self.params.geometry(track, wheel_radius)
        self.xml = mjcf(
            vehicle, self.params, beta_max=beta_max, track=track, wheel_radius=wheel_radius
        )
        self._quiet = _Quiet(mujoco)
        with self._quiet:
            self.model = mujoco.MjModel.from_xml_string(self.xml)
            self.data = mujoco.MjData(self.model)
        # A bad state ends the run (failure()); MuJoCo would put the model back at its
        # default pose and go on, and the run would report that pose.
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        n = vehicle.n
        body = mujoco.mjtObj.mjOBJ_BODY
        self._bodies = [mujoco.mj_name2id(self.model, body, f"unit{i}") for i in range(n + 1)]
        jnt = mujoco.mjtObj.mjOBJ_JOINT
        hitches = [mujoco.mj_name2id(self.model, jnt, f"hitch{i}") for i in range(1, n + 1)]
        self._hitch_qpos = [int(self.model.jnt_qposadr[j]) for j in hitches]
        self._chassis_dofs = np.array(
            [*range(6), *(int(self.model.jnt_dofadr[j]) for j in hitches)], dtype=np.intp
        )
        self._hitch_bound = [
            lim + 2.0 * self.params.joint_margin if math.isfinite(lim) else 2.0 * math.pi
            for lim in _limits(beta_max, n)
        ]
        self._theta = np.zeros(n + 1)
        self._vel = np.zeros(6)
        self._slip = (0.0, 0.0)
        self._q = np.zeros(n + 3)
        self._failure: tuple[float, str] | None = None

    @classmethod
    def from_config(cls, config: Any, params: PhysicsParams | None = None) -> MujocoPlant:
        """The plant of a :class:`~ntrailer.config.run.RunConfig`: its vehicle, limits, drive.

        ``params`` default: the config's ``friction`` and ``patch`` keys on the
        defaults of :class:`PhysicsParams` (:func:`config_params`).
        """
        return cls(
            config.vehicle,
            config_params(config) if params is None else params,
            beta_max=config.beta_max,
            track=config.track,
            wheel_radius=config.wheel_radius,
        )

    # -- the plant protocol ---------------------------------------------------------

    def reset(self, q0: ArrayLike) -> None:
        """Put the vehicle at rest at ``q0 = (x_n, y_n, θ_0..θ_n)`` (m, m, rad...)."""
        mj = self._mj
        n = self.vehicle.n
        q = np.asarray(q0, dtype=float)
        if q.shape != (n + 3,) or not np.isfinite(q).all():
            raise InputError(
                f"q0 must be {n + 3} finite numbers (x_n, y_n, theta_0..theta_n), got {q.tolist()}"
            )
        with self._quiet:
            mj.mj_resetData(self.model, self.data)
            axles, _ = positions(q, self.vehicle)
            th0 = q[2]
            qpos = self.data.qpos
            qpos[0:3] = (axles[0, 0], axles[0, 1], self.wheel_radius)  # wheels on the ground
            qpos[3:7] = (math.cos(th0 / 2), 0.0, 0.0, math.sin(th0 / 2))
            for i, adr in enumerate(self._hitch_qpos, start=1):
                qpos[adr] = q[2 + i] - q[1 + i]  # theta_i - theta_{i-1} = -beta_i
            mj.mj_forward(self.model, self.data)
        self._theta = q[2:].copy()
        self._slip = (0.0, 0.0)
        self._failure = None
        self._quiet.messages.clear()
        self._q = self._measure()

    def failure(self) -> tuple[float, str] | None:
        """``(t, reason)`` once the physics has failed (module docstring), else ``None``.

        A failed plant no longer steps: :meth:`advance` returns its last state, until
        :meth:`reset`.
        """
        return self._failure

    def state(self) -> FloatArray:
        """The measured state (a copy)."""
        return self._q.copy()

    def true_slip(self) -> tuple[float, float]:
        """The last sample's mean slip of the last trailer (rad/s, m/s), eq. (3).

        The actual ``(ω_n, u_n)`` minus ``J_n ⋯ J_1 (ω_0, u_0)`` of the applied input
        at the current joint angles, averaged over the sample's physics steps.
        """
        return self._slip

    def advance(self, t: float, v0: tuple[float, float], dt: float, slip: Any = None) -> FloatArray:
        """Hold ``v0`` over ``[t, t + dt)`` as wheel-speed references; the state at ``t + dt``."""
        mj = self._mj
        steps = dt / self.params.timestep
        k = round(steps)
        if k < 1 or abs(steps - k) > 1e-6 * max(1.0, steps):
            raise InputError(
                f"dt = {dt:g} s must be a whole multiple of the physics timestep "
                f"{self.params.timestep:g} s"
            )
        if self._failure is not None:
            return self._q.copy()
        w0, u0 = float(v0[0]), float(v0[1])
        half = 0.5 * self.track * w0
        d = self.data
        d.ctrl[0] = (u0 - half) / self.wheel_radius
        d.ctrl[1] = (u0 + half) / self.wheel_radius
        h = self.params.timestep
        messages = self._quiet.messages
        sw = su = 0.0
        j = 0
        with self._quiet:
            while j < k:
                mj.mj_step(self.model, d)
                j += 1
                if messages:  # MuJoCo warned: a bad state, a full buffer
                    text = messages[0].split(". ")[0].rstrip(".")
                    self._failure = (t + j * h, f"the physics became unstable (MuJoCo: {text})")
                    break
                dw, du = self._instant_slip(w0, u0)
                sw += dw
                su += du
        self._slip = (sw / j, su / j)
        self._q = self._measure()
        if self._failure is None:
            self._check_sample(t + dt, dt)
        return self._q.copy()

    # -- failure --------------------------------------------------------------------

    def _check_sample(self, t: float, dt: float) -> None:
        """Fail on a huge acceleration, a unit tipped over or spinning, a hitch past its stop.

        At the end of a sample; MuJoCo's own checks are at every step (:meth:`advance`).
        """
        d = self.data
        a = float(np.abs(d.qacc[self._chassis_dofs]).max())
        if not a <= self.params.acceleration_max:
            what = "not finite" if math.isnan(a) else f"{a:.3g}"
            self._failure = (
                t,
                f"the physics became unstable (a chassis acceleration of {what} m/s^2 or "
                f"rad/s^2, past acceleration_max = {self.params.acceleration_max:g})",
            )
            return
        cos_tilt = math.cos(TILT_MAX)
        for i, b in enumerate(self._bodies):
            up = float(d.xmat[b, 8])
            if not up >= cos_tilt:
                tilt = math.degrees(math.acos(max(-1.0, min(1.0, up))))
                self._failure = (t, f"unit {i} tipped over ({tilt:.0f} deg from upright)")
                return
            turn = abs(float(d.cvel[b, 2])) * dt
            if not turn <= TURN_PER_SAMPLE_MAX:
                self._failure = (
                    t,
                    f"the physics became unstable (unit {i} turns {turn:.3g} rad in one "
                    f"sample of {dt:g} s, more than {TURN_PER_SAMPLE_MAX:.3g})",
                )
                return
        for i, (adr, bound) in enumerate(zip(self._hitch_qpos, self._hitch_bound), start=1):
            angle = abs(float(d.qpos[adr]))
            if not angle <= bound:
                self._failure = (
                    t,
                    f"the physics became unstable (hitch {i} at {angle:.3g} rad, past "
                    f"{bound:.3g} rad: "
                    + ("its stop broke)" if bound != 2.0 * math.pi else "more than a full turn)"),
                )
                return

    # -- measurements ---------------------------------------------------------------

    def _measure(self) -> FloatArray:
        d = self.data
        n = self.vehicle.n
        for i, b in enumerate(self._bodies):
            yaw = _yaw(d.xmat[b])
            prev = self._theta[i]
            self._theta[i] = prev + (yaw - prev + math.pi) % (2.0 * math.pi) - math.pi
        q = np.empty(n + 3)
        q[0:2] = d.xpos[self._bodies[-1], 0:2]
        q[2:] = self._theta
        return q

    def _instant_slip(self, w0: float, u0: float) -> tuple[float, float]:
        """Actual minus kinematic ``(ω_n, u_n)`` at the current physics state."""
        mj = self._mj
        d = self.data
        qpos = d.qpos
        w, u = w0, u0
        for i, adr in enumerate(self._hitch_qpos):
            beta = -qpos[adr]
            c, s = math.cos(beta), math.sin(beta)
            L, Lh = self.vehicle.L[i], self.vehicle.Lh[i]
            w, u = -(Lh / L) * c * w + (s / L) * u, Lh * s * w + c * u
        bn = self._bodies[-1]
        mj.mj_objectVelocity(self.model, d, mj.mjtObj.mjOBJ_BODY, bn, self._vel, 0)
        mat = d.xmat[bn]
        wn = float(self._vel[2])
        un = float(self._vel[3] * mat[0] + self._vel[4] * mat[3])
        return wn - w, un - u
