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
