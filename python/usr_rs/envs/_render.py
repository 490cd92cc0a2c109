"""render() of PositionHoldEnv: a matplotlib Agg canvas, artists created once and updated per frame.

Model (10) has prismatic joints: the links stay parallel to the heading η and are displaced sideways.
Link i sits at s_i = (i - (N+1)/2)·L along the body (link N is the head) and at the lateral offset
y = D̄ φ (ēᵀy = 0, D y = φ), L = ``render_link_length`` (a drawing choice; (10) has no length).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from usr_rs.controllers.guidance import point


def make_figure(env: Any) -> dict[str, Any]:
    # matplotlib only when render() is first called: the env itself does not need it
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    H, W = env.config.render_size
    fig = Figure(figsize=(W / 100.0, H / 100.0), dpi=100)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.1, 0.1, 0.87, 0.83))
    p = env.params
    half_w = 2.5
    half_h = half_w * (H * 0.83) / (W * 0.87)
    ax.set_xlim(p.xd - 1.7 * half_w + 0.5, p.xd + 0.3 * half_w + 0.5)
    ax.set_ylim(p.yd - half_h, p.yd + half_h)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.plot([p.xd], [p.yd], "x", color="k", ms=10, mew=2, label="target")
    (trail,) = ax.plot([], [], "-", color="0.6", lw=0.8)
    style = {"color": "tab:blue", "lw": 4, "solid_capstyle": "round"}
    links = [ax.plot([], [], "-", **style)[0] for _ in range(env.n + 1)]
    (head,) = ax.plot([], [], "o", color="tab:red", ms=5)
    (point,) = ax.plot([], [], "o", color="tab:green", ms=5, label="position point (44)")
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    arrow = ax.annotate(
        "",
        xy=(x0 + 0.3, y1 - 0.3),
        xytext=(x0 + 0.3, y1 - 0.3),
        arrowprops={"arrowstyle": "->", "color": "tab:purple", "lw": 2},
    )
    label = ax.text(x0 + 0.05, y1 - 0.12, "", fontsize=8, color="tab:purple", va="top")
    title = ax.set_title("")
    ax.legend(loc="lower right", fontsize=8)
    return {
        "fig": fig, "canvas": canvas, "ax": ax, "trail": trail, "links": links, "head": head,
        "point": point, "arrow": arrow, "label": label, "title": title, "origin": (x0 + 0.3, y1 - 0.45),
    }  # fmt: skip


def draw(env: Any, f: dict[str, Any]) -> np.ndarray:
    n, X, p = env.n, env.X, env.params
    N = n + 1
    L = env.config.render_link_length
    eta, px, py = X[2 * n], X[2 * n + 1], X[2 * n + 2]
    tx, ty = math.cos(eta), math.sin(eta)
    nx_, ny_ = -ty, tx
    s = (np.arange(1, N + 1) - 0.5 * (N + 1)) * L
    y = env.mats.D_bar @ X[:n]
    cx, cy = px + s * tx + y * nx_, py + s * ty + y * ny_
    for i, line in enumerate(f["links"]):
        dx, dy = 0.45 * L * tx, 0.45 * L * ty
        line.set_data([cx[i] - dx, cx[i] + dx], [cy[i] - dy, cy[i] + dy])
    f["head"].set_data([cx[-1] + 0.5 * L * tx], [cy[-1] + 0.5 * L * ty])
    qx, qy = point(px, py, tx, ty, p.epsilon)
    f["point"].set_data([qx], [qy])
    tr = np.roll(env._trail, -(env._trail_i % len(env._trail)), axis=0)
    f["trail"].set_data(tr[:, 0], tr[:, 1])
    Vx, Vy = env.current.Vx, float(env.current.vy(env.t)[0])
    ox, oy = f["origin"]
    scale = 3.0  # m per (m/s)
    f["arrow"].xy = (ox + scale * Vx + 0.3, oy + scale * Vy)
    f["arrow"].set_position((ox + 0.3, oy))
    f["label"].set_text(f"current ({Vx:+.3f}, {Vy:+.3f}) m/s")
    e = math.hypot(qx - p.xd, qy - p.yd)
    f["title"].set_text(f"t = {env.t:6.2f} s   |e| = {e:.3f} m")
    f["canvas"].draw()
    return np.asarray(f["canvas"].buffer_rgba())[..., :3].copy()
