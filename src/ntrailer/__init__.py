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
    from . import physics as physics
    from .config import RunConfig as RunConfig
    from .config import load_toml as load_toml
    from .control import Gains as Gains
    from .control import goal_frame as goal_frame
    from .control import lyapunov as lyapunov
    from .control import paper_law as paper_law
    from .control import wrap_angle as wrap_angle
    from .controller import Controller as Controller
    from .errors import InputError as InputError
    from .result import Result as Result
    from .simulate import SimulationError as SimulationError
    from .simulate import rk4_step as rk4_step
    from .simulate import simulate as simulate
    from .slip import SlipProfile as SlipProfile
    from .slip import estimate_model as estimate_model
    from .slip import estimate_paper as estimate_paper
    from .slip import parse_slip as parse_slip
    from .vehicle import Vehicle as Vehicle
    from .vehicle import default_initial as default_initial
    from .vehicle import forward_chain as forward_chain
    from .vehicle import inverse_chain as inverse_chain
    from .vehicle import joint_matrix as joint_matrix
    from .vehicle import joint_matrix_inverse as joint_matrix_inverse
    from .vehicle import positions as positions
    from .vehicle import state_derivative as state_derivative
    from .vehicle import state_labels as state_labels
finally:
    if _collecting:
        _gc.enable()
    del _collecting
