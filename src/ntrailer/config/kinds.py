"""The kinds of value a run key takes, each with its check, its parsing and its encoding.

A :class:`Kind` turns what a TOML file, a flag or a JSON result gives into the run's
value (or refuses it, in one line naming the key and the value: :class:`InputError`),
and back into JSON and TOML. :mod:`ntrailer.config.run` declares the keys with these kinds.
"""

from __future__ import annotations

import functools
import math
import numbers
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..control.law import Gains
from ..errors import InputError
from ..model.slip import SlipProfile, parse_slip
from ..model.vehicle import default_initial, state_labels

if TYPE_CHECKING:
    from .run import Key

CAP = 1e6
"""The largest magnitude (SI units) of any number of a run unless its key says otherwise."""
MAX_TRAILERS = 100
"""The most trailers a run may have."""
MAX_SUBSTEPS = 1000
"""The most RK4 steps per sample."""
MAX_SAMPLES = 50_000_000
"""The most samples, ``ceil(duration / dt)``, a run may have."""
MAX_SEED = 2**63 - 1
"""The largest seed (it fits a signed 64-bit integer)."""
MAX_SIGMA_POS = 1000.0
"""The largest standard deviation of the position noise (m)."""

_ASCII = {
    "π": "pi",
    "θ": "theta",
    "α": "alpha",
    "ω": "omega",
    "β": "beta",
    "σ": "sigma",
    "δ": "delta",
    "φ": "phi",
    "μ": "mu",
    "…": "...",
    "≤": "<=",
    "≥": ">=",
    "∈": "in",
    "−": "-",
    "–": "-",
    "×": "x",
    "·": " ",
    "√": "sqrt ",
    "²": "^2",
    "⁶³": "^63",
}


def _ascii(text: str) -> str:
    """``text`` with its Greek letters and symbols spelled out, for ``--help`` and errors."""
    for symbol, spelled in _ASCII.items():
        text = text.replace(symbol, spelled)
    return text


def _num(x: float) -> str:
    """A number as the docs write it: ``0``, ``0.05``, ``1000``, ``1e6``."""
    if abs(x) >= 1e5 and math.log10(abs(x)).is_integer():
        return ("-" if x < 0 else "") + f"1e{int(math.log10(abs(x)))}"
    return f"{x:g}"


def _unit(unit: str) -> str:
    return f" {_ascii(unit)}" if unit else ""


# -- allowed values ------------------------------------------------------------------


@dataclass(frozen=True)
class Range:
    """The allowed values of one number: from ``lo`` to ``hi``, each end open or closed.

    Parameters
    ----------
    lo, hi : float
        The bounds (in the key's unit).
    lo_open, hi_open : bool
        Whether the bound itself is excluded.
    inf : bool
        Whether ``+inf`` is allowed too (for "no limit" or "no filter").
    integer : bool
        Whether the number is an integer (the docs write ``lo … hi``).
    hi_name : str
        How the docs write ``hi`` when it is not a plain number (``"π/2"``).
    """

    lo: float = -CAP
    hi: float = CAP
    lo_open: bool = False
    hi_open: bool = False
    inf: bool = False
    integer: bool = False
    hi_name: str = ""

    def allows(self, x: float) -> bool:
        """True when ``x`` is in the range (never for NaN)."""
        if x == math.inf:
            return self.inf
        above = x > self.lo if self.lo_open else x >= self.lo
        return above and (x < self.hi if self.hi_open else x <= self.hi)

    def check(self, label: str, x: float, unit: str = "", hint: str = "") -> None:
        """Raise :class:`InputError` naming ``label = x`` unless ``x`` is allowed."""
        if self.allows(x):
            return
        if math.isnan(x) or (math.isinf(x) and not self.inf):
            raise InputError(f"{label} = {x} is not a finite number{hint}")
        shown = f"{label} = {x if self.integer else format(x, 'g')}{_unit(unit)}"
        if x < self.lo or (self.lo_open and x == self.lo):
            op = ">" if self.lo_open else ">="
            raise InputError(f"{shown} must be {op} {_num(self.lo)}{hint}")
        if x != math.inf and (x > self.hi or (self.hi_open and x == self.hi)):
            op = "<" if self.hi_open else "<="
            raise InputError(f"{shown} must be {op} {_ascii(self._hi())}{hint}")

    def _hi(self) -> str:
        return self.hi_name or _num(self.hi)

    def text(self) -> str:
        """The range as the docs write it, e.g. ``(0, 1e6]``, ``1 … 1000``."""
        if self.integer:
            out = f"{_num(self.lo)} … {self._hi()}"
        else:
            out = (
                ("(" if self.lo_open else "[")
                + f"{_num(self.lo)}, {self._hi()}"
                + (")" if self.hi_open else "]")
            )
        return out + (" or inf" if self.inf else "")


POSITIVE = Range(0.0, CAP, lo_open=True)
ANY = Range()


def _number(name: str, value: Any) -> float:
    if type(value) is float or type(value) is int:  # the common case, without the ABCs
        return float(value)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"{name} = {value!r} must be a number, not {type(value).__name__}")
    return float(value)


def _describe(f: object) -> str:
    return "callable:" + getattr(f, "__qualname__", type(f).__name__)


def _refuse_callable(name: str, value: Any) -> None:
    if isinstance(value, str) and value.startswith("callable:"):
        raise InputError(
            f"{name} = {value!r} was a Python callable and cannot be rerun from a file; "
            "pass the callable again from Python"
        )


def _split_floats(flag: str, text: str) -> list[float]:
    out = []
    for item in (s.strip() for s in text.split(",")):
        try:
            out.append(float(item))
        except ValueError:
            raise InputError(f"{flag} {text!r}: {item!r} is not a number") from None
    return out


class Kind:
    """How the values of one key are typed and checked, read, written and parsed.

    ``check`` takes what Python code may pass to :class:`RunConfig` and returns the
    value stored; ``decode`` turns a TOML or JSON value into such a value; ``encode``
    turns a stored value into its JSON form; ``parse`` turns the text of a flag into a
    TOML-like value.
    """

    py_type = ""

    def metavar(self) -> str:
        """The flag's placeholder when the key gives none."""
        return ""

    def check(self, key: Key, value: Any, n: int) -> Any:
        """The checked, normalized value of ``key`` for a vehicle of ``n`` trailers."""
        raise NotImplementedError

    def decode(self, key: Key, value: Any) -> Any:
        """The Python value of a TOML or JSON ``value`` (``"inf"``: infinity)."""
        return value

    def encode(self, value: Any) -> Any:
        """The JSON form of a checked value (``inf`` as ``"inf"``)."""
        return value

    def parse(self, key: Key, text: str) -> Any:
        """The value of the flag text ``text``."""
        return text

    def allowed(self) -> str:
        """The allowed values as the docs write them."""
        return ""


def _encode_float(x: float) -> float | str:
    return "inf" if x == math.inf else float(x)


@dataclass(frozen=True)
class Real(Kind):
    """One number.

    Parameters
    ----------
    range : Range
        The allowed values.
    optional : bool
        ``None`` is allowed (unset).
    inf_is_none : bool
        ``inf`` means unset, and is stored as ``None``.
    null : float or None
        What a JSON ``null`` reads as (``None``: unset).
    """

    range: Range = POSITIVE
    optional: bool = False
    inf_is_none: bool = False
    null: float | None = None

    @property
    def py_type(self) -> str:  # type: ignore[override]  # noqa: D102
        return "float or None" if self.optional else "float"

    def check(self, key: Key, value: Any, n: int) -> float | None:  # noqa: D102
        if value is None and self.optional:
            return None
        x = _number(key.name, value)
        if x == math.inf and self.inf_is_none:
            return None
        self.range.check(key.name, x, key.unit, key.hint)
        return x

    def decode(self, key: Key, value: Any) -> Any:  # noqa: D102
        if value is None:
            return self.null
        if value == "inf" and (self.range.inf or self.inf_is_none):
            return math.inf
        return value

    def encode(self, value: Any) -> Any:  # noqa: D102
        return None if value is None else _encode_float(value)

    def parse(self, key: Key, text: str) -> float:  # noqa: D102
        try:
            return float(text)
        except ValueError:
            raise InputError(f"{key.flag} {text!r} is not a number") from None

    def allowed(self) -> str:  # noqa: D102
        return self.range.text() + ("; inf: none" if self.inf_is_none else "")


@dataclass(frozen=True)
class Integer(Kind):
    """One integer in ``range``."""

    range: Range = Range(0, CAP, integer=True)
    py_type = "int"

    def check(self, key: Key, value: Any, n: int) -> int:  # noqa: D102
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise InputError(
                f"{key.name} = {value!r} must be an integer, not {type(value).__name__}"
            )
        i = int(value)
        self.range.check(key.name, i, key.unit, key.hint)
        return i

    def parse(self, key: Key, text: str) -> int:  # noqa: D102
        try:
            return int(text)
        except ValueError:
            raise InputError(f"{key.flag} {text!r} is not an integer") from None

    def allowed(self) -> str:  # noqa: D102
        return self.range.text()


@dataclass(frozen=True)
class Reals(Kind):
    """A list of numbers: a fixed count, a state (``n + 3``) or one per joint (1 or ``n``).

    Parameters
    ----------
    count : int or {"state", "joints", "units"}
        How many numbers: exactly ``count``; ``n + 3`` (a state; ``None`` gives
        :func:`default_initial`); 1 or ``n`` (one per joint, a single value is
        used for every joint); or 1 or ``n + 1`` (one per unit, likewise).
    ranges : tuple of Range
        The allowed values of each element (one range is used for all).
    names : tuple of str
        The elements' names in error messages (default ``key_i``).
    units : tuple of str
        The elements' units in error messages (default the key's unit).
    optional : bool
        ``None`` is allowed (unset).
    callables : bool
        A callable of time is allowed instead (``open_loop``).
    """

    count: int | str = 2
    ranges: tuple[Range, ...] = (ANY,)
    names: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    optional: bool = False
    callables: bool = False

    @property
    def py_type(self) -> str:  # type: ignore[override]  # noqa: D102
        return "tuple of float" + (" or None" if self.optional else "")

    def numbers(self, key: Key, value: Any) -> tuple[float, ...]:
        """The numbers of ``value`` (one number is a list of one), typed and finite."""
        if type(value) is not tuple and type(value) is not list:
            if isinstance(value, numbers.Real) and not isinstance(value, bool):
                value = [value]
            elif isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
                raise InputError(f"{key.name} = {value!r} must be a list of numbers")
        out = tuple(_number(key.name, v) for v in value)
        for x in out:
            if not math.isfinite(x) and not (x == math.inf and self.inf):
                raise InputError(f"{key.name} = {x} is not a finite number")
        return out

    @property
    def inf(self) -> bool:
        """True when an element may be ``inf``."""
        return any(r.inf for r in self.ranges)

    def check(self, key: Key, value: Any, n: int) -> Any:  # noqa: D102
        if value is None and self.count == "state":
            return default_initial(n)
        if value is None and self.optional:
            return None
        if self.callables and callable(value):
            return value
        items = self.numbers(key, value)
        if self.count == "state":
            if len(items) != n + 3:
                raise InputError(
                    f"{key.name} has {len(items)} values; with {n} trailer(s) it needs "
                    f"n + 3 = {n + 3}: x_n, y_n, theta_0..theta_{n}"
                )
        elif self.count == "joints":
            if len(items) == 1:
                items = items * n
            elif len(items) != n:
                raise InputError(
                    f"{key.name} has {len(items)} values; give 1 (for every joint) or n = {n}"
                )
        elif self.count == "units":
            if len(items) == 1:
                items = items * (n + 1)
            elif len(items) != n + 1:
                raise InputError(
                    f"{key.name} has {len(items)} values; give 1 (for every unit) or "
                    f"n + 1 = {n + 1}"
                )
        elif len(items) != self.count:
            raise InputError(f"{key.name} has {len(items)} values; it needs {self.count}")
        last = len(self.ranges) - 1
        for i, x in enumerate(items):
            r = self.ranges[i if i < last else last]
            if not r.allows(x):
                self._refuse(key, i, x, r, n)
        return items

    def _refuse(self, key: Key, i: int, x: float, r: Range, n: int) -> None:
        """Raise the error for element ``i``, named and with its unit."""
        names, units = self.names, self.units
        if self.count == "state":
            names, units = state_labels(n), ("m", "m") + ("rad",) * (n + 1)
        first = 0 if self.count == "units" else 1  # units count from 0 (the tractor)
        label = f"{key.name}: {_ascii(names[i])}" if names else f"{key.name}_{i + first}"
        r.check(label, x, units[i] if units else key.unit, key.hint)

    def decode(self, key: Key, value: Any) -> Any:  # noqa: D102
        _refuse_callable(key.name, value)
        if not self.inf:
            return value
        if isinstance(value, list):
            return [math.inf if v == "inf" else v for v in value]
        return math.inf if value == "inf" else value

    def encode(self, value: Any) -> Any:  # noqa: D102
        if value is None:
            return None
        if callable(value):
            return _describe(value)
        return [_encode_float(x) for x in value]

    def parse(self, key: Key, text: str) -> list[float]:  # noqa: D102
        return _split_floats(key.flag, text)

    def allowed(self) -> str:  # noqa: D102
        if len(self.ranges) > 1:
            items = zip(self.names, self.ranges, self.units)
            return ", ".join(f"{name} ∈ {r.text()}{_unit(u)}" for name, r, u in items)
        return ("each in " if self.count != 1 else "") + self.ranges[0].text()


@dataclass(frozen=True)
class GainsPair(Kind):
    """The gains ``(α_u, α_ω)``: a :class:`~ntrailer.control.law.Gains` or two numbers."""

    range: Range = POSITIVE
    py_type = "Gains or (float, float)"

    def check(self, key: Key, value: Any, n: int) -> Gains:  # noqa: D102
        if not isinstance(value, Gains):
            shape = Reals(2, names=("alpha_u", "alpha_w"), units=("1/(m s)", "1/s"))
            items = shape.check(key, value, n)
            try:
                value = Gains(*items)  # Gains refuses values <= 0 itself
            except InputError as exc:
                raise InputError(f"{key.name}: {exc}") from None
        for name, unit in (("alpha_u", "1/(m s)"), ("alpha_w", "1/s")):
            self.range.check(f"{key.name}: {name}", getattr(value, name), unit, key.hint)
        return value

    def encode(self, value: Any) -> Any:  # noqa: D102
        return [value.alpha_u, value.alpha_w]

    def parse(self, key: Key, text: str) -> list[float]:  # noqa: D102
        return _split_floats(key.flag, text)

    def allowed(self) -> str:  # noqa: D102
        return "each in " + self.range.text()


@dataclass(frozen=True)
class Choice(Kind):
    """One of a few names."""

    options: tuple[str, ...] = ()
    py_type = "str"

    def metavar(self) -> str:  # noqa: D102
        return "{" + ",".join(self.options) + "}"

    def check(self, key: Key, value: Any, n: int) -> str:  # noqa: D102
        if not isinstance(value, str):
            raise InputError(f"{key.name} = {value!r} must be a string")
        if value not in self.options:
            raise InputError(f"unknown {key.name} {value!r}; use one of: {', '.join(self.options)}")
        return value

    def allowed(self) -> str:  # noqa: D102
        return "one of " + ", ".join(self.options)


@dataclass(frozen=True)
class SlipSpec(Kind):
    """A slip profile: a text spec, or from Python a profile or a callable of time.

    The spec is parsed by :func:`~ntrailer.model.slip.parse_slip` into a
    :class:`~ntrailer.model.slip.SlipProfile`, whose every value must be in ``range``.
    """

    range: Range = ANY
    py_type = "str, SlipProfile or callable"

    def check(self, key: Key, value: Any, n: int) -> Any:  # noqa: D102
        if isinstance(value, str):
            value = parse_slip(value)
        if isinstance(value, SlipProfile):
            for i, p in enumerate(value.params, start=1):
                self.range.check(f"{key.name} {value.kind}: value {i}", p, "", key.hint)
            return value
        if callable(value):
            return value
        raise InputError(f"{key.name} = {value!r} must be a spec or a callable of time")

    def decode(self, key: Key, value: Any) -> Any:  # noqa: D102
        if not isinstance(value, str):
            raise InputError(f"{key.name} = {value!r} must be a string")
        _refuse_callable(key.name, value)
        return value

    def encode(self, value: Any) -> Any:  # noqa: D102
        return value.spec if isinstance(value, SlipProfile) else _describe(value)

    def allowed(self) -> str:  # noqa: D102
        return "every value in " + self.range.text()


@dataclass(frozen=True)
class PathFile(Kind):
    """A path for the last trailer: a CSV file's name, or from Python a ``Path``.

    The file is read and checked by :func:`ntrailer.model.path.load_path` when the
    configuration is made (:attr:`RunConfig.follow_path`); a ``Path`` object is
    written to JSON as its points and directions, so that a result reruns.
    """

    py_type = "str, ntrailer.model.path.Path or None"

    def check(self, key: Key, value: Any, n: int) -> Any:  # noqa: D102
        from ..model.path import Path as TrailerPath

        if value is None or isinstance(value, (str, TrailerPath)):
            return value
        if isinstance(value, os.PathLike):
            return os.fspath(value)
        raise InputError(f"{key.name} = {value!r} must be the name of a CSV path file")

    def decode(self, key: Key, value: Any) -> Any:  # noqa: D102
        from ..model.path import Path as TrailerPath

        if isinstance(value, Mapping) and set(value) == {"points", "directions"}:
            return TrailerPath.from_arrays(value["points"], value["directions"])
        if value is None or isinstance(value, str):
            return value
        raise InputError(f"{key.name} = {value!r} must be the name of a CSV path file")

    def encode(self, value: Any) -> Any:  # noqa: D102
        if value is None or isinstance(value, str):
            return value
        return {"points": value.points.tolist(), "directions": value.directions.tolist()}

    def metavar(self) -> str:  # noqa: D102
        return "FILE"

    def allowed(self) -> str:  # noqa: D102
        return "a CSV file (read only by strategy `follow`)"


@dataclass(frozen=True)
class Patches(Kind):
    """Ground patches of the physics plant: a list of ``(x0, x1, y0, y1, mu)``.

    Each is checked by :class:`ntrailer.plants.mujoco.Patch` (``x0 < x1``, ``y0 < y1``,
    ``mu > 0``); the flag is repeated, once per patch. Stored as a tuple of tuples.
    """

    py_type = "sequence of (x0, x1, y0, y1, mu)"
    repeat = True

    def check(self, key: Key, value: Any, n: int) -> tuple[tuple[float, ...], ...]:  # noqa: D102
        from ..plants.mujoco import parse_patch

        if isinstance(value, str) or not isinstance(value, (list, tuple)):
            raise InputError(f"{key.name} = {value!r} must be a list of (x0, x1, y0, y1, mu)")
        return tuple(parse_patch(v).as_tuple() for v in value)

    def encode(self, value: Any) -> Any:  # noqa: D102
        return [list(v) for v in value]

    def parse(self, key: Key, text: Any) -> Any:  # noqa: D102
        texts = [text] if isinstance(text, str) else list(text)
        return [_split_floats(key.flag, t) for t in texts]

    def metavar(self) -> str:  # noqa: D102
        return "X0,X1,Y0,Y1,MU"

    def allowed(self) -> str:  # noqa: D102
        return "x0 < x1, y0 < y1 (m), 0 < mu <= 100; the flag may be repeated"


@dataclass(frozen=True)
class Obstacles(Kind):
    """A yard's obstacles: a list of ``{polygon = [[x, y], ...]}`` or ``{circle = [x, y, r]}``.

    Each is checked by :class:`ntrailer.model.geometry.Yard` (a polygon simple, at least 3
    vertices, not degenerate; a circle's radius > 0), named by its index in the list.
    Stored as a tuple of ``("polygon", ((x, y), ...))`` and ``("circle", (x, y, r))``.
    On the command line the flag is repeated, once per obstacle:
    ``circle:X,Y,R`` or ``polygon:X1,Y1,X2,Y2,X3,Y3,...``.
    """

    py_type = "sequence of {'polygon': [[x, y], ...]} or {'circle': [x, y, r]}"
    repeat = True

    def check(self, key: Key, value: Any, n: int) -> tuple[tuple[Any, ...], ...]:  # noqa: D102
        try:
            return _checked_obstacles(self, key.name, value)  # the stored form: checked once
        except TypeError:  # not hashable (lists from TOML or JSON): check it now
            return self._check(key, value)

    def _check(self, key: Key, value: Any) -> tuple[tuple[Any, ...], ...]:
        from ..model.geometry import Yard

        if isinstance(value, (str, Mapping)) or not isinstance(value, (list, tuple)):
            raise InputError(
                f"{key.name} = {value!r} must be a list of {{ polygon = [[x, y], ...] }} or "
                "{ circle = [x, y, r] }"
            )
        entries = [
            {v[0]: v[1]} if isinstance(v, tuple) and len(v) == 2 and isinstance(v[0], str) else v
            for v in value
        ]
        yard = Yard.from_obstacles(entries)
        out: list[tuple[Any, ...]] = []
        for i, entry in enumerate(yard.obstacles()):
            data = entry.get("polygon", [entry.get("circle")])
            for x in (v for row in data for v in row):  # every number within the cap
                if abs(x) > CAP:
                    raise InputError(f"obstacles[{i}]: {x:g} m is past the cap of {CAP:g} m")
            if "polygon" in entry:
                out.append(("polygon", tuple((float(x), float(y)) for x, y in entry["polygon"])))
            else:
                out.append(("circle", tuple(float(v) for v in entry["circle"])))
        return tuple(out)

    def encode(self, value: Any) -> Any:  # noqa: D102
        return [
            {kind: [list(v) for v in data] if kind == "polygon" else list(data)}
            for kind, data in value
        ]

    def parse(self, key: Key, text: Any) -> Any:  # noqa: D102
        texts = [text] if isinstance(text, str) else list(text)
        out: list[dict[str, Any]] = []
        for t in texts:
            kind, _, numbers_ = t.partition(":")
            values = _split_floats(key.flag, numbers_)
            if kind == "circle":
                out.append({"circle": values})
            elif kind == "polygon":
                if len(values) % 2:
                    raise InputError(
                        f"{key.flag} {t!r}: a polygon needs pairs of numbers X1,Y1,X2,Y2,..."
                    )
                out.append({"polygon": [values[i : i + 2] for i in range(0, len(values), 2)]})
            else:
                raise InputError(
                    f"{key.flag} {t!r} must be circle:X,Y,R or polygon:X1,Y1,X2,Y2,X3,Y3,..."
                )
        return out

    def metavar(self) -> str:  # noqa: D102
        return "circle:X,Y,R|polygon:X1,Y1,..."

    def allowed(self) -> str:  # noqa: D102
        return (
            "polygons simple, >= 3 vertices, any orientation; circles r > 0; "
            "the flag may be repeated"
        )


@functools.lru_cache(maxsize=256)
def _checked_obstacles(kind: Obstacles, name: str, value: Any) -> tuple[tuple[Any, ...], ...]:
    from .run import KEY

    return kind._check(KEY[name], value)


@dataclass(frozen=True)
class Switch(Kind):
    """True or false: a flag on the command line."""

    py_type = "bool"

    def check(self, key: Key, value: Any, n: int) -> bool:  # noqa: D102
        if not isinstance(value, bool):
            raise InputError(f"{key.name} = {value!r} must be true or false")
        return value

    def parse(self, key: Key, text: Any) -> bool:  # noqa: D102
        return bool(text)

    def allowed(self) -> str:  # noqa: D102
        return "a flag (true or false in TOML)"


@dataclass(frozen=True)
class FaultSpecs(Kind):
    """Injected sensor faults: a list of specs (:func:`ntrailer.control.faults.parse_fault`).

    Each is checked and normalized when the configuration is made; the flag is
    repeated, once per fault. Stored as a tuple of spec texts.
    """

    py_type = "sequence of str"
    repeat = True

    def check(self, key: Key, value: Any, n: int) -> tuple[str, ...]:  # noqa: D102
        from ..control.faults import parse_fault

        if isinstance(value, str):
            value = [value]
        if not isinstance(value, (list, tuple)):
            raise InputError(f"{key.name} = {value!r} must be a list of fault specs")
        return tuple(parse_fault(v, n).spec for v in value)

    def encode(self, value: Any) -> Any:  # noqa: D102
        return list(value)

    def parse(self, key: Key, text: Any) -> Any:  # noqa: D102
        return [text] if isinstance(text, str) else list(text)

    def metavar(self) -> str:  # noqa: D102
        return "SPEC"

    def allowed(self) -> str:  # noqa: D102
        return (
            "dropout:T0,T1 (s), outlier:T,INDEX,DQ (s, entry of q, m or rad), "
            "jitter:SIGMA_S (s), late:P,S (share, s); the flag may be repeated"
        )
