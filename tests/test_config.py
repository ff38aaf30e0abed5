"""The run keys' table: checks, files, flags and docs all derived from it, and kept so."""

import argparse
import dataclasses
import json
import math
import re
import time
from pathlib import Path

import pytest

import ntrailer as nt
from ntrailer.cli import build_parser, flag_table, main, resolve_run
from ntrailer.config.run import (
    DEFAULTS,
    FIELD_KEYS,
    GROUPS,
    KEY,
    KEYS,
    TABLE,
    Drive,
    Estimation,
    RunConfig,
    Sensing,
    list_presets,
    load_preset,
    load_toml,
    markdown_table,
    toml_template,
)
from ntrailer.errors import InputError
from ntrailer.model.limits import Limits
from ntrailer.model.vehicle import default_initial

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
TEMPLATE = ROOT / "examples" / "run.toml"


def _simulate_parser() -> argparse.ArgumentParser:
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices["simulate"]


def _options(parser):
    """(option strings, metavar, group title) of every option but --help, in order."""
    out = []
    for g in parser._action_groups:
        for a in g._group_actions:
            if a.option_strings and a.dest != "help":
                out.append((tuple(a.option_strings), a.metavar, g.title))
    return out


# -- the flags -------------------------------------------------------------------------

RUN = "run (flags override --config)"
LIM = "actuator and joint limits"
SEN = "sensing and estimation"
DRV = "drive outputs (extra columns in the JSON result)"

# `ntrailer simulate`'s options before the table existed (main at 10d6560): the table
# must give the same flag names, metavars and argument groups, in the same order.
BEFORE = [
    (("--preset",), "NAME", RUN),
    (("--config",), "FILE", RUN),
    (("--trailers",), "N", RUN),
    (("--L",), "A[,B,...]", RUN),
    (("--Lh",), "A[,B,...]", RUN),
    (("--initial",), "X,Y,TH0,...,THN", RUN),
    (("--goal",), "X,Y,TH", RUN),
    (("--duration",), "T", RUN),
    (("--dt",), "DT", RUN),
    (("--substeps",), "K", RUN),
    (("--gains",), "AU,AW", RUN),
    (("--slip",), "SPEC", RUN),
    (("--estimator",), "{none,paper,model}", RUN),
    (("--open-loop",), "W0,U0", RUN),
    (("--law",), "{paper,normalized}", RUN),
    (("--strategy",), "{paper,safe,dock,follow}", RUN),
    (("--u-max",), "U", LIM),
    (("--w-max",), "W", LIM),
    (("--du-max",), "A", LIM),
    (("--dw-max",), "B", LIM),
    (("--saturation",), "{scale,clip}", LIM),
    (("--beta-max",), "RAD[,RAD...]", LIM),
    (("--stop-on-jackknife",), None, LIM),
    (("--noise",), "SIGMA_POS,SIGMA_ANG", SEN),
    (("--seed",), "S", SEN),
    (("--delay",), "N", SEN),
    (("--kz",), "RAD_S", SEN),
    (("--track",), "M", DRV),
    (("--wheel-radius",), "M", DRV),
    (("--wheelbase",), "M", DRV),
    (("--steer-max",), "RAD", DRV),
    (("--json",), "PATH", "output"),
    (("--plot",), "PATH.png", "output"),
    (("-q", "--quiet"), None, "output"),
]


ADDED_SINCE = {
    "--npz",
    "--force",
    "--steer-rate-max",
    "--path",
    "--direction",
    "--record-stride",
    "--plant",
    "--friction",
    "--patch",
    "--write-mjcf",
    "--planner",
    "--footprint-width",
    "--footprint-front",
    "--footprint-rear",
    "--obstacles",
    "--bounds",
    "--clearance",
    "--plan-time-max",
    "--rosbag",
    "--mcap",
    "--dropout-max",
    "--gate-position",
    "--gate-angle",
    "--faults",
    "--solver",
    "--replan-every",
}


def test_flags_metavars_and_groups_unchanged():
    """The flags of before keep their metavars, groups and order; new ones may come between."""
    options = _options(_simulate_parser())
    before = {o[0][-1] for o in BEFORE}
    assert [o for o in options if o[0][-1] in before] == BEFORE
    assert ADDED_SINCE <= {o[0][-1] for o in options} - before


def test_every_key_has_its_flag_in_its_group():
    by_flag = {o[0][-1]: o for o in _options(_simulate_parser())}
    for key in TABLE:
        flags, metavar, group = by_flag[key.flag]
        assert group == GROUPS[key.group], key.name
        assert metavar == (key.placeholder or None), key.name
    assert set(KEYS) == {k.name for k in TABLE} and len(KEYS) == len(TABLE)


def test_help_texts_are_plain_and_state_the_defaults_the_code_applies():
    for key in TABLE:
        text = key.help()
        assert text.isascii(), (key.name, text)
        plain = key.default_doc().replace("π", "pi").replace("…", "...").replace("²", "^2")
        assert "default " + plain in text
    assert "default 10 with noise or delay, else inf (no filter)" in KEY["kz"].help()
    # and they are true: the automatic kz
    assert RunConfig().kz == math.inf
    assert RunConfig(noise=(0.01, 0.0)).kz == 10.0 and RunConfig(delay=1).kz == 10.0
    assert RunConfig().initial == default_initial(3) == (1.0, 0.5, 0.0, 0.0, 0.0, 0.0)
    assert RunConfig().beta_max == (math.pi / 2,) * 3


def test_every_default_is_the_dataclass_default():
    fields = {f.name: f for f in dataclasses.fields(RunConfig)}
    assert list(fields) == ["vehicle"] + [k.name for k in FIELD_KEYS]
    cfg = RunConfig()
    assert cfg.vehicle == nt.Vehicle.uniform(DEFAULTS["trailers"], DEFAULTS["L"], DEFAULTS["Lh"])
    for key in FIELD_KEYS:
        if key.default is not None and key.name not in ("gains", "slip", "beta_max"):
            assert getattr(cfg, key.name) == key.default, key.name
    assert (cfg.gains.alpha_u, cfg.gains.alpha_w) == DEFAULTS["gains"]
    assert cfg.slip.spec == DEFAULTS["slip"]


def test_flags_reach_the_config(tmp_path):
    args = _simulate_parser().parse_args(
        ["--stop-on-jackknife", "--beta-max=1.2,inf,1.3", "--u-max", "inf", "--kz", "inf"]
    )
    cfg = resolve_run(args)
    assert cfg.stop_on_jackknife is True
    assert cfg.beta_max == (1.2, math.inf, 1.3)
    assert cfg.u_max is None and cfg.kz == math.inf


# -- the docs --------------------------------------------------------------------------


def _readme_table() -> str:
    text = README.read_text(encoding="utf-8")
    m = re.search(
        r"<!-- The flag table is generated.*?-->\n\n(.*?)\n<!-- End of the generated", text, re.S
    )
    assert m, "README.md lost the markers around its flag table"
    return m.group(1)


def test_readme_flag_table_is_the_generated_one():
    assert _readme_table() == flag_table(), (
        "README.md's flag table is stale: paste in `python -c 'from ntrailer.cli import "
        'flag_table; print(flag_table(), end="")\'`'
    )


def test_readme_has_a_row_for_every_key_and_the_other_flags():
    rows = [line for line in _readme_table().splitlines()[2:]]
    firsts = [row.split(" | ")[0] for row in rows]
    for key in TABLE:
        assert any(f.startswith(f"| `{key.flag}") for f in firsts), key.name
    flags = (
        "--strategy",
        "--preset",
        "--config",
        "--json",
        "--plot",
        "--npz",
        "--write-mjcf",
        "--rosbag",
        "--mcap",
    )
    for flag in (*flags, "-q"):
        assert any(f"`{flag}" in f for f in firsts), flag
    assert len(rows) == len(TABLE) + 9  # with --write-mjcf, --rosbag and --mcap
    assert markdown_table().count("\n") == len(TABLE) + 2 + 2


def test_docstrings_list_every_key():
    import ntrailer.config.run as config

    for key in TABLE:
        assert f"\n{key.name} " in config.__doc__, key.name
    for key in FIELD_KEYS:
        assert f"\n    {key.name} : " in RunConfig.__doc__, key.name
    assert "{parameters}" not in RunConfig.__doc__ and "{keys}" not in config.__doc__
    assert "noise : tuple of float" in Sensing.__doc__ and "(m, rad)" in Sensing.__doc__
    assert "kz : float\n" in Estimation.__doc__ and "(rad/s)" in Estimation.__doc__
    assert "steer_max : float or None" in Drive.__doc__ and "(rad)" in Drive.__doc__


# -- round trips -----------------------------------------------------------------------


def _ramp(t):
    return (0.0, 0.1 * t)


VARIED = {
    "defaults": {},
    "noise, kz automatic": dict(noise=(0.001, 0.01), seed=7),
    "delay, kz automatic": dict(delay=3, estimator="model", slip="paper"),
    "noise, no filter": dict(noise=(0.001, 0.0), kz=math.inf),
    "kz set": dict(kz=30.0, estimator="model"),
    "no joint limit": dict(beta_max=math.inf),
    "mixed joint limits": dict(beta_max=(1.2, math.inf, 2.0), stop_on_jackknife=True),
    "per-joint vehicle": dict(
        vehicle=nt.Vehicle.uniform(2, L=[0.4, 0.6], Lh=[0.3, -0.2]), initial=(1, 1, 0, 0, 0)
    ),
    "no trailers": dict(vehicle=nt.Vehicle.uniform(0), initial=(1.0, 0.5, 0.3)),
    "open loop": dict(vehicle=nt.Vehicle.uniform(1, 0.3, 0.0), open_loop=(0.2, -0.5)),
    "safe": dict(strategy="safe", initial=(-1, 1, 0, 0, 0, 0), goal=(0.5, -0.5, 1.0)),
    "limits": dict(u_max=0.5, w_max=2.0, du_max=2.0, dw_max=8.0, saturation="clip"),
    "inf limit": dict(u_max=math.inf, w_max=1.0),
    "drive": dict(track=0.3, wheel_radius=0.05, wheelbase=0.4, steer_max=0.6),
    "sine slip": dict(slip="sine:0.5,0.2,1,0.3", substeps=4, law="normalized"),
    "pulse slip": dict(slip="pulse:0.1,0.3,0.5,-0.2", estimator="paper", gains=(5, 2)),
    "timing": dict(duration=1.5, dt=0.3, seed=2**63 - 1),
}


@pytest.mark.parametrize("changes", VARIED.values(), ids=VARIED.keys())
def test_json_round_trip_gives_every_field_back(changes):
    c = RunConfig(**changes)
    text = json.dumps(c.to_dict(), allow_nan=False)  # strict JSON
    back = RunConfig.from_mapping(json.loads(text))
    for f in dataclasses.fields(RunConfig):
        assert getattr(back, f.name) == getattr(c, f.name), f.name
    assert back == c and back.to_dict() == c.to_dict()


def test_resolved_values_are_written():
    d = RunConfig(noise=(0.01, 0.01), beta_max=math.inf).to_dict()
    assert d["kz"] == 10.0 and d["beta_max"] == ["inf"] * 3 and d["initial"] == [1, 0.5, 0, 0, 0, 0]
    assert RunConfig().to_dict()["kz"] == "inf"
    assert list(d) == list(KEYS)


def test_older_results_null_kz_reads_as_no_filter():
    # before, to_dict wrote an unfiltered estimator as null, with noise too
    cfg = RunConfig.from_mapping({"kz": None, "noise": [0.01, 0.01]})
    assert cfg.kz == math.inf


def test_toml_inf_and_the_inf_string(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text('kz = inf\nbeta_max = [1.2, inf, "inf"]\nu_max = inf\n')
    cfg = RunConfig.from_mapping(load_toml(p))
    assert cfg.kz == math.inf and cfg.beta_max == (1.2, math.inf, math.inf) and cfg.u_max is None


def test_callables_from_python_are_kept_but_not_rerunnable():
    c = RunConfig(slip=_ramp, open_loop=lambda t: (0.0, 1.0))
    assert c.slip is _ramp and callable(c.open_loop)
    d = c.to_dict()
    assert d["slip"] == "callable:_ramp" and d["open_loop"].startswith("callable:")
    json.dumps(d, allow_nan=False)
    for key in ("slip", "open_loop"):
        with pytest.raises(InputError, match=f"{key} = 'callable:.*' was a Python callable"):
            RunConfig.from_mapping({key: d[key]})


# -- bad values, key by key --------------------------------------------------------------

# key -> [(value, part of the message)]; every message also names the key.
BAD = {
    "trailers": [
        (-1, "trailers = -1 must be >= 0"),
        (101, "trailers = 101 must be <= 100"),
        (1_000_000, "trailers = 1000000 must be <= 100"),
        (2.5, "trailers = 2.5 must be an integer, not float"),
        ("3", "trailers = '3' must be an integer, not str"),
        (True, "trailers = True must be an integer, not bool"),
    ],
    "L": [
        (0, "L_1 = 0 m must be > 0"),
        ([0.05, -0.1, 0.05], "L_2 = -0.1 m must be > 0"),
        (2e6, "L_1 = 2e+06 m must be <= 1e6"),
        ([0.1, 0.2], "L has 2 values; give 1 (for every joint) or n = 3"),
        ("x", "L = 'x' must be a list of numbers"),
        (math.nan, "L = nan is not a finite number"),
    ],
    "Lh": [
        (-2e6, "Lh_1 = -2e+06 m must be >= -1e6"),
        (math.inf, "Lh = inf is not a finite number"),
        (["a"], "Lh = 'a' must be a number, not str"),
    ],
    "initial": [
        ([1, 0, 0], "initial has 3 values; with 3 trailer(s) it needs n + 3 = 6"),
        ([1, math.nan, 0, 0, 0, 0], "initial = nan is not a finite number"),
        ([0, 0, 0, 0, 0, 2e6], "initial: theta_3 = 2e+06 rad must be <= 1e6"),
        ("1,2", "initial = '1,2' must be a list of numbers"),
    ],
    "goal": [
        ([1, 2], "goal has 2 values; it needs 3"),
        ([0, 0, -1e7], "goal: theta_d = -1e+07 rad must be >= -1e6"),
        (["a", 0, 0], "goal = 'a' must be a number, not str"),
    ],
    "duration": [
        (0, "duration = 0 s must be > 0"),
        (-3, "duration = -3 s must be > 0"),
        (2e6, "duration = 2e+06 s must be <= 1e6"),
        (math.inf, "duration = inf is not a finite number"),
        ("20", "duration = '20' must be a number, not str"),
    ],
    "dt": [
        (0, "dt = 0 s must be > 0"),
        (50.0, "dt = 50 s is longer than duration = 20 s"),
        (1e-9, "samples; at most 50000000 are allowed"),
        ("fast", "dt = 'fast' must be a number, not str"),
    ],
    "record_stride": [
        (0, "record_stride = 0 must be >= 1"),
        (-3, "record_stride = -3 must be >= 1"),
        (2.5, "record_stride = 2.5 must be an integer, not float"),
    ],
    "substeps": [
        (0, "substeps = 0 must be >= 1"),
        (1001, "substeps = 1001 must be <= 1000"),
        (1.5, "substeps = 1.5 must be an integer, not float"),
    ],
    "gains": [
        ([10], "gains has 1 values; it needs 2"),
        ([1e300, 3], "gains: alpha_u = 1e+300 1/(m s) must be <= 1e6"),
        ([10, -3], "alpha_w = -3.0 must be a finite number > 0"),
        ([math.inf, 3], "gains = inf is not a finite number"),
        ("10,3", "gains = '10,3' must be a list of numbers"),
    ],
    "slip": [
        ("wobble", "unknown slip profile 'wobble'"),
        ("constant:1e300,0", "slip constant: value 1 = 1e+300 must be <= 1e6"),
        ("constant:1", "slip profile 'constant' takes DW,DU, got 1"),
        (3, "slip = 3 must be a string"),
    ],
    "estimator": [("kalman", "unknown estimator 'kalman'"), (1, "estimator = 1 must be a string")],
    "open_loop": [
        ([1], "open_loop has 1 values; it needs 2"),
        ([1e7, 0], "open_loop: omega_0 = 1e+07 rad/s must be <= 1e6"),
    ],
    "law": [("fast", "unknown law 'fast'; use one of: paper, normalized")],
    "strategy": [("bold", "unknown strategy 'bold'; use one of: paper, safe")],
    "u_max": [(0, "u_max = 0 m/s must be > 0"), (2e6, "u_max = 2e+06 m/s must be <= 1e6")],
    "w_max": [(-1, "w_max = -1 rad/s must be > 0"), ("1", "w_max = '1' must be a number")],
    "du_max": [(math.nan, "du_max = nan is not a finite number")],
    "dw_max": [(-math.inf, "dw_max = -inf is not a finite number")],
    "saturation": [("squash", "unknown saturation 'squash'; use one of: scale, clip")],
    "beta_max": [
        (0, "beta_max_1 = 0 rad must be > 0 (inf: no limit)"),
        ([1, -2, 1], "beta_max_2 = -2 rad must be > 0"),
        ([1, 2], "beta_max has 2 values; give 1 (for every joint) or n = 3"),
        (2e6, "beta_max_1 = 2e+06 rad must be <= 1e6"),
        ("pi", "beta_max = 'pi' must be a list of numbers"),
    ],
    "stop_on_jackknife": [(1, "stop_on_jackknife = 1 must be true or false")],
    "noise": [
        ([0.1], "noise has 1 values; it needs 2"),
        ([-0.1, 0], "noise: sigma_pos = -0.1 m must be >= 0"),
        ([1e6, 1e6], "noise: sigma_pos = 1e+06 m must be <= 1000"),
        ([0, 4], "noise: sigma_ang = 4 rad must be <= pi"),
    ],
    "seed": [
        (-5, "seed = -5 must be >= 0"),
        (2**63, "seed = 9223372036854775808 must be <= 2^63 - 1"),
        (1.5, "seed = 1.5 must be an integer, not float"),
    ],
    "delay": [
        (-1, "delay = -1 samples must be >= 0"),
        (20_000, "delay = 20000 samples must be < the run's 20000 samples"),
        (100_000, "delay = 100000 samples must be < the run's 20000 samples"),
    ],
    "kz": [
        (0, "kz = 0 rad/s must be > 0 (inf: no filter)"),
        (-math.inf, "kz = -inf rad/s must be > 0"),
        (math.nan, "kz = nan is not a finite number"),
        (2e6, "kz = 2e+06 rad/s must be <= 1e6"),
        ("fast", "kz = 'fast' must be a number, not str"),
    ],
    "track": [(0, "track = 0 m must be > 0"), (0.3, "track and wheel_radius go together")],
    "wheel_radius": [(0.05, "track and wheel_radius go together")],
    "wheelbase": [(-1, "wheelbase = -1 m must be > 0")],
    "path": [
        (3, "path = 3 must be the name of a CSV path file"),
        ("no-such-file.csv", "no-such-file.csv"),
    ],
    "direction": [
        (2, "direction = 2"),
        (0, "direction = 0 must be -1 (reverse) or +1 (forward)"),
    ],
    "steer_rate_max": [
        (0.0, "steer_rate_max = 0 rad/s must be > 0"),
        (0.3, "steer_rate_max needs steer_max and wheelbase"),
    ],
    "plant": [("bullet", "unknown plant 'bullet'; use one of: kinematic, mujoco")],
    "solver": [("snopt", "unknown solver 'snopt'; use one of: fatrop, ipopt")],
    "replan_every": [(-0.1, "replan_every = -0.1 s must be > 0")],
    "planner": [
        ("rrt", "unknown planner 'rrt'; use one of: none, ocp, mpc, search"),
        ("ocp", "planner = 'ocp' plans the dock: it needs strategy 'dock', not 'paper'"),
        ("search", "planner = 'search' plans the dock: it needs strategy 'dock', not 'paper'"),
    ],
    "plan_time_max": [
        (0, "plan_time_max = 0 s must be > 0"),
        (math.inf, "plan_time_max = inf is not a finite number"),
    ],
    "friction": [
        (0, "friction = 0 must be > 0"),
        (-0.1, "friction = -0.1 must be > 0"),
        (1000, "friction = 1000 must be <= 100"),
    ],
    "patch": [
        ([[2, 1, 0, 1, 0.1]], "patch x1 = 1 m must be > x0 = 2 m"),
        ([[0, 1, 0, 1, 0]], "patch mu = 0 must be > 0"),
        ([[0, 1, 0, 1]], "patch [0, 1, 0, 1] has 4 values"),
        ("0,1,0,1,0.1", "must be a list of (x0, x1, y0, y1, mu)"),
    ],
    "footprint_width": [
        (0, "footprint_width_0 = 0 m must be > 0"),
        ([1, 2], "footprint_width has 2 values; give 1 (for every unit) or n + 1 = 4"),
    ],
    "footprint_front": [
        (-0.2, "footprint_front_0 + footprint_rear_0 = -0.09 m must be > 0"),
        (math.nan, "footprint_front = nan is not a finite number"),
    ],
    "footprint_rear": [([0.1, 0.1], "footprint_rear has 2 values; give 1")],
    "obstacles": [
        ([{"polygon": [[0, 0], [1, 1], [1, 0], [0, 1.5]]}], "obstacles[0]: polygon is self-"),
        ([{"circle": [0, 0]}], "obstacles[0]: circle must be [x, y, r]"),
        ([{"circle": [5, 5, 1]}, {"square": 1}], "obstacles[1]: must be"),
        ({"circle": [0, 0, 1]}, "obstacles = {'circle': [0, 0, 1]} must be a list"),
        ([{"circle": [1e7, 0, 1]}], "obstacles[0]: 1e+07 m is past the cap"),
    ],
    "bounds": [
        ([0, 1, 0], "bounds has 3 values; it needs 4"),
        ([1, 0, 0, 1], "bounds = [1.0, 0.0, 0.0, 1.0] must have x0 < x1 and y0 < y1 (m)"),
    ],
    "dropout_max": [
        (0, "dropout_max = 0 s must be > 0"),
        (math.inf, "dropout_max = inf is not a finite number"),
    ],
    "gate_position": [
        (0, "gate_position = 0 m must be > 0 (inf: no gate)"),
        (-1.0, "gate_position = -1 m must be > 0"),
    ],
    "gate_angle": [
        (0, "gate_angle = 0 rad must be > 0 (inf: no gate)"),
        ("x", "gate_angle = 'x' must be a number, not str"),
    ],
    "faults": [
        (["bogus:1"], "faults: 'bogus:1' is not a fault spec"),
        (["dropout:2,1"], "T0 = 2 s and T1 = 1 s must be 0 <= T0 < T1"),
    ],
    "clearance": [
        (-0.1, "clearance = -0.1 m must be >= 0"),
        (math.inf, "clearance = inf is not a finite number"),
    ],
    "steer_max": [
        (1.6, "steer_max = 1.6 rad must be < pi/2"),
        (0.5, "steer_max needs wheelbase"),
    ],
}


def _bad_numbers(key):
    """Bad values of a numeric key, from its declared range: a key added later needs none."""
    from ntrailer.config.kinds import CAP, Integer, Real

    kind = key.kind
    if not isinstance(kind, (Real, Integer)):
        return []
    r = kind.range
    cases = [(math.nan, key.name), ("fast", key.name)]
    if r.lo > -CAP:
        cases.append((r.lo if r.lo_open else r.lo - 1.0, key.name))
    if r.hi < CAP:
        cases.append((r.hi * 2.0 + 1.0, key.name))
    if not r.inf and not getattr(kind, "inf_is_none", False):
        cases.append((math.inf, key.name))
    return cases


DERIVED = {k.name: _bad_numbers(k) for k in TABLE if k.name not in BAD}
CASES = [(k, v, m) for k, cases in {**BAD, **DERIVED}.items() for v, m in cases]


def test_every_key_has_bad_cases():
    """Hand-written cases, or, for a number, the ones its range implies."""
    assert set(BAD) | set(DERIVED) == set(KEYS)
    assert all(DERIVED.values()), [k for k, v in DERIVED.items() if not v]


@pytest.mark.parametrize("key, value, message", CASES, ids=[f"{k}={v!r}" for k, v, _ in CASES])
def test_bad_value_is_an_input_error_naming_it(key, value, message):
    extra = {"wheelbase": 1.0} if key == "steer_max" and value != 0.5 else {}
    if key == "path":
        extra = {"strategy": "follow"}
    with pytest.raises(InputError) as info:
        RunConfig.from_mapping({key: value, **extra})
    text = str(info.value)
    assert message in text and key in text and "\n" not in text


ISSUE_14 = [
    ["--seed", "-5", "--noise", "0.1,0.1"],
    ["--gains", "1e300,3"],
    ["--noise", "1e6,1e6"],
    ["--slip", "constant:1e300,0"],
    ["--substeps", "1000000"],
    ["--trailers", "1000000"],
    ["--delay", "100000"],
    ["--kz", "fast"],
]


@pytest.mark.parametrize("flags", ISSUE_14, ids=[" ".join(f) for f in ISSUE_14])
def test_issue_14_inputs_are_refused_at_once(tmp_path, capsys, flags):
    out = tmp_path / "o.json"
    t0 = time.perf_counter()
    code = main(["simulate", *flags, "--json", str(out)])
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("ntrailer simulate: error: ") and err.count("\n") == 1
    assert flags[0].lstrip("-").replace("-", "_") in err
    assert "internal error" not in err and not out.exists()
    assert elapsed < 2.0


def test_beta_max_inf_means_no_joint_limit(tmp_path, capsys):
    path = tmp_path / "o.json"
    argv = ["simulate", "--initial", "-1,1,0,0,0,0", "--duration", "3", "--beta-max", "inf"]
    every = ["--record-stride", "1"]  # every sample in the JSON
    assert main([*argv, "--stop-on-jackknife", *every, "--json", str(path), "-q"]) == 0
    data = json.loads(path.read_text())
    assert data["config"]["beta_max"] == ["inf"] * 3
    assert data["summary"]["jackknife"] is None and data["summary"]["max_joint_angle"] > math.pi / 2
    assert len(data["t"]) == 3001  # never stopped


# -- sub-configs -------------------------------------------------------------------------


def test_sub_configs_group_and_check_themselves():
    c = RunConfig(
        noise=(0.001, 0.01), seed=3, delay=2, estimator="model", track=0.3, wheel_radius=0.05
    )
    assert c.sensing == Sensing((0.001, 0.01), 3, 2) and c.sensing.noisy
    assert c.estimation == Estimation("model", 10.0) and c.estimation.filtered
    assert c.drive == Drive(0.3, 0.05) and c.drive.differential and not c.drive.car_like
    assert c.limits == Limits() and c.gains == nt.Gains() and c.vehicle.n == 3
    assert not RunConfig().estimation.filtered and not RunConfig().sensing.noisy
    with pytest.raises(InputError, match="noise: sigma_pos = -1 m must be >= 0"):
        Sensing(noise=(-1.0, 0.0))
    with pytest.raises(InputError, match="seed = -1 must be >= 0"):
        Sensing(seed=-1)
    with pytest.raises(InputError, match="unknown estimator 'ekf'"):
        Estimation("ekf")
    with pytest.raises(InputError, match="kz = None"):
        Estimation("model", None)
    with pytest.raises(InputError, match="track and wheel_radius go together"):
        Drive(track=0.3)
    with pytest.raises(InputError, match="steer_max = 2 rad must be < pi/2"):
        Drive(wheelbase=1.0, steer_max=2.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.sensing.seed = 4


def test_replace_lets_an_automatic_kz_follow_the_noise():
    assert RunConfig().replace(noise=(0.01, 0.01)).kz == 10.0
    assert RunConfig(delay=2).replace(delay=0).kz == math.inf
    assert RunConfig(kz=30.0).replace(noise=(0.01, 0.01)).kz == 30.0  # pinned
    assert RunConfig(noise=(0.01, 0.0)).replace(duration=2.0).kz == 10.0
    assert RunConfig(noise=(0.01, 0.0)).replace(noise=(0.0, 0.0), kz=10.0).kz == 10.0


# -- files -----------------------------------------------------------------------------


def test_template_is_current_and_loads():
    assert TEMPLATE.read_text(encoding="utf-8") == toml_template(), (
        "examples/run.toml is stale: write ntrailer.config.run.toml_template() to it"
    )
    data = load_toml(TEMPLATE)
    assert set(data) == {"description"}
    assert RunConfig.from_mapping(data) == RunConfig()


def test_template_uncommented_is_a_valid_config(tmp_path):
    text = TEMPLATE.read_text(encoding="utf-8")
    lines = [re.sub(r"^# (\w+ = )", r"\1", line) for line in text.splitlines()]
    p = tmp_path / "all.toml"
    p.write_text("\n".join(lines) + "\n")
    data = load_toml(p)
    assert set(data) == set(KEYS) | {"description"}
    cfg = RunConfig.from_mapping(data)
    assert cfg.track == 0.45 and cfg.kz == 30.0 and cfg.open_loop == (0.2, 0.5)


def test_template_works_on_the_command_line(capsys):
    assert main(["simulate", "--config", str(TEMPLATE), "--duration", "0.2", "-q"]) == 0


@pytest.mark.parametrize("name", sorted(list_presets()))
def test_presets_are_config_files_too(name, capsys):
    from ntrailer.config.run import _preset_files

    path = _preset_files()[name]
    data = load_toml(path)
    assert isinstance(data["description"], str)
    assert RunConfig.from_mapping(data) == RunConfig.from_mapping(load_preset(name))
    # a planned dock refuses a run too short for any manoeuvre (planner.check_reachable)
    plain = ["--planner", "none"] if data.get("planner", "none") != "none" else []
    assert main(["simulate", "--config", str(path), "--duration", "0.2", "-q", *plain]) == 0


def test_description_must_be_text(tmp_path):
    p = tmp_path / "d.toml"
    p.write_text("description = 3\n")
    with pytest.raises(InputError, match="description = 3 must be a string"):
        load_toml(p)
    with pytest.raises(InputError, match="unknown key 'descr'"):
        RunConfig.from_mapping({"descr": "x"})
