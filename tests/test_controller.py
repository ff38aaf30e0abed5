"""ntrailer.control.controller: the controller taken out of the simulator.

- ``Controller`` (and the pure ``init``/``step``) driven by hand in a plain loop is
  ``simulate()``, bit for bit, for every feature of the step; ``simulate(plant=...)``
  is the engine.
- Bad measurements raise ``InputError`` and change nothing; the pure step is pure.
- ``applied`` feeds the rate limits and the estimator; a delayed measurement is paired
  with the input that moved the plant into it.
- The claims: r(t) ~ 1/t (paper law) and 1/t^2 (normalized), the k_z filter's time
  constant, and the summary's settling and jackknife times on hand-made trajectories
  (replayed by ``ReplayPlant``).

No test here times anything (the benchmarks do).
"""

import importlib.util
import math
import re
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.control import controller
from ntrailer.plants.kinematic import KinematicPlant, ReplayPlant

ROOT = Path(__file__).resolve().parents[1]
PAPER_Q0 = (1.0, 0.5, 0.0, 0.0, 0.0, 0.0)  # the default start


# --- a plain loop around the controller, written from the documentation ---------------------


def measurement_noise(config):
    """The noise simulate() adds to what the controller sees (docs: seeded, one row a sample)."""
    if config.noise == (0.0, 0.0):
        return None
    sp, sa = config.noise
    n = config.vehicle.n
    sigma = np.array([sp, sp] + [sa] * (n + 1))
    return np.random.default_rng(config.seed).standard_normal((config.samples, n + 3)) * sigma


def hand_loop(config, pure=False):
    """Measure (``delay`` samples old, plus noise), step, hold the command, advance the plant."""
    plant = KinematicPlant(config.vehicle, config.substeps)
    q0 = np.array(config.initial, dtype=float)
    plant.reset(q0)
    noise = measurement_noise(config)
    K, dt, D = config.samples, config.dt, config.delay
    if pure:
        p = controller.params(config)
        S = controller.init(p, q0)
    else:
        ctrl = nt.Controller(config)
        ctrl.reset(q0)
    states = [plant.state()]
    out = {k: [] for k in ("inputs", "wanted", "trailer", "estimate", "phase", "measured")}
    for k in range(K):
        t = k * dt
        qm = states[k - D] if k >= D else states[0]
        if noise is not None:
            qm = qm + noise[k]
        if pure:
            command, S, info = controller.step(p, S, t, qm)
            wanted, trailer = info["tractor_command"], info["trailer_command"]
            estimate, phase = info["slip_estimate"], info["phase"]
        else:
            command = ctrl.step(t, qm)
            wanted, trailer = ctrl.tractor_command, ctrl.trailer_command
            estimate, phase = ctrl.slip_estimate, ctrl.phase
        for key, value in zip(out, (command, wanted, trailer, estimate, phase, qm), strict=True):
            out[key].append(value)
        states.append(plant.advance(t, command, dt, config.slip))
    res = {key: np.array(value) for key, value in out.items()}
    res["states"] = np.array(states)
    return res


def transitions(phases, dt):
    """The phase sequence as Result.phases lists it: where it changes, with the time."""
    return tuple(
        {"t": k * dt, "name": name}
        for k, name in enumerate(phases)
        if k == 0 or name != phases[k - 1]
    )


EXACT = {
    "paper defaults": {},
    "slip pulse, model estimator": {"slip": "paper", "estimator": "model", "duration": 5.0},
    "slip pulse, paper estimator": {"slip": "paper", "estimator": "paper", "duration": 5.0},
    "noise with a seed": {
        "noise": (0.001, 0.01),
        "seed": 4,
        "slip": "paper",
        "estimator": "model",
        "duration": 5.0,
    },
    "delay": {"delay": 4, "slip": "paper", "estimator": "model", "duration": 5.0},
    "noise and delay": {
        "noise": (0.0005, 0.005),
        "seed": 11,
        "delay": 2,
        "slip": "paper",
        "estimator": "model",
        "kz": 30.0,
        "duration": 5.0,
    },
    "actuator and rate limits": {
        "u_max": 0.8,
        "w_max": 2.0,
        "du_max": 4.0,
        "dw_max": 20.0,
        "duration": 10.0,
    },
    "limits, clipped": {
        "u_max": 0.8,
        "w_max": 0.5,
        "du_max": 4.0,
        "saturation": "clip",
        "duration": 10.0,
    },
    "safe strategy from -x": {"initial": (-1, 1, 0, 0, 0, 0), "strategy": "safe", "duration": 30.0},
    # the approach turns the train by more than pi: a heading is never taken to have wrapped
    "safe strategy, turning round": {
        "initial": (2, 2, 3, 3, 3, 3),
        "strategy": "safe",
        "duration": 20.0,
    },
    "substeps, smooth slip": {
        "substeps": 3,
        "slip": "sine:0.5,0.3,2",
        "estimator": "model",
        "duration": 3.0,
    },
}


@pytest.mark.parametrize("pure", [False, True], ids=["Controller", "init/step"])
@pytest.mark.parametrize("name", list(EXACT))
def test_a_plain_loop_is_simulate_bit_for_bit(name, pure):
    config = nt.RunConfig(**EXACT[name])
    r = nt.simulate(config)
    h = hand_loop(config, pure=pure)
    np.testing.assert_array_equal(h["states"], r.state)
    np.testing.assert_array_equal(h["inputs"], r.tractor_input)
    np.testing.assert_array_equal(h["wanted"], r.tractor_command)
    np.testing.assert_array_equal(h["trailer"], r.trailer_command)
    np.testing.assert_array_equal(h["estimate"], r.slip_estimate)
    assert transitions(list(h["phase"]), config.dt) == r.phases
    if config.noisy:
        np.testing.assert_array_equal(h["measured"], r.measured_state)


def test_the_exact_cases_exercise_what_they_name():
    """Each case of the bit-for-bit test really uses its feature (else it proves nothing)."""
    limited = nt.simulate(nt.RunConfig(**EXACT["actuator and rate limits"]))
    assert limited.summary["max_abs_u0"] == 0.8
    rate = np.abs(np.diff(limited.tractor_input, axis=0)).max(axis=0) / limited.config["dt"]
    assert rate[1] == pytest.approx(4.0) and rate[0] <= 20.0 * (1 + 1e-9)
    safe = nt.simulate(nt.RunConfig(**EXACT["safe strategy from -x"]))
    assert [p["name"] for p in safe.phases] == ["approach", "park"]
    assert safe.summary["settling_time"] is not None
    turning = nt.simulate(nt.RunConfig(**EXACT["safe strategy, turning round"]))
    assert np.abs(turning.state[:, 2:] - turning.state[0, 2:]).max() > 4.0
    assert turning.summary["settling_time"] is not None
    noisy = nt.simulate(nt.RunConfig(**EXACT["noise and delay"]))
    lag = noisy.measured_state[2:] - noisy.state[:-3]  # measured k = true k - 2, plus noise
    assert 0.0003 < lag[:, 0].std() < 0.0007  # sigma_pos = 0.0005
    pulse = nt.simulate(nt.RunConfig(**EXACT["slip pulse, model estimator"]))
    assert np.abs(pulse.slip_estimate).max() > 0.9


PLANT_CASES = {
    "paper defaults": {"duration": 5.0},
    "slip pulse, model estimator": {"slip": "paper", "estimator": "model", "duration": 5.0},
    "noise and delay": {
        "noise": (0.001, 0.01),
        "seed": 2,
        "delay": 3,
        "slip": "paper",
        "estimator": "model",
        "duration": 5.0,
    },
    "limits": {"u_max": 0.5, "w_max": 2.0, "du_max": 3.0, "dw_max": 10.0, "duration": 5.0},
    "safe strategy": {"initial": (-1, 1, 0, 0, 0, 0), "strategy": "safe", "duration": 30.0},
    "stop on jackknife": {
        "initial": (-1, 1, 0, 0, 0, 0),
        "beta_max": 1.2,
        "stop_on_jackknife": True,
        "duration": 5.0,
    },
    "callable smooth slip, substeps": {
        "slip": lambda t: (0.2 * math.sin(3 * t), 0.1 * math.cos(2 * t)),
        "estimator": "model",
        "substeps": 4,
        "duration": 5.0,
    },
    "callable open loop": {
        "open_loop": lambda t: (0.5 * math.sin(t), 0.3),
        "vehicle": nt.Vehicle.uniform(3, 0.3, 0.2),
        "duration": 5.0,
    },
}
RESULT_ARRAYS = (
    "state",
    "tractor_input",
    "tractor_command",
    "trailer_command",
    "slip",
    "slip_estimate_raw",
    "slip_estimate",
)


@pytest.mark.parametrize("name", list(PLANT_CASES))
def test_simulate_with_the_kinematic_plant_is_the_engine(name):
    config = nt.RunConfig(**PLANT_CASES[name])
    engine = nt.simulate(config)
    driven = nt.simulate(config, plant=KinematicPlant(config.vehicle, config.substeps))
    for field in RESULT_ARRAYS:
        a, b = getattr(engine, field), getattr(driven, field)
        assert a.shape == b.shape, field
        # a callable slip is tabulated at t + (j h + h/2) by the engine and at
        # (t + j h) + h/2 by the plant: the times differ in round-off only
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12, err_msg=field)
    if config.noisy:
        np.testing.assert_allclose(driven.measured_state, engine.measured_state, atol=1e-12)
    assert driven.phases == engine.phases
    for key, value in engine.summary.items():
        assert driven.summary[key] == pytest.approx(value, abs=1e-12), key


# --- bad input ---------------------------------------------------------------------------------

BAD_MEASUREMENTS = {
    "too short": (PAPER_Q0[:5], r"n \+ 3 = 6 entries .* shape \(5,\)"),
    "too long": ((*PAPER_Q0, 0.0), r"n \+ 3 = 6 entries .* shape \(7,\)"),
    "inf": ((1.0, 0.5, 0, 0, math.inf, 0), r"entry 4 is inf, not a finite number"),
    "-inf": ((1.0, 0.5, 0, 0, 0, -math.inf), r"entry 5 is -inf, not a finite number"),
    "a string": ("1, 0.5, 0, 0, 0, 0", r"must be 6 real numbers"),
    "numeric strings": (["1", "0.5", "0", "0", "0", "0"], r"must be 6 real numbers"),
    "bytes": (b"\x00" * 6, r"must be 6 real numbers"),
    # NaN entries and None are dropouts, no longer refused (tests/test_faults.py)
    "entries None": ([None] * 6, r"must be 6 real numbers"),
    "booleans": ([True] * 6, r"must be 6 real numbers"),
    "complex": ([1j] * 6, r"must be 6"),
    "a mapping": ({"x": 1.0}, r"must be 6"),
    "a scalar": (1.0, r"n \+ 3 = 6 entries .* shape \(\)"),
    "2-D, one row": ([PAPER_Q0], r"n \+ 3 = 6 entries .* shape \(1, 6\)"),
    "2-D, two rows": (np.array([PAPER_Q0, PAPER_Q0]), r"shape \(2, 6\)"),
    "ragged": ([1.0, [0.5, 0.0], 0, 0, 0], r"must be 6"),
}


def warmed(config=None, steps=30):
    """A controller some steps into a run (its state is not the initial one)."""
    ctrl = nt.Controller(config or nt.RunConfig(slip="paper", estimator="model", delay=2))
    ctrl.reset()
    plant = KinematicPlant(ctrl.config.vehicle)
    plant.reset(ctrl.config.initial)
    for k in range(steps):
        command = ctrl.step(k * ctrl.config.dt, plant.state())
        plant.advance(k * ctrl.config.dt, command, ctrl.config.dt, ctrl.config.slip)
    return ctrl, plant


@pytest.mark.parametrize("name", list(BAD_MEASUREMENTS))
def test_a_bad_measurement_is_refused_and_changes_nothing(name):
    bad, message = BAD_MEASUREMENTS[name]
    ctrl, plant = warmed()
    twin, _ = warmed()
    before = ctrl.state
    t = 30 * ctrl.config.dt
    with pytest.raises(nt.InputError, match="the measured state") as err:
        ctrl.step(t, bad)
    assert re.search(message, str(err.value)), str(err.value)
    assert "\n" not in str(err.value)
    np.testing.assert_array_equal(ctrl.state, before)
    # and the next good step is the one a controller that never saw it takes
    assert ctrl.step(t, plant.state()) == twin.step(t, plant.state())
    np.testing.assert_array_equal(ctrl.state, twin.state)


@pytest.mark.parametrize("name", list(BAD_MEASUREMENTS))
def test_the_pure_step_refuses_a_bad_measurement_and_its_state_is_untouched(name):
    bad, message = BAD_MEASUREMENTS[name]
    p = controller.params(nt.RunConfig(estimator="model"))
    S = controller.init(p)
    S.setflags(write=False)  # a write would raise
    before = S.copy()
    with pytest.raises(nt.InputError, match=message):
        controller.step(p, S, 0.0, bad)
    np.testing.assert_array_equal(S, before)
    if bad is not None:  # init(params, None) starts at the configured initial state
        with pytest.raises(nt.InputError, match="the measured state"):
            controller.init(p, bad)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"t": math.nan}, r"t = nan must be finite"),
        ({"t": math.inf}, r"t = inf must be finite"),
        ({"t": "0.03"}, r"t = '0.03' must be a real number"),
        ({"t": None}, r"t = None must be a real number"),
        ({"applied": (math.nan, 0.0)}, r"applied\[0\] \(omega_0\) = nan must be finite"),
        ({"applied": (0.0, "1.0")}, r"applied\[1\] \(u_0\) = '1.0' must be a real number"),
        ({"applied": (0.0, True)}, r"must be a real number"),
        ({"applied": (0.0, 1.0, 2.0)}, r"applied must be \(omega_0, u_0\)"),
        ({"applied": 1.0}, r"applied must be \(omega_0, u_0\)"),
    ],
)
def test_a_bad_time_or_applied_input_is_refused_and_changes_nothing(kwargs, message):
    ctrl, plant = warmed()
    before = ctrl.state
    args = {"t": 30 * ctrl.config.dt, "q_measured": plant.state(), **kwargs}
    with pytest.raises(nt.InputError, match=message):
        ctrl.step(**args)
    np.testing.assert_array_equal(ctrl.state, before)
    p = ctrl.params
    with pytest.raises(nt.InputError, match=message):
        controller.step(p, before, **args)


def test_a_bad_reset_changes_nothing():
    ctrl, _ = warmed()
    before = ctrl.state
    for q0, t0 in ((PAPER_Q0[:4], 0.0), ((1.0, math.nan, 0, 0, 0, 0), 0.0), (PAPER_Q0, "soon")):
        with pytest.raises(nt.InputError):
            ctrl.reset(q0, t0)
        np.testing.assert_array_equal(ctrl.state, before)
    ctrl.reset((0.5, 0.5, 0.1, 0.1, 0.1, 0.1), 2.0)
    np.testing.assert_array_equal(
        ctrl.state, controller.init(ctrl.params, (0.5, 0.5, 0.1, 0.1, 0.1, 0.1))
    )


def test_the_pure_step_never_changes_the_state_it_is_given():
    config = nt.RunConfig(
        slip="paper", estimator="model", delay=3, strategy="safe", initial=(-1, 1, 0, 0, 0, 0)
    )
    p = controller.params(config)
    plant = KinematicPlant(config.vehicle)
    plant.reset(config.initial)
    S = controller.init(p)
    for k in range(200):
        S.setflags(write=False)
        kept = S.copy()
        q = plant.state()
        command, new, info = controller.step(p, S, k * config.dt, q)
        np.testing.assert_array_equal(S, kept)
        assert new is not S and not np.shares_memory(new, S)
        # the same state and measurement give the same step (no hidden state)
        again, new2, info2 = controller.step(p, S, k * config.dt, q)
        assert again == command and info2 == info
        np.testing.assert_array_equal(new2, new)
        plant.advance(k * config.dt, command, config.dt, config.slip)
        S = new
    assert info["sample"] == 200


@pytest.mark.parametrize("estimator", ["none", "paper", "model"])
def test_the_state_holds_the_last_measurement_unwrapped(estimator):
    """docs/controller.md: entries S_QPREV .. S_QPREV + n + 2 are q(k - 1), any estimator."""
    ctrl = nt.Controller(estimator=estimator, open_loop=(2.0, 0.5), duration=5.0)
    ctrl.reset()
    plant = KinematicPlant(ctrl.config.vehicle)
    plant.reset(ctrl.config.initial)
    m = ctrl.config.vehicle.n + 3
    at = controller.S_QPREV
    held, measured = [], []  # every sample's stored q(k - 1), and the plant's q
    for k in range(ctrl.config.samples):  # the tractor turns by 10 rad
        q = plant.state()
        command = ctrl.step(k * ctrl.config.dt, _wrap_headings(q))
        held.append(ctrl.state[at : at + m])
        measured.append(q)
        plant.advance(k * ctrl.config.dt, command, ctrl.config.dt, None)
    np.testing.assert_allclose(np.array(held), np.array(measured), rtol=0, atol=1e-12)
    assert abs(q[2] - ctrl.config.initial[2]) > 9.0


def _wrap_headings(q):
    return np.r_[q[:2], _wrap(q[2:])]


def _wrap(a):
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize("strategy", ["paper", "safe"])
@pytest.mark.parametrize("estimator", ["none", "paper", "model"])
def test_headings_wrapped_by_a_sensor_give_the_same_commands(estimator, strategy):
    """A yaw wrapped to (-pi, pi] (what a sensor gives) reads as the continuous heading.

    Parked at a goal heading of pi, the headings cross +-pi: read raw, a wrapped jump
    is 2 pi / dt of slip for the estimators and a folded joint for the strategy.
    """
    config = nt.RunConfig(
        goal=(0.0, 0.0, math.pi),
        initial=(-1.0, -0.3, math.pi - 0.2, math.pi - 0.1, math.pi + 0.1, math.pi + 0.2),
        estimator=estimator,
        strategy=strategy,
        duration=10.0,
    )
    plant = KinematicPlant(config.vehicle)
    plant.reset(config.initial)
    ctrl, ctrl_wrapped = nt.Controller(config), nt.Controller(config)
    ctrl.reset()
    ctrl_wrapped.reset()  # from the configured, continuous q0; then the sensor's angles
    crossed = 0
    command = (0.0, 0.0)
    wrapped, continuous = [], []  # every sample's command and slip estimate, each way
    for k in range(config.samples):
        t = k * config.dt
        q = plant.state()
        qw = np.r_[q[:2], _wrap(q[2:])]
        crossed += np.any(np.abs(qw[2:] - q[2:]) > 1.0)
        # the plant applies ctrl's commands: the shadow controller is told so
        shadow = ctrl_wrapped.step(t, qw, applied=command)
        command = ctrl.step(t, q)
        wrapped.append((*shadow, *ctrl_wrapped.slip_estimate))
        continuous.append((*command, *ctrl.slip_estimate))
        plant.advance(t, command, config.dt, config.slip)
    # equal at every sample but for the round-off of the 2 pi moved (the estimators
    # divide it by dt); one check of all samples costs what one a sample did 10 000 times
    wrapped, continuous = np.array(wrapped), np.array(continuous)
    np.testing.assert_allclose(wrapped[:, :2], continuous[:, :2], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(wrapped[:, 2:], continuous[:, 2:], atol=1e-9)
    assert crossed > 0  # the test did wrap something


# --- applied: what the tractor really did --------------------------------------------------


def test_the_rate_limits_start_from_what_the_tractor_applied():
    config = nt.RunConfig(du_max=2.0, dw_max=5.0, duration=0.5)
    dt = config.dt
    told, untold = nt.Controller(config), nt.Controller(config)
    told.reset()
    untold.reset()
    q = np.array(config.initial)  # a tractor that does not move: it applies (0, 0)
    for k in range(config.samples):
        w, u = told.step(k * dt, q, applied=(0.0, 0.0))
        assert abs(u) <= 2.0 * dt * (1 + 1e-12) and abs(w) <= 5.0 * dt * (1 + 1e-12)
        assert abs(told.tractor_command[1]) > 1.0  # the law wants much more
        w, u = untold.step(k * dt, q)
    # told nothing, the controller takes its own command as applied: it ramps at du_max
    assert abs(u) == pytest.approx(min(2.0 * dt * config.samples, abs(untold.tractor_command[1])))
    # at the first step, applied is the input held before the start
    moving = nt.Controller(config)
    moving.reset()
    w, u = moving.step(0.0, q, applied=(0.0, 1.0))
    assert abs(u - 1.0) <= 2.0 * dt * (1 + 1e-12) and u < 1.0


def _one_sample(q, v0, vehicle, dt, slip=(0.0, 0.0)):
    """The model's state one sample after q under a held input, by the reference RK4."""

    def f(t, x):
        return nt.state_derivative(x, v0, vehicle, slip).tolist()

    return np.array(nt.rk4_step(f, 0.0, list(q), dt))


def _least_squares_slip(q, q_prev, v0, vehicle, dt):
    """The model estimator, written from its docstring: least squares on unit-slip responses."""
    m = len(q)
    rows = [m - 1, 0, 1]  # theta_n, x_n, y_n
    base = _one_sample(q_prev, v0, vehicle, dt)
    response = [
        _one_sample(q_prev, v0, vehicle, dt, e)[rows] - base[rows] for e in ((1, 0), (0, 1))
    ]
    return np.linalg.lstsq(np.column_stack(response), (q - base)[rows], rcond=None)[0]


@pytest.mark.parametrize(
    "vehicle, q0",
    [
        (nt.Vehicle.uniform(3, 0.05, 0.17), PAPER_Q0),
        (nt.Vehicle.uniform(0), (1.0, 0.5, 0.0)),
    ],
    ids=["paper", "lone tractor"],
)
@pytest.mark.parametrize("told", ["the truth", "nothing", "a wrong input"])
def test_the_model_estimator_reads_what_was_applied(vehicle, q0, told):
    """The tractor applies (0.8 w, 0.9 u) of each command, with no slip at all.

    Told the truth, the model estimator reads zero slip. Told nothing (it then assumes
    its command) or a wrong input, it reads the difference as slip: the least-squares
    solution computed here from the reference RK4 and, for the lone tractor (whose
    input and slip enter alike), the difference itself.
    """
    config = nt.RunConfig(vehicle=vehicle, initial=q0, estimator="model", duration=1.0)
    dt = config.dt
    ctrl = nt.Controller(config)
    ctrl.reset()
    plant = KinematicPlant(vehicle)
    plant.reset(q0)
    q, q_prev, actual = plant.state(), None, None
    estimates = []
    for k in range(config.samples):
        if k == 0:
            command = ctrl.step(0.0, q)
        else:
            said = {
                "the truth": actual,
                "nothing": None,
                "a wrong input": (actual[0] + 0.1, actual[1] - 0.05),
            }[told]
            assumed = command if said is None else said
            command = ctrl.step(k * dt, q, applied=said)
            estimate = np.array(ctrl.slip_estimate)
            estimates.append(estimate)
            if told == "the truth":
                assert np.abs(estimate).max() < 1e-9
            elif k % 25 == 1:
                expected = _least_squares_slip(q, q_prev, assumed, vehicle, dt)
                np.testing.assert_allclose(estimate, expected, rtol=1e-7, atol=1e-10)
                if vehicle.n == 0:
                    np.testing.assert_allclose(
                        estimate, np.subtract(actual, assumed), rtol=1e-4, atol=1e-6
                    )
        actual = (0.8 * command[0], 0.9 * command[1])
        q_prev, q = q, plant.advance(k * dt, actual, dt, config.slip)
    if told != "the truth":
        assert np.abs(estimates).max() > 0.05  # the difference is really there


def _lagged_drive(told, duration, lag=0.02, **changes):
    """The paper's system (1 kHz, no limits, slip pulse, model estimator) behind a drive
    that follows its commands with a first-order lag the controller does not model."""
    config = nt.RunConfig(slip="paper", estimator="model", duration=duration, **changes)
    ctrl = nt.Controller(config)
    ctrl.reset()
    plant = KinematicPlant(config.vehicle)
    plant.reset(config.initial)
    follow = 1 - math.exp(-config.dt / lag)
    held, q = np.zeros(2), plant.state()
    for k in range(config.samples):
        t = k * config.dt
        if not np.all(np.abs(q) < 100.0):
            return t, q  # diverged
        command = ctrl.step(t, q, applied=tuple(held) if told else None)
        held = held + follow * (np.array(command) - held)
        q = plant.advance(t, tuple(held), config.dt, config.slip)
    return None, q


def test_a_drive_lag_is_harmless_when_the_controller_is_told_what_was_applied():
    diverged, q = _lagged_drive(told=True, duration=20.0)
    assert diverged is None and math.hypot(*q[:2]) < 0.01  # 5.6 mm, from 1.12 m
    # told nothing, the estimator reads the lag as slip, compensates it, and the loop runs
    # away with the measurement gate open; the gate rejects the runaway and stops the train
    # (docs/faults.md)
    diverged, q = _lagged_drive(
        told=False, duration=0.2, gate_position=math.inf, gate_angle=math.inf
    )
    assert diverged is not None and diverged < 0.05
    diverged, q = _lagged_drive(told=False, duration=20.0)
    assert diverged is None and math.hypot(*q[:2]) < 5.0


# --- delay -------------------------------------------------------------------------------


def _delayed_run(true_delay, configured_delay, **changes):
    config = nt.RunConfig(
        slip="constant:0.2,0.1", estimator="model", delay=configured_delay, **changes
    )
    ctrl = nt.Controller(config)
    ctrl.reset()
    plant = KinematicPlant(config.vehicle)
    plant.reset(config.initial)
    states, estimates = [plant.state()], []
    for k in range(config.samples):
        t = k * config.dt
        command = ctrl.step(t, states[k - true_delay] if k >= true_delay else states[0])
        estimates.append(ctrl.slip_estimate)
        states.append(plant.advance(t, command, config.dt, config.slip))
    return np.array(estimates), np.array(states)


@pytest.mark.parametrize("delay", [1, 3])
def test_under_delay_the_closed_loop_estimate_converges_to_the_true_slip(delay):
    estimates, states = _delayed_run(delay, delay, duration=5.0)
    late = estimates[len(estimates) // 2 :]
    assert np.abs(late - (0.2, 0.1)).max() < 1e-6
    assert math.hypot(*states[-1, :2]) < 0.05  # and the slip is compensated


@pytest.mark.parametrize("delay", [1, 4, 10])
def test_a_delayed_measurement_is_paired_with_the_input_applied_at_k_minus_1_minus_delay(delay):
    """Open loop (so that no pairing can destabilize it), a smooth input: only the right
    pairing reads the true slip; one sample off either way reads the input's change."""

    def steer(t):
        return 0.5 * math.sin(2 * t), 0.3 + 0.2 * math.cos(3 * t)

    kwargs = {"open_loop": steer, "vehicle": nt.Vehicle.uniform(3, 0.3, 0.2), "duration": 3.0}
    errors = {}
    for configured in (delay - 1, delay, delay + 1):
        estimates, _ = _delayed_run(delay, configured, **kwargs)
        errors[configured] = np.abs(estimates[len(estimates) // 2 :] - (0.2, 0.1)).max()
    assert errors[delay] < 1e-6
    assert errors[delay - 1] > 1e-4 and errors[delay + 1] > 1e-4


# --- the claims ----------------------------------------------------------------------------


@pytest.mark.parametrize("alpha_u", [5.0, 10.0, 20.0])
@pytest.mark.parametrize("law, slope", [("paper", -1.0), ("normalized", -2.0)])
def test_the_distance_falls_algebraically(law, slope, alpha_u):
    """Near the goal u_n ~ -alpha_u x^2 (paper): r ~ 1/(alpha_u t); normalized, u_n ~
    -alpha_u x^1.5: r ~ 4/(alpha_u t)^2. Log-log slope over the last 10 of 20 s."""
    r = nt.simulate(law=law, gains=(alpha_u, 3.0), duration=20.0)
    dist = np.hypot(r.state[:, 0], r.state[:, 1])
    late = r.t >= 10.0
    fitted = np.polyfit(np.log(r.t[late]), np.log(dist[late]), 1)[0]
    assert fitted == pytest.approx(slope, abs=0.15)
    t = r.t[-1]
    predicted = 1 / (alpha_u * t) if law == "paper" else 4 / (alpha_u * t) ** 2
    assert dist[-1] == pytest.approx(predicted, rel=0.1)


@pytest.mark.parametrize("kz", [5.0, 10.0, 30.0])
def test_the_kz_filter_has_time_constant_one_over_kz(kz):
    """A slip step at t0, the model estimator: the filtered estimate reaches 63.2 % of
    the step at t0 + 1/k_z, 86.5 % at t0 + 2/k_z and 95.0 % at t0 + 3/k_z.

    The raw estimate at sample k reads the slip over the sample before it, so the step
    shows first at sample k0 + 1, which is the filter's first update of the step:
    after j updates the estimate is 1 - exp(-k_z j dt) of the step, at time t0 + j dt.
    """
    t0, step = 0.5, (0.3, 0.2)
    r = nt.simulate(slip=f"step:{t0},{step[0]},{step[1]}", estimator="model", kz=kz, duration=1.5)
    dt = r.config["dt"]
    k0 = round(t0 / dt)
    raw = r.slip_estimate_raw
    np.testing.assert_array_equal(raw[: k0 + 1], 0.0)  # no slip read before the step
    np.testing.assert_allclose(raw[k0 + 1 :], np.broadcast_to(step, raw[k0 + 1 :].shape), atol=1e-6)
    for c in (0, 1):
        fraction = r.slip_estimate[:, c] / step[c]
        for taus in (1, 2, 3):
            level = 1 - math.exp(-taus)
            k_cross = int(np.argmax(fraction >= level))
            assert abs(k_cross - (k0 + taus / (kz * dt))) <= 2, (c, taus, k_cross)


# --- the summary on hand-made trajectories (ReplayPlant) -------------------------------------

ONE = nt.Vehicle.uniform(1, L=0.5, Lh=0.2)
DT = 0.01
K = 100  # samples of each hand-made run


def replay(states, vehicle=ONE, **changes):
    states = np.asarray(states, dtype=float)
    config = nt.RunConfig(
        vehicle=vehicle,
        initial=tuple(states[0]),
        dt=DT,
        duration=(len(states) - 1) * DT,
        **changes,
    )
    return nt.simulate(config, plant=ReplayPlant(states, dt=DT))


def trajectory(distance, heading_deg=None, y=None):
    """A lone trailer (n = 1, straight) at ``distance[k]`` m on the x axis at sample k."""
    x = np.asarray(distance, dtype=float)
    th = np.radians(np.zeros_like(x) if heading_deg is None else np.asarray(heading_deg, float))
    y = np.zeros_like(x) if y is None else np.asarray(y, dtype=float)
    return np.column_stack([x, y, th, th])


def pattern(*segments):
    """``pattern((0.05, 37), (0.004, 64))``: values held for counts of samples."""
    return np.concatenate([np.full(count, value) for value, count in segments])


SETTLING = {
    # enters the 1 cm ball at sample 37 and stays
    "enters at 37": (trajectory(pattern((0.05, 37), (0.004, K + 1 - 37))), 37 * DT),
    # in from 10 to 19, out from 20 to 29, in again from 30: settling is the last entry
    "leaves and re-enters": (
        trajectory(pattern((0.05, 10), (0.004, 10), (0.02, 10), (0.004, K + 1 - 30))),
        30 * DT,
    ),
    "never enters": (trajectory(np.linspace(0.5, 0.011, K + 1)), None),
    "in, but out at the end": (trajectory(pattern((0.004, K), (0.05, 1))), None),
    "in from the start": (trajectory(np.full(K + 1, 0.004)), 0.0),
    "the 1 cm boundary is in": (trajectory(pattern((0.0100001, 50), (0.01, K + 1 - 50))), 50 * DT),
    # in position throughout; the heading is 1.5 deg off until sample 50, then 0.9 deg
    "heading counts": (
        trajectory(np.full(K + 1, 0.004), heading_deg=pattern((1.5, 50), (-0.9, K + 1 - 50))),
        50 * DT,
    ),
    # a distance in y counts as in x: 0.007 m in x and 0.008 m in y is 1.06 cm, out
    "distance, not coordinates": (
        trajectory(np.full(K + 1, 0.007), y=pattern((0.008, 61), (0.007, K + 1 - 61))),
        61 * DT,
    ),
}


@pytest.mark.parametrize("name", list(SETTLING))
def test_the_settling_time_of_a_hand_made_trajectory(name):
    states, expected = SETTLING[name]
    s = replay(states).summary
    if expected is None:
        assert s["settling_time"] is None
    else:
        assert s["settling_time"] == pytest.approx(expected, abs=1e-12)
    np.testing.assert_allclose(s["final_position_error"], math.hypot(*states[-1, :2]))


def test_the_settling_time_is_taken_in_the_goal_frame():
    """The 'enters at 37' trajectory moved and turned to the goal (2, -1, pi/2)."""
    local = SETTLING["enters at 37"][0]
    c, s = math.cos(math.pi / 2), math.sin(math.pi / 2)
    moved = local.copy()
    moved[:, 0] = 2 + c * local[:, 0] - s * local[:, 1]
    moved[:, 1] = -1 + s * local[:, 0] + c * local[:, 1]
    moved[:, 2:] += math.pi / 2
    summary = replay(moved, goal=(2.0, -1.0, math.pi / 2)).summary
    assert summary["settling_time"] == pytest.approx(37 * DT, abs=1e-12)


TWO = nt.Vehicle.uniform(2, L=0.5, Lh=0.2)


def folding(rate_1=0.0041, rate_2=0.0123):
    """n = 2: beta_1 = rate_1 k and beta_2 = rate_2 k at sample k (theta_0 = 0)."""
    k = np.arange(K + 1)
    th1 = -rate_1 * k
    th2 = th1 - rate_2 * k
    return np.column_stack([np.ones(K + 1), np.zeros(K + 1), np.zeros(K + 1), th1, th2])


def test_the_jackknife_time_joint_and_angle_of_a_hand_made_trajectory():
    # beta_2 = 0.0123 k passes 1 rad first at k = 82 (1.0086 rad); beta_1 never does
    s = replay(folding(), vehicle=TWO, beta_max=1.0).summary
    assert s["jackknife"] == {
        "time": pytest.approx(82 * DT),
        "joint": 2,
        "angle": pytest.approx(0.0123 * 82),
    }
    np.testing.assert_allclose(s["max_joint_angles"], [0.0041 * K, 0.0123 * K], rtol=1e-12)
    # per-joint limits: joint 1's 0.3 rad is passed first (k = 74), though beta_2 is larger
    s = replay(folding(), vehicle=TWO, beta_max=(0.3, 1.0)).summary
    assert (s["jackknife"]["joint"], s["jackknife"]["time"]) == (1, pytest.approx(74 * DT))
    # none below the limit
    assert replay(folding(), vehicle=TWO, beta_max=1.3).summary["jackknife"] is None
    # stop_on_jackknife ends the run at that sample
    r = replay(folding(), vehicle=TWO, beta_max=1.0, stop_on_jackknife=True)
    assert r.summary["status"] == "stopped_on_jackknife"
    assert len(r.state) == 83 and r.t[-1] == pytest.approx(82 * DT)


def test_joint_angles_are_counted_from_the_start_modulo_two_pi():
    """A start with theta_0 - theta_1 = 2 pi + 0.1 is a joint bent by 0.1 rad."""
    states = folding(rate_1=0.0, rate_2=0.0)
    states[:, 2] += 2 * math.pi + 0.1
    s = replay(states, vehicle=TWO, beta_max=0.5).summary
    assert s["jackknife"] is None
    np.testing.assert_allclose(s["max_joint_angles"], [0.1, 0.0], atol=1e-12)


def test_a_replayed_log_of_a_run_gives_the_run():
    """Replaying a recorded run: the controller sees what it saw, so the same commands and
    the same summary."""
    config = nt.RunConfig(initial=(-1, 1, 0, 0, 0, 0), duration=3.0)
    r = nt.simulate(config)
    log = nt.simulate(config, plant=ReplayPlant(r.state, dt=config.dt))
    np.testing.assert_array_equal(log.state, r.state)
    np.testing.assert_array_equal(log.tractor_input, r.tractor_input)
    assert log.summary == r.summary
    assert log.summary["jackknife"] is not None  # a summary with something in it


def test_replay_plant_refuses_what_it_cannot_replay():
    states = trajectory(np.full(11, 0.004))
    plant = ReplayPlant(states, dt=DT)
    with pytest.raises(nt.InputError, match="starts at"):
        plant.reset(states[1] + 1.0)
    plant.reset(states[0])
    with pytest.raises(nt.InputError, match="sampled every 0.01 s, not 0.02 s"):
        plant.advance(0.0, (0.0, 0.0), 0.02, None)
    config = nt.RunConfig(vehicle=ONE, initial=tuple(states[0]), dt=DT, duration=0.2)
    with pytest.raises(nt.InputError, match="has 10 samples"):
        nt.simulate(config, plant=ReplayPlant(states))
    for bad, message in (
        ([[0.0, 0.0]], "shape"),
        ([[0.0, 0.0, math.nan, 0.0]], "state 0 is not finite"),
        ("log", "numbers"),
    ):
        with pytest.raises(nt.InputError, match=message):
            ReplayPlant(bad)
    assert isinstance(plant, nt.plants.kinematic.Plant)


# --- phases, and the example -------------------------------------------------------------


def test_phase_names():
    safe = nt.Controller(strategy="safe", initial=(-1, 1, 0, 0, 0, 0))
    safe.reset()
    assert safe.phase == "undecided"
    safe.step(0.0, (-1, 1, 0, 0, 0, 0))
    assert safe.phase == "approach"
    paper = nt.Controller()
    paper.reset()
    assert paper.phase == "park"  # the paper's strategy is the law alone, from the start


def test_the_controller_loop_example_runs_and_reports_its_error(tmp_path, capsys):
    """The example's main (tests/test_first_steps.py runs it as a program, as the README)."""
    figure = tmp_path / "loop.png"
    example = ROOT / "examples" / "controller_loop.py"
    spec = importlib.util.spec_from_file_location("controller_loop", example)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    runs = []  # what main's run returned (the run itself, recorded)
    run = module.run
    module.run = lambda *args, **kwargs: runs.append(run(*args, **kwargs)) or runs[-1]
    module.main([str(figure), "--duration", "20"])
    module.run = run
    stdout = capsys.readouterr().out
    m = re.search(r"final position error ([0-9.e+-]+) m", stdout)
    assert m, stdout
    printed = float(m.group(1))
    assert printed < 0.01  # from 3 m away, despite the lag, the geometry and the slip
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the printed error is the final state's distance to the goal (to the printed digits)
    config, t, states, *_ = runs[0]
    assert t[-1] == pytest.approx(20.0) and config.goal == (0.0, 0.0, 0.0)
    assert printed == pytest.approx(math.hypot(*states[-1, :2]), rel=1e-3)
    # and the estimator is what brings it there: without it, several times farther
    _, _, without, *_ = module.run(duration=20.0, estimator="none")
    assert math.hypot(*without[-1, :2]) > 5 * printed
