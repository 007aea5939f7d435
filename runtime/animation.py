"""A run as an animation (``auvrac plot RESULT --animate``): the vehicle's body axes moving
along its path in NED, with the reference, as a GIF (matplotlib's PillowWriter; Pillow
comes with matplotlib) or an MP4 (matplotlib's FFMpegWriter; needs ``ffmpeg`` on PATH)."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from auvrac.core.errors import BadInputError

from .result import Result
from .run_figures import body_to_ned, ned_axes

__all__ = ["animate", "ANIMATION_FORMATS"]

#: File suffix -> matplotlib writer name.
ANIMATION_FORMATS = {".gif": "pillow", ".mp4": "ffmpeg"}


def _writer(path: Path, fps: int):
    from matplotlib import animation

    kind = ANIMATION_FORMATS.get(path.suffix.lower())
    if kind is None:
        raise BadInputError(f"{path.name}: an animation is written as {' or '.join(ANIMATION_FORMATS)}",
                            "give a file name ending in .gif (or .mp4 with ffmpeg installed)")
    if kind == "ffmpeg" and shutil.which("ffmpeg") is None:
        raise BadInputError(f"{path.name}: MP4 needs ffmpeg, which is not on PATH",
                            "install ffmpeg (e.g. `apt-get install ffmpeg`), or write a .gif")
    return animation.PillowWriter(fps=fps) if kind == "pillow" else animation.FFMpegWriter(fps=fps)


def _frames(r: Result, seconds: float, fps: int) -> np.ndarray:
    """Sample indices of the frames: the run compressed into ``seconds`` of animation."""
    count = int(np.clip(round(seconds * fps), 2, max(r.t.size, 2)))
    return np.unique(np.linspace(0, r.t.size - 1, count).round().astype(int))


def _scene(r: Result, title: str):
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(6, 5.5))            # a fixed layout: each frame is drawn once, not laid out
    fig.subplots_adjust(left=0.02, right=0.92, bottom=0.05, top=0.95)
    ax = fig.add_subplot(projection="3d")
    eta, ref = r["eta"], r["eta_des"]
    ax.plot(ref[1], ref[0], -ref[2], "k--", lw=1, label="reference")
    ax.plot([], [], [], lw=1.5, label="vehicle")            # its line is drawn frame by frame
    span = ned_axes(ax, eta, ref)
    ax.set_title(f"{title}; body x, y, z in red, green, blue", fontsize=9)
    ax.legend(fontsize=8, loc="upper left")
    return fig, ax, span


def animate(r: Result, path: str | Path, title: str | None = None, seconds: float = 6.0, fps: int = 10) -> Path:
    """Write the run as an animation, atomically.

    Parameters
    ----------
    r : Result
    path : path
        ``.gif`` or ``.mp4``.
    title : str, optional
        Default: the scenario's name.
    seconds : float
        Length of the animation, s (the run is sampled to fit, at most one frame per sample).
    fps : int
        Frames per second.

    Returns
    -------
    Path

    Raises
    ------
    BadInputError
        For another suffix, or MP4 without ffmpeg.
    """
    import tempfile

    import matplotlib.pyplot as plt

    from .build import atomic_write_bytes

    path = Path(path)
    writer = _writer(path, fps)
    if not (np.isfinite(seconds) and seconds > 0 and 1 <= fps <= 60):
        raise BadInputError(f"animation of {seconds} s at {fps} fps", "give seconds > 0 and 1 to 60 fps")
    title = title or r.metadata.get("scenario", {}).get("name", path.stem)
    fig, ax, span = _scene(r, title)
    eta = r["eta"]
    path_line = ax.lines[1]
    axes_lines = [ax.plot([], [], [], color=c, lw=2)[0] for c in ("r", "g", "b")]
    clock = ax.text2D(0.02, 0.02, "", transform=ax.transAxes, fontsize=8)

    def draw(k: int):
        path_line.set_data_3d(eta[1, :k + 1], eta[0, :k + 1], -eta[2, :k + 1])
        R = body_to_ned(*eta[3:, k])
        for axis, line in enumerate(axes_lines):
            tip = eta[:3, k] + R[:, axis] * span / 6
            line.set_data_3d([eta[1, k], tip[1]], [eta[0, k], tip[0]], [-eta[2, k], -tip[2]])
        clock.set_text(f"t = {r.t[k]:.1f} s")

    try:
        with tempfile.TemporaryDirectory() as tmp:              # the writers want a file name
            scratch = Path(tmp) / f"animation{path.suffix.lower()}"
            with writer.saving(fig, str(scratch), dpi=80):
                for k in _frames(r, seconds, fps):
                    draw(int(k))
                    writer.grab_frame()                       # one draw per frame
            data = scratch.read_bytes()
    finally:
        plt.close(fig)
    atomic_write_bytes(path, data)
    return path
