"""Sensor faults injected into the Gymnasium envs' measurements (``docs/gym.md``, issue 24).

The run key ``faults`` (:mod:`ntrailer.control.faults`) on the env's own grid of steps,
``control_period · dt`` apart, for the single and the vector env alike: at a step of a
dropout the measured state behind the observation is NaN, as a deployed controller sees
it, and the observation holds the last measured step's (with the action applied since
then); an outlier is added to the measured state, and the observation is that of the
corrupted measurement. The compiled step (:mod:`ntrailer.envs._gym`) is not touched: the
faults act on its outputs, after it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..control import _offsets
from ..control import faults as fl
from ..errors import InputError
from . import _gym

__all__ = ["SensorFaults"]

FloatArray = NDArray[np.float64]


@dataclass
class SensorFaults:
    """The faults of B envs: what each step's measurement gets, and what it last saw.

    Attributes
    ----------
    add : ndarray, shape (steps + 1, n + 3)
        What the measurement after step ``k`` gets added (NaN: missing), ``k = 0`` the
        reset's (always clean).
    held : ndarray, shape (B, observation size)
        Each env's observation of its last measured step.
    age : ndarray, shape (B,)
        Time since each env's last measured step (s).
    missing : ndarray of bool, shape (B,)
        Whether each env's last measurement was missing.
    """

    add: FloatArray
    held: FloatArray
    age: FloatArray
    missing: NDArray[np.bool_]

    @classmethod
    def of(cls, config: Any, core: Any) -> SensorFaults:
        """The faults of ``config`` on the steps of an env's ``core`` (InputError if unfit).

        A clock's faults (``jitter``, ``late``) mean nothing to an env that is its own
        clock, and a fault at ``t = 0`` would hide or corrupt the measurement an episode
        begins from: both are refused, in one line.
        """
        n, step = core.n, core.step_time
        parsed = [(text, fl.parse_fault(text, n)) for text in config.faults]
        for text, f in parsed:
            if f.kind in ("jitter", "late"):
                raise InputError(
                    f"faults: {text!r}: the env steps on its own clock, every {step:g} s; "
                    f"{f.kind} is a fault of a controller's clock (inject it with "
                    "ntrailer.simulate, or give Controller.step irregular times)"
                )
        add = fl.schedule_on(config.faults, n, step, core.max_steps + 1, 0)["add"]
        if np.isnan(add[0]).any() or add[0].any():
            first = next((t for t, f in parsed if f.values[0] < step), config.faults[0])
            raise InputError(
                f"faults: {first!r}: an episode begins from the measurement at its reset "
                "(t = 0); give a time after 0 s"
            )
        B = core.count
        return cls(
            add=add,
            held=np.zeros((B, core.OBS.shape[1])),
            age=np.zeros(B),
            missing=np.zeros(B, dtype=np.bool_),
        )

    def sense(self, core: Any, which: NDArray[np.bool_]) -> None:
        """Apply the faults to the measurements of the envs of ``which``, just stepped."""
        n, E = core.n, core.E
        for i in np.flatnonzero(which):
            k = int(core.STEPS[i])
            row = self.add[k] if k < len(self.add) else None
            if row is not None and np.isnan(row).any():  # a dropout: nothing measured
                core.QM[i] += row
                held = self.held[i]
                held[4 + 2 * n] = core.APP[i, 0] / E[_offsets.E_WMAX]
                held[5 + 2 * n] = core.APP[i, 1] / E[_offsets.E_UMAX]
                core.OBS[i] = held
                core.ACH[i] = held[:4]
                self.missing[i] = True
                self.age[i] += core.step_time
                continue
            if row is not None and row.any():  # an outlier: the corrupted fix is observed
                core.QM[i] += row
                from .._jit import python_twin  # (this module compiles nothing)

                features = python_twin(_gym.features)  # plain Python: nothing to compile
                features(core.QM[i], core.APP[i, 0], core.APP[i, 1], E, core.OBS[i], core.ACH[i])
            self.held[i] = core.OBS[i]
            self.missing[i] = False
            self.age[i] = 0.0

    def info(self, i: int | None = None) -> dict[str, Any]:
        """``info``'s ``measurement`` (``"measured"`` or ``"missing"``) and its age (s).

        For env ``i`` (plain values), or every env (arrays) if ``i`` is None.
        """
        if i is not None:
            return {
                "measurement": "missing" if self.missing[i] else "measured",
                "measurement_age": float(self.age[i]),
            }
        status = np.where(self.missing, "missing", "measured")
        return {"measurement": status, "measurement_age": self.age.copy()}
