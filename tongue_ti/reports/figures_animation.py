"""A run as an animation: the tongue's contour, the tracked nodes' trails and the time (and the
jaw, hyoid and lips of a run that moves them), as a matplotlib FuncAnimation, a
self-contained HTML player that needs no network, or a GIF."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ..engine.motion import result_motion
from ..model.mesh import outline
from .figures_draw import (MOVING_PARTS, TRACKED_COLOURS, draw_moving_parts, draw_vocal_tract,
                           model_or_default, set_sagittal_axes, vocal_tract_at)
from .figures_paths import (FIG_DPI, TONGUE_EDGE, TONGUE_FILL, draw_tongue, legend_below,
                            palate_handles)

__all__ = ["sequence_animation", "sequence_animation_html", "offline_player_html",
           "animate_sequence"]


def sequence_animation(result, model=None, *, max_frames=60, interval_ms=80, view=None):
    """A matplotlib FuncAnimation of a run: tongue contour, tracked-node trails and time, at most
    ``max_frames`` frames evenly spaced over the run.  Returns (animation, figure)."""
    from matplotlib.animation import FuncAnimation
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from matplotlib.patches import Polygon

    model = model_or_default(model)
    T = len(result.time_s)
    frames = np.unique(np.linspace(0, T - 1, max(2, min(max_frames, T))).round().astype(int))
    # the size and resolution of the static trajectory figures (>= 900 px wide)
    fig = Figure(figsize=(6.4, 5.6), dpi=FIG_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    moving = result_motion(result) is not None
    still = model.vocal_tract
    if moving:  # the skull's contours once; the jaw's, hyoid's and lips' drawn at every frame
        still = vocal_tract_at(result, model, 0)
    draw_vocal_tract(ax, still, palate=result.palate, skip=MOVING_PARTS if moving else ())
    parts = draw_moving_parts(ax, still) if moving else {}
    draw_tongue(ax, result.nodes_mm[0], model.mesh, fill=False, colour="0.55", ls=":", lw=1.0)
    xy0 = outline(result.nodes_mm[0], model.mesh)
    body = Polygon(xy0, closed=True, fc=TONGUE_FILL, ec=TONGUE_EDGE, lw=1.8, alpha=0.8, zorder=2)
    ax.add_patch(body)
    p = result.tracked_path_mm()
    trails = [ax.plot([], [], "-", color=TRACKED_COLOURS[j], lw=1.6, zorder=4)[0]
              for j in range(p.shape[1])]
    heads = [ax.plot([], [], "o", color=TRACKED_COLOURS[j], mec="k", mew=0.6, ms=6, zorder=5)[0]
             for j in range(p.shape[1])]
    label = ax.text(0.98, 0.97, "", transform=ax.transAxes, ha="right", va="top", fontsize=10,
                    bbox=dict(boxstyle="round,pad=0.25", fc="white", ec="0.7", lw=0.6))
    set_sagittal_axes(ax, **(view or dict(xlim=(40, 135), ylim=(50, 130))))
    legend_below(fig, [Line2D([], [], color=c, lw=2, label=f"node {j + 1}")
                       for j, c in enumerate(TRACKED_COLOURS)] + palate_handles(), ncol=3)
    contact = result.in_contact

    def update(i):
        body.set_xy(outline(result.nodes_mm[i], model.mesh))
        for j in range(p.shape[1]):
            trails[j].set_data(p[: i + 1, j, 0], p[: i + 1, j, 1])
            heads[j].set_data([p[i, j, 0]], [p[i, j, 1]])
        label.set_text(f"[{result.sequence}] t = {1e3 * result.time_s[i]:.0f} ms"
                       + ("  contact" if contact[i] else ""))
        if parts:
            vt = vocal_tract_at(result, model, i)
            for name, line in parts.items():
                line.set_data(getattr(vt, name)[:, 0], getattr(vt, name)[:, 1])
        return [body, label, *trails, *heads, *parts.values()]

    anim = FuncAnimation(fig, update, frames=list(frames), interval=interval_ms, blit=False)
    return anim, fig


def sequence_animation_html(result, model=None, *, max_frames=60, interval_ms=80, view=None) -> str:
    """The run as a self-contained HTML/JavaScript animation (``FuncAnimation.to_jshtml``), for
    ``IPython.display.HTML`` in a notebook."""
    import matplotlib

    anim, _ = sequence_animation(result, model, max_frames=max_frames, interval_ms=interval_ms,
                                 view=view)
    import tempfile
    from pathlib import Path

    from matplotlib.animation import HTMLWriter

    # JPEG frames (~5x smaller than PNG) at quality 60: the frames are as large as the static
    # figures, and the page stays a few MB
    with matplotlib.rc_context({"animation.frame_format": "jpeg"}), \
            tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp, "animation.html")
        anim.save(str(path), writer=HTMLWriter(fps=1000 / interval_ms, embed_frames=True,
                                               default_mode="once"),
                  savefig_kwargs={"pil_kwargs": {"quality": 60}})
        return offline_player_html(path.read_text(encoding="utf-8"))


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
