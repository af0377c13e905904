"""A run as an animation: the tongue's contour, the tracked nodes' trails and the time (and the
jaw, hyoid and lips of a run that moves them), as a matplotlib FuncAnimation, a
self-contained HTML player that needs no network, or a GIF."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .figures_draw import (MOVING_PARTS, TRACKED_COLOURS, model_or_default, draw_contour,
                           draw_moving_parts, draw_vocal_tract, set_sagittal_axes, vocal_tract_at)
from ..engine.motion import result_motion
from ..model.mesh import outline

__all__ = ["sequence_animation", "sequence_animation_html", "offline_player_html",
           "animate_sequence"]


def sequence_animation(result, model=None, *, max_frames=60, interval_ms=80, view=None):
    """A matplotlib FuncAnimation of a run: tongue contour, tracked-node trails and time, at most
    ``max_frames`` frames evenly spaced over the run.  Returns (animation, figure)."""
    from matplotlib.animation import FuncAnimation
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    model = model_or_default(model)
    T = len(result.time_s)
    frames = np.unique(np.linspace(0, T - 1, max(2, min(max_frames, T))).round().astype(int))
    fig = Figure(figsize=(5.0, 4.2), dpi=72)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    moving = result_motion(result) is not None
    still = model.vocal_tract
    if moving:  # the skull's contours once; the jaw's, hyoid's and lips' drawn at every frame
        still = vocal_tract_at(result, model, 0)
    draw_vocal_tract(ax, still, palate=result.palate, skip=MOVING_PARTS if moving else ())
    parts = draw_moving_parts(ax, still) if moving else {}
    draw_contour(ax, result.nodes_mm[0], model.mesh, color="0.6", ls=":", lw=1.0)
    (contour,) = ax.plot([], [], color="#c0392b", lw=1.8)
    p = result.tracked_path_mm()
    trails = [ax.plot([], [], "-", color=TRACKED_COLOURS[j], lw=1.2)[0] for j in range(p.shape[1])]
    heads = [ax.plot([], [], "o", color=TRACKED_COLOURS[j], ms=4)[0] for j in range(p.shape[1])]
    label = ax.text(0.98, 0.97, "", transform=ax.transAxes, ha="right", va="top", fontsize=9)
    set_sagittal_axes(ax, **(view or dict(xlim=(40, 135), ylim=(50, 130))))
    contact = result.in_contact

    def update(i):
        xy = outline(result.nodes_mm[i], model.mesh)
        contour.set_data(xy[:, 0], xy[:, 1])
        for j in range(p.shape[1]):
            trails[j].set_data(p[: i + 1, j, 0], p[: i + 1, j, 1])
            heads[j].set_data([p[i, j, 0]], [p[i, j, 1]])
        label.set_text(f"[{result.sequence}] t = {1e3 * result.time_s[i]:.0f} ms"
                       + ("  contact" if contact[i] else ""))
        if parts:
            vt = vocal_tract_at(result, model, i)
            for name, line in parts.items():
                line.set_data(getattr(vt, name)[:, 0], getattr(vt, name)[:, 1])
        return [contour, label, *trails, *heads, *parts.values()]

    anim = FuncAnimation(fig, update, frames=list(frames), interval=interval_ms, blit=False)
    return anim, fig


def sequence_animation_html(result, model=None, *, max_frames=60, interval_ms=80, view=None) -> str:
    """The run as a self-contained HTML/JavaScript animation (``FuncAnimation.to_jshtml``), for
    ``IPython.display.HTML`` in a notebook."""
    import matplotlib

    anim, _ = sequence_animation(result, model, max_frames=max_frames, interval_ms=interval_ms,
                                 view=view)
    with matplotlib.rc_context({"animation.frame_format": "jpeg"}):  # ~5x smaller than PNG
        return offline_player_html(anim.to_jshtml(default_mode="once"))


# matplotlib's player draws its buttons with an icon font loaded from a CDN: without internet
# they are blank boxes; plain characters need nothing from the network
_PLAYER_LABELS = {"fa-minus": "&minus;", "fa-fast-backward": "|&#9664;&#9664;",
                  "fa-step-backward": "|&#9664;", "fa-play fa-flip-horizontal": "&#9664;",
                  "fa-pause": "||", "fa-play": "&#9654;", "fa-step-forward": "&#9654;|",
                  "fa-fast-forward": "&#9654;&#9654;|", "fa-plus": "+"}


def offline_player_html(html: str) -> str:
    """``FuncAnimation.to_jshtml`` output without its network asset: the icon-font stylesheet
    link is dropped and each icon becomes a plain-text label (the buttons keep their titles)."""
    import re

    html = re.sub(r'<link[^>]*font-awesome[^>]*>\s*', "", html)

    def label(m):
        key = m.group(1).removeprefix("fa ").strip()
        return f'<span class="tt-anim-label">{_PLAYER_LABELS.get(key, "?")}</span>'

    return re.sub(r'<i class="(fa [^"]*)"></i>', label, html)


def animate_sequence(result, path, model=None, *, max_frames=60, interval_ms=80, view=None):
    """Write the run's animation to ``path``: ``.html`` (JavaScript player) or ``.gif``
    (Pillow writer). Returns the path."""
    from pathlib import Path

    path = Path(path)
    if path.suffix.lower() in (".html", ".htm"):
        path.write_text(sequence_animation_html(result, model, max_frames=max_frames,
                                                interval_ms=interval_ms, view=view),
                        encoding="utf-8")
        return path
    if path.suffix.lower() == ".gif":
        from matplotlib.animation import PillowWriter

        anim, _ = sequence_animation(result, model, max_frames=max_frames,
                                     interval_ms=interval_ms, view=view)
        anim.save(str(path), writer=PillowWriter(fps=max(1, int(round(1000 / interval_ms)))))
        return path
    raise ValueError(f"animate_sequence: unsupported file type {path.suffix!r} (use .html or .gif)")
