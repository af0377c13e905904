"""Figures of the studies over many runs: node 3's slide over mass and damping (the
sensitivity study), per speaker, and the stability maps over changes of the [k] target."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .figures_paths import FIG_DPI

__all__ = ["figure_sensitivity", "figure_speakers_slides", "figure_stability_maps"]


def figure_sensitivity(sensitivity, sequences=None) -> Figure:
    """Node 3's forward slide during closure against the inertia width (mass), one line per
    Rayleigh α, one panel per sequence; the shipped default circled, a failed run or one
    without closure left out.  ``sensitivity`` a :class:`tongue_ti.studies.sensitivity.SensitivityResult`;
    ``sequences`` default its slide-table sequences ([aka], [uku], [iki], [ika] when run)."""
    sens = sensitivity
    sequences = sens.slide_sequences(sequences)
    widths = np.asarray(sens.widths_mm, float)
    masses = {c.combination.inertia_width_mm: c.combination.mass_g for c in sens.combinations}
    n = len(sequences)
    ncols = min(n, 2)
    nrows = -(-n // ncols)
    fig = Figure(figsize=(max(6.4, 4.2 * ncols), 3.4 * nrows), dpi=FIG_DPI)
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
        ax.set_ylabel("node 3 slide (mm, + forward)", fontsize=8)
        ax.set_title(f"[{s}]", fontsize=10)
        if k == 0:
            ax.legend(fontsize=7)
    fig.suptitle("Node 3's slide during closure (+ forward) over mass and damping"
                 + (" (quick)" if sens.quick else ""), fontsize=10)
    fig.tight_layout()
    return fig


def figure_speakers_slides(rows, sequences=("aka", "uku", "iki", "ika")) -> Figure:
    """Node 3's forward slide during the closure per sequence, one marker per speaker (the
    default model a black star); filled: counter-clockwise (forward) loop, open: clockwise;
    a run without closure or that diverged is listed under the axis instead."""
    fig = Figure(figsize=(8.2, 4.6), dpi=FIG_DPI)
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
    ax.set_ylabel("node 3 slide during closure (mm, + forward)")
    ax.legend(fontsize=7.5, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.grid(True, axis="y", lw=0.3, alpha=0.6)
    if missing:
        ax.set_title("not shown: " + "; ".join(missing), fontsize=7.5, wrap=True)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------------------------------
# stability maps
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

    from ..studies.stability import OUTSIDE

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

    from ..paper.judges_k_target import LARGE_SHIFT, SMALL_SHIFT
    from ..studies.stability import NEIGHBOURHOOD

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
    no closure.  ``maps`` {sequence: :class:`tongue_ti.studies.stability.StabilityMap`}."""
    from matplotlib.colors import ListedColormap, TwoSlopeNorm

    from ..paper.judges_verdicts import EDGE_BAND

    sequences = list(maps) if sequences is None else list(sequences)
    n = len(sequences)
    fig = Figure(figsize=(11.5, 4.1 * n + 0.6), dpi=FIG_DPI)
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
        cb.set_label("node 3 slide (mm, + forward)", fontsize=8)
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
