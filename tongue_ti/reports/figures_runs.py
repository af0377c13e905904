"""Figures of V1-[k]-V2 runs: the four tracked nodes' trajectories and loops (Figures 6–9), the
tongue at closure against the virtual target (Figure 11), node 3 in all sequences (Figure 10),
the loop reversal by a [k] target shift (Figures 12–13), the run without palate (Figure 14),
and Table I's λ commands over time."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .figures_draw import (MUSCLE_COLOURS, PALATAL_VIEW, TRACKED_COLOURS, mark_contact, model_or_default,
                           draw_contour, draw_moving_parts, draw_vocal_tract, palatal_view,
                           set_sagittal_axes, vcv_view, vocal_tract_at)
from ..engine.motion import result_motion

__all__ = ["figure_vcv_trajectories", "figure11_closure_vs_target",
           "figure10_node3_all_sequences", "figure12_13_reversal", "figure14_no_palate",
           "figure_timing"]

V2_STYLES = {"i": dict(ls="-.", lw=1.4), "a": dict(ls="-", lw=1.6), "u": dict(ls=":", lw=1.8)}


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
    close-up (bottom); solid: initial vowel contour; dotted: contour just before release (and,
    for a run with jaw or hyoid motion, the jaw, lips and hyoid then, the solid ones at the
    start)."""
    model = model_or_default(model)
    fig = Figure(figsize=(7, 10))
    idx = result.closure_index
    release = idx[1] if idx is not None else len(result.time_s) - 1
    for k, view in enumerate((vcv_view(model), palatal_view(model))):
        ax = fig.add_subplot(2, 1, k + 1)
        draw_vocal_tract(ax, vocal_tract_at(result, model, 0), palate=result.palate or True)
        if result_motion(result) is not None:  # the jaw (hyoid, lips) just before release
            draw_moving_parts(ax, vocal_tract_at(result, model, max(0, release - 1)), ls=":")
        draw_contour(ax, result.nodes_mm[0], model.mesh, color="k", lw=1.4)
        draw_contour(ax, result.nodes_mm[max(0, release - 1)], model.mesh, color="k", ls=":", lw=1.2)
        _draw_tracked(ax, result)
        if idx is not None and result.palate:
            mid = (idx[0] + idx[1]) // 2
            mark_contact(ax, result.nodes_mm[mid], result.penetration_mm[mid], model,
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
    model = model_or_default(model)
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
    from ..paper.measures import V1_ORDER, closing_phase_index

    model = model_or_default(model)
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
    model = model_or_default(model)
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
    model = model_or_default(model)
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
    from ..model.control import Timing, load_targets, parse_sequence, sequence_schedule
    from ..model.muscles import MUSCLES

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
