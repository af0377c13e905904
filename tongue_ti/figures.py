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
    "figure_stability_maps",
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
    other = np.setdiff1d(mesh.fixed_nodes, np.union1d(mesh.mandible_nodes, mesh.hyoid_nodes))
    if len(other):
        o = nodes[other]
        ax.plot(o[:, 0], o[:, 1], "s", ms=4, mfc="w", mec="k", ls="none",
                label=f"fixed: held with the tubercle ({len(o)})")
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
    view = palatal_view(model) if palate_view else vcv_view(model)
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


def _mark_contact(ax, nodes_mm, penetration_mm, model, **style):
    """Square markers on the dorsal nodes in contact (p > 0); returns how many."""
    d = np.asarray(model.mesh.dorsal_nodes)
    pen = np.asarray(penetration_mm)
    pen = pen[d] if len(pen) != len(d) else pen
    on = d[pen > 0]
    style = {"marker": "s", "ms": 6, "ls": "none", "mfc": "k", "mec": "k", **style}
    if len(on):
        ax.plot(nodes_mm[on, 0], nodes_mm[on, 1], **style)
    return len(on)


def figure5_consonant_targets(k_back_nodes, k_front_nodes, model=None, *,
                              palate_postures=None) -> Figure:
    """Figure 5: posterior and anterior virtual [k] targets and their palatal close-up.

    ``palate_postures`` {"k_back": Equilibrium, "k_front": Equilibrium} settled with the palate:
    the close-up then also draws their dorsum and marks the dorsal nodes in contact."""
    model = _model(model)
    fig = Figure(figsize=(6, 11))
    for k, (nodes, name) in enumerate(((k_back_nodes, "posterior (back) [k] target"),
                                       (k_front_nodes, "anterior (front) [k] target"))):
        ax = fig.add_subplot(3, 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract)
        draw_contour(ax, model.mesh.nodes, model.mesh, color="k", ls=":", lw=1.0)
        draw_contour(ax, nodes, model.mesh, color="#c0392b", lw=1.8)
        ax.set_title(name)
        set_sagittal_axes(ax, **vcv_view(model), anterior_marker=(k == 0))
    ax = fig.add_subplot(3, 1, 3)
    draw_vocal_tract(ax, model.vocal_tract)
    d = model.mesh.dorsal_nodes
    ax.plot(k_back_nodes[d, 0], k_back_nodes[d, 1], "k:", lw=1.6, label="posterior target")
    ax.plot(k_front_nodes[d, 0], k_front_nodes[d, 1], "k-", lw=2.4, label="anterior target")
    pns = model.vocal_tract.hard_palate[-1]
    ax.plot(*pns, marker="|", ms=14, color="#555555", ls="none", label="hard palate | velum")
    # k_back's contact nodes as large open squares, k_front's as small filled ones, so that a
    # node both touch shows both
    for name, colour, marks in (("k_back", "#2471a3", dict(ms=10, mfc="none", mew=1.6)),
                                ("k_front", "#c0392b", dict(ms=5))):
        eq = (palate_postures or {}).get(name)
        if eq is None:
            continue
        ax.plot(eq.nodes_mm[d, 0], eq.nodes_mm[d, 1], color=colour, lw=1.0,
                label=f"{name} with the palate")
        _mark_contact(ax, eq.nodes_mm, eq.penetration_mm, model, **{"mfc": colour, **marks},
                      mec=colour, label=f"{name}: nodes in contact")
    ax.legend(fontsize=7)
    ax.set_title("palatal region")
    set_sagittal_axes(ax, **palatal_view(model), anterior_marker=False)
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
    for k, view in enumerate((vcv_view(model), palatal_view(model))):
        ax = fig.add_subplot(2, 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract, palate=result.palate or True)
        draw_contour(ax, result.nodes_mm[0], model.mesh, color="k", lw=1.4)
        draw_contour(ax, result.nodes_mm[max(0, release - 1)], model.mesh, color="k", ls=":", lw=1.2)
        _draw_tracked(ax, result)
        if idx is not None and result.palate:
            mid = (idx[0] + idx[1]) // 2
            _mark_contact(ax, result.nodes_mm[mid], result.penetration_mm[mid], model,
                          label=f"in contact at mid-closure ({1e3 * result.time_s[mid]:.0f} ms)")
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


# ============================================================================================
# Figures 3, 4, 10, 12–14 and the sequence animation (issue 4)
# ============================================================================================
__all__ += ["figure3_muscle_actions", "figure4_vowel_targets", "figure10_node3_all_sequences",
            "figure12_13_reversal", "figure14_no_palate", "figure_timing",
            "sequence_animation", "sequence_animation_html", "animate_sequence"]

V2_STYLES = {"i": dict(ls="-.", lw=1.4), "a": dict(ls="-", lw=1.6), "u": dict(ls=":", lw=1.8)}
TRACKED_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728")


def figure3_muscle_actions(equilibria, model=None, *, actions=None) -> Figure:
    """Figure 3: the settled tongue with each muscle recruited alone (seven panels, rest contour
    dotted, no palate).  ``equilibria`` {muscle: Equilibrium or exception} from
    :func:`tongue_ti.simulate.single_muscle_equilibria`; ``actions`` (optional) the descriptors of
    :func:`tongue_ti.paper.muscle_actions`, printed in each panel."""
    from .muscles import MUSCLE_NAMES, MUSCLES
    from .measures import recruited_fraction

    model = _model(model)
    fig = Figure(figsize=(15, 7.2))
    for k, m in enumerate(MUSCLES):
        ax = fig.add_subplot(2, 4, k + 1)
        draw_vocal_tract(ax, model.vocal_tract, palate=True)
        draw_contour(ax, model.mesh.nodes, model.mesh, color="k", ls=":", lw=1.0)
        eq = equilibria.get(m)
        if eq is None or isinstance(eq, BaseException):
            ax.text(0.5, 0.5, f"no equilibrium\n{type(eq).__name__}", transform=ax.transAxes,
                    ha="center", va="center", color="#9b1c1c", fontsize=9)
        else:
            draw_contour(ax, eq.nodes_mm, model.mesh, color=MUSCLE_COLOURS[m], lw=2.0)
            F = float(np.asarray(eq.muscle_force_n)[k])
            txt = f"λ = {recruited_fraction(eq, m, model):.2f} × rest, F = {F:.2f} N"
            if actions and m in actions and actions[m].get("holds") is not None:
                a = actions[m]
                txt += f"\nbody dx {a['body_dx']:+.1f}, dorsum dy {a['dorsum_dy']:+.1f} mm"
            ax.text(0.97, 0.04, txt, transform=ax.transAxes, ha="right", va="bottom", fontsize=7.5,
                    bbox=dict(fc="white", ec="0.7", lw=0.5, alpha=0.9))
        ax.set_title(f"{m}: {MUSCLE_NAMES[m]}", fontsize=9)
        set_sagittal_axes(ax, xlim=(35, 140), ylim=(45, 130), anterior_marker=(k == 0))
    ax = fig.add_subplot(2, 4, 8)
    ax.set_axis_off()
    ax.text(0.02, 0.95, "dotted: rest contour\ncoloured: the muscle alone recruited\n"
                        "(other muscles silent, no palate)", va="top", fontsize=9,
            transform=ax.transAxes)
    fig.suptitle("Figure 3 — tongue deformation by each muscle alone")
    fig.tight_layout()
    return fig


def figure4_vowel_targets(vowel_equilibria, model=None) -> Figure:
    """Figure 4: the vowel targets [i], [a], [u] (equilibria with the palate), one panel each,
    rest contour dotted. ``vowel_equilibria`` {name: Equilibrium}."""
    names = [n for n in ("i", "a", "u") if n in vowel_equilibria] or list(vowel_equilibria)
    fig = figure_shapes([vowel_equilibria[n].nodes_mm for n in names], model,
                        labels=[f"[{n}] target" for n in names], ncols=len(names),
                        title="Figure 4 — vowel targets (with palate)")
    return fig


def _closing_arrow(ax, path, i0, i1, colour):
    """An arrow along ``path`` (T, 2) in the middle of the closing phase [i0, i1]."""
    i1 = min(i1, len(path) - 1)
    if i1 - i0 < 2:
        return
    a = i0 + (i1 - i0) // 2
    b = min(i1, a + max(1, (i1 - i0) // 4))
    if np.linalg.norm(path[b] - path[a]) < 1e-6:
        return
    ax.annotate("", xy=tuple(path[b]), xytext=tuple(path[a]),
                arrowprops=dict(arrowstyle="-|>", color=colour, lw=1.4, mutation_scale=14))


def figure10_node3_all_sequences(results, model=None, *, node=2) -> Figure:
    """Figure 10: node 3 ("second from the back") in all V1-[k]-V2 sequences; one panel per V1
    ([ik]-V2, [ak]-V2, [uk]-V2 from top), V2 by line style ([i] dash-dot, [a] solid, [u] dotted),
    arrows on the closing phase.  ``results`` {sequence: SimulationResult}."""
    from .measures import V1_ORDER, closing_phase_index

    model = _model(model)
    fig = Figure(figsize=(6.5, 11))
    colours = {"i": "#1f77b4", "a": "#d62728", "u": "#2ca02c"}
    for k, v1 in enumerate(V1_ORDER):
        ax = fig.add_subplot(3, 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract)
        pts = []
        for s, r in results.items():
            if s[0] != v1 or r is None:
                continue
            p = r.tracked_path_mm()[:, node]
            pts.append(p)
            ax.plot(p[:, 0], p[:, 1], color=colours[s[2]], label=f"[{s}]", **V2_STYLES[s[2]])
            ax.plot(p[0, 0], p[0, 1], "o", mfc="white", mec=colours[s[2]], ms=5)
            i0, i1 = closing_phase_index(r)
            _closing_arrow(ax, p, i0, i1, "k")
            idx = r.closure_index
            if idx is not None:
                ax.plot(*p[idx[0]], "|", color=colours[s[2]], ms=9, mew=2)
        if pts:
            allp = np.vstack(pts)
            cx, cy = allp.mean(axis=0)
            half = max(6.0, 0.6 * np.ptp(allp, axis=0).max())
            set_sagittal_axes(ax, xlim=(cx - 1.6 * half, cx + 1.6 * half),
                              ylim=(cy - half, cy + half), anterior_marker=(k == 0))
            ax.legend(fontsize=8, loc="lower right")
        else:
            set_sagittal_axes(ax, **PALATAL_VIEW, anterior_marker=(k == 0))
        ax.set_title(f"[{v1}k]-V2: node 3 (| closure onset, arrow: closing phase)", fontsize=9)
    fig.suptitle("Figure 10 — node 3 in all sequences, grouped by V1")
    fig.tight_layout()
    return fig


def _trajectory_panel(ax, result, model, *, view=PALATAL_VIEW, palate=True, marker_start=True,
                      style="-", label=True):
    draw_vocal_tract(ax, model.vocal_tract, palate=palate)
    idx = result.closure_index
    release = idx[1] if idx is not None else len(result.time_s) - 1
    draw_contour(ax, result.nodes_mm[0], model.mesh, color="k", lw=1.4)
    draw_contour(ax, result.nodes_mm[max(0, release - 1)], model.mesh, color="k", ls=":", lw=1.2)
    p = result.tracked_path_mm()
    for j in range(p.shape[1]):
        ax.plot(p[:, j, 0], p[:, j, 1], style, color=TRACKED_COLOURS[j], lw=1.4,
                label=f"node {j + 1}" if label else None)
        if marker_start:
            ax.plot(p[0, j, 0], p[0, j, 1], "o", mfc="white", mec=TRACKED_COLOURS[j], ms=5)
    set_sagittal_axes(ax, **view, anterior_marker=False)


def figure12_13_reversal(search, model=None) -> Figure:
    """Figures 12–13: top, the original (dotted) and boundary (bold) virtual [k] targets; bottom,
    the four tracked nodes in the sequence with the boundary target (palatal close-up; solid:
    initial vowel contour, dotted: just before release, open circles: starting points).
    ``search`` a :class:`tongue_ti.paper.ReversalSearch`; without a boundary, the bottom panel
    shows the run with the largest shift."""
    model = _model(model)
    fig = Figure(figsize=(7, 10))
    ax = fig.add_subplot(2, 1, 1)
    draw_vocal_tract(ax, model.vocal_tract)
    orig, bound = search.target_nodes
    if orig is not None:
        draw_contour(ax, orig, model.mesh, color="k", ls=":", lw=1.4, label="original target")
    if bound is not None:
        draw_contour(ax, bound, model.mesh, color="k", lw=2.4, label="boundary target")
    ax.axvline(search.pns_x_mm, color="0.6", lw=0.8, ls="--")
    ax.text(search.pns_x_mm + 0.5, 126, "PNS", fontsize=8, color="0.4")
    set_sagittal_axes(ax, xlim=(35, 135), ylim=(45, 130))
    ax.legend(fontsize=8, loc="lower right")
    if search.found:
        ax.set_title(f"[{search.sequence}]: {search.direction} shift of λ by "
                     f"{search.boundary_shift_mm:.2f} mm (GGp/STY) reverses node 3", fontsize=9)
        run = search.boundary
    else:
        ok = [j for j in np.argsort(search.shifts_mm) if search.results[j] is not None]
        n_failed = len(search.results) - len(ok)
        reached = max(search.shifts_mm[j] for j in ok)
        note = f"; {n_failed} shifted run(s) failed" if n_failed else ""
        ax.set_title(f"[{search.sequence}]: no reversal found; largest {search.direction} shift "
                     f"that ran {reached:.1f} mm{note}", fontsize=9)
        run = search.results[ok[-1]]
    ax = fig.add_subplot(2, 1, 2)
    _trajectory_panel(ax, run, model)
    ax.legend(fontsize=8, loc="lower right")
    on, off = run.closure_s
    when = f"closure {1e3 * on:.0f}–{1e3 * off:.0f} ms" if run.closure_index else "no palatal contact"
    if search.found:
        which = "the boundary target"
    else:
        j = int(np.argmax([search.shifts_mm[k] if search.results[k] is not None else -1
                           for k in range(len(search.results))]))
        which = f"the largest shift that ran ({search.shifts_mm[j]:.1f} mm)"
    ax.set_title(f"tracked nodes with {which}; {when}", fontsize=9)
    n = "12" if search.direction == "backward" else "13"
    fig.suptitle(f"Figure {n} — [{search.sequence}] loop reversal by [k] target shift")
    fig.tight_layout()
    return fig


def figure14_no_palate(comparison, model=None) -> Figure:
    """Figure 14: top, [aka] without palate (palatal contour as reference), the virtual [k]
    target dotted, the initial contour solid and the node positions at the three instants
    (circles: node 3 passes up through the palate line, squares: node 2 does, triangles: just
    before node 3 passes down); bottom, the trajectories with (dashed) and without (solid)
    palate.  ``comparison`` a :class:`tongue_ti.paper.PalateComparison`."""
    model = _model(model)
    fig = Figure(figsize=(7, 10))
    res = comparison.without_palate
    ax = fig.add_subplot(2, 1, 1)
    draw_vocal_tract(ax, model.vocal_tract, palate=True)
    draw_contour(ax, res.nodes_mm[0], model.mesh, color="k", lw=1.4)
    draw_contour(ax, comparison.target_nodes, model.mesh, color="k", ls=":", lw=1.2)
    p = res.tracked_path_mm()
    for j in range(p.shape[1]):
        ax.plot(p[:, j, 0], p[:, j, 1], "-", color=TRACKED_COLOURS[j], lw=1.3, label=f"node {j + 1}")
    marks = (("node3_up", "o", "node 3 passes up"), ("node2_up", "s", "node 2 passes up"),
             ("node3_down", "^", "before node 3 passes down"))
    for key, mk, lab in marks:
        i = comparison.instants.get(key)
        if i is None:
            ax.plot([], [], mk, mfc="white", mec="k", ls="none", label=f"{lab}: not reached")
            continue
        ax.plot(p[i, :, 0], p[i, :, 1], mk, mfc="white", mec="k", ms=7, ls="none",
                label=f"{lab} ({1e3 * res.time_s[i]:.0f} ms)")
    set_sagittal_axes(ax, xlim=(60, 125), ylim=(85, 130))
    ax.legend(fontsize=7.5, loc="lower left")
    ax.set_title(f"[{comparison.sequence}] without palate (palatal contour for reference)", fontsize=9)
    ax = fig.add_subplot(2, 1, 2)
    draw_vocal_tract(ax, model.vocal_tract, palate=True)
    q = comparison.with_palate.tracked_path_mm()
    for j in range(p.shape[1]):
        ax.plot(p[:, j, 0], p[:, j, 1], "-", color=TRACKED_COLOURS[j], lw=1.3,
                label="without palate" if j == 0 else None)
        ax.plot(q[:, j, 0], q[:, j, 1], "--", color=TRACKED_COLOURS[j], lw=1.3,
                label="with palate" if j == 0 else None)
    set_sagittal_axes(ax, xlim=(60, 125), ylim=(85, 130), anterior_marker=False)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title("with (dashed) and without (solid) palate, same commands", fontsize=9)
    fig.suptitle("Figure 14 — the palate's influence on [aka]")
    fig.tight_layout()
    return fig


def figure_timing(timing=None, targets=None, sequence="aka") -> Figure:
    """Table I as a picture: λ(t) of each muscle for ``sequence`` with Table I's timing
    (phases shaded)."""
    from .control import Timing, load_targets, parse_sequence, sequence_schedule
    from .muscles import MUSCLES

    timing = Timing.from_any(timing)
    table = load_targets()
    table.update(targets or {})
    seq = parse_sequence(sequence)
    knots, lam = sequence_schedule(seq, table, timing)
    fig = Figure(figsize=(8, 4.2))
    ax = fig.add_subplot(1, 1, 1)
    for k, m in enumerate(MUSCLES):
        ax.plot(1e3 * knots, lam[:, k], "-o", ms=3, color=MUSCLE_COLOURS[m], label=m)
    names = ("V1 hold", "V1→[k]", "[k] hold", "[k]→V2", "V2 hold")
    for j in range(5):
        if j % 2 == 1:
            ax.axvspan(1e3 * knots[j], 1e3 * knots[j + 1], color="0.92", zorder=0)
        ax.text(1e3 * (knots[j] + knots[j + 1]) / 2, 1.0, names[j], transform=ax.get_xaxis_transform(),
                ha="center", va="bottom", fontsize=8)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel("λ (mm)")
    ax.legend(fontsize=7, ncol=4, loc="upper right")
    ax.set_title(f"Table I timing, λ commands of [{seq.text}]", fontsize=10, pad=16)
    fig.tight_layout()
    return fig


def figure_sensitivity(sensitivity, sequences=None) -> Figure:
    """Node 3's forward slide during closure against the inertia width (mass), one line per
    Rayleigh α, one panel per sequence; the shipped default circled, a failed run or one
    without closure left out.  ``sensitivity`` a :class:`tongue_ti.sensitivity.SensitivityResult`;
    ``sequences`` default its slide-table sequences ([aka], [uku], [iki], [ika] when run)."""
    sens = sensitivity
    sequences = sens.slide_sequences(sequences)
    widths = np.asarray(sens.widths_mm, float)
    masses = {c.combination.inertia_width_mm: c.combination.mass_g for c in sens.combinations}
    n = len(sequences)
    ncols = min(n, 2)
    nrows = -(-n // ncols)
    fig = Figure(figsize=(4.2 * ncols, 3.4 * nrows))
    cmap = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"]
    d = sens.default_index
    for k, s in enumerate(sequences):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        grid = sens.slide_grid_mm(s)
        for j, a in enumerate(sens.alphas_per_s):
            ax.plot(widths, grid[:, j], "-o", ms=4, color=cmap[j % len(cmap)],
                    label=f"α = {a:g} 1/s")
        if d is not None:
            i, j = divmod(d, len(sens.alphas_per_s))
            if np.isfinite(grid[i, j]):
                ax.plot(widths[i], grid[i, j], "o", ms=11, mfc="none", mec="k", mew=1.4,
                        label="default")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.set_xticks(widths)
        ax.set_xticklabels([f"{w:g}\n{masses.get(w, float('nan')):.0f} g" for w in widths],
                           fontsize=8)
        ax.set_xlabel("inertia width (mm) / tongue mass", fontsize=8)
        ax.set_ylabel("node 3 forward slide (mm)", fontsize=8)
        ax.set_title(f"[{s}]", fontsize=10)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle("Node 3's forward slide during closure over mass and damping"
                 + (" (quick)" if sens.quick else ""), fontsize=10)
    fig.tight_layout()
    return fig


def sequence_animation(result, model=None, *, max_frames=60, interval_ms=80, view=None):
    """A matplotlib FuncAnimation of a run: tongue contour, tracked-node trails and time, at most
    ``max_frames`` frames evenly spaced over the run.  Returns (animation, figure)."""
    from matplotlib.animation import FuncAnimation
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    model = _model(model)
    T = len(result.time_s)
    frames = np.unique(np.linspace(0, T - 1, max(2, min(max_frames, T))).round().astype(int))
    fig = Figure(figsize=(5.0, 4.2), dpi=72)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    draw_vocal_tract(ax, model.vocal_tract, palate=result.palate)
    draw_contour(ax, result.nodes_mm[0], model.mesh, color="0.6", ls=":", lw=1.0)
    (contour,) = ax.plot([], [], color="#c0392b", lw=1.8)
    p = result.tracked_path_mm()
    trails = [ax.plot([], [], "-", color=TRACKED_COLOURS[j], lw=1.2)[0] for j in range(p.shape[1])]
    heads = [ax.plot([], [], "o", color=TRACKED_COLOURS[j], ms=4)[0] for j in range(p.shape[1])]
    label = ax.text(0.98, 0.97, "", transform=ax.transAxes, ha="right", va="top", fontsize=9)
    set_sagittal_axes(ax, **(view or dict(xlim=(40, 135), ylim=(50, 130))))
    contact = result.in_contact

    def update(i):
        xy = geometry.outline(result.nodes_mm[i], model.mesh)
        contour.set_data(xy[:, 0], xy[:, 1])
        for j in range(p.shape[1]):
            trails[j].set_data(p[: i + 1, j, 0], p[: i + 1, j, 1])
            heads[j].set_data([p[i, j, 0]], [p[i, j, 1]])
        label.set_text(f"[{result.sequence}] t = {1e3 * result.time_s[i]:.0f} ms"
                       + ("  contact" if contact[i] else ""))
        return [contour, label, *trails, *heads]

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


# ============================================================================================
# Speakers (issue 16)
# ============================================================================================
def figure_speaker_rest(model, name="") -> Figure:
    """A speaker's rest mesh in its vocal tract (Figure 1's drawing), its hard palate–velum
    junction marked."""
    fig = figure1_mesh(model)
    ax = fig.axes[0]
    jx, jy = model.vocal_tract.hard_palate[-1]
    ax.plot([jx], [jy], marker="|", ms=16, mew=2, color="#c0392b", ls="none")
    ax.annotate("hard palate | velum", xy=(jx, jy), xytext=(4, 10), textcoords="offset points",
                fontsize=8, color="#c0392b")
    ax.set_title(f"speaker {name}: " + ax.get_title(), fontsize=10)
    return fig


def figure_speakers_slides(rows, sequences=("aka", "uku", "iki", "ika")) -> Figure:
    """Node 3's forward slide during the closure per sequence, one marker per speaker (the
    default model a black star); filled: counter-clockwise (forward) loop, open: clockwise;
    a run without closure or that diverged is listed under the axis instead."""
    fig = Figure(figsize=(8.2, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    speakers = sorted({r["speaker"] for r in rows if r["speaker"] != "default"})
    markers = dict(zip(speakers, ("o", "s", "^", "D", "v", "P", "X", "h")))
    colours = dict(zip(speakers, ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                  "#8c564b", "#e377c2", "#7f7f7f")))
    missing = []
    for r in rows:
        if r["sequence"] not in sequences:
            continue
        k = sequences.index(r["sequence"])
        v = r.get("node3_forward_slide_mm", float("nan"))
        if r["status"] == "diverged" or not np.isfinite(v):
            missing.append(f"{r['speaker']} [{r['sequence']}]: "
                           + ("diverged" if r["status"] == "diverged" else "no closure"))
            continue
        ccw = r["node3_loop"] == "counter-clockwise"
        if r["speaker"] == "default":
            ax.plot(k, v, marker="*", ms=15, color="k", mfc="k" if ccw else "w", ls="none")
            continue
        j = speakers.index(r["speaker"])
        c = colours[r["speaker"]]
        ax.plot(k + 0.08 * (j - (len(speakers) - 1) / 2), v, marker=markers[r["speaker"]], ms=8,
                color=c, mfc=c if ccw else "w", mew=1.6, ls="none")
    for name in speakers:
        ax.plot([], [], marker=markers[name], color=colours[name], ls="none", label=name)
    ax.plot([], [], marker="*", color="k", ms=12, ls="none", label="default model")
    ax.plot([], [], marker="o", color="0.4", mfc="0.4", ls="none", label="filled: forward loop")
    ax.plot([], [], marker="o", color="0.4", mfc="w", ls="none", label="open: backward loop")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xticks(range(len(sequences)), [f"[{s}]" for s in sequences])
    ax.set_xlim(-0.5, len(sequences) - 0.5)
    ax.set_ylabel("node 3 forward slide during closure (mm)")
    ax.legend(fontsize=7.5, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(True, axis="y", lw=0.3, alpha=0.6)
    if missing:
        ax.set_title("not shown: " + "; ".join(missing), fontsize=7.5, wrap=True)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------------------
# stability maps (issue 17)
# --------------------------------------------------------------------------------------------
_LOOP_COLOURS = {1: "#2b6cb0", -1: "#dd8452"}  # counter-clockwise (forward) / clockwise


def _cell_edges(v):
    v = np.asarray(v, float)
    if len(v) == 1:
        return np.array([v[0] - 1.0, v[0] + 1.0])
    mid = 0.5 * (v[1:] + v[:-1])
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def _mark_unmeasured(ax, smap, B, S):
    """Hatch the points outside the λ range, cross the failed runs."""
    from matplotlib.patches import Rectangle

    from .stability import OUTSIDE

    eb, es = _cell_edges(B), _cell_edges(S)
    st = smap.status()
    for i in range(st.shape[0]):
        for j in range(st.shape[1]):
            w, h = eb[j + 1] - eb[j], es[i + 1] - es[i]
            if st[i, j] == OUTSIDE:
                ax.add_patch(Rectangle((eb[j], es[i]), w, h, facecolor="0.92", edgecolor="0.6",
                                       hatch="///", lw=0.0))
            elif st[i, j] == "failed":
                ax.add_patch(Rectangle((eb[j], es[i]), w, h, facecolor="0.25", edgecolor="none"))
                ax.plot(B[j], S[i], "x", color="w", ms=6, mew=1.5)


def _mark_references(ax, smap, B, S, *, legend=True):
    """The shipped target, the ±5 % neighbourhood, the Figure 12–13 line (s = 0) with the
    paper's threshold for this sequence and, when the map shows one, the model's reversal of
    node 3's slide along it."""
    from matplotlib.patches import Rectangle

    from .judges import LARGE_SHIFT, SMALL_SHIFT
    from .stability import NEIGHBOURHOOD

    h = 100 * NEIGHBOURHOOD
    ax.add_patch(Rectangle((-h, -h), 2 * h, 2 * h, fill=False, ec="k", lw=1.3, ls="-",
                           label="±5 % neighbourhood"))
    ax.axhline(0.0, color="k", lw=0.8, ls=":", label="Fig 12–13 direction (s = 0)")
    if smap.sequence.startswith("i"):
        x, txt = -100 * SMALL_SHIFT, "paper Fig 13: reversal within 5 % forward"
    else:
        x, txt = 100 * LARGE_SHIFT, "paper Fig 12: reversal only beyond 10 % backward"
    if B.min() - 1e-9 <= x <= B.max() + 1e-9:
        ax.axvline(x, color="#7b2cbf", lw=1.3, ls="--", label=txt)
    ax.plot(0, 0, "*", ms=14, mfc="yellow", mec="k", mew=1.0, label="shipped target", zorder=5)
    rev = smap.reversals()["slide"]
    side = "forward" if smap.sequence.startswith("i") else "backward"
    if rev[side] is not None:
        xb = 100 * rev[side] * (-1 if side == "forward" else 1)
        ax.plot(xb, 0, "D", ms=8, mfc="none", mec="#7b2cbf", mew=1.8, zorder=5,
                label=f"model: first slide reversal {side} (Fig {13 if side == 'forward' else 12})")


def figure_stability_maps(maps, *, sequences=None) -> Figure:
    """The stability maps: one row per sequence, node 3's forward slide during closure (left,
    mm, + forward; the zero contour drawn) and its loop orientation (right: blue
    counter-clockwise = the paper's forward loop, orange clockwise; a dot marks a point whose
    |loop area| lies within the edge band) over balance b (x, % of rest λ_GGp, + backward:
    more STY, less GGp) and strength s (y, % of rest λ, + stronger).  Hatched: outside the
    model's λ range (not run); dark with a cross: a failed run; light grey on the slide map:
    no closure.  ``maps`` {sequence: :class:`tongue_ti.stability.StabilityMap`}."""
    from matplotlib.colors import ListedColormap, TwoSlopeNorm

    from .judges import EDGE_BAND

    sequences = list(maps) if sequences is None else list(sequences)
    n = len(sequences)
    fig = Figure(figsize=(11.5, 4.1 * n + 0.6))
    for r, seq in enumerate(sequences):
        smap = maps[seq]
        B = 100 * np.asarray(smap.grid.balance)
        S = 100 * np.asarray(smap.grid.strength)
        eb, es = _cell_edges(B), _cell_edges(S)
        slide = smap.forward_slide_mm()
        measured = smap.measured()
        # slide map
        ax = fig.add_subplot(n, 2, 2 * r + 1)
        finite = slide[np.isfinite(slide)]
        lim = max(float(np.abs(finite).max()) if finite.size else 1.0, 0.1)
        ax.pcolormesh(eb, es, np.where(measured & ~np.isfinite(slide), 1.0, np.nan),
                      cmap=ListedColormap(["0.82"]), shading="flat")
        pm = ax.pcolormesh(eb, es, np.ma.masked_invalid(slide), cmap="RdBu",
                           norm=TwoSlopeNorm(0.0, -lim, lim), shading="flat")
        if finite.size and len(B) > 1 and len(S) > 1 and finite.min() < 0 < finite.max():
            ax.contour(B, S, np.ma.masked_invalid(slide), levels=[0.0], colors="k",
                       linewidths=1.6)
        cb = fig.colorbar(pm, ax=ax, shrink=0.9)
        cb.set_label("node 3 forward slide (mm)", fontsize=8)
        _mark_unmeasured(ax, smap, B, S)
        _mark_references(ax, smap, B, S)
        ax.set_title(f"[{seq}] ({smap.target_name}): node 3 slide during closure "
                     "(black line: 0)", fontsize=9)
        # orientation map
        ax2 = fig.add_subplot(n, 2, 2 * r + 2)
        o = smap.orientation().astype(float)
        o[o == 0] = np.nan
        ax2.pcolormesh(eb, es, np.ma.masked_invalid(o),
                       cmap=ListedColormap([_LOOP_COLOURS[-1], _LOOP_COLOURS[1]]), vmin=-1, vmax=1,
                       shading="flat")
        area = np.abs(smap.loop_area_mm2())
        ii, jj = np.nonzero(measured & (area <= EDGE_BAND["mm²"]))
        if len(ii):
            ax2.plot(B[jj], S[ii], "o", ms=4, color="k", label="|loop area| ≤ "
                     f"{EDGE_BAND['mm²']:g} mm²")
        _mark_unmeasured(ax2, smap, B, S)
        _mark_references(ax2, smap, B, S)
        sh = smap.share()
        share = "n/a" if not np.isfinite(sh["share"]) else f"{100 * sh['share']:.0f} %"
        ax2.set_title(f"[{seq}]: node 3 loop orientation; ±5 % square keeps the target's: "
                      f"{share} ({sh['kept']}/{sh['measured']})", fontsize=8.5)
        for a in (ax, ax2):
            a.set_xlim(eb[0], eb[-1])
            a.set_ylim(es[0], es[-1])
            a.set_xlabel("balance b (% of rest λ_GGp;  ← forward: more GGp | backward: more "
                         "STY →)", fontsize=8)
            a.set_ylabel("strength s (% of rest λ; ↑ stronger)", fontsize=8)
            a.tick_params(labelsize=8)
    from matplotlib.patches import Patch

    handles, labels = [], []
    for a in fig.axes:  # every marker once, whichever row drew it
        for h_, l_ in zip(*a.get_legend_handles_labels()):
            if l_ not in labels:
                handles.append(h_)
                labels.append(l_)
    handles += [Patch(facecolor=_LOOP_COLOURS[1]), Patch(facecolor=_LOOP_COLOURS[-1]),
                Patch(facecolor="0.92", edgecolor="0.6", hatch="///"),
                Patch(facecolor="0.25"), Patch(facecolor="0.82")]
    labels += ["loop counter-clockwise (paper's forward loop)", "loop clockwise",
               "outside the λ range (not run)", "failed run", "no closure (slide)"]
    fig.legend(handles, labels, loc="upper center", ncol=4, fontsize=7.5, frameon=False,
               bbox_to_anchor=(0.5, 1.0))
    quick = any(maps[s].quick for s in sequences)
    fig.suptitle("Stability of node 3's slide and loop over changes of the [k] target"
                 + (" (quick)" if quick else ""), fontsize=10, y=1.0 - 0.55 / fig.get_figheight())
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.9 / fig.get_figheight()))
    return fig
