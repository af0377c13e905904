"""Figures of V1-[k]-V2 runs: the four tracked nodes' trajectories and loops (Figures 6–9), the
tongue at closure against the virtual target (Figure 11), node 3 in all sequences (Figure 10),
the loop reversal by a [k] target shift (Figures 12–13), the run without palate (Figure 14),
and Table I's λ commands over time."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..engine.motion import result_motion
from .figures_draw import (MUSCLE_COLOURS, PALATAL_VIEW, TRACKED_COLOURS, draw_moving_parts,
                           draw_vocal_tract, mark_contact, model_or_default, set_sagittal_axes,
                           vcv_view, vocal_tract_at)
from .figures_paths import (TARGET_COLOUR, TONGUE_EDGE, draw_timed_path, draw_tongue,
                            event_handles, legend_below, new_figure, palate_handles, path_view,
                            tongue_handles)

__all__ = ["figure_vcv_trajectories", "figure11_closure_vs_target",
           "figure10_node3_all_sequences", "figure12_13_reversal", "figure14_no_palate",
           "figure_timing"]

V2_STYLES = {"i": dict(ls="-.", lw=1.4), "a": dict(ls="-", lw=1.6), "u": dict(ls=":", lw=1.8)}


_ORIENTATION = {"counter-clockwise": "ccw (forward)", "clockwise": "cw (backward)", "none": "none"}


def _node_paths(ax, result, *, n_arrows=6, ls="-", lw=1.6, label=True, numbers=False,
                alpha=1.0, zorder=4, start=True):
    """The four tracked nodes' paths with direction arrows, start, closure onset and release."""
    p = result.tracked_path_mm()
    for j in range(p.shape[1]):
        draw_timed_path(ax, p[:, j], TRACKED_COLOURS[j], closure_index=result.closure_index,
                        n_arrows=n_arrows, ls=ls, lw=lw, alpha=alpha, zorder=zorder,
                        label=f"node {j + 1}" if label else None, start=start)
        if numbers:
            ax.annotate(str(j + 1), xy=tuple(p[0, j]), xytext=(-9, -9), textcoords="offset points",
                        fontsize=9, fontweight="bold", color=TRACKED_COLOURS[j], ha="center",
                        va="center", zorder=zorder + 2)
    return p


def _node_handles():
    from matplotlib.lines import Line2D

    return [Line2D([], [], color=c, lw=2, label=f"node {j + 1}")
            for j, c in enumerate(TRACKED_COLOURS)]


def _loops_text(result) -> str:
    return "loops, nodes 1–4: " + ", ".join(_ORIENTATION.get(o, o) for o in result.loop_orientation())


def _contact_handle(result, n_contact):
    from matplotlib.lines import Line2D

    idx = result.closure_index
    if not n_contact or idx is None:
        return []
    t = 1e3 * result.time_s[(idx[0] + idx[1]) // 2]
    return [Line2D([], [], marker="s", ms=5, ls="none", mfc="k", mec="k",
                   label=f"in contact at mid-closure ({t:.0f} ms)")]


def _node_closeups(fig, cells, result, model, release):
    """One close-up per tracked node, each zoomed on that node's path, titled with its loop's
    orientation and its slide (forward_slide_mm)."""
    p = result.tracked_path_mm()
    slide = result.forward_slide_mm()
    orient = result.loop_orientation()
    for j, cell in enumerate(cells):
        ax = fig.add_subplot(cell)
        draw_vocal_tract(ax, model.vocal_tract, palate=True, fill=False)
        draw_tongue(ax, result.nodes_mm[0], model.mesh, lw=1.2)
        draw_tongue(ax, result.nodes_mm[max(0, release - 1)], model.mesh, fill=False, ls="--",
                    lw=1.1)
        draw_timed_path(ax, p[:, j], TRACKED_COLOURS[j], closure_index=result.closure_index,
                        n_arrows=6, lw=2.0, arrow_scale=15)
        set_sagittal_axes(ax, **path_view(p[:, j], pad_mm=1.2, min_half_mm=2.5, aspect=1.3),
                          anterior_marker=False)
        ax.set_xlabel("x (mm)", fontsize=8)
        ax.set_ylabel("y (mm)", fontsize=8)
        ax.tick_params(labelsize=7.5)
        fw = "no closure" if not np.isfinite(slide[j]) else f"slide {slide[j]:+.2f} mm"
        ax.set_title(f"node {j + 1}: {_ORIENTATION.get(orient[j], orient[j])}; {fw}",
                     fontsize=9, color=TRACKED_COLOURS[j])


def figure_vcv_trajectories(result, model=None, *, title=None) -> Figure:
    """Figures 6–9: the four tracked nodes in one V1-[k]-V2 run: the sagittal view (top) and one
    close-up per node (bottom, each titled with its loop's orientation and its slide
    ``forward_slide_mm``, + forward).  Arrowheads give the direction of travel; open circle:
    start, filled down-triangle: closure onset, open up-triangle: release, dot: end; the filled
    tongue is the initial vowel's, the dashed contour the tongue just before release; palate
    blue, velum purple.  A run with jaw or hyoid motion draws the jaw, lips and hyoid at the
    start (solid) and just before release (dotted)."""
    model = model_or_default(model)
    fig = new_figure(7.5, 13.0)
    idx = result.closure_index
    release = idx[1] if idx is not None else len(result.time_s) - 1
    gs = fig.add_gridspec(3, 2, height_ratios=(1.55, 1.0, 1.0))
    ax = fig.add_subplot(gs[0, :])
    draw_vocal_tract(ax, vocal_tract_at(result, model, 0), palate=True)
    if result_motion(result) is not None:  # the jaw (hyoid, lips) just before release
        draw_moving_parts(ax, vocal_tract_at(result, model, max(0, release - 1)), ls=":")
    draw_tongue(ax, result.nodes_mm[0], model.mesh)
    draw_tongue(ax, result.nodes_mm[max(0, release - 1)], model.mesh, fill=False, ls="--", lw=1.3)
    _node_paths(ax, result, n_arrows=4, lw=1.5, label=False)
    n_contact = 0
    if idx is not None and result.palate:
        mid = (idx[0] + idx[1]) // 2
        n_contact = mark_contact(ax, result.nodes_mm[mid], result.penetration_mm[mid], model,
                                 ms=5, zorder=6)
    set_sagittal_axes(ax, **vcv_view(model), anterior_marker=True)
    ax.set_title("sagittal view (close-ups of each node below)", fontsize=10)
    _node_closeups(fig, [gs[1, 0], gs[1, 1], gs[2, 0], gs[2, 1]], result, model, release)
    handles = (_node_handles() + event_handles(idx is not None) + tongue_handles()
               + palate_handles() + _contact_handle(result, n_contact))
    legend_below(fig, handles, ncol=3)
    if idx is not None:
        on, off = result.closure_s
        when = f"closure {1e3 * on:.0f}–{1e3 * off:.0f} ms"
    else:
        when = "no palatal contact"
    fig.suptitle(title or f"[{result.sequence}] tracked nodes; {when}; ccw = forward loop",
                 fontsize=12)
    return fig


def figure11_closure_vs_target(results, virtual_targets, model=None) -> Figure:
    """Figure 11: for each run, the dorsum at closure onset (C, bold red) against the
    consonant's virtual target (V, dashed green: its equilibrium without palate), palatal
    region; the palate blue, the velum purple."""
    from matplotlib.lines import Line2D

    model = model_or_default(model)
    n = max(1, len(results))
    fig = new_figure(7.0, 3.1 * n + 0.9)
    d = model.mesh.dorsal_nodes
    for k, (res, target_nodes) in enumerate(zip(results, virtual_targets)):
        ax = fig.add_subplot(n, 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract)
        idx = res.closure_index
        if idx is not None:
            c = res.nodes_mm[idx[0]]
            ax.plot(c[d, 0], c[d, 1], "-", color=TONGUE_EDGE, lw=2.4, zorder=3)
        ax.plot(target_nodes[d, 0], target_nodes[d, 1], "--", color=TARGET_COLOUR, lw=1.8,
                zorder=3)
        slide = float(res.forward_slide_mm()[2])
        ax.set_title(f"[{res.sequence}]: node-3 slide {slide:+.2f} mm" if np.isfinite(slide)
                     else f"[{res.sequence}]: no closure", fontsize=10)
        set_sagittal_axes(ax, xlim=(55, 125), ylim=(85, 130), anterior_marker=(k == 0))
    handles = [Line2D([], [], color=TONGUE_EDGE, lw=2.4, label="C: dorsum at closure onset"),
               Line2D([], [], color=TARGET_COLOUR, ls="--", lw=1.8,
                      label="V: virtual [k] target (no palate)")] + palate_handles()
    legend_below(fig, handles, ncol=2)
    return fig


def figure10_node3_all_sequences(results, model=None, *, node=2) -> Figure:
    """Figure 10: node 3 ("second from the back") in all V1-[k]-V2 sequences; one panel per V1
    ([ik]-V2, [ak]-V2, [uk]-V2 from top), V2 by colour and line style ([i] blue dash-dot, [a]
    red solid, [u] green dotted); arrowheads give the direction of travel, with start, closure
    onset and release marked on every path.  ``results`` {sequence: SimulationResult}."""
    from matplotlib.lines import Line2D

    from ..paper.measures import V1_ORDER

    model = model_or_default(model)
    fig = new_figure(7.5, 13.0)
    colours = {"i": "#1f77b4", "a": "#d62728", "u": "#2ca02c"}
    for k, v1 in enumerate(V1_ORDER):
        ax = fig.add_subplot(3, 1, k + 1)
        draw_vocal_tract(ax, model.vocal_tract)
        pts, slides = [], []
        for s, r in results.items():
            if s[0] != v1 or r is None:
                continue
            p = r.tracked_path_mm()[:, node]
            pts.append(p)
            draw_timed_path(ax, p, colours[s[2]], closure_index=r.closure_index, n_arrows=6,
                            arrow_scale=14, **V2_STYLES[s[2]])
            fw = float(r.forward_slide_mm()[node])
            slides.append(f"[{s}] {fw:+.2f}" if np.isfinite(fw) else f"[{s}] no closure")
        if pts:
            set_sagittal_axes(ax, **path_view(np.vstack(pts), pad_mm=1.5, aspect=1.6),
                              anterior_marker=(k == 0))
        else:
            set_sagittal_axes(ax, **PALATAL_VIEW, anterior_marker=(k == 0))
        ax.set_title(f"[{v1}k]-V2, node 3; slide (+ forward, mm): " + ", ".join(slides),
                     fontsize=9.5)
    handles = [Line2D([], [], color=colours[v], lw=2, ls=V2_STYLES[v]["ls"], label=f"V2 = [{v}]")
               for v in ("i", "a", "u")] + event_handles() + palate_handles()
    legend_below(fig, handles, ncol=3)
    fig.suptitle("Figure 10 — node 3 in all sequences, grouped by V1; ccw = forward loop")
    return fig


def _trajectory_panel(ax, result, model, *, view=None, palate=True, n_arrows=5):
    draw_vocal_tract(ax, model.vocal_tract, palate=palate)
    idx = result.closure_index
    release = idx[1] if idx is not None else len(result.time_s) - 1
    draw_tongue(ax, result.nodes_mm[0], model.mesh)
    draw_tongue(ax, result.nodes_mm[max(0, release - 1)], model.mesh, fill=False, ls="--", lw=1.3)
    p = _node_paths(ax, result, n_arrows=n_arrows, lw=1.6, numbers=True, label=False)
    set_sagittal_axes(ax, **(view or path_view(p, pad_mm=2.5)), anterior_marker=False)
    return p


BOUNDARY_COLOUR = "#d35400"


def figure12_13_reversal(search, model=None) -> Figure:
    """Figures 12–13: top, the original (dashed green) and boundary (bold orange) virtual [k]
    targets; bottom, the four tracked nodes in the sequence with the boundary target (filled:
    the initial vowel's tongue, dashed: just before release; arrowheads: direction of travel),
    node 3 of the unshifted run in grey for comparison.  ``search`` a
    :class:`tongue_ti.paper.ReversalSearch`; without a boundary, the bottom panel shows the run
    with the largest shift that ran and the titles say that none reverses the movement."""
    from matplotlib.lines import Line2D

    model = model_or_default(model)
    fig = new_figure(8.0, 12.0)
    gs = fig.add_gridspec(2, 2, height_ratios=(1.15, 1.0))
    ax = fig.add_subplot(gs[0, :])
    draw_vocal_tract(ax, model.vocal_tract)
    orig, bound = search.target_nodes
    handles = []
    if orig is not None:
        draw_tongue(ax, orig, model.mesh, fill=False, ls="--", lw=1.6, colour=TARGET_COLOUR)
        handles.append(Line2D([], [], color=TARGET_COLOUR, ls="--", lw=1.6,
                              label="original [k] target (shipped)"))
    if bound is not None:
        draw_tongue(ax, bound, model.mesh, fill=False, lw=2.6, colour=BOUNDARY_COLOUR)
        handles.append(Line2D([], [], color=BOUNDARY_COLOUR, lw=2.6,
                              label="boundary [k] target (first reversal)"))
    ax.axvline(search.pns_x_mm, color="0.6", lw=0.8, ls="--")
    ax.text(search.pns_x_mm + 0.5, 126, "PNS", fontsize=8, color="0.4")
    set_sagittal_axes(ax, xlim=(35, 135), ylim=(45, 130))
    ok = [j for j in np.argsort(search.shifts_mm) if search.results[j] is not None]
    if search.found:
        ax.set_title(f"[{search.sequence}]: a {search.direction} shift of λ by "
                     f"{search.boundary_shift_mm:.2f} mm (GGp/STY) reverses node 3", fontsize=9.5)
        run, which = search.boundary, "the boundary target"
    else:
        n_failed = len(search.results) - len(ok)
        reached = search.shifts_mm[ok[-1]]
        note = f"; {n_failed} shifted run(s) failed" if n_failed else ""
        ax.set_title(f"[{search.sequence}]: no {search.direction} shift within the λ range "
                     f"(up to {reached:.1f} mm) reverses node 3 — no boundary target{note}",
                     fontsize=9.5)
        run, which = search.results[ok[-1]], f"the largest shift that ran ({reached:.1f} mm)"
    base = search.baseline
    if base is run:
        base = None
    ax = fig.add_subplot(gs[1, 0])
    _trajectory_panel(ax, run, model, view=path_view(run.tracked_path_mm(), pad_mm=2.0, aspect=1.0))
    on, off = run.closure_s
    when = f"closure {1e3 * on:.0f}–{1e3 * off:.0f} ms" if run.closure_index else "no palatal contact"
    ax.set_title(f"tracked nodes with {which}\n{when}", fontsize=9)
    ax = fig.add_subplot(gs[1, 1])
    draw_vocal_tract(ax, model.vocal_tract, fill=False)
    p3 = [run.tracked_path_mm()[:, 2]]
    draw_timed_path(ax, p3[0], TRACKED_COLOURS[2], closure_index=run.closure_index, lw=2.0,
                    n_arrows=6, arrow_scale=15, zorder=5)
    if base is not None:
        p3.append(base.tracked_path_mm()[:, 2])
        draw_timed_path(ax, p3[1], "0.45", ls=":", lw=1.8, n_arrows=6, arrow_scale=13,
                        closure_index=base.closure_index, zorder=4)
        handles.append(Line2D([], [], color="0.45", ls=":", lw=1.8,
                              label="node 3 with the original target"))
    set_sagittal_axes(ax, **path_view(np.vstack(p3), pad_mm=1.0, min_half_mm=2.5, aspect=1.0),
                      anterior_marker=False)
    f_run = float(run.forward_slide_mm()[2])
    ax.set_title(f"node 3: slide {float(search.forward_mm[0]):+.2f} mm (original, grey) → "
                 f"{f_run:+.2f} mm\n(+ forward); loop {run.loop_orientation()[2]}", fontsize=9)
    handles = (handles + _node_handles() + event_handles(run.closure_index is not None)
               + tongue_handles() + palate_handles())
    legend_below(fig, handles, ncol=3)
    n = "12" if search.direction == "backward" else "13"
    fig.suptitle(f"Figure {n} — [{search.sequence}] loop reversal by [k] target shift")
    return fig


def figure14_no_palate(comparison, model=None) -> Figure:
    """Figure 14: top, [aka] without palate (palatal contour as reference), the virtual [k]
    target dashed green, the initial tongue filled, the paths with their direction and the node
    positions at the three instants (circles: node 3 passes up through the palate line,
    squares: node 2 does, diamonds: just before node 3 passes down); bottom, the trajectories
    with (dashed, drawn on top) and without (solid, wide and pale) palate, same commands.
    ``comparison`` a :class:`tongue_ti.paper.PalateComparison`."""
    from matplotlib.lines import Line2D

    model = model_or_default(model)
    fig = new_figure(7.5, 12.0)
    res = comparison.without_palate
    p = res.tracked_path_mm()
    q = comparison.with_palate.tracked_path_mm()
    view = path_view(np.vstack([p.reshape(-1, 2), q.reshape(-1, 2)]), pad_mm=3.0)
    ax = fig.add_subplot(2, 1, 1)
    draw_vocal_tract(ax, model.vocal_tract, palate=True)
    draw_tongue(ax, res.nodes_mm[0], model.mesh)
    draw_tongue(ax, comparison.target_nodes, model.mesh, fill=False, ls="--", lw=1.5,
                colour=TARGET_COLOUR)
    for j in range(p.shape[1]):
        draw_timed_path(ax, p[:, j], TRACKED_COLOURS[j], n_arrows=6, lw=1.6)
    marks = (("node3_up", "o", "node 3 passes up"), ("node2_up", "s", "node 2 passes up"),
             ("node3_down", "D", "before node 3 passes down"))
    top = [Line2D([], [], color=TARGET_COLOUR, ls="--", lw=1.5, label="virtual [k] target")]
    for key, mk, lab in marks:
        i = comparison.instants.get(key)
        if i is None:
            top.append(Line2D([], [], marker=mk, mfc="white", mec="k", ls="none",
                              label=f"{lab}: not reached"))
            continue
        ax.plot(p[i, :, 0], p[i, :, 1], mk, mfc="none", mec="k", mew=1.4, ms=9, ls="none",
                zorder=7)
        top.append(Line2D([], [], marker=mk, mfc="none", mec="k", mew=1.4, ms=8, ls="none",
                          label=f"{lab} ({1e3 * res.time_s[i]:.0f} ms)"))
    set_sagittal_axes(ax, **view)
    ax.set_title(f"[{comparison.sequence}] without palate (palatal contour for reference)",
                 fontsize=9.5)
    ax = fig.add_subplot(2, 1, 2)
    draw_vocal_tract(ax, model.vocal_tract, palate=True)
    for j in range(p.shape[1]):
        draw_timed_path(ax, p[:, j], TRACKED_COLOURS[j], lw=4.0, alpha=0.35, n_arrows=0,
                        zorder=3, end=False)
        draw_timed_path(ax, q[:, j], TRACKED_COLOURS[j], ls="--", lw=1.5, n_arrows=6,
                        closure_index=comparison.with_palate.closure_index, zorder=5)
    set_sagittal_axes(ax, **view, anterior_marker=False)
    ax.set_title("with palate (dashed, arrows) and without (wide pale band), same commands",
                 fontsize=9.5)
    top += [Line2D([], [], color="0.4", lw=4.0, alpha=0.35, label="without palate"),
            Line2D([], [], color="0.4", ls="--", lw=1.5, label="with palate")]
    legend_below(fig, _node_handles() + top + event_handles() + palate_handles(), ncol=3)
    fig.suptitle("Figure 14 — the palate's influence on [aka]")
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
    fig = new_figure(8.5, 4.4)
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
    fig.legend(loc="outside right upper", fontsize=8, frameon=False)
    ax.set_title(f"Table I timing, λ commands of [{seq.text}]", fontsize=10, pad=16)
    return fig
