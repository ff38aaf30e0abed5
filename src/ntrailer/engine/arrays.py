"""``BatchArrays``: a batch's inputs and outputs, one row a run, as one argument of the kernels.

:func:`ntrailer.engine.batch.run_engine` fills it once; the scalar engine's loop over
a range of runs (:func:`ntrailer.engine.scalar.run_range`) and the lanes' loop over a
block (:func:`ntrailer.engine.lanes.run_block`) take it whole and read its fields by
name (numba types a named tuple of arrays as a struct: no copies, no cost). An input
that no run of the batch uses is a single shared row, row 0.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class BatchArrays(NamedTuple):
    """The arrays of a batch of ``B`` runs of ``m = n + 3`` state components (module docstring)."""

    P: FloatArray
    """(B, P_SIZE) each run's controller parameters (:data:`ntrailer.control.layout.PARAMETERS`)."""
    G: FloatArray
    """(B, n, 8) the vehicles' coefficients (``Vehicle.coefficients``)."""
    GT: FloatArray
    """(n, 8, B) the same, lanes innermost, for the lane engine (empty for the scalar one)."""
    beta_max: FloatArray
    """(B, n) the jackknife bounds (rad)."""
    goal: FloatArray
    """(B, GOAL_SIZE) the targets (:func:`ntrailer.engine.scalar.goal_row`)."""
    q0: FloatArray
    """(B, m) the starts."""
    noise: FloatArray
    """(B, K, m) each sample's measurement noise (one shared row if no run is noisy)."""
    noisy: BoolArray
    """(B,) whether a run's measurements are noisy."""
    kind: NDArray[np.int64]
    """(B,) the slip's code (:data:`ntrailer.model.slip.SLIP_CODES`; 6 and up: tabulated)."""
    p: FloatArray
    """(B, 4) a named slip profile's parameters."""
    table: FloatArray
    """(B, K sub, 3, 2) a slip callable's values at every RK4 stage (or one shared row)."""
    rec_slip: FloatArray
    """(B, K, 2) the same at the samples' midpoints, for the record (or one shared row)."""
    ol_table: FloatArray
    """(B, K, 2) an open-loop callable's input at every sample (or one shared row)."""
    ol_tabled: BoolArray
    """(B,) whether a run's open loop is tabulated."""
    stop_on_jackknife: BoolArray
    """(B,) whether a run ends at its first jackknife."""
    paths: FloatArray
    """(B, rows, columns) the follower's path or the planned dock's table, zero-padded."""
    yards: FloatArray
    """(B, size) each run's yard (:func:`ntrailer.model.geometry.yard_array`; zeros: none)."""
    states: FloatArray
    """out: (B, rows + 1, m) the recorded states (one shared row without a record)."""
    rec: FloatArray
    """out: (B, rows, REC_SIZE) the recorded columns (one shared row without a record)."""
    meas: FloatArray
    """out: (B, rows, m) the recorded measurements of noisy runs (or one shared row)."""
    rows: FloatArray
    """out: (B, len(METRICS)) the summaries' metrics rows."""
    max_beta: FloatArray
    """out: (B, n) the largest joint angles (rad)."""
    final: FloatArray
    """out: (B, m) the final states."""
    clrs: FloatArray
    """out: (B, len(CLEARANCE)) the yard's least clearance and where it happened."""
