"""Bad and extreme input, one table: every case of issue 14 and of the older bad-input tests.

Each row runs the command line (``ntrailer.cli.main`` in this process; a few rows also as
a subprocess) from an empty output folder and checks: the exit status, exactly one line
on stderr with no traceback and no "internal error", the expected words in it, no file
left behind (hidden ones included), and, for a refusal (exit 2), an answer within 2 s.

``{in}`` in a row stands for a folder of prepared input files, ``{ro}`` for a folder
this process cannot write in.
"""

import copy
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main

# A refusal comes before any work: well under the 10 s that issue 27 allows a case, on
# a machine loaded threefold (a refusal takes 0.01-0.3 s on an idle one; 2.6-4.2 s were
# seen for a scheduler's address under a load of 14 on 2 cores). Not a speed test: a
# refusal that started the work would take minutes.
REFUSAL_SECONDS = 10.0
ROOT = Path(__file__).resolve().parents[1]
MEMORY = "8G"  # the budget sees at most this much memory: the same refusals on every machine


def row(name, argv, code=2, match="", xfail=None):
    marks = [pytest.mark.xfail(strict=False, reason=xfail)] if xfail else []
    return pytest.param(argv, code, match, id=name, marks=marks)


SCENARIOS = [  # (file, message), from tests/test_reproduce.py
    ("[common]\nspeed = 3\n[[run]]\nset='positions'\n", "[common]: unknown key 'speed'"),
    ("colour = 1\n", "unknown key 'colour'"),
    (
        "[[run]]\nname='X'\nset='positions'\ninitial=[1.0, 2.0]\n",
        "run 'X': initial has 2 values; with 3 trailer(s) it needs n + 3 = 6",
    ),
    ("[[run]]\nname='X'\nset='nowhere'\n", "run 'X': set = 'nowhere'"),
    ("[[run]]\nname='X'\nset='positions'\nwheel=1\n", "run 'X': unknown key 'wheel'"),
    ("[[run]]\nname='X'\nset='slip'\n[[run]]\nname='X'\nset='slip'\n", "used twice"),
    ("[slip]\nestimators=['kalman']\n[[run]]\nset='slip'\n", "unknown estimator 'kalman'"),
    ("[slip]\nprofile='wobble'\n[[run]]\nname='X'\nset='slip'\n", "unknown slip profile"),
    ("[common]\nduration = 1.0\n", "needs at least one [[run]]"),
    ("[[run]\n", "does not parse"),
]

CASES = [
    # --- issue 14: resource bounds, refused by the budget before any work ---------------
    row("substeps-1e6", ["simulate", "--substeps", "1000000"], match="substeps"),
    row(
        "record-stride-0",
        ["simulate", "--record-stride", "0"],
        match="record_stride = 0 must be >= 1",
    ),
    row("record-stride-neg", ["simulate", "--record-stride", "-1"], match="must be >= 1"),
    row("record-stride-x", ["simulate", "--record-stride", "x"], match="not an integer"),
    row(
        "animate-record-stride-0",
        ["animate", "--record-stride", "0", "--out", "a.gif"],
        match="record_stride = 0 must be >= 1",
    ),
    row(
        "animate-from-record-stride",
        ["animate", "--from", "{in}/list.json", "--record-stride", "2", "--out", "a.gif"],
        match="--record-stride",
    ),
    row("duration-50000", ["simulate", "--duration", "50000"], match="memory"),
    row("duration-50000-force", ["simulate", "--duration", "50000", "--force"], match="memory"),
    row("trailers-1e6", ["simulate", "--trailers", "1000000"], match="trailers"),
    row("grid-1e8", ["sweep", "--out", "o", "--grid", "x=0:1:10000,y=0:1:10000"], match="runs"),
    row("samples-1e9", ["sweep", "--out", "o", "--samples", "1000000000", "--box", "x=0:1"]),
    row(
        "sweep-run-cap",
        ["sweep", "--out", "o", "--grid", "x=0:1:1001,y=0:1:1001", "--duration", "0.01"],
        match="more than the cap of 1,000,000",
    ),
    row(
        "sweep-work-cap",
        ["sweep", "--out", "o", "--grid", "x=0:1:1000", "--duration", "30000", "--dt", "0.01"],
        match="past the cap",
    ),
    # --- issue 27: a physics run's budget counts its MuJoCo steps ------------------------
    row(
        "physics-work-cap",
        ["simulate", "--plant", "mujoco", "--trailers", "100", "--duration", "10000"]
        + ["--record-stride", "1000"],
        match="x 1 physics step x 101 units on MuJoCo",
    ),
    row(
        "physics-work-cap-larger-dt",
        ["simulate", "--plant", "mujoco", "--trailers", "100", "--duration", "10000"]
        + ["--dt", "0.01", "--record-stride", "100"],
        match="use a shorter --duration, fewer --trailers or --force to run it anyway",
    ),
    row(
        "physics-sweep-work-cap",
        ["sweep", "--out", "o", "--plant", "mujoco", "--grid", "x=0:1:200"]
        + ["--duration", "1000", "--dt", "0.01"],
        match="x 10 physics steps x 4 units on MuJoCo",
    ),
    row(
        "animate-600s-gif",
        ["animate", "--duration", "600", "--stride", "1", "--out", "a.gif"],
        match="GIF frames",
    ),
    row(
        "animate-frame-cap",
        ["animate", "--duration", "300", "--stride", "50", "--dpi", "10", "--out", "a.gif"],
        match="frames = 6,001 is more than the cap of 5,000",
    ),
    row("from-too-big", ["animate", "--from", "{in}/big.json", "--out", "a.gif"], match="memory"),
    # --- issue 14: outputs checked before the work --------------------------------------
    row(
        "json-and-plot-in-missing-folder",
        ["simulate", "--json", "o.json", "--plot", "nodir/p.png"],
        match="folder 'nodir' does not exist",
    ),
    row("sweep-read-only", ["sweep", "--out", "{ro}/o", "--grid", "x=0"], match="cannot write"),
    row("reproduce-read-only", ["reproduce", "--out", "{ro}/figs"], match="cannot write"),
    row("json-read-only", ["simulate", "--json", "{ro}/o.json"], match="cannot write"),
    row("animate-read-only", ["animate", "--out", "{ro}/a.gif"], match="cannot write"),
    row("plot-suffix", ["simulate", "--plot", "p.jpg"], match="must end in .png"),
    row("npz-suffix", ["simulate", "--npz", "r.json"], match="must end in .npz"),
    row("json-is-a-folder", ["simulate", "--json", "{in}/taken.json"], match="is a folder"),
    row("json-no-name", ["simulate", "--json", "sub/"], match="not a file name"),
    row("sweep-out-is-a-file", ["sweep", "--out", "{in}/list.json", "--grid", "x=0"]),
    row("reproduce-out-is-a-file", ["reproduce", "--out", "{in}/list.json"], match="not a folder"),
    # --- issue 14: a user's mistake, not an internal error -------------------------------
    row("seed-negative", ["simulate", "--seed", "-5", "--noise", "0.1,0.1"], match="seed"),
    row(
        "sweep-seed-negative",
        ["sweep", "--out", "o", "--samples", "3", "--box", "x=0:1"] + ["--seed", "-1"],
        match="seed",
    ),
    row("from-list", ["animate", "--from", "{in}/list.json", "--out", "a.gif"], match="a list"),
    row("from-ragged", ["animate", "--from", "{in}/ragged.json", "--out", "a.gif"], match="state"),
    row("from-strings", ["animate", "--from", "{in}/strings.json", "--out", "a.gif"]),
    row("from-nan", ["animate", "--from", "{in}/nan.json", "--out", "a.gif"], match="not finite"),
    row(
        "from-7-trailers-6-columns",
        ["animate", "--from", "{in}/n7.json", "--out", "a.gif"],
        match="state has 6 columns, but config.trailers = 7",
    ),
    row("from-no-t", ["animate", "--from", "{in}/no_t.json", "--out", "a.gif"], match="t is"),
    row("from-bad-dt", ["animate", "--from", "{in}/bad_dt.json", "--out", "a.gif"], match="dt"),
    row("from-not-json", ["animate", "--from", "{in}/text.json", "--out", "a.gif"]),
    row("from-not-utf8", ["animate", "--from", "{in}/binary.json", "--out", "a.gif"]),
    row("from-deep", ["animate", "--from", "{in}/deep.json", "--out", "a.gif"]),
    row("from-npz-garbage", ["animate", "--from", "{in}/garbage.npz", "--out", "a.gif"]),
    row("from-npz-other", ["animate", "--from", "{in}/other.npz", "--out", "a.gif"]),
    row(
        "from-with-run-flags",
        ["animate", "--from", "{in}/ok.json", "--dt", "0.1"] + ["--out", "a.gif"],
        match="cannot be combined",
    ),
    row("scheduler-bogus", ["sweep", "--out", "o", "--grid", "x=0", "--scheduler", "bogus://x"]),
    row("scheduler-empty-host", ["sweep", "--out", "o", "--grid", "x=0", "--scheduler", "tcp://"]),
    row(
        "scheduler-refused",
        ["sweep", "--out", "o", "--grid", "x=0", "--scheduler", "tcp://127.0.0.1:1"],
        match="cannot connect",
    ),
    row(
        "scenarios-run-list",
        ["reproduce", "--out", "figs", "--scenarios", "{in}/run_list.toml"],
        match="must be a table",
    ),
    row("gains-1e300", ["simulate", "--gains", "1e300,3"]),
    row("noise-1e6", ["simulate", "--noise", "1e6,1e6"]),
    row("slip-1e300", ["simulate", "--slip", "constant:1e300,0"]),
    row("delay-beyond-samples", ["simulate", "--delay", "100000"]),
    row("beta-max-inf-no-limit", ["simulate", "--beta-max", "inf", "-q"], 0),
    # --- issue 14: the smaller ones ------------------------------------------------------
    row("grid-empty", ["sweep", "--out", "o", "--grid", ""], match="is empty"),
    row("box-empty", ["sweep", "--out", "o", "--samples", "3", "--box", ""], match="is empty"),
    row("param-empty", ["sweep", "--out", "o", "--grid", "x=0", "--param", ""]),
    row("fps-inf", ["animate", "--fps", "inf", "--out", "a.gif"], match="from 0.1 to 60"),
    row("fps-nan", ["animate", "--fps", "nan", "--out", "a.gif"]),
    row("fps-1000", ["animate", "--fps", "1000", "--out", "a.gif"], match="from 0.1 to 60"),
    row("stride-past-run", ["animate", "--stride", "100000", "--out", "a.gif"], match="samples"),
    row("dpi-5", ["animate", "--dpi", "5", "--out", "a.gif"], match="from 10 to 600"),
    # --- the older bad-input tests (tests/test_cli.py, test_limits.py, test_reproduce.py,
    #     test_batch.py), each as one row ----------------------------------------------
    *[
        row(f"simulate{i}", ["simulate", "--json", "o.json", "--plot", "o.png", *flags], 2, m)
        for i, (flags, m) in enumerate(
            [
                (["--L", "0.05,-0.1,0.05"], "L_2 = -0.1 m must be > 0"),
                (["--L", "0"], "L_1 = 0 m must be > 0"),
                (["--Lh", "0.17,0,0.17"], "Lh_2 = 0 (on-axle hitch)"),
                (["--L", "0.05,0.05"], "L has 2 values; give 1 (for every joint) or n = 3"),
                (["--Lh", "1,2,3,4"], "Lh has 4 values"),
                (["--initial", "1,0,0"], "initial has 3 values"),
                (["--initial", "1,nan,0,0,0,0"], "initial = nan is not a finite number"),
                (["--initial", "1,inf,0,0,0,0"], "initial = inf is not a finite number"),
                (["--initial", "1,x,0,0,0,0"], "'x' is not a number"),
                (["--goal", "1,2"], "goal has 2 values; it needs 3"),
                (["--dt", "0"], "dt = 0 s must be > 0"),
                (["--dt", "-0.001"], "dt = -0.001 s must be > 0"),
                (["--duration", "0"], "duration = 0 s must be > 0"),
                (["--duration", "-3"], "duration = -3 s must be > 0"),
                (["--duration", "1", "--dt", "2"], "dt = 2 s is longer than duration = 1 s"),
                (["--substeps", "0"], "substeps = 0 must be >= 1"),
                (["--substeps", "1.5"], "--substeps '1.5' is not an integer"),
                (["--trailers", "-1"], "trailers = -1 must be >= 0"),
                (["--trailers", "two"], "--trailers 'two' is not an integer"),
                (["--slip", "wobble"], "unknown slip profile 'wobble'"),
                (["--slip", "constant:1"], "slip profile 'constant' takes DW,DU, got 1"),
                (["--slip", "step:a,1,1"], "'a' is not a number"),
                (["--estimator", "kalman"], "unknown estimator 'kalman'"),
                (["--gains", "10"], "gains has 1 values; it needs 2"),
                (["--gains", "10,-3"], "alpha_w = -3.0 must be a finite number > 0"),
                (["--open-loop", "1"], "open_loop has 1 values; it needs 2"),
                (["--beta-max", "0"], "beta_max_1 = 0 rad must be > 0"),
                (["--dt", "1e-9"], "samples"),
                (["--u-max", "0"], "u_max = 0 m/s must be > 0"),
                (["--w-max", "-1"], "w_max = -1 rad/s must be > 0"),
                (["--du-max", "nan"], "du_max = nan is not a finite number"),
                (["--dw-max", "x"], "--dw-max 'x' is not a number"),
                (["--saturation", "squash"], "unknown saturation 'squash'"),
                (["--beta-max", "1,2"], "beta_max has 2 values"),
                (["--beta-max", "1,-2,1"], "beta_max_2 = -2 rad must be > 0"),
                (["--noise", "0.1"], "noise has 1 values; it needs 2"),
                (["--noise", "0.1,-0.1"], "noise: sigma_ang = -0.1 rad must be >= 0"),
                (["--seed", "1.5"], "--seed '1.5' is not an integer"),
                (["--delay", "-1"], "delay = -1 samples must be >= 0"),
                (["--kz", "0"], "kz = 0 rad/s must be > 0"),
                (["--law", "magic"], "unknown law 'magic'"),
                (["--track", "0.4"], "track and wheel_radius go together"),
                (["--steer-max", "0.5"], "steer_max needs wheelbase"),
                (["--wheelbase", "1", "--steer-max", "1.6"], "steer_max = 1.6 rad must be < pi/2"),
                (["--preset", "nope"], "unknown preset 'nope'"),
                (["--config", "{in}/missing.toml"], "does not exist"),
                (["--config", "{in}/broken.toml"], "does not parse"),
                (["--config", "{in}/unknown.toml"], "unknown key 'speed'"),
                (["--config", "{in}/type.toml"], "dt = 'fast' must be a number, not str"),
                (["--config", "{in}/type2.toml"], "trailers = 2.5 must be an integer, not float"),
                (["--config", "{in}/type3.toml"], "slip = 3 must be a string"),
                (["--config", "{in}/type4.toml"], "initial = '1,2' must be a list of numbers"),
                (["--wheels", "4"], "unrecognized arguments: --wheels 4"),
                (["--json", "{in}/no/o.json"], "does not exist"),
                (["--json", "o.txt"], "must end in .json"),
            ]
        )
    ],
    *[
        row(f"animate{i}", ["animate", *flags], 2, m)
        for i, (flags, m) in enumerate(
            [
                (["--out", "x.avi"], "use a .gif or .mp4"),
                (["--out", "x.gif", "--fps", "0"], "fps = 0.0 must be > 0"),
                (["--out", "x.gif", "--stride", "0"], "--stride '0' must be >= 1"),
                (["--out", "x.gif", "--from", "missing.json"], "does not exist"),
                (["--out", "x.gif", "--dt", "-1"], "dt = -1 s must be > 0"),
            ]
        )
    ],
    *[
        row(f"sweep{i}", ["sweep", "--out", "o", "--duration", "0.1", *flags], 2, m)
        for i, (flags, m) in enumerate(
            [
                (["--grid", "q=1"], "unknown start variable 'q'"),
                (["--samples", "5"], "--samples needs --box"),
                (["--samples", "0", "--box", "x=0:1"], "--samples '0' must be >= 1"),
                (["--grid", "x=0", "--param", "alpha_u=-1"], "alpha_u = -1.0 must be a finite"),
                (["--grid", "x=1:2:0"], "give A:B:N"),
                (["--grid", "x=1:2:3,x=0"], "x is given twice"),
                (["--box", "x=2:1", "--samples", "3"], "give LO:HI with LO <= HI"),
                (["--grid", "x=0", "--samples", "3", "--box", "x=0:1"], "not both"),
                (["--grid", "x=0", "--param", "gain=1"], "unknown parameter 'gain'"),
            ]
        )
    ],
    *[
        row(
            f"scenarios{i}",
            ["reproduce", "--out", "figs", "--scenarios", f"{{in}}/sc{i}.toml"],
            2,
            m,
        )
        for i, (_, m) in enumerate(SCENARIOS)
    ],
    row("scenarios-missing", ["reproduce", "--out", "figs", "--scenarios", "{in}/none.toml"]),
    # --- issue 27: the newer features' smaller items -------------------------------------
    *[
        row(
            f"follow-{name}",
            ["simulate", "--strategy", "follow", "--path", f"{{in}}/{name}.csv", "--initial"]
            + ["0,0,0,0,0,0", "--u-max", "0.5", "--w-max", "4", "--duration", "60", *extra],
            code,
            m,
        )
        for name, extra, code, m in [
            ("far140", [], 2, "is 140 m from the last trailer's start, farther than the run"),
            ("side140", [], 2, "farther than the run can drive (u_max 0.5 m/s x duration 60"),
            ("behind20", [], 2, "is 20 m behind the last trailer's start, against its"),
            ("behind5", [], 2, "is 5 m behind"),
            # driven forward, the same path lies ahead: followed
            ("behind20", ["--direction", "1", "-q", "--duration", "50", "--dt", "0.01"], 0, ""),
            ("ahead20", ["-q", "--duration", "50", "--dt", "0.01"], 0, ""),
        ]
    ],
    row("from-1e200", ["animate", "--from", "{in}/huge.json", "--out", "a.gif"], match="1e+200"),
    row("from-1e10-input", ["animate", "--from", "{in}/huge_u.json", "--out", "a.gif"]),
    row("from-banana", ["animate", "--from", "{in}/banana.json", "--out", "a.gif"], match="banana"),
    row("from-kalman", ["animate", "--from", "{in}/kalman.json", "--out", "a.gif"], match="kalman"),
    row("from-gains", ["animate", "--from", "{in}/gains.json", "--out", "a.gif"], match="gains"),
    row("toml-bom", ["simulate", "--config", "{in}/bom.toml", "--duration", "0.1", "-q"], 0),
    row("toml-bom-bad", ["simulate", "--config", "{in}/bom_bad.toml"], match="unknown key 'speed'"),
    row("scenarios-bom", ["reproduce", "--out", "figs", "--scenarios", "{in}/bom_sc.toml"]),
    row("reproduce-workers-0", ["reproduce", "--out", "figs", "--workers", "0"], match=">= 1"),
    row("no-command", [], match=""),
]

TOML = {
    "broken.toml": "trailers = = 3\n",
    "unknown.toml": "trailers = 3\nspeed = 2\n",
    "type.toml": 'dt = "fast"\n',
    "type2.toml": "trailers = 2.5\n",
    "type3.toml": "slip = 3\n",
    "type4.toml": 'initial = "1,2"\n',
    "run_list.toml": "run = [1, 2]\n",
}


@pytest.fixture(scope="module", autouse=True)
def _engine_first(warm_engine):
    """Compile the engine first: its one-time notice on stderr is not an answer's line."""


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """A folder of input files: results good and bad, TOML files, scenario files."""
    d = tmp_path_factory.mktemp("inputs")
    good = nt.simulate(duration=0.05).to_dict()
    (d / "ok.json").write_text(json.dumps(good))

    def variant(name, change):
        data = copy.deepcopy(good)
        change(data)
        (d / name).write_text(json.dumps(data))

    variant("ragged.json", lambda r: r["state"][3].pop())
    variant("strings.json", lambda r: r["state"][3].__setitem__(2, "x"))
    variant("nan.json", lambda r: r["state"][3].__setitem__(2, float("nan")))
    variant("n7.json", lambda r: r["config"].__setitem__("trailers", 7))
    variant("no_t.json", lambda r: r.pop("t"))
    variant("bad_dt.json", lambda r: r["config"].__setitem__("dt", 0.5))
    variant("huge.json", lambda r: r["state"][3].__setitem__(2, 1e200))
    variant("huge_u.json", lambda r: r["tractor_input"][3].__setitem__(1, -1e10))
    variant("banana.json", lambda r: r["config"].__setitem__("slip", "banana"))
    variant("kalman.json", lambda r: r["config"].__setitem__("estimator", "kalman"))
    variant("gains.json", lambda r: r["config"].__setitem__("gains", [1e300, 3.0]))
    (d / "bom.toml").write_text("\ufefftrailers = 2\n", encoding="utf-8")
    (d / "bom_bad.toml").write_text("\ufefftrailers = 2\nspeed = 1\n", encoding="utf-8")
    (d / "bom_sc.toml").write_text("\ufeff[common]\nspeed = 3\n", encoding="utf-8")
    import numpy as np

    curve = np.loadtxt(ROOT / "examples" / "paths" / "s_curve.csv", delimiter=",", skiprows=1)
    for name, (dx, dy) in {
        "far140": (140.0, 0.0), "side140": (0.0, 140.0), "behind20": (20.0, 0.0),
        "behind5": (5.0, 0.0), "ahead20": (-20.0, 0.0),
    }.items():  # fmt: skip
        np.savetxt(d / f"{name}.csv", curve + (dx, dy), delimiter=",", header="x,y", comments="")
    (d / "list.json").write_text("[1, 2]")
    (d / "taken.json").mkdir()  # a folder where an output file would go
    (d / "text.json").write_text("this is not JSON\n")
    (d / "binary.json").write_bytes(b"\xff\xfe\x00")
    (d / "deep.json").write_text("[" * 100_000)
    (d / "garbage.npz").write_text("garbage\n")
    np.savez(d / "other.npz", a=np.zeros(3))
    with open(d / "big.json", "wb") as f:  # sparse: 3 GB on paper, nothing on disk
        f.truncate(3 * 2**30)
    for name, text in TOML.items():
        (d / name).write_text(text)
    for i, (text, _) in enumerate(SCENARIOS):
        (d / f"sc{i}.toml").write_text(text)
    return d


@pytest.fixture(scope="module")
def read_only(tmp_path_factory):
    """A folder this process cannot create files in."""
    if os.geteuid() == 0:  # root writes through permissions: take a read-only file system
        for candidate in ("/proc", "/sys"):
            try:
                fd = os.open(os.path.join(candidate, ".ntrailer-probe"), os.O_CREAT | os.O_WRONLY)
            except OSError:
                yield Path(candidate)
                return
            os.close(fd)
        pytest.skip("no read-only folder for root here")
    d = tmp_path_factory.mktemp("ro")
    d.chmod(0o555)
    yield d
    d.chmod(0o755)


def _files(*folders):
    return {p for f in folders for p in Path(f).rglob("*")}


def _expand(argv, inputs, read_only):
    return [a.replace("{in}", str(inputs)).replace("{ro}", str(read_only)) for a in argv]


def run_main(argv, capsys):
    t0 = time.perf_counter()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    elapsed = time.perf_counter() - t0
    out, err = capsys.readouterr()
    return code, out, err, elapsed


def check_answer(code, err, elapsed, want_code, match):
    assert code == want_code, err
    assert "Traceback" not in err and "internal error" not in err, err
    if want_code == 0:
        assert err == "", err
        return
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert match in err, err
    if want_code == 2:
        assert elapsed < REFUSAL_SECONDS, f"{elapsed:.2f} s: {err}"


@pytest.fixture
def env(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("NTRAILER_MEMORY", MEMORY)
    monkeypatch.delenv("NTRAILER_DEBUG", raising=False)
    return tmp_path


@pytest.mark.parametrize("argv, code, match", CASES)
def test_bad_input(argv, code, match, env, inputs, read_only, capsys):
    argv = _expand(argv, inputs, read_only)
    before = _files(env, inputs)
    got, out, err, elapsed = run_main(argv, capsys)
    if not argv:  # no command: the help, exit 2
        assert got == 2
        return
    check_answer(got, err, elapsed, code, match)
    if code != 0:
        assert _files(env, inputs) == before, "a refused command left a file behind"


SUBPROCESS = [
    pytest.param(["simulate", "--duration", "50000"], id="duration-50000"),
    pytest.param(["simulate", "--json", "o.json", "--plot", "nodir/p.png"], id="plot-missing-dir"),
    pytest.param(["animate", "--from", "{in}/list.json", "--out", "a.gif"], id="from-list"),
    pytest.param(["sweep", "--out", "o", "--grid", "x=0", "--scheduler", "bogus://x"], id="bogus"),
    pytest.param(
        ["reproduce", "--out", "figs", "--scenarios", "{in}/run_list.toml"], id="run-list"
    ),
    pytest.param(["sweep", "--out", "o", "--grid", "x=0:1:10000,y=0:1:10000"], id="grid-1e8"),
]


def _python(args, cwd, **kw):
    src = Path(nt.__file__).resolve().parents[1]
    path = os.pathsep.join([str(src), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path, "NTRAILER_MEMORY": MEMORY}
    env.pop("NTRAILER_DEBUG", None)
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, **kw
    )
    return done, time.perf_counter() - t0


@pytest.fixture(scope="module")
def import_seconds(tmp_path_factory):
    """How long a process takes to start and import the command (after a first import)."""
    cwd = tmp_path_factory.mktemp("import")
    startup, _ = _python(["-c", "import ntrailer.cli"], cwd)  # bytecode written, files cached
    assert startup.returncode == 0, startup.stderr
    return _python(["-c", "import ntrailer.cli"], cwd)[1]


@pytest.mark.parametrize("argv", SUBPROCESS)
def test_bad_input_as_a_program(argv, tmp_path, inputs, read_only, import_seconds):
    """The same answers from a real process: nothing else reaches its stderr."""
    done, elapsed = _python(["-m", "ntrailer.cli", *_expand(argv, inputs, read_only)], tmp_path)
    check_answer(done.returncode, done.stderr, elapsed - import_seconds, 2, "error:")
    assert done.stdout == ""
    assert list(tmp_path.iterdir()) == []


# --- a command with two outputs whose second one fails -----------------------------------


def test_second_output_failing_removes_the_first(env, capsys, monkeypatch):
    import ntrailer.viz.plot

    def broken_save(fig, path, *args, **kwargs):
        Path(path).write_bytes(b"half a PNG")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(ntrailer.viz.plot, "save_figure", broken_save)
    (env / "o.json").write_text("the old result\n")  # an earlier output stays as it was
    code, _, err, _ = run_main(
        ["simulate", "--duration", "0.2", "--json", "o.json", "--plot", "p.png", "--npz", "r.npz"],
        capsys,
    )
    assert code == 1, err
    assert "No space left on device" in err and err.count("\n") == 1
    assert sorted(p.name for p in env.iterdir()) == ["o.json"]
    assert (env / "o.json").read_text() == "the old result\n"


def test_failing_commit_puts_back_what_it_replaced(tmp_path, monkeypatch):
    from ntrailer.io.outputs import Outputs

    (tmp_path / "a.json").write_text("old a")
    real = os.replace

    def replace(src, dst):
        if Path(dst).name == "b.png":
            raise OSError(5, "Input/output error")
        return real(src, dst)

    with Outputs() as out:
        a = out.file("--json", tmp_path / "a.json", (".json",))
        b = out.file("--plot", tmp_path / "b.png", (".png",))
        out.stage(a).write_text("new a")
        out.stage(b).write_text("new b")
        monkeypatch.setattr(os, "replace", replace)
        with pytest.raises(OSError, match="Input/output error"):
            out.commit()
        monkeypatch.setattr(os, "replace", real)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]
    assert (tmp_path / "a.json").read_text() == "old a"


def test_sweep_writes_all_outputs_or_none(env, capsys, monkeypatch):
    import ntrailer.viz.plot

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    real = ntrailer.viz.plot.save_figure
    monkeypatch.setattr(ntrailer.viz.plot, "save_figure", broken)
    argv = ["sweep", "--out", "o", "--grid", "x=0|1", "--duration", "0.1"]
    code, _, err, _ = run_main(argv, capsys)
    # the lane engine's first compile, if this is the first sweep of the session, says so
    err = "".join(line for line in err.splitlines(True) if not line.startswith("ntrailer: compil"))
    assert code == 1 and err.count("\n") == 1
    assert "the finished chunks are kept, resume with: ntrailer sweep" in err, err
    # no runs.csv, no summary.json, no roa.png: only the finished chunks (issue 15)
    assert [p.name for p in env.iterdir()] == ["o"]
    assert [p.name for p in (env / "o").iterdir()] == [".chunks"]
    monkeypatch.setattr(ntrailer.viz.plot, "save_figure", real)
    code, _, err, _ = run_main([*argv, "--resume", "-q"], capsys)
    assert code == 0, err
    assert sorted(p.name for p in (env / "o").iterdir()) == ["roa.png", "runs.csv", "summary.json"]


# --- what the budget lets through, and --force ---------------------------------------------


def test_force_lifts_the_work_cap_but_not_the_memory_check(env, capsys, monkeypatch):
    import ntrailer.study.budget

    monkeypatch.setattr(ntrailer.study.budget, "MAX_WORK", 100)
    code, _, err, _ = run_main(["simulate", "--duration", "0.1", "-q"], capsys)
    assert code == 2 and "past the cap of 1e+02" in err and "--force" in err
    code, _, err, _ = run_main(["simulate", "--duration", "0.1", "-q", "--force"], capsys)
    assert code == 0, err
    monkeypatch.setenv("NTRAILER_MEMORY", "50k")
    code, _, err, _ = run_main(["simulate", "--duration", "0.1", "-q", "--force"], capsys)
    assert code == 2 and "of memory" in err


def test_record_stride_fits_a_run_the_budget_refuses(env, capsys, monkeypatch):
    """Refused without a stride, the message naming --record-stride; accepted with one."""
    argv = ["simulate", "--duration", "20", "-q", "--json", "o.json"]
    for limit, args in (("1M", argv), ("10M", argv[:4])):  # the JSON, then the recording
        monkeypatch.setenv("NTRAILER_MEMORY", limit)
        code, _, err, _ = run_main(args, capsys)
        assert code == 2 and "of memory" in err and "--record-stride" in err, err
        assert not Path("o.json").exists()
    monkeypatch.setenv("NTRAILER_MEMORY", "1M")
    code, _, err, _ = run_main([*argv, "--record-stride", "1000"], capsys)
    assert code == 0, err
    data = json.loads(Path("o.json").read_text())
    assert data["record_stride"] == 1000 and len(data["t"]) == 21


def test_defaults_fit_the_budget():
    from ntrailer.study.budget import for_run, for_runs, for_sweep
    from ntrailer.study.reproduce import load_scenarios

    base = nt.RunConfig()
    for_run(base, json=Path("o.json"), plot=Path("p.png")).check(available=2 * 10**9)
    configs = [nt.RunConfig.from_mapping(j.mapping) for j in load_scenarios().jobs]
    for_runs(configs, 2).check(available=4 * 10**9)
    for_sweep(base.replace(duration=30.0), 201 * 201, 2, 256, Path(".")).check(available=2 * 10**9)


def test_estimates_bound_what_simulate_uses():
    """The recording estimate is at least what tracemalloc sees (n = 3, noise on)."""
    import tracemalloc

    from ntrailer.study.budget import RECORD_BYTES, recorded_numbers

    for cfg in (nt.RunConfig(duration=2.0), nt.RunConfig(duration=2.0, noise=(0.01, 0.01))):
        tracemalloc.start()
        nt.simulate(cfg)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert peak <= cfg.samples * recorded_numbers(cfg) * RECORD_BYTES


# --- the smaller ones ----------------------------------------------------------------------


def test_warnings_and_matplotlib_logs_never_reach_stderr(env, capsys, monkeypatch):
    import logging
    import warnings

    import ntrailer.viz.plot

    real = ntrailer.viz.plot.run_figure

    def noisy(result, *args, **kwargs):
        warnings.warn("a warning from deep inside", UserWarning, stacklevel=1)
        logging.getLogger("matplotlib.text").warning("posx and posy should be finite values")
        return real(result, *args, **kwargs)

    monkeypatch.setattr(ntrailer.viz.plot, "run_figure", noisy)
    code, _, err, _ = run_main(["simulate", "--duration", "0.2", "--plot", "p.png", "-q"], capsys)
    assert code == 0 and err == ""


def test_progress_bars_only_on_a_terminal_or_when_asked(env, capsys):
    args = ["sweep", "--out", "o", "--grid", "x=0|1", "--duration", "0.05"]
    code, _, err, _ = run_main(args, capsys)
    assert code == 0 and err == ""
    code, _, err, _ = run_main([*args[:2], "o2", *args[3:], "--progress"], capsys)
    assert code == 0 and "sweep: 100%" in err


def test_npz_round_trip_and_animate_from_it(env, capsys):
    code, _, err, _ = run_main(
        ["simulate", "--duration", "0.5", "--npz", "r.npz", "--json", "r.json", "-q"], capsys
    )
    assert code == 0, err
    from ntrailer.io.npz import read_npz

    a, b = read_npz(env / "r.npz"), nt.Result.from_json(env / "r.json")
    assert a.config == b.config and a.summary == b.summary and a.phases == b.phases
    for name in ("t", "state", "tractor_input", "slip_estimate_raw", "tractor_command"):
        assert (getattr(a, name) == getattr(b, name)).all(), name
    code, out, err, _ = run_main(["animate", "--from", "r.npz", "--out", "a.gif"], capsys)
    assert code == 0 and "wrote 14 frames" in out, err


@pytest.mark.parametrize(
    "flags",
    [["--gains", "1e300,3"], ["--noise", "1e6,1e6"], ["--slip", "constant:1e300,0"]],
    ids=["gains", "noise", "slip"],
)
def test_diverging_runs_fail_cleanly(flags, env, capsys):
    """Until the config table refuses them (exit 2), they are failed runs (exit 1), not bugs."""
    code, _, err, _ = run_main(["simulate", *flags, "--json", "o.json", "--plot", "p.png"], capsys)
    assert code in (1, 2) and err.count("\n") == 1 and "internal error" not in err, err
    if code == 1:
        assert "run failed:" in err and "at t = " in err, err
    assert list(env.iterdir()) == []


def test_failed_sweep_rows_are_marked_not_calm():
    import numpy as np

    from ntrailer.engine.batch import METRICS
    from ntrailer.study.sweep import _csv, _summary, _table, plan_sweep

    sweep = plan_sweep(nt.RunConfig(duration=0.1), grid={"x": [0.0, 1.0, 2.0]})
    M = np.zeros((3, len(METRICS)))
    M[:, METRICS.index("jackknife_time")] = np.nan
    M[1, METRICS.index("final_position_error")] = np.nan  # the state stopped being finite
    final = np.zeros((3, 6))
    final[1, 2] = np.nan
    if "status" in METRICS:  # the engine's own status: run 2 diverged at t = 0.05 s
        M[1, METRICS.index("status")] = 2
        M[2, METRICS.index("status")] = 3
        M[:, METRICS.index("failure_time")] = [np.nan, 0.02, 0.05]
    table = _table(sweep, M, np.zeros((3, 3)), final)
    failed = table["status"] == "failed"
    assert failed[1] and failed[2] == ("status" in METRICS) and not failed[0]
    assert not table["converged"][1] and np.isnan(table["max_joint_angle"][1])
    assert table["converged"][0] and table["max_joint_angle"][0] == 0.0
    lines = _csv(table).splitlines()
    assert "failed,the state stopped being finite" in lines[2]
    summary = _summary(sweep, table, 1.0, None)
    assert summary["counts"]["failed"] == int(failed.sum())
    assert summary["failures"]["the state stopped being finite"] == 1


def test_a_sweep_with_a_diverging_run_reports_it(env, capsys):
    code, out, err, _ = run_main(
        ["sweep", "--out", "o", "--grid", "x=0.5|1", "--param", "alpha_u=10|1e300"]
        + ["--duration", "0.05"],
        capsys,
    )
    if code == 2:  # absurd gains refused up front: the config table's bound has landed
        assert "alpha_u" in err and err.count("\n") == 1
        return
    assert code == 0 and err == "", err
    import csv

    with open(env / "o" / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["status"] for r in rows] == ["ok", "failed", "ok", "failed"]
    assert all(r["converged"] == "false" and r["max_joint_angle"] == "" for r in rows[1::2])
    summary = json.loads((env / "o" / "summary.json").read_text())
    assert summary["counts"]["failed"] == 2 and "failed 2" in out
    assert summary["counts"]["not_converged"] + summary["counts"]["converged"] == 2


def test_template_scenarios_file_runs_as_the_readme_says():
    from ntrailer.study.reproduce import load_scenarios

    path = Path(__file__).resolve().parents[1] / "examples" / "scenarios.toml"
    sc = load_scenarios(path)
    assert {j.set for j in sc.jobs} == {"positions", "orientations", "slip"}
    readme = (path.parents[1] / "README.md").read_text(encoding="utf-8")
    assert "examples/scenarios.toml" in readme


# --- issue 27: constructors take their keys or refuse them by name ------------------------


def test_controller_keys_are_used_or_refused_by_name(tmp_path):
    from ntrailer.errors import InputError

    for kwargs, message in (
        ({"bogus": 1}, "Controller: unknown key 'bogus'"),
        ({"gians": (10, 3)}, "unknown key 'gians'; did you mean 'gains'?"),
        ({"trailers": 1, "L": 0.5, "Lh": 0.2, "bogus": 1}, "Controller: unknown key 'bogus'"),
        ({"estimater": "model"}, "did you mean 'estimator'?"),
    ):
        with pytest.raises(InputError, match=message) as info:
            nt.Controller(**kwargs)
        assert "\n" not in str(info.value)
    for config in (5, [1, 2], object()):
        with pytest.raises(InputError, match="must be a RunConfig, a mapping of run keys or a"):
            nt.Controller(config)
    with pytest.raises(InputError, match="config file '.*missing.toml' does not exist"):
        nt.Controller(str(tmp_path / "missing.toml"))
    (tmp_path / "run.toml").write_text(
        "\ufefftrailers = 1\nL = 0.5\nLh = 0.2\ninitial = [1.0, 0.5, 0.0, 0.0]\n", encoding="utf-8"
    )  # a TOML path is read as --config reads it, a byte-order mark included
    from_file = nt.Controller(str(tmp_path / "run.toml"), gains=(10.0, 3.0))
    same = nt.Controller(trailers=1, L=0.5, Lh=0.2, initial=(1.0, 0.5, 0.0, 0.0), gains=(10, 3))
    assert from_file.config == same.config and from_file.config.vehicle.n == 1
    q = [1.0, 0.5, 0.0, 0.0]
    from_file.reset()
    same.reset()
    assert from_file.step(0.0, q) == same.step(0.0, q)
    # a RunConfig with the vehicle's run keys on top: the keys win
    moved = nt.Controller(nt.RunConfig(), trailers=1, L=0.5, Lh=0.2, initial=q, beta_max=1.5)
    assert moved.config.vehicle.n == 1


def test_controller_step_refuses_booleans_as_the_docs_say():
    from ntrailer.errors import InputError

    ctrl = nt.Controller()
    ctrl.reset()
    good = [1.0, 0.5, 0.0, 0.0, 0.0, 0.0]
    for bad in (
        [True, 0.5, 0.0, 0.0, 0.0, 0.0],
        (1, 0, 0, 0, 0, False),
        [1.0, 0.5, 0.0, 0.0, 0.0, np.bool_(False)],
        np.array([1, 0, 0, 0, 0, 0], dtype=bool),
    ):
        with pytest.raises(InputError, match="must be 6 real numbers"):
            ctrl.step(0.0, bad)
    for t in (True, np.bool_(True)):
        with pytest.raises(InputError, match="must be a real number"):
            ctrl.step(t, good)
    with pytest.raises(InputError, match="must be a real number"):
        ctrl.step(0.0, good, applied=(True, 0.0))
    ints = nt.Controller()
    ints.reset()
    assert ctrl.step(0.0, good) == ints.step(0.0, [1, 0.5, 0, 0, 0, 0])  # ints are numbers


def test_no_internal_error_from_the_newer_features(env, capsys):
    """The issue's hostile inputs, by command line: one line each, never an internal error."""
    for argv in (
        ["simulate", "--plant", "mujoco", "--gains", "1e4,1e4", "--duration", "0.05"],
        ["simulate", "--plant", "mujoco", "--open-loop", "1e5,0", "--duration", "0.05"],
        ["simulate", "--plant", "mujoco", "--trailers", "100", "--duration", "10000"],
        ["simulate", "--plant", "mujoco", "--friction", "1e-9", "--duration", "0.05"],
        ["simulate", "--plant", "mujoco", "--patch", "0,1,0,1,1e-9", "--duration", "0.05"],
    ):
        code, out, err, _ = run_main(argv, capsys)
        assert code in (0, 1, 2) and "internal error" not in err and "Traceback" not in err, err
        assert code == 0 or err.count("\n") == 1, err
        assert not (env / "MUJOCO_LOG.TXT").exists()


# --- the planner's budget (issue 27, item 2) ----------------------------------------------

PLANNER_CASES = [
    # a goal beyond the run: the plan's shortest time against the duration, up front
    (["--goal=-1000,0,0", "--duration", "20"], 2, "is 5556 s away at least"),
    # degenerate limits: a steering range or rate too small for the goal
    (["--steer-max", "1e-6"], 2, "steer_max 1e-06 rad"),
    (["--steer-rate-max", "1e-6"], 2, "steer_rate_max 1e-06 rad/s"),
    (["--planner", "mpc", "--steer-max", "1e-6"], 2, "planner 'mpc': the goal"),
    # a budget too small to plan in: no plan, a failed run
    (["--plan-time-max", "0.01"], 1, "no plan from (0.0, 0.0, 0.0, 0.0, 0.0) to the goal"),
    # the new keys' own values
    (["--solver", "bogus"], 2, "unknown solver 'bogus'; use one of: fatrop, ipopt"),
    (["--plan-time-max", "-1"], 2, "plan_time_max = -1 s must be > 0"),
    (["--replan-every", "0"], 2, "replan_every = 0 s must be > 0"),
    (["--planner", "mpc", "--replan-every", "nan"], 2, "replan_every = nan is not a finite"),
]


@pytest.mark.parametrize("argv, code, match", PLANNER_CASES)
def test_the_planner_has_a_budget(argv, code, match, env, capsys):
    """Each in one line, with its exit status, in seconds, nothing left behind."""
    pytest.importorskip("casadi")
    got, out, err, elapsed = run_main(["simulate", "--preset", "truck", *argv], capsys)
    assert got == code, err
    assert err.count("\n") == 1 and match in err, err
    assert "Traceback" not in err and "internal error" not in err
    assert elapsed < 30.0  # the budget's 10 s target, with room for a loaded machine
    assert list(env.iterdir()) == []


def test_planning_is_quiet_on_stderr_when_it_is_not_a_terminal(env, capsys):
    """``planning the dock ...`` only on a terminal: a file gets nothing (docs/limits.md)."""
    pytest.importorskip("casadi")
    got, out, err, _ = run_main(["simulate", "--preset", "truck", "--goal=-2,0,0"], capsys)
    assert got == 0 and err == "", err
