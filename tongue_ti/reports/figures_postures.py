"""Figures of the tongue at rest and in settled postures: the mesh (Figure 1), the muscles
(Figure 2), each muscle alone (Figure 3), the vowel and [k] targets (Figures 4–5), any list of
shapes, and a speaker's rest mesh.  They take computed postures; computing them is the
package's job."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .figures_draw import (MUSCLE_COLOURS, SAGITTAL_VIEW, mark_contact, model_or_default, draw_contour,
                           draw_mesh, draw_vocal_tract, palatal_view, set_sagittal_axes, vcv_view)
from .figures_paths import FIG_DPI, legend_below, new_figure, palate_handles

__all__ = ["figure1_mesh", "figure2_muscles", "figure_shapes", "figure3_muscle_actions",
           "figure4_vowel_targets", "figure5_consonant_targets", "figure_speaker_rest"]


def figure1_mesh(model=None) -> Figure:
    """Figure 1: the FE mesh at rest inside the vocal-tract contours (mm).

    Fixed nodes (mandible and hyoid attachments) and the mouth-floor nodes (one-sided support,
    no downward motion) are marked. ``model`` defaults to ``TongueModel.default()``.
    """
    if model is None:
        from ..model.params import TongueModel

        model = TongueModel.default()
    mesh, vt = model.mesh, model.vocal_tract
    nodes = mesh.nodes

    fig = Figure(figsize=(7.2, 7.6), dpi=FIG_DPI)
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


def figure2_muscles(model=None) -> Figure:
    """Figure 2: each muscle's macro-fibres (bold) and its stiffening elements (shaded)."""
    from matplotlib.patches import Polygon

    from ..model.muscles import MUSCLE_NAMES, MUSCLES

    model = model_or_default(model)
    mesh, X = model.mesh, model.mesh.nodes
    fig = Figure(figsize=(14, 7.5), dpi=FIG_DPI)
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
                  labels=None, shape_label="settled tongue") -> Figure:
    """One panel per tongue shape (list of (N, 2) node arrays) over the vocal tract, the rest
    contour dotted, one legend under the panels (Figures 3–5)."""
    model = model_or_default(model)
    n = len(shapes)
    ncols = ncols or min(n, 4)
    nrows = int(np.ceil(n / ncols))
    fig = new_figure(max(6.4, 3.8 * ncols), 3.5 * nrows + 0.8)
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
    handles = [Line2D([], [], color="#c0392b", lw=1.8, label=shape_label)]
    if rest:
        handles.insert(0, Line2D([], [], color="k", ls=":", lw=1.0, label="rest shape"))
    legend_below(fig, handles + palate_handles(), ncol=4)
    return fig


def figure3_muscle_actions(equilibria, model=None, *, actions=None) -> Figure:
    """Figure 3: the settled tongue with each muscle recruited alone (seven panels, rest contour
    dotted, no palate).  ``equilibria`` {muscle: Equilibrium or exception} from
    :func:`tongue_ti.engine.simulate.single_muscle_equilibria`; ``actions`` (optional) the descriptors of
    :func:`tongue_ti.paper.muscle_actions`, printed in each panel."""
    from ..model.muscles import MUSCLE_NAMES, MUSCLES
    from ..paper.measures import recruited_fraction

    model = model_or_default(model)
    fig = Figure(figsize=(15, 7.2), dpi=FIG_DPI)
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
                        title="Figure 4 — vowel targets (with palate)",
                        shape_label="vowel target (with palate)")
    return fig


def figure5_consonant_targets(k_back_nodes, k_front_nodes, model=None, *,
                              palate_postures=None) -> Figure:
    """Figure 5: posterior and anterior virtual [k] targets and their palatal close-up.

    ``palate_postures`` {"k_back": Equilibrium, "k_front": Equilibrium} settled with the palate:
    the close-up then also draws their dorsum and marks the dorsal nodes in contact."""
    model = model_or_default(model)
    fig = new_figure(7.0, 13.0)
    colours = {"k_back": "#2471a3", "k_front": "#c0392b"}
    for k, (nodes, name, key) in enumerate(((k_back_nodes, "posterior (back) [k] target", "k_back"),
                                            (k_front_nodes, "anterior (front) [k] target", "k_front"))):
        ax = fig.add_subplot(3, 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract)
        draw_contour(ax, model.mesh.nodes, model.mesh, color="k", ls=":", lw=1.0)
        draw_contour(ax, nodes, model.mesh, color=colours[key], lw=1.8)
        ax.set_title(name + " (no palate)", fontsize=10)
        set_sagittal_axes(ax, **vcv_view(model), anterior_marker=(k == 0))
    ax = fig.add_subplot(3, 1, 3)
    draw_vocal_tract(ax, model.vocal_tract)
    d = model.mesh.dorsal_nodes
    ax.plot(k_back_nodes[d, 0], k_back_nodes[d, 1], "--", color=colours["k_back"], lw=1.8,
            label="posterior target (no palate)")
    ax.plot(k_front_nodes[d, 0], k_front_nodes[d, 1], "--", color=colours["k_front"], lw=1.8,
            label="anterior target (no palate)")
    pns = model.vocal_tract.hard_palate[-1]
    ax.plot(*pns, marker="|", ms=14, color="#555555", ls="none", label="hard palate | velum")
    # k_back's contact nodes as large open squares, k_front's as small filled ones, so that a
    # node both touch shows both
    for name, marks in (("k_back", dict(ms=10, mfc="none", mew=1.6)), ("k_front", dict(ms=5))):
        eq = (palate_postures or {}).get(name)
        if eq is None:
            continue
        colour = colours[name]
        ax.plot(eq.nodes_mm[d, 0], eq.nodes_mm[d, 1], color=colour, lw=1.2,
                label=f"{name} with the palate")
        mark_contact(ax, eq.nodes_mm, eq.penetration_mm, model, **{"mfc": colour, **marks},
                     mec=colour, label=f"{name}: nodes in contact")
    ax.set_title("palatal region", fontsize=10)
    set_sagittal_axes(ax, **palatal_view(model), anterior_marker=False)
    handles = ([Line2D([], [], color="k", ls=":", lw=1.0, label="rest shape")]
               + ax.get_legend_handles_labels()[0] + palate_handles())
    legend_below(fig, handles, ncol=2)
    return fig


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
