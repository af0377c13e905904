"""Paths in time, for every trajectory figure (matplotlib, object API: headless-safe): a
tracked node's path with arrowheads along it (the direction of travel, so that a forward,
counter-clockwise loop and a backward, clockwise one read apart at a glance), its start, closure
onset and release marked; the tongue drawn as a filled body; the figures' size and resolution
(:data:`FIG_DPI`, :func:`new_figure`) and a legend that sits outside the data
(:func:`legend_below`).

Coordinates are in mm in the model frame: x grows towards the back of the head, y upwards; the
face is on the left, so a forward loop runs counter-clockwise on the page.
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ..model.mesh import outline

__all__ = ["FIG_DPI", "TONGUE_EDGE", "TONGUE_FILL", "TARGET_COLOUR", "EVENT_STYLE", "new_figure",
           "draw_tongue", "draw_timed_path", "event_handles", "tongue_handles",
           "palate_handles", "legend_below", "path_view"]

# every report figure is saved at this resolution; with widths >= 6.4 in a figure is >= 960 px
FIG_DPI = 150
TONGUE_EDGE = "#9e2a2b"   # the tongue's contour (the palate is blue, the velum purple)
TONGUE_FILL = "#f4c2c2"
TARGET_COLOUR = "#0b6e4f"  # a virtual target's contour
# start (open circle), closure onset (filled down-triangle), release (open up-triangle),
# end (small filled dot); arrowheads between them give the direction of travel
EVENT_STYLE = {
    "start": dict(marker="o", ms=7, mfc="white", mew=1.6),
    "onset": dict(marker="v", ms=8, mew=1.0, mec="k"),
    "release": dict(marker="^", ms=8, mfc="white", mew=1.6),
    "end": dict(marker="o", ms=3.5, mew=0.0),
}
EVENT_LABELS = {"start": "start (V1)", "onset": "closure onset", "release": "release",
                "end": "end (V2)"}


def new_figure(width_in: float, height_in: float) -> Figure:
    """A figure at :data:`FIG_DPI` with constrained layout (room kept for a legend placed
    outside the axes with ``loc="outside …"``)."""
    return Figure(figsize=(width_in, height_in), dpi=FIG_DPI, layout="constrained")


def draw_tongue(ax, nodes, mesh, *, fill: bool = True, ls="-", lw=1.6, colour=TONGUE_EDGE,
                alpha=0.55, zorder=2):
    """The tongue's outer contour for ``nodes`` (N, 2) mm, filled as a body when ``fill``."""
    xy = outline(nodes, mesh)
    if fill:
        ax.fill(xy[:, 0], xy[:, 1], color=TONGUE_FILL, alpha=alpha, lw=0, zorder=zorder - 0.2)
    (h,) = ax.plot(xy[:, 0], xy[:, 1], ls=ls, lw=lw, color=colour, zorder=zorder)
    return h


def _arrow_points(xy, n_arrows):
    """Indices (tail, head) of ``n_arrows`` arrowheads spread evenly by arc length."""
    seg = np.linalg.norm(np.diff(xy, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    if total < 1e-6 or n_arrows < 1:
        return []
    step = max(0.004 * total, 0.05)  # the tangent's chord (mm)
    out = []
    for k in range(n_arrows):
        s = total * (k + 0.5) / n_arrows
        head = int(np.searchsorted(cum, s))
        tail = int(np.searchsorted(cum, max(0.0, s - step)))
        head = min(max(head, tail + 1), len(xy) - 1)
        if np.linalg.norm(xy[head] - xy[tail]) > 1e-9:
            out.append((tail, head))
    return out


def draw_timed_path(ax, xy, colour, *, closure_index=None, n_arrows=6, ls="-", lw=1.6,
                    label=None, start=True, end=True, arrow_scale=13.0, zorder=4, alpha=1.0):
    """One node's path (T, 2) mm with arrowheads along it in the direction of travel, its start
    (open circle), closure onset (filled down-triangle) and release (open up-triangle) at the
    records ``closure_index`` (onset, release), and its end (small dot).  Returns the line."""
    xy = np.asarray(xy, float)
    (line,) = ax.plot(xy[:, 0], xy[:, 1], ls=ls, lw=lw, color=colour, label=label,
                      zorder=zorder, alpha=alpha, solid_capstyle="round")
    for tail, head in _arrow_points(xy, n_arrows):
        ax.annotate("", xy=tuple(xy[head]), xytext=tuple(xy[tail]), zorder=zorder + 0.5,
                    arrowprops=dict(arrowstyle="-|>", color=colour, lw=0.0, alpha=alpha,
                                    mutation_scale=arrow_scale, shrinkA=0, shrinkB=0))
    z = zorder + 1
    if start:
        ax.plot(*xy[0], ls="none", mec=colour, zorder=z, **EVENT_STYLE["start"])
    if closure_index is not None:
        i0, i1 = (min(int(i), len(xy) - 1) for i in closure_index)
        ax.plot(*xy[i0], ls="none", mfc=colour, zorder=z, **EVENT_STYLE["onset"])
        ax.plot(*xy[i1], ls="none", mec=colour, zorder=z, **EVENT_STYLE["release"])
    if end:
        ax.plot(*xy[-1], ls="none", mfc=colour, zorder=z, **EVENT_STYLE["end"])
    return line


def event_handles(closure: bool = True) -> list:
    """Legend entries (in grey) for the markers and arrowheads of :func:`draw_timed_path`."""
    keys = ("start", "onset", "release", "end") if closure else ("start", "end")
    hs = [Line2D([], [], ls="none", color="0.3", label=EVENT_LABELS[k],
                 **{"mfc": "0.3", **EVENT_STYLE[k], "mec": "k" if k == "onset" else "0.3"})
          for k in keys]
    hs.insert(1, Line2D([], [], color="0.3", lw=1.4, marker=">", ms=7, markevery=[1],
                        label="direction of travel (arrowheads)"))
    return hs


def tongue_handles(initial="tongue at the start (V1)", before_release="tongue just before release"):
    """Legend entries for the filled initial tongue and the dashed contour before release."""
    hs = [Patch(fc=TONGUE_FILL, ec=TONGUE_EDGE, alpha=0.8, label=initial)]
    if before_release:
        hs.append(Line2D([], [], color=TONGUE_EDGE, ls="--", lw=1.3, label=before_release))
    return hs


def palate_handles(velum: bool = True) -> list:
    """Legend entries for the hard palate and the velum (their styles in
    :data:`tongue_ti.reports.figures_draw.VOCAL_TRACT_STYLE`)."""
    from .figures_draw import VOCAL_TRACT_STYLE

    names = ("hard_palate", "velum") if velum else ("hard_palate",)
    return [Line2D([], [], label=n.replace("_", " "), **VOCAL_TRACT_STYLE[n]) for n in names]


def legend_below(fig, handles, ncol=4, fontsize=8.5, **kw):
    """One legend for the whole figure, under its axes (outside the data)."""
    return fig.legend(handles=handles, loc="outside lower center", ncol=ncol, fontsize=fontsize,
                      frameon=False, **kw)


def path_view(paths, pad_mm=2.5, min_half_mm=5.0, aspect=1.4) -> dict:
    """``xlim``/``ylim`` around the points ``paths`` (…, 2) mm, padded, at least ``min_half_mm``
    either side of the centre and widened to ``aspect`` (width / height)."""
    p = np.asarray(paths, float).reshape(-1, 2)
    p = p[np.isfinite(p).all(axis=1)]
    lo, hi = p.min(axis=0) - pad_mm, p.max(axis=0) + pad_mm
    c = 0.5 * (lo + hi)
    hx, hy = max(0.5 * (hi[0] - lo[0]), min_half_mm), max(0.5 * (hi[1] - lo[1]), min_half_mm)
    hx, hy = max(hx, aspect * hy), max(hy, hx / aspect)
    return dict(xlim=(c[0] - hx, c[0] + hx), ylim=(c[1] - hy, c[1] + hy))
