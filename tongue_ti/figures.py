"""Plotting helpers and the paper's figures (matplotlib, object API: headless-safe).

All coordinates are in mm in the model frame: x grows towards the back of the head (posterior),
y grows upwards; the face is on the left of every figure. Importing this module has no side
effects (no pyplot state, no backend selection).
"""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from . import geometry

__all__ = [
    "VOCAL_TRACT_STYLE",
    "set_sagittal_axes",
    "draw_vocal_tract",
    "draw_mesh",
    "draw_contour",
    "figure1_mesh",
]

# colour / line style per vocal-tract part
VOCAL_TRACT_STYLE: dict[str, dict] = {
    "hard_palate": dict(color="0.15", lw=2.0),
    "velum": dict(color="0.15", lw=2.0),
    "velum_nasal": dict(color="0.45", lw=1.0),
    "pharynx": dict(color="0.15", lw=1.6),
    "larynx": dict(color="0.35", lw=1.2),
    "mandible": dict(color="0.35", lw=1.4),
    "mandible_labial": dict(color="0.35", lw=1.4),
    "lower_incisor": dict(color="0.35", lw=1.0),
    "upper_incisor": dict(color="0.35", lw=1.0),
    "maxilla": dict(color="0.45", lw=1.0),
    "upper_lip": dict(color="#b5651d", lw=1.3),
    "lower_lip": dict(color="#b5651d", lw=1.3),
    "hyoid": dict(color="0.25", lw=1.3),
    "styloid": dict(color="0.25", lw=1.6),
}

_TISSUE_FILL = {"hyoid": "0.80", "upper_incisor": "0.93", "lower_incisor": "0.93"}


def set_sagittal_axes(ax, xlim=None, ylim=None, anterior_marker: bool = True):
    """Equal-aspect mm axes in the model frame, labelled, with the anterior direction marked."""
    ax.set_aspect("equal", adjustable="box")
    if xlim is not None:
        ax.set_xlim(*xlim)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_xlabel("x (mm, → posterior)")
    ax.set_ylabel("y (mm, ↑ up)")
    if anterior_marker:
        ax.annotate("anterior ←", xy=(0.03, 0.96), xycoords="axes fraction",
                    ha="left", va="top", fontsize=9,
                    bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="0.6", lw=0.6))
    return ax


def draw_vocal_tract(ax, vocal_tract: geometry.VocalTract, palate: bool = True,
                     labels: bool = False, fill: bool = True):
    """Draw the vocal-tract contours; ``palate=False`` omits the palatal contour (hard + velum)."""
    vt = vocal_tract
    handles = {}
    for name, style in VOCAL_TRACT_STYLE.items():
        if not palate and name in ("hard_palate", "velum"):
            continue
        xy = getattr(vt, name)
        if fill and name in _TISSUE_FILL:
            ax.fill(xy[:, 0], xy[:, 1], color=_TISSUE_FILL[name], zorder=0.5)
        (h,) = ax.plot(xy[:, 0], xy[:, 1], solid_capstyle="round", zorder=1, **style)
        handles[name] = h
    ax.plot(*vt.styloid_mm, marker="o", ms=3.5, color="0.25", zorder=1)
    if labels:
        notes = {
            "palate": (vt.hard_palate[len(vt.hard_palate) // 2], (0, 8)),
            "velum": (vt.velum[len(vt.velum) // 2], (8, 6)),
            "pharynx": (vt.pharynx[len(vt.pharynx) // 2], (6, 0)),
            "larynx": (vt.larynx[len(vt.larynx) // 3], (6, -8)),
            "hyoid": ((vt.hyoid[:, 0].mean(), vt.hyoid[:, 1].min()), (-10, -9)),
            "styloid": (vt.styloid_mm, (6, -4)),
            "mandible": (vt.mandible_labial[len(vt.mandible_labial) // 2], (-38, 0)),
            "lips": (vt.lower_lip[len(vt.lower_lip) // 2], (-26, -4)),
        }
        for text, (xy, off) in notes.items():
            if not palate and text in ("palate", "velum"):
                continue
            ax.annotate(text, xy=tuple(xy), xytext=off, textcoords="offset points",
                        fontsize=8, color="0.3", ha="left", va="center")
    return handles


def draw_mesh(ax, nodes, quads, **style):
    """Draw the edges of every quad (one line collection). ``style`` goes to the collection."""
    from matplotlib.collections import PolyCollection

    kw = dict(facecolors="none", edgecolors="tab:red", linewidths=0.6)
    kw.update(style)
    xy = np.asarray(nodes, float)[np.asarray(quads)]
    coll = PolyCollection(xy, closed=True, **kw)
    ax.add_collection(coll)
    ax.autoscale_view()
    return coll


def draw_contour(ax, nodes, mesh: geometry.Mesh, **style):
    """Draw the tongue's closed outer contour for the given node positions."""
    kw = dict(color="tab:red", lw=1.6)
    kw.update(style)
    xy = geometry.outline(nodes, mesh)
    (h,) = ax.plot(xy[:, 0], xy[:, 1], **kw)
    return h


def figure1_mesh(model=None) -> Figure:
    """Figure 1: the FE mesh at rest inside the vocal-tract contours (mm).

    Fixed nodes (mandible and hyoid attachments) and the mouth-floor nodes (one-sided support,
    no downward motion) are marked. ``model`` defaults to ``TongueModel.default()``.
    """
    if model is None:
        from .model import TongueModel

        model = TongueModel.default()
    mesh, vt = model.mesh, model.vocal_tract
    nodes = mesh.nodes

    fig = Figure(figsize=(7.2, 7.6), dpi=110)
    ax = fig.add_subplot(1, 1, 1)
    draw_vocal_tract(ax, vt, palate=True, labels=True)
    draw_mesh(ax, nodes, mesh.quads, edgecolors="tab:red", linewidths=0.6)
    draw_contour(ax, nodes, mesh, color="tab:red", lw=1.5, label="tongue (rest)")
    m = nodes[mesh.mandible_nodes]
    h = nodes[mesh.hyoid_nodes]
    fl = nodes[mesh.floor_nodes]
    ax.plot(m[:, 0], m[:, 1], "s", ms=4, mfc="k", mec="k", ls="none",
            label=f"fixed: mandible ({len(m)})")
    ax.plot(h[:, 0], h[:, 1], "D", ms=4.5, mfc="k", mec="w", ls="none",
            label=f"fixed: hyoid ({len(h)})")
    ax.plot(fl[:, 0], fl[:, 1], "^", ms=5.5, mfc="tab:blue", mec="k", mew=0.5, ls="none",
            label=f"mouth floor: no downward motion ({len(fl)})")
    ax.plot(*vt.styloid_mm, "o", ms=5, mfc="w", mec="k", ls="none",
            label="styloid process tip (STY origin)")
    ax.plot([], [], color="0.15", lw=2.0, label="palatal contour (hard palate + velum)")
    set_sagittal_axes(ax, xlim=(15, 155), ylim=(2, 150))
    ax.legend(loc="lower left", fontsize=7.5, framealpha=0.9)
    ax.set_title(f"Rest mesh: {mesh.n_nodes} nodes, {mesh.n_elements} quadrilaterals", fontsize=10)
    ax.grid(True, lw=0.3, alpha=0.5)
    fig.tight_layout()
    return fig
