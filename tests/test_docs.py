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
        "[-0.070779, -7.5] park 56",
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
    quotes = ("[-0.070779, -7.5] park 56", "2004.1 mm", "5.6 mm", "t = 0.042 s", "5.06", "3.203")
    for quoted in quotes:
        assert quoted in text  # the page's prose and comments quote what its code prints


# --- the documentation site (mkdocs.yml, sitegen/, docs/site.md) --------------------------

SITE_PAGES = ["README.md", *sorted(f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md"))]

# every Python block of the site's pages (page, block index) and the test that runs it
RUN_ELSEWHERE = {
    ("README.md", 0): "tests/test_docs.py::test_the_readme_python_section_runs",
    ("README.md", 1): "tests/test_docs.py::test_the_readme_python_section_runs",
    **{
        ("docs/controller.md", i): "tests/test_docs.py::test_the_controller_page_runs_and_"
        "prints_what_it_says"
        for i in range(5)
    },
    ("docs/dock.md", 0): "tests/test_dock.py::test_the_dock_page_commands_run_and_its_python_"
    "reads_their_outputs",
    ("docs/gym.md", 0): "tests/test_envs.py::test_the_gym_page_runs_and_prints_what_it_says",
    ("docs/gym.md", 2): "tests/test_envs_mpc.py::test_the_gym_pages_mpc_example_prints_what_it_"
    "says",
}
RUN_HERE = {  # run by test_a_site_python_block_runs below
    ("README.md", 2): "gymnasium",
    ("docs/gym.md", 1): "gymnasium",
    ("docs/gym.md", 3): "stable_baselines3",
    ("docs/result-schema.md", 0): None,
    ("docs/result-schema.md", 1): None,
    ("docs/ros.md", 0): "rosbags",
    ("docs/faults.md", 0): None,
}


def _site_blocks():
    return {
        (page, i): block
        for page in SITE_PAGES
        for i, block in enumerate(_python_blocks(ROOT / page))
    }


def test_every_python_block_of_the_site_is_run_by_a_test():
    blocks = set(_site_blocks())
    assert blocks == set(RUN_ELSEWHERE) | set(RUN_HERE), (
        "a Python block of the site is run by no test (or a listed one is gone): "
        f"{sorted(blocks ^ (set(RUN_ELSEWHERE) | set(RUN_HERE)))}"
    )
    for where in set(RUN_ELSEWHERE.values()):
        path, name = where.split("::")
        assert f"def {name}(" in (ROOT / path).read_text(encoding="utf-8"), where


@pytest.mark.parametrize("where", sorted(RUN_HERE), ids=lambda w: f"{w[0]}-{w[1]}")
def test_a_site_python_block_runs(where, tmp_path, monkeypatch, capsys):
    page, index = where
    needs = RUN_HERE[where]
    if needs is not None:
        pytest.importorskip(needs)
    block = _site_blocks()[where]
    monkeypatch.chdir(tmp_path)
    if page == "docs/result-schema.md":  # the files it reads, as the page's commands write
        from ntrailer.io.npz import write_npz

        r = nt.simulate(duration=0.5)
        write_npz(r, tmp_path / "run.npz")
        r.to_json(tmp_path / "x.json")
    if page == "docs/gym.md":  # a few steps of the training it shows, not 200 000
        block = block.replace("total_timesteps=200_000", "total_timesteps=200")
    if page == "docs/faults.md":  # its last line shows the refusal of a time going back
        with pytest.raises(nt.InputError, match="is not after the last step"):
            exec(compile(block, page, "exec"), {})
    else:
        exec(compile(block, page, "exec"), {})
    out = capsys.readouterr().out
    if page == "docs/faults.md":
        lines = out.splitlines()
        assert lines[0] == "predicted 0.001"
        assert eval(lines[1]) == {  # the dict the page prints in its comment
            "predicted_samples": 2,
            "predicted_time": 0.002,
            "rejected_samples": 0,
            "dropouts": 1,
            "controlled_stops": 0,
        }
    if where == ("docs/gym.md", 1):  # the faults' example prints what its comment says
        assert out.splitlines() == ["True 1"] and "# True 1" in block
    if page == "docs/ros.md":
        assert out.splitlines() == ["2001 2000 3", "2000000000 unit_3", "True True"]
        assert all(f"# {line}" in block for line in out.splitlines())


def _gallery():
    import sys

    sys.path.insert(0, str(ROOT / "sitegen"))
    import gallery

    return gallery


GALLERY_SLOW = ("sweep", "reproduce")


def _gallery_sections():
    g = _gallery()
    return g.sections((ROOT / "docs" / "gallery.md").read_text(encoding="utf-8"))


@pytest.mark.parametrize(
    "title",
    [
        pytest.param(t, marks=pytest.mark.slow) if any(w in t for w in GALLERY_SLOW) else t
        for t, _, _ in _gallery_sections()
    ],
)
def test_the_gallery_commands_draw_their_figures(title, tmp_path, capsys):
    if "replay" in title:
        pytest.importorskip("rosbags")
    (section,) = [s for s in _gallery_sections() if s[0] == title]
    _, commands, figures = section
    assert commands and figures
    _gallery().run_section(commands, tmp_path)
    for fig in figures:
        data = (tmp_path / fig).read_bytes()
        assert data[:4] in (b"\x89PNG", b"GIF8"), fig  # a PNG or a GIF, written whole
        assert (ROOT / "docs" / "gallery" / fig).is_file(), f"run sitegen/gallery.py: {fig}"


def _hooks():
    import sys

    pytest.importorskip("mkdocs")
    sys.path.insert(0, str(ROOT / "sitegen"))
    import hooks

    return hooks


def test_the_site_lists_every_page_and_the_cli_reference_every_flag():
    import argparse

    from ntrailer.cli import build_parser

    hooks = _hooks()
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    pages = re.findall(r":\s+([\w.-]+\.md)\s*$", nav, re.M)
    listed = [{"x": [p]} for p in pages]
    # every page is on the site: in the nav, or added under "More" by the hook
    assert set(pages) | set(hooks.unlisted_pages(listed)) == {
        *hooks.GENERATED,
        *(p[5:] for p in SITE_PAGES[1:]),
    }
    assert all(p in hooks.GENERATED or (ROOT / "docs" / p).is_file() for p in pages)
    assert hooks.nav_pages([{"A": "a.md"}, {"B": [{"C": "c.md"}, "d.md"]}]) == [
        "a.md",
        "c.md",
        "d.md",
    ]
    cli = hooks.cli_page()
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for name, parser in sub.choices.items():
        assert f"## `ntrailer {name}`" in cli
        for action in parser._actions:
            for flag in action.option_strings:
                assert flag in cli, (name, flag)
    api = hooks.api_page()
    public = [n for n, v in vars(nt).items() if not n.startswith("_") and n != "annotations"]
    for name in public:
        if callable(vars(nt)[name]) or name == "physics":
            obj = vars(nt)[name]
            where = obj.__name__ if name == "physics" else f"{obj.__module__}.{obj.__qualname__}"
            assert f"## `nt.{name}`\n\n::: {where}\n" in api, name


def test_site_links_to_repository_files_become_code_and_docs_links_site_links():
    hooks = _hooks()
    text = hooks.index_page()
    assert "[docs/limits.md](docs/limits.md)" in text

    class Page:
        class file:
            src_uri = "index.md"

    out = hooks.on_page_markdown(text, Page, {}, None)
    assert "[docs/limits.md](limits.md)" in out and "](docs/" not in out
    assert "`examples/run.toml`" in out and "](examples/" not in out

    class Follow:
        class file:
            src_uri = "follow.md"

    md = "[a](../examples/paths/README.md), [b](../README.md#python), [c](dock.md#reproduce)"
    assert hooks.on_page_markdown(md, Follow, {}, None) == (
        "`a`, [b](index.md#python), [c](dock.md#reproduce)"
    )
    fenced = "```sh\n[x](../examples/a.csv)\n```"
    assert hooks.on_page_markdown(fenced, Follow, {}, None) == fenced


@pytest.mark.slow
def test_the_site_builds_strictly_and_its_search_finds_every_flag(tmp_path):
    import json
    import subprocess
    import sys

    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    site = tmp_path / "site"
    done = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"},  # Material's banner
    )
    assert done.returncode == 0, done.stderr[-3000:]
    assert "WARNING -" not in done.stderr, done.stderr[-3000:]
    index = json.loads((site / "search" / "search_index.json").read_text(encoding="utf-8"))
    text = " ".join(d["text"] + " " + d["title"] for d in index["docs"])
    from ntrailer.cli import build_parser

    for action in build_parser()._subparsers._group_actions[0].choices["simulate"]._actions:
        for flag in action.option_strings:
            assert flag in text, flag


def test_sphinx_roles_of_docstrings_show_as_the_code_they_name():
    hooks = _hooks()
    html = (
        "from a :class:<code>~ntrailer.model.vehicle.Vehicle</code>, "
        ":func:<code>default_initial &lt;ntrailer.config.run.default_initial&gt;</code> and "
        ":meth:<code>MujocoPlant.true_slip</code>"
    )
    assert hooks.on_page_content(html, None, {}, None) == (
        "from a <code>Vehicle</code>, <code>default_initial</code> and "
        "<code>MujocoPlant.true_slip</code>"
    )
