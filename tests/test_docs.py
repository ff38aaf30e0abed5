"""What the README claims of the API holds, and the tracked text holds no stray bytes."""

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ntrailer as nt

ROOT = Path(__file__).resolve().parents[1]
VEH = nt.Vehicle.uniform(3, L=[0.3, 0.4, 0.5], Lh=[0.2, -0.1, 0.3])
RNG = np.random.default_rng(9)
BATCH = (2, 3)


def _q(shape=BATCH):
    return RNG.normal(size=(*shape, VEH.n + 3))


def _v(shape=BATCH):
    return RNG.normal(size=(*shape, 2))


# name -> batched arguments; each function is also called on every sample alone
BATCHED = {
    "state_derivative": lambda: (_q(), _v(), VEH, _v()),
    "forward_chain": lambda: (_q(), _v(), VEH),
    "inverse_chain": lambda: (_q(), _v(), VEH),
    "positions": lambda: (_q(), VEH),
    "lyapunov": lambda: (RNG.normal(size=BATCH), RNG.normal(size=BATCH)),
}


def _readme_sentence(phrase):
    text = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    (sentence,) = [s for s in re.split(r"(?<=[.;])\s", text) if phrase in s]
    return sentence


def _sample(args, idx):
    return tuple(a[idx] if isinstance(a, np.ndarray) else a for a in args)


def test_readme_batch_shape_claim_holds():
    claimed = re.findall(r"`nt\.(\w+)`", _readme_sentence("any batch shape"))
    assert claimed, "the README names the functions that take any batch shape"
    for name in claimed:
        assert name in BATCHED, f"README claims nt.{name} takes any batch shape; test it here"
        fn = getattr(nt, name)
        args = BATCHED[name]()
        out = fn(*args)
        outs = out if isinstance(out, tuple) else (out,)
        for idx in np.ndindex(*BATCH):
            one = fn(*_sample(args, idx))
            ones = one if isinstance(one, tuple) else (one,)
            for batched, alone in zip(outs, ones):
                assert np.shape(batched)[: len(BATCH)] == BATCH, name
                np.testing.assert_allclose(batched[idx], alone, rtol=1e-12, err_msg=name)


def test_readme_scalar_claim_holds():
    named = re.findall(r"`nt\.(\w+)`", _readme_sentence("are scalar"))
    assert set(named) == {"paper_law", "goal_frame", "wrap_angle"}
    assert isinstance(nt.wrap_angle(7.0), float)
    assert all(isinstance(v, float) for v in nt.goal_frame(1.0, 2.0, 0.3, (0.5, 0.5, 0.1)))
    assert all(isinstance(v, float) for v in nt.paper_law(1.0, 0.5, 0.2))


def _tracked_text():
    try:
        done = subprocess.run(
            ["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True, check=True
        )
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("needs a git checkout, to know the tracked files")
    names = [n.decode() for n in done.stdout.split(b"\0") if n]
    text = (".py", ".md", ".toml", ".txt", ".cfg", ".ini", ".json", ".yml", ".yaml")
    return [ROOT / n for n in names if n.endswith(text) or n.startswith(".ci/")]


def test_tracked_text_has_no_control_bytes():
    bad = re.compile(rb"[\x00-\x08\x0b-\x1f\x7f]")  # all but tab and newline
    found = []
    for path in _tracked_text():
        for lineno, line in enumerate(path.read_bytes().split(b"\n"), start=1):
            m = bad.search(line)
            if m:
                found.append(f"{path.relative_to(ROOT)}:{lineno}: byte {m.group()!r}")
    assert found == []


def _python_blocks(path, after=None):
    text = path.read_text(encoding="utf-8")
    if after is not None:
        text = text[text.index(after) :]
    return re.findall(r"```python\n(.*?)```", text, re.S)


def test_the_readme_python_section_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # it writes run.json and run.png
    blocks = _python_blocks(ROOT / "README.md", after="## Python")
    assert len(blocks) >= 2
    ns = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), ns)
    assert (tmp_path / "run.json").is_file() and (tmp_path / "run.png").is_file()
    ctrl = ns["ctrl"]
    assert ctrl.phase == "park" and ctrl.config.limits.u_max == 1.0
    # the README's hand loop is simulate(), and the replayed log is the run it replays
    np.testing.assert_array_equal(ns["vehicle"].state(), nt.simulate(ctrl.config).state[-1])
    assert ns["log"].summary == ns["r3"].summary


def test_the_controller_page_runs_and_prints_what_it_says(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    ns = {}
    for block in _python_blocks(ROOT / "docs" / "controller.md"):
        exec(compile(block, "docs/controller.md", "exec"), ns)
    out = capsys.readouterr().out.splitlines()
    assert out[:6] == [
        "park (0.0, 0.0)",
        "[-0.070779, -7.5] park 55",
        "5.6 mm from the goal",
        "left the 100 m box at t = 0.042 s",  # the measurement gate open
        "2004.1 mm from the goal",  # the gate stopped the runaway (docs/faults.md)
        "5.06 mm from the goal after 20 s",
    ]
    out = out[:4] + out[5:]
    assert out[5].startswith("{'time': 0.137, 'joint': 2, 'angle': -1.58") and out[5].endswith(
        " 3.203"
    )
    text = " ".join((ROOT / "docs" / "controller.md").read_text(encoding="utf-8").split())
    quotes = ("[-0.070779, -7.5] park 55", "2004.1 mm", "5.6 mm", "t = 0.042 s", "5.06", "3.203")
    for quoted in quotes:
        assert quoted in text  # the page's prose and comments quote what its code prints
