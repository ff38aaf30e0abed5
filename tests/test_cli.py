"""End-to-end: `ntrailer simulate`, TOML configs, JSON results and every bad input."""

import json
import math

import numpy as np
import pytest

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.config.run import RunConfig, load_toml


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_defaults_writes_schema(tmp_path, capsys):
    path = tmp_path / "out.json"
    code, out, err = run_cli(capsys, "simulate", "--duration", "2", "--json", str(path))
    assert code == 0, err
    assert "final position error" in out
    data = json.loads(path.read_text())
    assert data["schema"] == "ntrailer.io.result/1"
    K = 2000
    n = data["config"]["trailers"]
    assert n == 3
    assert np.shape(data["t"]) == (K + 1,)
    assert np.shape(data["state"]) == (K + 1, n + 3)
    assert np.shape(data["axles"]) == (K + 1, n + 1, 2)
    for key in ("tractor_input", "trailer_command", "slip", "slip_estimate"):
        assert np.shape(data[key]) == (K, 2), key
    assert np.shape(data["lyapunov"]) == (K + 1,)
    for key in ("final_position_error", "final_heading_error", "max_joint_angle", "settling_time"):
        assert key in data["summary"]
    cfg = data["config"]
    assert cfg["L"] == [0.05] * 3 and cfg["Lh"] == [0.17] * 3 and cfg["gains"] == [10.0, 3.0]
    assert cfg["slip"] == "none" and cfg["estimator"] == "none" and cfg["goal"] == [0.0, 0.0, 0.0]
    # the JSON agrees with the API
    r = nt.simulate(duration=2.0)
    np.testing.assert_array_equal(np.array(data["state"]), r.state)
    np.testing.assert_allclose(np.array(data["axles"]), r.axles)
    np.testing.assert_allclose(np.array(data["lyapunov"]), r.lyapunov)


@pytest.mark.parametrize("eq", [False, True])
def test_negative_values_with_or_without_equals(tmp_path, capsys, eq):
    path = tmp_path / "neg.json"
    flags = ["--initial", "-1,1,0,0,0,0", "--goal", "-0.5,-0.2,-0.3"]
    if eq:
        flags = ["--initial=-1,1,0,0,0,0", "--goal=-0.5,-0.2,-0.3"]
    code, _, err = run_cli(capsys, "simulate", *flags, "--duration", "1", "--json", str(path), "-q")
    assert code == 0, err
    cfg = json.loads(path.read_text())["config"]
    assert cfg["initial"] == [-1.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    assert cfg["goal"] == [-0.5, -0.2, -0.3]


def test_toml_config_and_flags_override(tmp_path, capsys):
    toml = tmp_path / "run.toml"
    toml.write_text(
        "trailers = 2\nL = [0.3, 0.4]\nLh = 0.2\ninitial = [0.5, 0.5, 0.0, 0.0, 0.0]\n"
        'duration = 3.0\nslip = "constant:0.1,0.05"\nestimator = "model"\ngains = [5, 2]\n'
    )
    path = tmp_path / "out.json"
    code, _, err = run_cli(
        capsys, "simulate", "--config", str(toml), "--duration", "1.5", "--json", str(path), "-q"
    )
    assert code == 0, err
    cfg = json.loads(path.read_text())["config"]
    assert cfg["trailers"] == 2 and cfg["L"] == [0.3, 0.4] and cfg["Lh"] == [0.2, 0.2]
    assert cfg["duration"] == 1.5  # the flag wins
    assert cfg["gains"] == [5.0, 2.0] and cfg["estimator"] == "model"
    # the recorded config reruns the same run
    again = nt.simulate(RunConfig.from_mapping(cfg))
    np.testing.assert_allclose(again.state[-1], json.loads(path.read_text())["state"][-1])


def test_open_loop_flag_and_on_axle(tmp_path, capsys):
    path = tmp_path / "ol.json"
    code, _, err = run_cli(
        capsys,
        "simulate",
        "--Lh",
        "0",
        "--L",
        "0.3",
        "--open-loop",
        "-0.2,0.5",
        "--duration",
        "1",
        "--json",
        str(path),
        "-q",
    )
    assert code == 0, err
    data = json.loads(path.read_text())
    np.testing.assert_allclose(np.array(data["tractor_input"]), [[-0.2, 0.5]] * 1000)


BAD = [
    (["--L", "0.05,-0.1,0.05"], "L_2 = -0.1 m must be > 0"),
    (["--L", "0"], "L_1 = 0 m must be > 0"),
    (["--Lh", "0.17,0,0.17"], "Lh_2 = 0 (on-axle hitch)"),
    (["--L", "0.05,0.05"], "L has 2 values; give 1 (for every joint) or n = 3"),
    (["--Lh", "1,2,3,4"], "Lh has 4 values"),
    (["--initial", "1,0,0"], "initial has 3 values; with 3 trailer(s) it needs n + 3 = 6"),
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
    (["--dt", "1e-9"], "samples; at most"),
]


@pytest.mark.parametrize("flags, message", BAD)
def test_bad_input_cli(tmp_path, capsys, flags, message):
    path = tmp_path / "out.json"
    png = tmp_path / "out.png"
    code, out, err = run_cli(capsys, "simulate", *flags, "--json", str(path), "--plot", str(png))
    assert code == 2
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not path.exists() and not png.exists()
    assert list(tmp_path.iterdir()) == []


API_BAD = [(f, m) for f, m in BAD if "is not an integer" not in m and "is not a number" not in m]


def _flags_to_mapping(flags):
    mapping = {}
    for flag, value in zip(flags[::2], flags[1::2]):
        key = flag.lstrip("-").replace("-", "_")
        if key in ("slip", "estimator"):
            mapping[key] = value
        elif key in ("trailers", "substeps"):
            mapping[key] = int(value)
        elif key in ("duration", "dt", "beta_max"):
            mapping[key] = float(value)
        else:
            mapping[key] = [float(v) for v in value.split(",")]
    return mapping


@pytest.mark.parametrize("flags, message", API_BAD)
def test_bad_input_api_same_message(flags, message):
    with pytest.raises(ValueError) as info:
        RunConfig.from_mapping(_flags_to_mapping(flags))
    assert message in str(info.value)


def test_bad_toml_files(tmp_path, capsys):
    cases = {
        "broken.toml": ("trailers = = 3\n", "does not parse"),
        "unknown.toml": ("trailers = 3\nspeed = 2\n", "unknown key 'speed'"),
        "type.toml": ('dt = "fast"\n', "dt = 'fast' must be a number, not str"),
        "type2.toml": ("trailers = 2.5\n", "trailers = 2.5 must be an integer, not float"),
        "type3.toml": ("slip = 3\n", "slip = 3 must be a string"),
        "type4.toml": ('initial = "1,2"\n', "initial = '1,2' must be a list of numbers"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        out = tmp_path / "o.json"
        code, _, err = run_cli(
            capsys, "simulate", "--config", str(tmp_path / name), "--json", str(out)
        )
        assert code == 2, name
        assert message in err, (name, err)
        assert err.count("\n") == 1
        assert not out.exists()
    code, _, err = run_cli(capsys, "simulate", "--config", str(tmp_path / "missing.toml"))
    assert code == 2 and "does not exist" in err


def test_load_toml_names_unknown_key(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text("gain = [1, 2]\n")
    with pytest.raises(ValueError, match="unknown key 'gain'"):
        load_toml(p)


def test_unknown_flag_and_missing_command(capsys):
    with pytest.raises(SystemExit) as info:
        main(["simulate", "--wheels", "4"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments: --wheels 4" in err and err.count("\n") == 1
    code = main([])
    assert code == 2


def test_output_in_missing_folder(tmp_path, capsys):
    code, _, err = run_cli(
        capsys, "simulate", "--duration", "0.5", "--json", str(tmp_path / "no" / "o.json")
    )
    assert code == 2 and "does not exist" in err


def test_wrong_output_suffix(tmp_path, capsys):
    code, _, err = run_cli(capsys, "simulate", "--json", str(tmp_path / "o.txt"))
    assert code == 2 and "must end in .json" in err


def test_diverging_open_loop_is_a_clean_failure(capsys):
    # n = 0 with an enormous input stays finite; use a callable that returns nan instead
    def bad(t):
        return (math.nan, 1.0) if t > 0.1 else (0.0, 1.0)

    with pytest.raises(nt.SimulationError, match="stopped being finite"):
        nt.simulate(open_loop=bad, duration=0.5)


def test_internal_error_is_one_line_exit_1(monkeypatch, capsys):
    import ntrailer.cli as cli

    def broken(config, **kwargs):
        raise KeyError("boom")

    monkeypatch.setattr(cli, "simulate", broken)
    monkeypatch.delenv("NTRAILER_DEBUG", raising=False)
    assert main(["simulate", "--duration", "0.1"]) == 1
    err = capsys.readouterr().err
    assert "internal error (KeyError" in err and err.count("\n") == 1


def test_unwritable_output_is_one_line_and_leaves_no_file(tmp_path, capsys):
    target = tmp_path / "taken.json"
    target.mkdir()  # a folder stands where the file should go: refused before the run
    assert main(["simulate", "--duration", "0.1", "--json", str(target), "-q"]) == 2
    err = capsys.readouterr().err
    assert "is a folder" in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken.json"]


def test_input_error_is_a_value_error():
    assert issubclass(nt.InputError, ValueError)
    with pytest.raises(nt.InputError, match="dt = -1 s must be > 0"):
        RunConfig(dt=-1)


def test_simulate_json_keeps_2000_rows_by_default_and_every_sample_when_asked(tmp_path, capsys):
    """The first command's JSON: ~1 MB for 20 s at 1 kHz; the summary from every sample."""
    default, full = tmp_path / "default.json", tmp_path / "full.json"
    assert main(["simulate", "--json", str(default)]) == 0
    said = capsys.readouterr().out
    assert f"{default}: every 10th sample (2001 rows)" in said
    assert main(["simulate", "-q", "--json", str(full), "--record-stride", "1"]) == 0
    a, b = json.loads(default.read_text()), json.loads(full.read_text())
    assert (a["record_stride"], len(a["t"])) == (10, 2001)
    assert (b["record_stride"], len(b["t"])) == (1, 20001)
    assert a["summary"] == b["summary"]
    assert a["state"] == b["state"][::10]  # the same rows, every 10th (20 000 is a multiple)
    assert default.stat().st_size < 1.2e6 < 9e6 < full.stat().st_size
