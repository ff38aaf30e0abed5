"""ntrailer: a tractor towing n off-axle trailers, stabilized at the last trailer despite slip.

Implements "Stabilization of a Tractor with n Trailers in the Presence of Wheel Slip
Effects" (the paper's eqs. cited in each docstring); the conventions and the
paper's errata are in ``docs/paper-notes.md``.

Quick start
-----------
>>> import ntrailer
>>> r = ntrailer.simulate(duration=2.0, slip="paper", estimator="model")
>>> r.state.shape, r.labels[:3]
((2001, 6), ('x_n', 'y_n', 'theta_0'))
"""

__version__ = "0.1.0"

import gc as _gc

# numpy's and numba's imports make a few hundred thousand objects and little garbage; the
# cyclic collector would walk them again and again as they are made (about 0.02 s of
# the import, docs/performance.md). Paused during the imports, resumed after.
_collecting = _gc.isenabled()
_gc.disable()
try:
    from .config.run import RunConfig as RunConfig
    from .config.run import load_toml as load_toml
    from .control.controller import Controller as Controller
    from .control.law import Gains as Gains
    from .control.law import goal_frame as goal_frame
    from .control.law import lyapunov as lyapunov
    from .control.law import paper_law as paper_law
    from .control.law import wrap_angle as wrap_angle
    from .engine.simulate import SimulationError as SimulationError
    from .engine.simulate import rk4_step as rk4_step
    from .engine.simulate import simulate as simulate
    from .errors import InputError as InputError
    from .io.result import Result as Result
    from .model.slip import SlipProfile as SlipProfile
    from .model.slip import estimate_model as estimate_model
    from .model.slip import estimate_paper as estimate_paper
    from .model.slip import parse_slip as parse_slip
    from .model.vehicle import Vehicle as Vehicle
    from .model.vehicle import default_initial as default_initial
    from .model.vehicle import forward_chain as forward_chain
    from .model.vehicle import inverse_chain as inverse_chain
    from .model.vehicle import joint_matrix as joint_matrix
    from .model.vehicle import joint_matrix_inverse as joint_matrix_inverse
    from .model.vehicle import positions as positions
    from .model.vehicle import state_derivative as state_derivative
    from .model.vehicle import state_labels as state_labels
    from .plants import mujoco as physics  # noqa: F401 (nt.physics, the module)
finally:
    if _collecting:
        _gc.enable()
    del _collecting
