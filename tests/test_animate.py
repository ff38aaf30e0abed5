"""`ntrailer animate`: frames, the GIF and MP4 writers, and outputs that appear whole."""

import numpy as np
import pytest
from PIL import Image

import ntrailer as nt
from ntrailer.cli import main
from ntrailer.viz import animate as animate_module
from ntrailer.viz.animate import animate, frame_indices


def test_animation_frame_count_and_from_json(tmp_path, capsys):
    r = nt.simulate(duration=1.0)
    idx = frame_indices(r, fps=10)  # real time: every 100th sample
    assert idx == list(range(0, 1001, 100))
    gif = tmp_path / "run.gif"
    assert animate(r, gif, fps=10, progress=False) == len(idx)
    with Image.open(gif) as im:
        assert im.n_frames == len(idx)
        assert im.size == (640, 520)
    # through the CLI, from a saved result, with a stride that does not divide K
    js = tmp_path / "r.json"
    r.to_json(js)
    gif2 = tmp_path / "run2.gif"
    assert main(["animate", "--from", str(js), "--out", str(gif2), "--stride", "300", "-q"]) == 0
    with Image.open(gif2) as im:
        assert im.n_frames == 5  # samples 0, 300, 600, 900 and the last, 1000
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize(
    "flags, message",
    [
        (["--out", "x.avi"], "use a .gif or .mp4"),
        (["--out", "x.gif", "--fps", "0"], "fps = 0.0 must be > 0"),
        (["--out", "x.gif", "--stride", "0"], "--stride '0' must be >= 1"),
        (["--out", "x.gif", "--from", "missing.json"], "does not exist"),
        (["--out", "x.gif", "--dt", "-1"], "dt = -1 s must be > 0"),
    ],
)
def test_bad_animate_input(tmp_path, capsys, monkeypatch, flags, message):
    monkeypatch.chdir(tmp_path)
    assert main(["animate", *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_mp4_without_ffmpeg_names_the_program(tmp_path, capsys, monkeypatch):
    import shutil

    monkeypatch.setattr(shutil, "which", lambda name: None)
    assert main(["animate", "--duration", "0.1", "--out", str(tmp_path / "x.mp4")]) == 2
    assert "needs the program 'ffmpeg'" in capsys.readouterr().err


def test_a_failed_render_leaves_no_file(tmp_path, monkeypatch):
    r = nt.simulate(duration=0.5)
    drawn = []
    real = animate_module.draw_vehicle

    def fails_on_the_third_frame(*args, **kwargs):
        drawn.append(1)
        if len(drawn) == 3:
            raise RuntimeError("renderer died")
        return real(*args, **kwargs)

    monkeypatch.setattr(animate_module, "draw_vehicle", fails_on_the_third_frame)
    with pytest.raises(RuntimeError, match="renderer died"):
        animate(r, tmp_path / "run.gif", fps=10, progress=False)
    assert list(tmp_path.iterdir()) == []
    # an older animation at the same path stays as it was
    (tmp_path / "run.gif").write_bytes(b"old")
    drawn.clear()
    with pytest.raises(RuntimeError):
        animate(r, tmp_path / "run.gif", fps=10, progress=False)
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]
    assert (tmp_path / "run.gif").read_bytes() == b"old"


def test_frames_of_every_stride_end_on_the_last_sample():
    r = nt.simulate(duration=0.1)
    for stride in (1, 7, 33, 100, 1000):
        idx = frame_indices(r, fps=25, stride=stride)
        assert idx[0] == 0 and idx[-1] == 100
        assert np.all(np.diff(idx)[:-1] == stride) and 0 < idx[-1] - idx[-2] <= stride


def test_an_animation_of_a_jackknife_says_so_from_the_frame_it_happens():
    from ntrailer.model.vehicle import positions
    from ntrailer.viz.animate import frame_text, jackknife_at

    r = nt.simulate(initial=(-1.0, 1.0, 0.0, 0.0, 0.0, 0.0), duration=2.0)
    j = r.summary["jackknife"]
    # the joint angle measured from the states passes beta_max at the reported time
    beta = np.abs(r.joint_angles[:, j["joint"] - 1])
    first = int(np.argmax(beta > r.config["beta_max"][j["joint"] - 1]))
    assert r.t[first] == pytest.approx(j["time"], abs=1.5 * r.config["dt"])
    for k in frame_indices(r, fps=10):
        text = frame_text(r, k)
        ring = jackknife_at(r, k)
        if r.t[k] < j["time"]:
            assert "JACKKNIFE" not in text and ring is None
        else:
            assert f"JACKKNIFE: joint {j['joint']} passed beta_max at {j['time']:.2f} s" in text
            hitch = positions(r.state[k], r.vehicle)[1][j["joint"] - 1]
            assert ring == pytest.approx(tuple(hitch), abs=1e-12)
    calm = nt.simulate(duration=2.0)
    assert not any("JACKKNIFE" in frame_text(calm, k) for k in frame_indices(calm, fps=10))
