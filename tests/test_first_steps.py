"""A newcomer's first steps: "did you mean", one-line missing extras, the README's path."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import ntrailer as nt
from ntrailer.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    "argv, suggestion",
    [
        (["simulate", "--duraton", "3"], "(did you mean --duration?)"),
        (["simulate", "--duraton=3"], "(did you mean --duration?)"),
        (["sweep", "--out", "x", "--gird", "x=0:1:2"], "(did you mean --grid?)"),
        (["animate", "--out", "a.gif", "--fsp", "5"], "(did you mean --fps?)"),
    ],
)
def test_a_mistyped_flag_gets_a_did_you_mean(argv, suggestion, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unrecognized arguments" in err and suggestion in err
    assert list(tmp_path.iterdir()) == []


def test_a_flag_of_another_command_or_nothing_close_gets_no_guess(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "--zzzzzz", "1"])
    assert "did you mean" not in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["presets", "--grid", "x=1"])  # a sweep flag: presets has nothing close
    assert "did you mean" not in capsys.readouterr().err


def test_a_mistyped_toml_key_gets_a_did_you_mean(tmp_path, capsys):
    path = tmp_path / "run.toml"
    path.write_text("duraton = 3\n", encoding="utf-8")
    assert main(["simulate", "--config", str(path), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "unknown key 'duraton' (did you mean 'duration'?)" in err


HIDDEN = """
import sys
sys.modules["gymnasium"] = None  # as if the extra gym were not installed
import ntrailer.envs
"""


def test_import_envs_without_gymnasium_is_one_line():
    out = subprocess.run(
        [sys.executable, "-c", HIDDEN], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 1
    assert out.stderr.splitlines() == [
        "MissingExtra: ntrailer.envs needs gymnasium: pip install 'ntrailer[gym]'"
    ]


def test_a_program_may_still_catch_the_missing_extra_and_other_errors_keep_their_traceback():
    code = HIDDEN.replace(
        "import ntrailer.envs",
        "try:\n    import ntrailer.envs\nexcept ImportError as exc:\n    print('without:', exc)\n"
        "1 / 0",
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert out.stdout.startswith("without: ntrailer.envs needs gymnasium")
    assert "Traceback" in out.stderr and "ZeroDivisionError" in out.stderr


def test_the_controller_loop_example_runs_as_the_readme_shows(tmp_path):
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "python examples/controller_loop.py --duration 5" in readme
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""),
    }
    out = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "controller_loop.py"), "--duration", "5"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
        env=env,
        check=True,
    )
    assert "final position error" in out.stdout
    assert list(tmp_path.iterdir()) == []  # no figure unless one is named


@pytest.mark.parametrize(
    "name, known, want",
    [
        ("bogus", ["bounds", "gains"], None),  # three edits: no typo of either
        ("gian", ["gains", "goal"], "gains"),
        ("initail", ["initial", "goal"], "initial"),  # two letters swapped: one edit
        ("--fsp", ["--fps", "--out"], "--fps"),
        ("strategyy", ["strategy", "estimator"], "strategy"),
    ],
)
def test_did_you_mean_suggests_typos_only(name, known, want):
    """difflib's nearest name is suggested only when a few edits away (issue 26)."""
    from ntrailer.errors import nearest_name

    assert nearest_name(name, known) == want


def test_a_controller_key_that_is_no_typo_gets_no_suggestion():
    with pytest.raises(nt.InputError) as e:
        nt.Controller(bogus=1)
    assert "unknown key 'bogus'" in str(e.value) and "did you mean" not in str(e.value)
