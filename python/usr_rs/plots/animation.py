"""Animation of a high-fidelity run: vorticity with the swimmer, from the frames ``run_hifi`` writes.

``run_hifi(..., out_dir=D, frame_every=dt)`` stores one ``frames/frame_NNNNNN.npz`` per ``dt`` of
simulated time (vorticity at half resolution, link poses, time); :func:`write_animation` turns
them into a GIF (Pillow, a matplotlib dependency) or an MP4 (needs ``ffmpeg`` on the PATH).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from usr_rs.plots.hifi import draw_links


def load_frames(folder: str | Path) -> list[dict[str, np.ndarray]]:
    """The frames in ``folder`` in time order (``omega``, ``poses``, ``t``, ``grid``)."""
    files = sorted(Path(folder).glob("frame_*.npz"))
    out = []
    for f in files:
        with np.load(f) as z:
            out.append({k: z[k] for k in z.files})
    return out


def write_animation(
    folder: str | Path,
    path: str | Path,
    *,
    a: float,
    b: float,
    target: tuple[float, float] | None = None,
    fps: int = 10,
    dpi: int = 80,
) -> Path:
    """Write the frames of ``folder`` as an animation to ``path`` (``.gif`` or ``.mp4``).

    ``a, b`` are the links' semi-axes (drawn as ellipses at the recorded poses); ``target`` is
    marked when given. The colour range is fixed over the whole animation (99.5th percentile of
    |ω| over all frames) so that intensities compare across frames.
    """
    from matplotlib.animation import FFMpegWriter, PillowWriter

    if fps < 1:
        raise ValueError(f"fps must be >= 1, got {fps!r}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"animation path must end in .gif or .mp4, got {str(path)!r}")
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise RuntimeError("an .mp4 animation needs ffmpeg on the PATH; write a .gif instead")
    frames = load_frames(folder)
    if not frames:
        raise ValueError(f"no frames in {str(folder)!r}: run with frame_every set")
    nx, ny, h, x0, y0 = frames[0]["grid"]
    extent = (x0, x0 + nx * h, y0, y0 + ny * h)
    lim = max(float(np.percentile(np.abs(np.stack([f["omega"] for f in frames])), 99.5)), 1e-9)
    aspect = (extent[1] - extent[0]) / (extent[3] - extent[2])
    fig = Figure(figsize=(min(4.0 * aspect, 12.0), 4.0), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(frames[0]["omega"], origin="lower", extent=extent, cmap="RdBu_r", vmin=-lim, vmax=lim)
    fig.colorbar(im, ax=ax, label="ω [1/s]", shrink=0.9)
    if target is not None:
        ax.plot(*target, "x", color="lime", ms=8, mew=2, label="target")
    links = draw_links(ax, frames[0]["poses"], a, b)
    title = ax.set_title("")
    ax.set(xlabel="x [m]", ylabel="y [m]")
    writer = PillowWriter(fps=fps) if suffix == ".gif" else FFMpegWriter(fps=fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    with writer.saving(fig, str(tmp), dpi):
        for f in frames:
            im.set_data(f["omega"])
            for e, (x, y, ang) in zip(links, f["poses"], strict=True):
                e.set_center((x, y))
                e.set_angle(float(np.degrees(ang)))
            title.set_text(f"vorticity, t = {float(f['t']):.2f} s")
            writer.grab_frame()
    tmp.replace(path)
    return path


def render_rgb(
    omega: np.ndarray,
    poses: np.ndarray,
    extent: tuple[float, float, float, float],
    *,
    a: float,
    b: float,
    target: tuple[float, float] | None = None,
    t: float | None = None,
    size: tuple[float, float] = (6.0, 3.2),
    dpi: int = 80,
) -> np.ndarray:
    """One frame (vorticity, links as ellipses, target) as an ``(H, W, 3)`` uint8 RGB array."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=size, dpi=dpi, layout="constrained")
    canvas = FigureCanvasAgg(fig)
    ax = fig.subplots()
    lim = max(float(np.percentile(np.abs(omega), 99.5)), 1e-9)
    ax.imshow(omega, origin="lower", extent=extent, cmap="RdBu_r", vmin=-lim, vmax=lim)
    draw_links(ax, poses, a, b)
    if target is not None:
        ax.plot(*target, "x", color="lime", ms=8, mew=2)
    ax.set(xlabel="x [m]", ylabel="y [m]", title="" if t is None else f"t = {t:.2f} s")
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
