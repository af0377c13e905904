"""The drawing pieces every figure is made of (matplotlib, object API: headless-safe): the
vocal tract (with the jaw, hyoid and lips where a run's motion puts them), the mesh and the
tongue's contour on equal-aspect mm axes in the model frame, the figures' colours and views,
and the dorsal nodes in contact.

Coordinates are in mm: x grows towards the back of the head (posterior), y upwards; the face is
on the left of every figure.
"""
from __future__ import annotations

import numpy as np

from ..model.mesh import Mesh, outline
from ..model.vocal_tract import VocalTract

__all__ = ["VOCAL_TRACT_STYLE", "set_sagittal_axes", "draw_vocal_tract", "draw_mesh",
           "draw_contour", "MUSCLE_COLOURS", "TRACKED_COLOURS", "PALATAL_VIEW", "SAGITTAL_VIEW",
           "palatal_view", "vcv_view", "vocal_tract_at", "draw_moving_parts"]

# colour / line style per vocal-tract part; the palate and the velum, what the tongue closes
# against, in colours of their own (the tongue is drawn in red, the anatomy in greys)
VOCAL_TRACT_STYLE: dict[str, dict] = {
    "hard_palate": dict(color="#1f4e9c", lw=3.0),
    "velum": dict(color="#8e44ad", lw=3.0),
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


def draw_vocal_tract(ax, vocal_tract: VocalTract, palate: bool = True,
                     labels: bool = False, fill: bool = True, skip=()):
    """Draw the vocal-tract contours; ``palate=False`` omits the palatal contour (hard + velum),
    ``skip`` names contours not to draw (e.g. :data:`MOVING_PARTS`, drawn per frame)."""
    vt = vocal_tract
    handles = {}
    for name, style in VOCAL_TRACT_STYLE.items():
        if (not palate and name in ("hard_palate", "velum")) or name in skip:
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


def draw_contour(ax, nodes, mesh: Mesh, **style):
    """Draw the tongue's closed outer contour for the given node positions."""
    kw = dict(color="tab:red", lw=1.6)
    kw.update(style)
    xy = outline(nodes, mesh)
    (h,) = ax.plot(xy[:, 0], xy[:, 1], **kw)
    return h


MUSCLE_COLOURS = {"GGp": "#1f77b4", "GGa": "#17becf", "HG": "#d62728", "STY": "#2ca02c",
                  "SL": "#9467bd", "IL": "#8c564b", "VERT": "#e377c2"}
TRACKED_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")
PALATAL_VIEW = dict(xlim=(60, 120), ylim=(90, 125))
SAGITTAL_VIEW = dict(xlim=(30, 150), ylim=(40, 135))
# the default tongue's junction of hard palate and velum: the views above are placed around it,
# and move with a speaker's own junction (TongueModel.from_speechart)
_DEFAULT_JUNCTION = (93.0, 115.2)


def _shifted(view, model):
    if model is None or getattr(model, "source", None) is None:
        return dict(view)
    jx, jy = (float(v) for v in model.vocal_tract.hard_palate[-1])
    dx, dy = jx - _DEFAULT_JUNCTION[0], jy - _DEFAULT_JUNCTION[1]
    return dict(xlim=(view["xlim"][0] + dx, view["xlim"][1] + dx),
                ylim=(view["ylim"][0] + dy, view["ylim"][1] + dy))


def palatal_view(model=None) -> dict:
    """The palatal close-up's limits: PALATAL_VIEW for the default tongue, the same window
    around a speaker's own hard palate–velum junction."""
    return _shifted(PALATAL_VIEW, model)


def vcv_view(model=None) -> dict:
    """The sagittal view of Figures 3–9 (x 35–135, y 45–130 mm for the default tongue), moved
    with a speaker's junction."""
    return _shifted(dict(xlim=(35, 135), ylim=(45, 130)), model)


def model_or_default(model):
    if model is None:
        from ..model.params import TongueModel

        model = TongueModel.default()
    return model


def mark_contact(ax, nodes_mm, penetration_mm, model, **style):
    """Square markers on the dorsal nodes in contact (p > 0); returns how many."""
    d = np.asarray(model.mesh.dorsal_nodes)
    pen = np.asarray(penetration_mm)
    pen = pen[d] if len(pen) != len(d) else pen
    on = d[pen > 0]
    style = {"marker": "s", "ms": 6, "ls": "none", "mfc": "k", "mec": "k", **style}
    if len(on):
        ax.plot(nodes_mm[on, 0], nodes_mm[on, 1], **style)
    return len(on)


def vocal_tract_at(result, model, frame=0):
    """The vocal tract of ``result``'s record ``frame``: the model's, with the mandible, the
    lower incisor, the lips and the hyoid where the run's jaw and hyoid motion put them
    (:func:`tongue_ti.model.jaw.jaw_contours`); the model's own for a run without motion."""
    from dataclasses import replace

    from ..engine.motion import result_condyle_mm, result_motion
    from ..model.jaw import jaw_contours, jaw_rig

    motion = result_motion(result)
    if motion is None:
        return model.vocal_tract
    v = {k: a[0] for k, a in motion.at(result.time_s[frame]).items()}
    entry = result.config.get("motion") or {}
    glide = entry.get("glide_mm_per_deg")
    rig = jaw_rig(model, condyle_mm=result_condyle_mm(result), jaw_carries=entry.get("jaw_carries"),
                  **({"glide_mm_per_deg": glide} if glide is not None else {}))
    moved = jaw_contours(model.vocal_tract, rig, v["jaw_deg"], v["hyoid_mm"],
                         v["lip_protrusion_mm"], v["lip_rotation_deg"])
    return replace(model.vocal_tract, **moved)


MOVING_PARTS = ("mandible", "mandible_labial", "lower_incisor", "lower_lip", "upper_lip", "hyoid",
                "larynx")


def draw_moving_parts(ax, vocal_tract, **style):
    """The contours the jaw, the hyoid and the lips move (:data:`MOVING_PARTS`), e.g. dotted at
    a later frame; returns {name: line}."""
    out = {}
    for name in MOVING_PARTS:
        kw = {**VOCAL_TRACT_STYLE[name], **style}
        xy = getattr(vocal_tract, name)
        (out[name],) = ax.plot(xy[:, 0], xy[:, 1], zorder=1, **kw)
    return out
