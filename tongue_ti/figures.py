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
    "figure2_muscles",
    "figure_shapes",
    "figure5_consonant_targets",
    "figure_vcv_trajectories",
    "figure11_closure_vs_target",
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


# ============================================================================================
# Figures 2–9 and 11 (they take computed results; computing them is the package's job)
# ============================================================================================
MUSCLE_COLOURS = {"GGp": "#1f77b4", "GGa": "#17becf", "HG": "#d62728", "STY": "#2ca02c",
                  "SL": "#9467bd", "IL": "#8c564b", "VERT": "#e377c2"}
TRACKED_MARKERS = ("o", "s", "^", "D")
PALATAL_VIEW = dict(xlim=(60, 120), ylim=(90, 125))
SAGITTAL_VIEW = dict(xlim=(30, 150), ylim=(40, 135))


def _model(model):
    if model is None:
        from .model import TongueModel

        model = TongueModel.default()
    return model


def figure2_muscles(model=None) -> Figure:
    """Figure 2: each muscle's macro-fibres (bold) and its stiffening elements (shaded)."""
    from matplotlib.patches import Polygon

    from .muscles import MUSCLE_NAMES, MUSCLES

    model = _model(model)
    mesh, X = model.mesh, model.mesh.nodes
    fig = Figure(figsize=(14, 7.5))
    for k, m in enumerate(MUSCLES):
        ax = fig.add_subplot(2, 4, k + 1)
        for e in model.muscles.elements[m]:
            ax.add_patch(Polygon(X[mesh.quads[e]], closed=True, fc="0.75", ec="none"))
        draw_mesh(ax, X, mesh.quads, edgecolors="0.55", linewidths=0.3)
        for fib in model.muscles.fibres_of(m):
            p = fib.points_mm(X)
            ax.plot(p[:, 0], p[:, 1], "-", color=MUSCLE_COLOURS[m], lw=2.4)
            bony = fib.nodes < 0
            ax.plot(p[bony, 0], p[bony, 1], "o", color="k", ms=4)
        ax.set_title(f"{m}: {MUSCLE_NAMES[m]}", fontsize=9)
        set_sagittal_axes(ax, xlim=(45, 145), ylim=(45, 130), anterior_marker=(k == 0))
    ax = fig.add_subplot(2, 4, 8)
    draw_vocal_tract(ax, model.vocal_tract)
    draw_mesh(ax, X, mesh.quads, color="0.6", lw=0.3)
    for fib in model.muscles.fibres:
        p = fib.points_mm(X)
        ax.plot(p[:, 0], p[:, 1], "-", color=MUSCLE_COLOURS[fib.muscle], lw=1.6, label=fib.muscle)
    handles, labels = ax.get_legend_handles_labels()
    uniq = dict(zip(labels, handles))
    ax.legend(uniq.values(), uniq.keys(), fontsize=7, loc="lower right")
    ax.set_title("all macro-fibres", fontsize=9)
    set_sagittal_axes(ax, **SAGITTAL_VIEW, anterior_marker=False)
    fig.suptitle("Figure 2 — muscles: macro-fibres (bold) and stiffening elements (grey)")
    fig.tight_layout()
    return fig


def figure_shapes(shapes, model=None, *, title="", rest=True, palate_view=False, ncols=None,
                  labels=None) -> Figure:
    """One panel per tongue shape (list of (N, 2) node arrays) over the vocal tract, the rest
    contour dotted (Figures 3–5)."""
    model = _model(model)
    n = len(shapes)
    ncols = ncols or min(n, 4)
    nrows = int(np.ceil(n / ncols))
    fig = Figure(figsize=(3.8 * ncols, 3.5 * nrows))
    view = PALATAL_VIEW if palate_view else dict(xlim=(35, 135), ylim=(45, 130))
    for k, nodes in enumerate(shapes):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        draw_vocal_tract(ax, model.vocal_tract)
        if rest:
            draw_contour(ax, model.mesh.nodes, model.mesh, color="k", ls=":", lw=1.0)
        draw_contour(ax, nodes, model.mesh, color="#c0392b", lw=1.8)
        if labels:
            ax.set_title(labels[k], fontsize=10)
        set_sagittal_axes(ax, **view, anterior_marker=(k == 0))
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def figure5_consonant_targets(k_back_nodes, k_front_nodes, model=None) -> Figure:
    """Figure 5: posterior and anterior virtual [k] targets and their palatal close-up."""
    model = _model(model)
    fig = Figure(figsize=(6, 11))
    for k, (nodes, name) in enumerate(((k_back_nodes, "posterior (back) [k] target"),
                                       (k_front_nodes, "anterior (front) [k] target"))):
        ax = fig.add_subplot(3, 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract)
        draw_contour(ax, model.mesh.nodes, model.mesh, color="k", ls=":", lw=1.0)
        draw_contour(ax, nodes, model.mesh, color="#c0392b", lw=1.8)
        ax.set_title(name)
        set_sagittal_axes(ax, xlim=(35, 135), ylim=(45, 130), anterior_marker=(k == 0))
    ax = fig.add_subplot(3, 1, 3)
    draw_vocal_tract(ax, model.vocal_tract)
    d = model.mesh.dorsal_nodes
    ax.plot(k_back_nodes[d, 0], k_back_nodes[d, 1], "k:", lw=1.6, label="posterior target")
    ax.plot(k_front_nodes[d, 0], k_front_nodes[d, 1], "k-", lw=2.4, label="anterior target")
    ax.legend(fontsize=8)
    ax.set_title("palatal region")
    set_sagittal_axes(ax, **PALATAL_VIEW, anterior_marker=False)
    fig.tight_layout()
    return fig


def _draw_tracked(ax, result, *, style="-", colours=None, start_markers=True, label=True,
                  until=None):
    p = result.tracked_path_mm()
    if until is not None:
        p = p[:until]
    colours = colours or ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728"]
    for j in range(p.shape[1]):
        ax.plot(p[:, j, 0], p[:, j, 1], style, color=colours[j], lw=1.4,
                label=f"node {j + 1}" if label else None)
        if start_markers:
            ax.plot(p[0, j, 0], p[0, j, 1], "o", mfc="white", mec=colours[j], ms=6)


def figure_vcv_trajectories(result, model=None, *, title=None) -> Figure:
    """Figures 6–9: the four tracked nodes in one V1-[k]-V2 run, sagittal view (top) and palatal
    close-up (bottom); solid: initial vowel contour; dotted: contour just before release."""
    model = _model(model)
    fig = Figure(figsize=(7, 10))
    idx = result.closure_index
    release = idx[1] if idx is not None else len(result.time_s) - 1
    for k, view in enumerate((dict(xlim=(35, 135), ylim=(45, 130)), PALATAL_VIEW)):
        ax = fig.add_subplot(2, 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract, palate=result.palate or True)
        draw_contour(ax, result.nodes_mm[0], model.mesh, color="k", lw=1.4)
        draw_contour(ax, result.nodes_mm[max(0, release - 1)], model.mesh, color="k", ls=":", lw=1.2)
        _draw_tracked(ax, result)
        set_sagittal_axes(ax, **view, anterior_marker=(k == 0))
        if k == 0:
            ax.legend(fontsize=8, loc="lower right")
    on, off = result.closure_s
    fig.suptitle(title or f"[{result.sequence}] tracked nodes; closure {1e3 * on:.0f}–{1e3 * off:.0f} ms")
    fig.tight_layout()
    return fig


def figure11_closure_vs_target(results, virtual_targets, model=None) -> Figure:
    """Figure 11: for each run, the tongue at closure onset (C) against the consonant's virtual
    target (V), palatal region."""
    model = _model(model)
    fig = Figure(figsize=(6, 3.2 * len(results)))
    d = model.mesh.dorsal_nodes
    for k, (res, target_nodes) in enumerate(zip(results, virtual_targets)):
        ax = fig.add_subplot(len(results), 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract)
        idx = res.closure_index
        if idx is not None:
            c = res.nodes_mm[idx[0]]
            ax.plot(c[d, 0], c[d, 1], "k-", lw=2, label="C: closure onset")
        ax.plot(target_nodes[d, 0], target_nodes[d, 1], "k--", lw=1.5, label="V: virtual target")
        ax.set_title(f"[{res.sequence}]")
        ax.legend(fontsize=8, loc="lower left")
        set_sagittal_axes(ax, xlim=(55, 125), ylim=(85, 130), anterior_marker=(k == 0))
    fig.tight_layout()
    return fig
