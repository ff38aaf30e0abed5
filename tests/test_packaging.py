"""pyproject.toml: what a real (non-editable) install gets."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _tracked(*paths):
    try:
        done = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "-z", "--", *paths],
            capture_output=True,
            text=True,
            check=True,
        )
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("needs a git checkout, to know the tracked files")
    return [p for p in done.stdout.split("\0") if p]


@pytest.mark.wheel
def test_the_wheel_ships_every_package_file_and_its_presets_work(tmp_path):
    # build from a copy of the tracked files: the source tree is left alone, and an
    # untracked file lying in it cannot stand in for a missing package-data pattern
    files = _tracked("pyproject.toml", "README.md", "src")
    copy = tmp_path / "tree"
    for rel in files:
        (copy / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, copy / rel)
    dist = tmp_path / "dist"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(copy)],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert build.returncode == 0, build.stdout + build.stderr
    (wheel,) = dist.glob("ntrailer-*.whl")
    with zipfile.ZipFile(wheel) as z:
        shipped = set(z.namelist())
    package = [p.removeprefix("src/") for p in files if p.startswith("src/ntrailer/")]
    data = [p for p in package if p.startswith("ntrailer/data/")]
    assert "ntrailer/data/presets/agv.toml" in data  # the files the bug left out
    assert "ntrailer/data/yards/loading_dock.toml" in data
    assert [p for p in data if p not in shipped] == []
    assert [p for p in package if p not in shipped] == []

    # installed from the wheel alone (no source tree on the path), the presets load
    site = tmp_path / "site"
    install = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "-t", str(site), str(wheel)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert install.returncode == 0, install.stdout + install.stderr
    code = (
        "import sys, ntrailer\n"
        f"assert ntrailer.__file__.startswith({str(site)!r}), ntrailer.__file__\n"
        "from ntrailer.cli import main\n"
        "sys.exit(main(['presets']))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert run.returncode == 0, run.stderr
    names = [line.split()[0] for line in run.stdout.splitlines()]
    assert names == sorted(p.stem for p in (ROOT / "src/ntrailer/data/presets").glob("*.toml"))
    # and so do the shipped yards (issue 23), each a valid run
    code = code.replace("main(['presets'])", "main(['yards'])")
    code = code.replace("from ntrailer.cli import main\n", "from ntrailer.cli import main\n"
                        "from ntrailer.config.yards import list_yards, load_yard\n"
                        "[load_yard(y) for y in list_yards()]\n")  # fmt: skip
    run = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path
    )
    assert run.returncode == 0, run.stderr
    names = [line.split()[0] for line in run.stdout.splitlines() if not line.startswith(" ")]
    assert names == sorted(p.stem for p in (ROOT / "src/ntrailer/data/yards").glob("*.toml"))


def test_every_module_imports_without_the_optional_extras():
    # pytest imports every module of src/ntrailer to collect its doctests: a module
    # that needed dask (or mujoco) at import time would break the collection for users
    # without it
    code = (
        "import importlib, pkgutil, sys\n"
        "for name in ('dask', 'distributed', 'mujoco', 'rosbags', 'mcap', 'mkdocs'):\n"
        "    sys.modules[name] = None  # importing it raises ImportError\n"
        "import ntrailer\n"
        "names = [m.name for m in pkgutil.walk_packages(ntrailer.__path__, 'ntrailer.')]\n"
        "for name in names:\n"
        "    importlib.import_module(name)\n"
        "print(len(names))\n"
    )
    src = str(ROOT / "src")
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [src, os.environ.get("PYTHONPATH")])),
    }
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert run.returncode == 0, run.stderr
    assert int(run.stdout) >= 15
