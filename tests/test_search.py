"""The searched dock (``--planner search``): plans clear of the yard, within the limits, docked.

The clearance is recomputed here with shapely from the plan's states (the footprints
built from :func:`ntrailer.model.vehicle.positions`), independently of the yard's compiled
checker that the planner uses.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ntrailer.cli import main
from ntrailer.config.run import RunConfig, load_toml
from ntrailer.model.vehicle import positions
from ntrailer.planning.searchplan import NoPlan, plan_for

shapely = pytest.importorskip("shapely")
from shapely.geometry import Point, Polygon, box  # noqa: E402

YARDS = Path(__file__).resolve().parents[1] / "src" / "ntrailer" / "data" / "yards"
LOT = YARDS / "parking_lot.toml"


def _config(path: Path, **changes: object) -> RunConfig:
    data = load_toml(path)
    data.update(changes)
    return RunConfig.from_mapping(data)


def _rectangles(q: np.ndarray, config: RunConfig) -> list[Polygon]:
    axles, _ = positions(q, config.vehicle)
    fp = config.footprint
    out = []
    for i in range(config.vehicle.n + 1):
        th = q[2 + i]
        e = np.array([math.cos(th), math.sin(th)])
        nrm = np.array([-e[1], e[0]])
        p = axles[i]
        hw = 0.5 * fp.width[i]
        front, rear = p + fp.front[i] * e, p - fp.rear[i] * e
        out.append(Polygon([rear - hw * nrm, front - hw * nrm, front + hw * nrm, rear + hw * nrm]))
    return out


def _least_clearance(states: np.ndarray, config: RunConfig) -> float:
    yard = config.yard
    obstacles = [Polygon(p) for p in yard.polygons] + [
        Point(x, y).buffer(r, 256) for x, y, r in yard.circles
    ]
    x0, x1, y0, y1 = yard.bounds
    inside = box(x0, y0, x1, y1)
    least = math.inf
    for q in states:
        for rect in _rectangles(q, config):
            for ob in obstacles:
                least = min(least, rect.distance(ob))
            least = min(least, rect.exterior.distance(inside.exterior))
            if not inside.contains(rect):
                least = 0.0
    return least


@pytest.fixture(scope="module")
def lot_plan():  # type: ignore[no-untyped-def]
    config = _config(LOT, planner="search")
    return config, plan_for(config)


def test_plan_in_the_parking_lot_keeps_clear_and_ends_docked(lot_plan) -> None:  # type: ignore[no-untyped-def]
    config, searched = lot_plan
    plan = searched.plan
    # clearance: shapely on the fine path and on the uniform grid (circles as 256-gons
    # inside the true circle: at most 1 m (1 - cos(pi/256)) = 0.08 mm closer)
    least = min(_least_clearance(searched.path, config), _least_clearance(plan.states, config))
    assert least >= config.yard.clearance - 1e-4, least
    # docked at the end: 1 cm, 1 deg, every joint within 1 deg, stopped
    q = plan.states[-1]
    xg, yg, thg = config.goal
    assert math.hypot(q[0] - xg, q[1] - yg) <= 0.01
    assert abs((q[-1] - thg + math.pi) % (2 * math.pi) - math.pi) <= math.radians(1.0)
    assert np.max(np.abs(q[2:-1] - q[3:])) <= math.radians(1.0)
    assert plan.speed[-1] == 0.0 and plan.speed[0] == 0.0
    # within the limits: speed, steering, joints
    assert np.max(np.abs(plan.speed)) <= config.u_max * (1 + 1e-9)
    assert np.max(np.abs(plan.steering)) <= config.steer_max * (1 + 1e-9)
    beta = np.abs(plan.states[:, 2:-1] - plan.states[:, 3:])
    assert np.max(beta) <= config.beta_max[0]  # type: ignore[index]
    # the uniform grid follows the fine path (it is its resampling in time)
    assert plan.times[0] == 0.0
    assert np.allclose(np.diff(plan.times), plan.times[1] - plan.times[0])


def test_the_fine_path_obeys_the_model(lot_plan) -> None:  # type: ignore[no-untyped-def]
    """Each step of the fine path is an RK4 step of eqs. (1)-(4): the last trailer's
    displacement is along its heading (no sideways slip) to second order."""
    _, searched = lot_plan
    p = searched.path
    d = np.diff(p[:, :2], axis=0)
    th = 0.5 * (p[1:, -1] + p[:-1, -1])
    side = -d[:, 0] * np.sin(th) + d[:, 1] * np.cos(th)
    step = np.hypot(d[:, 0], d[:, 1])
    assert np.all(np.abs(side) <= 1e-3 * np.maximum(step, 1e-9) + 1e-9)


AISLE = YARDS / "warehouse_aisle.toml"


@pytest.fixture(scope="module")
def aisle_plan():  # type: ignore[no-untyped-def]
    config = _config(AISLE, planner="search")
    return config, plan_for(config)


def _docked(q: np.ndarray, goal: tuple[float, float, float]) -> bool:
    xg, yg, thg = goal
    return (
        math.hypot(q[0] - xg, q[1] - yg) <= 0.01
        and abs((q[-1] - thg + math.pi) % (2 * math.pi) - math.pi) <= math.radians(1.0)
        and float(np.max(np.abs(q[2:-1] - q[3:]))) <= math.radians(1.0)
    )


def test_the_aisle_plans_clear_into_its_side_bay(aisle_plan) -> None:  # type: ignore[no-untyped-def]
    """The tug with 3 carts turns its carts out of the 3 m aisle into the 3 m bay (by an
    exit reversed): every unit clear of the racks and the wall by the clearance,
    measured here with shapely on every state, docked at the end, one cusp or two."""
    config, searched = aisle_plan
    plan = searched.plan
    least = min(_least_clearance(searched.path, config), _least_clearance(plan.states, config))
    assert least >= config.yard.clearance - 1e-4, least
    assert _docked(plan.states[-1], tuple(config.goal))
    assert _docked(searched.path[-1], tuple(config.goal))
    assert 1 <= searched.cusps <= 2
    beta = np.abs(plan.states[:, 2:-1] - plan.states[:, 3:])
    assert np.max(beta) <= config.beta_max[0]  # type: ignore[index]
    # the whole train ends inside the bay (5.5 <= x <= 8.5, above the aisle y >= 1.5)
    for rect in _rectangles(plan.states[-1], config):
        x0, y0, x1, y1 = rect.bounds
        assert x0 >= 5.5 and x1 <= 8.5 and y0 >= 1.5, rect.bounds


@pytest.mark.parametrize("carts", [1, 2])
def test_the_aisle_plans_with_fewer_carts(carts) -> None:
    """The aisle's tug with 1 or 2 of its carts (1.2 m drawbars, hitches 0.3 m) plans
    into the same bay: clear by shapely on every state, docked, the train in the bay.
    (With 2 carts the bay's axis is clear across the aisle, so the goal looked like a
    target of its own and the search spent 82 000 expansions at the bay's mouth.)"""
    config = _config(
        YARDS / "warehouse_aisle.toml",
        trailers=carts,
        L=[1.2] * carts,
        Lh=[0.3] * carts,
        footprint_front=[0.8] + [0.9] * carts,
        footprint_rear=[0.4] + [0.5] * carts,
        initial=[-15.0, 0.0] + [0.0] * (carts + 1),
        plan_time_max=30.0,
    )
    searched = plan_for(config)
    assert searched.expansions <= 20_000  # measured 6 380 (2 carts); 81 821 before
    plan = searched.plan
    least = min(_least_clearance(searched.path, config), _least_clearance(plan.states, config))
    assert least >= config.yard.clearance - 1e-4, least
    assert _docked(plan.states[-1], tuple(config.goal))
    for rect in _rectangles(plan.states[-1], config):
        x0, y0, x1, y1 = rect.bounds
        assert x0 >= 5.5 and x1 <= 8.5 and y0 >= 1.5, rect.bounds


def test_the_aisle_path_obeys_the_model(aisle_plan) -> None:  # type: ignore[no-untyped-def]
    """No sideways slip of the last cart along the fine path beyond the connector's end
    tolerance (6 mrad: its difference from the exit's end is blended out along the exit,
    docs/yards-planner.md), and the path is continuous where the connector joins the
    exit (no step longer than the RK4 step, 5 % over)."""
    _, searched = aisle_plan
    p = searched.path
    d = np.diff(p[:, :2], axis=0)
    th = 0.5 * (p[1:, -1] + p[:-1, -1])
    side = -d[:, 0] * np.sin(th) + d[:, 1] * np.cos(th)
    step = np.hypot(d[:, 0], d[:, 1])
    assert np.all(np.abs(side) <= (0.006 + 1e-3) * np.maximum(step, 1e-9) + 1e-6)
    assert np.max(step) <= 0.1 * 1.05
    assert np.max(np.abs(np.diff(p[:, 2:], axis=0))) <= 0.2


def test_exits_run_backwards_are_reverse_manoeuvres_onto_the_goal() -> None:
    """An exit driven forward out of the goal ends straight, and run backwards by the
    model's own RK4 step from its end (open loop, its curvatures reversed) it returns
    to the goal: the kinematics are driftless (eqs. 1-4)."""
    import ntrailer.planning.search as K
    from ntrailer.planning import searchplan as SP

    config = _config(AISLE)
    veh = config.vehicle
    k0, kn, ell = SP._curvatures(veh, config.drive, SP.MARGIN)
    S = SP._settings(veh, k0, kn, config.yard, math.inf, SP.MARGIN * config.u_max, ell)
    L, Lh = np.array(veh.L), np.array(veh.Lh)
    FP = np.ascontiguousarray(np.array(config.footprint.arrays()))
    RHO = np.hypot(np.maximum(FP[1], FP[2]), 0.5 * FP[0])
    BMAX = SP.MARGIN * np.full(veh.n, config.beta_max[0])  # type: ignore[index]
    G = veh.coefficients
    KG, KC, KF = SP.gains(G, S, BMAX)
    goal = np.array(config.goal, dtype=float)
    model = SP.K.Model(G, L, Lh, FP, RHO, BMAX, KG, KC, KF, config.yard.pack())
    TP, TQ, TG, paths = SP.exits(goal, S, model)
    assert len(paths) >= 2  # this goal needs exits: the goal's own axis is not used
    m = veh.n + 3
    for ex, tq, tg in zip(paths, TQ, TG, strict=True):
        if not len(ex):
            continue
        assert np.max(np.abs(tq[2:-1] - tq[3:])) <= 0.5 * 0.006 + 1e-12
        assert tg[1] >= SP.EXIT_MARGIN
        least = _least_clearance(ex[:, :m], config)
        assert least >= config.yard.clearance + SP.EXIT_MARGIN - 1e-4
        # each step backwards: one RK4 step in reverse from the state after it, its
        # curvature ramp reversed, lands on the state before it (RK4's local error)
        W, T, out = np.empty((5, m)), np.empty(2 * veh.n + 1), np.empty(m)
        states = np.vstack([np.r_[goal[:2], np.full(m - 2, goal[2])], ex[:, :m]])
        curv = np.r_[0.0, ex[:, m]]
        worst = 0.0
        for k in range(len(ex), 0, -1):
            K.rk4(states[k], -1, curv[k], curv[k - 1], ex[k - 1, m + 2], G, W, T, out)
            worst = max(worst, float(np.max(np.abs(out - states[k - 1]))))
        assert worst <= 1e-5, worst


def _boxed() -> dict[str, object]:
    """The parking lot with four walls 0.45 m around the truck's start: clear, but shut in."""
    data = load_toml(LOT)
    config = RunConfig.from_mapping(data)
    rects = _rectangles(np.array(config.initial), config)
    x0, y0, x1, y1 = shapely.unary_union(rects).envelope.buffer(0.45, join_style=2).bounds
    t = 0.3
    walls = [
        [[x0 - t, y0 - t], [x1 + t, y0 - t], [x1 + t, y0], [x0 - t, y0]],
        [[x0 - t, y1], [x1 + t, y1], [x1 + t, y1 + t], [x0 - t, y1 + t]],
        [[x0 - t, y0], [x0, y0], [x0, y1], [x0 - t, y1]],
        [[x1, y0], [x1 + t, y0], [x1 + t, y1], [x1, y1]],
    ]
    data["obstacles"] = list(data["obstacles"]) + [{"polygon": w} for w in walls]
    return data


def _toml(data: dict[str, object]) -> str:
    def value(v: object) -> str:
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    return "\n".join(f"{k} = {value(v)}" for k, v in data.items()) + "\n"


def test_a_boxed_in_start_gives_no_plan_with_its_reason() -> None:
    boxed = RunConfig.from_mapping({**_boxed(), "planner": "search"})
    with pytest.raises(NoPlan, match="start boxed in"):
        plan_for(boxed)


def test_cli_plan_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    js, png = tmp_path / "plan.json", tmp_path / "plan.png"
    code = main(["plan", "--config", str(LOT), "--json", str(js), "--plot", str(png)])
    assert code == 0
    text = capsys.readouterr().out
    for word in ("manoeuvre time", "cusps", "least clearance", "planning time"):
        assert word in text
    data = json.loads(js.read_text())
    for key in ("planning_time", "manoeuvre_time", "cusps", "min_clearance", "t", "states"):
        assert key in data
    t, states, inputs = np.array(data["t"]), np.array(data["states"]), np.array(data["inputs"])
    assert states.shape == (len(t), 4) and inputs.shape == (len(t), 2)
    assert np.allclose(np.diff(t), data["dt"])
    assert abs(t[-1] - data["manoeuvre_time"]) < 1e-9
    config = _config(LOT)
    assert data["min_clearance"] >= config.yard.clearance
    assert png.stat().st_size > 10_000


def _plan_cli(
    tmp_path: Path, data: dict[str, object], capsys: pytest.CaptureFixture[str]
) -> tuple[int, str, Path]:
    """``ntrailer plan --config yard.toml --json plan.json`` of ``data``: exit code, the
    stripped standard error, and where the JSON would be."""
    toml = tmp_path / "yard.toml"
    toml.write_text(_toml(data), encoding="utf-8")
    js = tmp_path / "plan.json"
    code = main(["plan", "--config", str(toml), "--json", str(js)])
    return code, capsys.readouterr().err.strip(), js


def test_cli_plan_boxed_in_exits_1_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, err, js = _plan_cli(tmp_path, _boxed(), capsys)
    assert code == 1, err
    assert "no plan: start boxed in" in err and "\n" not in err
    assert not js.exists()


@pytest.mark.slow
def test_controller_in_a_users_loop_replans_after_a_shove() -> None:
    """Controller(strategy="dock", planner="search") in a user's loop on the kinematic
    plant: shoved 0.4 m sideways at 5 s (off its plan), it plans again from where it is
    and docks (1 cm, 1 deg, joints within 1 deg)."""
    from ntrailer.control.controller import Controller
    from ntrailer.plants.kinematic import KinematicPlant

    data = load_toml(LOT)
    data.pop("strategy", None)
    data.pop("planner", None)  # the shipped yard's own: search
    c = Controller(strategy="dock", planner="search", **data)
    cfg = c.params.config
    plant = KinematicPlant(cfg.vehicle)
    q = np.array(cfg.initial, dtype=float)
    plant.reset(q)
    t, dt = 0.0, cfg.dt
    for _ in range(int(70.0 / dt)):
        w, u = c.step(t, q)
        if 5.0 <= t < 5.5:  # the shove: the plant is moved, not by the model
            q = q.copy()
            q[1] += 0.4 * dt / 0.5
            plant.reset(q)
        q = plant.advance(t, (w, u), dt)
        t += dt
    assert c.replans and all(why is None for _, why in c.replans)
    xg, yg, thg = cfg.goal
    assert math.hypot(q[0] - xg, q[1] - yg) <= 0.01
    assert abs(q[-1] - thg) <= math.radians(1.0)
    assert np.max(np.abs(q[2:-1] - q[3:])) <= math.radians(1.0)
    assert c.command == (0.0, 0.0)


def test_simulate_without_a_plan_fails_with_its_reason() -> None:
    from ntrailer.engine.simulate import SimulationError, simulate

    boxed = RunConfig.from_mapping({**_boxed(), "planner": "search"})
    with pytest.raises(SimulationError, match="no plan: start boxed in"):
        simulate(boxed)


def _seeded_starts(config: RunConfig, count: int, seed: int) -> list[np.ndarray]:
    """Feasible starts near the yard's own (the benchmark's rule, bench/bench_yards.py):
    the last trailer moved by up to 2 m in x and y, the train straight, turned by up to
    0.3 rad; a start that breaks the clearance (measured here with shapely) is drawn again."""
    rng = np.random.default_rng(seed)
    base = np.array(config.initial, dtype=float)
    out: list[np.ndarray] = []
    while len(out) < count:
        q = base.copy()
        q[:2] += rng.uniform(-2.0, 2.0, 2)
        q[2:] = base[-1] + rng.uniform(-0.3, 0.3)
        if _least_clearance(q[None, :], config) >= config.yard.clearance:
            out.append(q)
    return out


def _study(count: int, seed: int, time_max: float) -> dict[str, float]:
    """Per shipped yard, the share of ``count`` seeded starts planned; every plan found is
    checked here: clear by shapely on every fine and every uniform-grid state, docked."""
    shares = {}
    for path in sorted(YARDS.glob("*.toml")):
        config = _config(path, planner="search", plan_time_max=time_max)
        planned = 0
        for q0 in _seeded_starts(config, count, seed):
            try:
                searched = plan_for(config, q0)
            except NoPlan:
                continue
            planned += 1
            least = min(
                _least_clearance(searched.path, config),
                _least_clearance(searched.plan.states, config),
            )
            assert least >= config.yard.clearance - 1e-4, (path.stem, q0, least)
            assert _docked(searched.plan.states[-1], tuple(config.goal)), (path.stem, q0)
        shares[path.stem] = planned / count
    return shares


@pytest.mark.slow
def test_seeded_starts_in_every_yard_plan_clear() -> None:
    """Two seeded starts per shipped yard (10 s each at most): every plan keeps the
    clearance and docks; half the starts plan at least (every one does on a quiet
    machine: the 10 s budget is wall time, so this holds only half of them)."""
    shares = _study(2, seed=1, time_max=10.0)
    assert sum(shares.values()) >= 0.5 * len(shares), shares


@pytest.mark.slow
def test_planned_share_target_in_every_yard() -> None:
    """Issue 23's target, planned >= 0.99, on 10 seeded starts per yard: every one plans
    and its plan is clear and docks (the 200-start study is `python
    bench/bench_yards.py --starts 200`; here 30 s a plan, so that a loaded machine's
    slower search is not a miss: the planning time is the benchmark's)."""
    shares = _study(10, seed=2, time_max=30.0)
    assert min(shares.values()) >= 0.99, shares


def _alone(config: RunConfig, q0: np.ndarray, setting: tuple[float, float], monkeypatch):
    """The plan of one setting of the search's portfolio searched on its own."""
    from ntrailer.planning import searchplan

    with monkeypatch.context() as m:
        m.setattr(searchplan, "PORTFOLIO", (setting,))
        try:
            return plan_for(config, q0)
        except NoPlan:
            return None


@pytest.mark.parametrize("yard", ["loading_dock", "open_lot"])
def test_the_portfolio_keeps_the_plan_of_the_fewest_expansions(yard, monkeypatch) -> None:
    """The portfolio's settings search side by side; the plan is the one that needed the
    fewest expansions (the earlier setting on a tie), the same as each setting searched
    alone and in turn, and the same on every call, however the threads ran."""
    from ntrailer.planning.searchplan import PORTFOLIO

    config = _config(YARDS / f"{yard}.toml", planner="search", plan_time_max=30.0)
    q0 = _seeded_starts(config, 2, seed=3)[1]
    both = plan_for(config, q0)
    again = plan_for(config, q0)
    assert np.array_equal(both.path, again.path) and both.expansions == again.expansions
    alone = [_alone(config, q0, s, monkeypatch) for s in PORTFOLIO]
    found = [(a.expansions, i) for i, a in enumerate(alone) if a is not None]
    assert found, "neither setting plans this start alone"
    expansions, first = min(found)
    assert both.expansions == expansions
    assert np.array_equal(both.path, alone[first].path)
    assert np.array_equal(both.plan.states, alone[first].plan.states)


def test_the_portfolio_stops_every_search_at_the_budget() -> None:
    """With too little time, every setting's search is stopped and the plan fails in one
    line; the threads are free again: the next plan is the same as before."""
    config = _config(LOT, planner="search", plan_time_max=30.0)
    q0 = _seeded_starts(config, 1, seed=4)[0]
    plan_for(config, q0)  # compiled, the goal's exits and grids built
    short = config.replace(plan_time_max=0.01)
    with pytest.raises(NoPlan, match=r"^no plan within plan_time_max = 0.01 s \(\d+ states"):
        plan_for(short, q0)
    assert np.array_equal(plan_for(config, q0).path, plan_for(config, q0).path)



def test_a_processs_first_plan_does_not_count_its_kernels_compile(monkeypatch) -> None:
    """The first plan in a process compiles (or loads) the exits' and the grids' kernels
    before it searches: that time is not the budget's (on a cold cache the exits'
    compile alone took the whole 10 s, so a new user's first yard plan failed). Here
    the exits are made slower than the whole budget (three times this plan's own time
    here): the first plan finds its path, a later one with the same delay runs out of
    time."""
    import time as _time

    from ntrailer.planning import searchplan as SP

    config = _config(LOT, planner="search", plan_time_max=30.0)
    q0 = _seeded_starts(config, 1, seed=4)[0]
    want = plan_for(config, q0).path  # compiled, exits cached
    t0 = _time.perf_counter()
    plan_for(config, q0)
    budget = round(max(1.0, 3.0 * (_time.perf_counter() - t0)), 1)
    original = SP.exits

    def slow(*args):  # type: ignore[no-untyped-def]
        _time.sleep(budget + 0.5)
        return original(*args)

    monkeypatch.setattr(SP, "exits", slow)
    tight = config.replace(plan_time_max=budget)
    monkeypatch.setattr(SP, "_prepared", False)  # as in a new process
    assert np.array_equal(plan_for(tight, q0).path, want)
    assert SP._prepared  # and only the first
    with pytest.raises(NoPlan, match=r"^no plan within plan_time_max = "):
        plan_for(tight, q0)

def test_the_turn_term_is_the_least_over_every_start_it_prunes() -> None:
    """The heuristic skips the Dubins paths that cannot lower its turn term (their
    straight line is already longer) and stops once the term cannot exceed the grid and
    pose terms; at random states of the parking lot it equals, to the bit, the largest
    of the grid, pose and turn terms with every Dubins path computed (written out here)."""
    from ntrailer.planning import search as K
    from ntrailer.planning import searchplan

    config = _config(LOT, planner="search", plan_time_max=30.0)
    cap = {}
    original = K.search

    def grab(*args):  # type: ignore[no-untyped-def]
        cap["args"] = args
        return original(*args)

    K.search, searchplan.K.search = grab, grab
    try:
        plan_for(config)
    finally:
        K.search = searchplan.K.search = original
    import inspect

    names = inspect.signature(getattr(original, "py_func", original)).parameters
    given = dict(zip(names, cap["args"], strict=True))  # the search's arguments by name
    q0, TP, TG, H, H3, HG = (given[k] for k in ("q0", "TP", "TG", "H", "H3", "HG"))
    HG = HG.copy()
    HG[10] = 1.0
    rng = np.random.default_rng(5)
    checked = 0
    for _ in range(400):
        q = q0.copy()
        q[0] = rng.uniform(-20.0, 20.0)
        q[1] = rng.uniform(0.0, 9.0)
        q[2:] = rng.uniform(-math.pi, math.pi)
        i = int(math.floor((q[0] - HG[0]) / HG[2]))
        j = int(math.floor((q[1] - HG[1]) / HG[2]))
        if not math.isfinite(H[i, j]):
            continue
        nt = H3.shape[2]
        k = int(round((q[-1] % (2 * math.pi)) / (2 * math.pi / nt))) % nt
        pose = H3[i, j, k] if math.isfinite(H3[i, j, k]) else H[i, j] + HG[8]
        turn = math.inf
        for t in range(TP.shape[0]):
            x, y, e = K.goal_frame(q, TP[t])
            if HG[4] <= x <= HG[6] and abs(y) <= HG[9] * x and abs(e) <= HG[9]:
                turn = min(turn, x + TG[t, 0])
                continue
            c, s = math.cos(TP[t, 2]), math.sin(TP[t, 2])
            for kk in range(4, 7):
                x = HG[kk]
                sx, sy = TP[t, 0] + x * c, TP[t, 1] + x * s
                fw = K.dubins(q[0], q[1], q[-1], sx, sy, TP[t, 2], HG[3])
                bw = K.dubins(q[0], q[1], q[-1] + math.pi, sx, sy, TP[t, 2] + math.pi, HG[3])
                turn = min(turn, min(fw, bw) + x + TG[t, 0])
        assert K.heuristic(q, TP, TG, H, H3, HG) == max(H[i, j], pose, turn)
        checked += 1
    assert checked >= 100


def test_a_bay_too_tight_for_the_train_is_said_at_once(tmp_path, capsys) -> None:
    """The aisle's tug with 5 carts (Λ = 7.5 m) cannot turn its carts into the 3 m bay:
    no way out of the goal is clear, and the straight train on the bay's axis reaches
    into the rack across the aisle wherever a reverse onto the goal would start. The
    planner says so before searching (it used to fill the budget, then its 400 000
    nodes), in one line, exit 1, no file."""
    changes = dict(
        trailers=5,
        L=[1.2] * 5,
        Lh=[0.3] * 5,
        footprint_front=[0.8] + [0.9] * 5,
        footprint_rear=[0.4] + [0.5] * 5,
        initial=[-15.0, 0.0] + [0.0] * 6,
        plan_time_max=1000.0,
    )
    config = _config(YARDS / "warehouse_aisle.toml", **changes)
    with pytest.raises(NoPlan, match=r"^goal unreachable: no way out of the goal .* too tight"):
        plan_for(config)
    data = load_toml(YARDS / "warehouse_aisle.toml")
    data.update(changes)
    code, err, js = _plan_cli(tmp_path, data, capsys)
    assert code == 1, err
    assert "goal unreachable: no way out of the goal" in err and "\n" not in err
    assert not js.exists()
