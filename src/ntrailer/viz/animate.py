"""Animate a run: the articulated vehicle moving, the traces of its axles, the goal, the time.

Reads a :class:`~ntrailer.io.result.Result` and never simulates. The static parts
(axes, ticks, legend, goal) are drawn once; each frame restores that background
and draws only the moving artists (blitting), about ten times faster than redrawing
the figure. Frames go to a GIF with Pillow (a dependency of matplotlib), with one
palette for all frames, or to an MP4 through ffmpeg when that program is on the
PATH. The output appears only when complete (a temporary file, then a rename).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import InputError
from ..io.files import atomic_path
from ..io.result import Result
from .plot import (
    PHASE_LABELS,
    draw_goal,
    draw_patches,
    draw_vehicle,
    length_scale,
    new_figure,
    phase_at,
    phase_color,
    run_title,
)

FloatArray = NDArray[np.float64]

__all__ = ["MAX_FPS", "MIN_FPS", "animate", "check_dpi", "check_fps", "frame_indices"]

MIN_FPS = 0.1
"""The lowest frame rate (one frame every 10 s)."""
MAX_FPS = 60.0
"""The highest frame rate (GIF viewers slow down faster ones)."""


def check_fps(fps: float) -> float:
    """Refuse a frame rate outside ``MIN_FPS .. MAX_FPS`` (nan and inf included).

    Parameters
    ----------
    fps : float

    Returns
    -------
    float

    Raises
    ------
    InputError
    """
    if not fps > 0:
        raise InputError(f"fps = {fps} must be > 0")
    if not MIN_FPS <= fps <= MAX_FPS:
        raise InputError(f"fps = {fps} must be from {MIN_FPS:g} to {MAX_FPS:g}")
    return float(fps)


def check_dpi(dpi: int) -> int:
    """Refuse a resolution outside 10 .. 600 dots per inch.

    Parameters
    ----------
    dpi : int

    Returns
    -------
    int

    Raises
    ------
    InputError
    """
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not 10 <= dpi <= 600:
        raise InputError(f"dpi = {dpi!r} must be an integer from 10 to 600")
    return dpi


def frame_indices(result: Result, fps: float, stride: int | None = None) -> list[int]:
    """The rows of ``result`` drawn: every ``stride``-th, and the last one.

    The default stride plays the run in real time at ``fps`` frames per second. The
    stride counts the result's rows, its recorded samples: with a record stride ``R``
    a row is ``R`` samples (``R·dt`` seconds) apart.
    """
    check_fps(fps)
    dt = float(result.config["dt"]) * result.record_stride
    if stride is None:
        stride = max(1, round(1.0 / (fps * dt)))
    if isinstance(stride, bool) or not isinstance(stride, int) or stride < 1:
        raise InputError(f"stride = {stride!r} must be an integer >= 1")
    last = len(result.t) - 1
    idx = list(range(0, last + 1, stride))
    if idx[-1] != last:
        idx.append(last)
    return idx


class _GifSink:
    """Collects RGBA frames and writes one GIF with a palette shared by all frames."""

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        self.path, self.fps = path, fps
        self.frames: list[Any] = []
        self.palette: Any = None

    def __enter__(self) -> _GifSink:
        return self

    def add(self, rgba: np.ndarray) -> None:
        from PIL import Image

        im = Image.fromarray(rgba[..., :3])
        if self.palette is None:
            self.palette = im.quantize(colors=255, method=Image.Quantize.MEDIANCUT)
        self.frames.append(im.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def __exit__(self, kind: Any, *rest: Any) -> None:
        if kind is None and self.frames:
            self.frames[0].save(
                self.path,
                format="GIF",
                save_all=True,
                append_images=self.frames[1:],
                duration=round(1000.0 / self.fps),
                loop=0,
                optimize=False,
            )


class _FfmpegSink:
    """Pipes raw RGBA frames to ffmpeg, which encodes H.264 into an MP4."""

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        import subprocess

        w, h = size
        self.proc = subprocess.Popen(
            [
                "ffmpeg",
                "-y",
                "-loglevel",
                "error",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgba",
                "-s",
                f"{w}x{h}",
                "-r",
                f"{fps:g}",
                "-i",
                "-",
                "-vf",
                "pad=ceil(iw/2)*2:ceil(ih/2)*2",
                "-pix_fmt",
                "yuv420p",
                "-f",
                "mp4",
                str(path),
            ],
            stdin=subprocess.PIPE,
        )

    def __enter__(self) -> _FfmpegSink:
        return self

    def add(self, rgba: np.ndarray) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(np.ascontiguousarray(rgba).tobytes())

    def __exit__(self, kind: Any, *rest: Any) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        if self.proc.wait() != 0 and kind is None:
            raise InputError(f"ffmpeg failed with exit status {self.proc.returncode}")


def _writer(path: Path, fps: float) -> Any:
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return _GifSink
    if suffix == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise InputError(
                f"writing {str(path)!r} needs the program 'ffmpeg', which is not on the PATH; "
                "install it or write a .gif instead"
            )
        return _FfmpegSink
    raise InputError(f"--out {str(path)!r}: use a .gif or .mp4 file name")


def frame_text(result: Result, k: int, errors: Any = None, clearances: Any = None) -> str:
    """The text box of frame ``k``: time, distance, clearance, phase, docked, a jackknife.

    In a yard (``clearances``: :attr:`Result.clearances`), the least clearance of the
    frame, and ``COLLISION`` where it is zero.

    From the first frame at or after the jackknife time (``summary["jackknife"]``) on,
    the box says ``JACKKNIFE: joint i passed beta_max at t s`` (and the animation rings
    that joint's hitch in red).
    """
    e = result.errors if errors is None else errors
    dist = float(np.hypot(e[k, 0], e[k, 1]))
    text = f"t = {result.t[k]:6.2f} s   |error| = {dist:.3f} m"
    if clearances is not None and np.isfinite(clearances[k, 0]):
        c = clearances[k, 0]
        text += f"   clearance {c:.3f} m" + (" COLLISION" if c <= 0.0 else "")
    if len(result.phases) > 1:
        phase = phase_at(result, k)
        text += f"\nphase: {PHASE_LABELS.get(phase, phase)}"
    dock_time = result.summary.get("dock_time") if result.config.get("strategy") == "dock" else None
    if dock_time is not None and result.t[k] >= dock_time - 1e-12:
        text += f"   DOCKED at {dock_time:.2f} s"
    j = result.summary.get("jackknife") if result.summary else None
    if j and result.t[k] >= float(j["time"]) - 1e-12:
        text += f"\nJACKKNIFE: joint {j['joint']} passed beta_max at {float(j['time']):.2f} s"
    return text


def jackknife_at(result: Result, k: int, hitches: Any = None) -> tuple[float, float] | None:
    """The hitch of the joint that jackknifed, at frame ``k`` if it is at or after it."""
    j = result.summary.get("jackknife") if result.summary else None
    if not j or result.t[k] < float(j["time"]) - 1e-12:
        return None
    hitch = (result.hitches if hitches is None else hitches)[k, int(j["joint"]) - 1]
    return float(hitch[0]), float(hitch[1])


def animate(
    result: Result,
    out: str | Path,
    fps: float = 25.0,
    stride: int | None = None,
    dpi: int = 80,
    progress: bool = True,
) -> int:
    """Write an animation of ``result`` to ``out`` (``.gif`` or ``.mp4``).

    Parameters
    ----------
    result : Result
    out : path
        Ends in ``.gif`` or ``.mp4`` (needs ffmpeg).
    fps : float
        Frames per second of the file.
    stride : int, optional
        Recorded samples (rows of ``result``) between frames; default real-time
        playback (see :func:`frame_indices`).
    dpi : int
        Resolution of the 8 x 6.5 inch frames.
    progress : bool
        Show a progress bar while rendering.

    Returns
    -------
    int
        The number of frames written.
    """
    from tqdm import tqdm

    out = Path(out)
    check_fps(fps)
    check_dpi(dpi)
    writer = _writer(out, fps)
    folder = out.parent if str(out.parent) else Path(".")
    if not folder.is_dir():  # before any rendering
        raise InputError(f"cannot write {str(out)!r}: folder {str(folder)!r} does not exist")
    frames = frame_indices(result, fps, stride)
    veh = result.vehicle
    axles = result.axles
    scale = length_scale(veh)
    pad = 1.2 * scale + 0.1
    lo = np.minimum(axles.reshape(-1, 2).min(axis=0), result.goal[:2]) - pad
    hi = np.maximum(axles.reshape(-1, 2).max(axis=0), result.goal[:2]) + pad
    yard = result.yard
    if yard is not None and yard.bounds is not None:  # the whole yard in view
        x0, x1, y0, y1 = yard.bounds
        margin = 0.03 * max(x1 - x0, y1 - y0)
        lo = np.minimum(lo, (x0 - margin, y0 - margin))
        hi = np.maximum(hi, (x1 + margin, y1 + margin))

    fig = new_figure(8.0, 6.5, layout=None)
    ax = fig.add_axes((0.1, 0.09, 0.87, 0.84))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.set_title(run_title(result), fontsize=9 if result.plant != "kinematic" else 11)
    draw_patches(ax, result)
    draw_goal(ax, result.goal, 0.6 * scale + 0.05)
    clearances = None
    if yard is not None:  # obstacles and walls in the background, footprints per frame
        from .yardplot import draw_footprints, draw_yard

        draw_yard(ax, yard, zorder=1.5)
        clearances = result.clearances
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    traces = [
        ax.plot(
            [],
            [],
            color=cmap(0.85 * i / max(veh.n, 1)),
            lw=1.6 if i == veh.n else 0.9,
            label="tractor P_0"
            if i == 0
            else (f"trailer {i}" + (" (controlled)" if i == veh.n else "")),
        )[0]
        for i in range(veh.n + 1)
    ]
    handles, _ = ax.get_legend_handles_labels()
    phased = len(result.phases) > 1
    if phased:  # the vehicle's colour says the phase (and puts it in the GIF's palette)
        from matplotlib.patches import Patch

        names = list(dict.fromkeys(str(p["name"]) for p in result.phases))
        handles += [
            Patch(
                facecolor=phase_color(name),
                edgecolor="black",
                alpha=0.85,
                label=PHASE_LABELS.get(name, name),
            )
            for name in names
        ]
    ax.legend(handles=handles, loc="upper right", fontsize=8)
    clock = ax.text(
        0.02,
        0.97,
        "",
        transform=ax.transAxes,
        va="top",
        fontsize=10,
        bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "none"},
    )
    (ring,) = ax.plot([], [], "o", ms=14, mfc="none", mec="crimson", mew=2.0, zorder=9)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    fig.dpi = dpi
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    errors = result.errors
    hitches = result.hitches
    bar = tqdm(total=len(frames), desc="rendering", unit="frame", disable=not progress)
    try:
        with atomic_path(out) as tmp, writer(tmp, canvas.get_width_height(), fps) as sink:
            for k in frames:
                canvas.restore_region(background)
                phase = phase_at(result, k)
                color = phase_color(phase) if phased else "tab:orange"
                artists = draw_vehicle(ax, result.state[k], veh, color=color, alpha=0.85)
                if clearances is not None:
                    artists.append(draw_footprints(ax, result.state[k], veh, result.footprint))
                for i, line in enumerate(traces):
                    line.set_data(axles[: k + 1, i, 0], axles[: k + 1, i, 1])
                text = frame_text(result, k, errors, clearances)
                jack = jackknife_at(result, k, hitches)
                clock.set_text(text)
                clock.set_color("crimson" if jack else (color if phased else "black"))
                if jack is not None:  # the joint that folded, ringed from its frame on
                    ring.set_data([jack[0]], [jack[1]])
                for artist in (*traces, *artists, clock, ring):
                    ax.draw_artist(artist)
                sink.add(np.asarray(canvas.buffer_rgba()))
                for artist in artists:
                    artist.remove()
                bar.update()
    finally:
        bar.close()
    return len(frames)
