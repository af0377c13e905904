"""The claims on the V1-[k]-V2 runs (paper §3.2–3.3.1, Figs 6–9 and 11): the loops' orientation
and size, [ika]'s backward slide, the slide during closure by V1, the first movement after
release, and the slide against the distance to the virtual target."""
from __future__ import annotations

import numpy as np

from .claims import Claim
from .judges_verdicts import NOT_RUN, format_measure, margin_of, missing_runs, no_closure, nodes_fmt
from .measures import NODE3, SEQUENCES, model_or_default, forward_slides_mm

__all__ = ["closure_target_distances_mm", "sequence_comparison"]


def claims_vcv_loops(results):
    out = []
    miss = missing_runs(results, "aka", "uku", "iki")
    if miss:
        reason = NOT_RUN.format(", ".join(f"[{s}]" for s in miss))
        for cid, st in (("fig6_7_forward_loops", "[aka] and [uku]: forward (counter-clockwise) "
                                                  "loops at all four nodes"),
                        ("fig6_7_a_larger_than_u", "loops larger for [a] than for [u]"),
                        ("fig8_iki_backward", "[iki]: backward movement during the whole closure, "
                                              "smaller horizontal extent")):
            out.append(Claim(cid, "§3.2.1, Fig 6–8", st, measured=reason))
        return out
    areas = {s: results[s].signed_loop_area_mm2() for s in ("aka", "uku", "iki")}
    ok = all((areas[s] > 0).all() for s in ("aka", "uku"))
    out.append(Claim("fig6_7_forward_loops", "§3.2.1, Fig 6–7",
                     "[aka] and [uku]: forward (counter-clockwise) loops at all four nodes",
                     measured=f"signed loop areas nodes 1–4: aka {nodes_fmt(areas['aka'], 'mm²')}, "
                              f"uku {nodes_fmt(areas['uku'], 'mm²')}",
                     tolerance="all eight loop areas > 0 (counter-clockwise)", holds=bool(ok),
                     aspect="direction",
                     **margin_of([(f"{s} node {n + 1} area", areas[s][n], "mm²")
                                for s in ("aka", "uku") for n in range(len(areas[s]))])))
    a, u = np.abs(areas["aka"]).mean(), np.abs(areas["uku"]).mean()
    out.append(Claim("fig6_7_a_larger_than_u", "§3.2.1, Fig 6–7",
                     "the loops are clearly larger in [a] context than in [u] context",
                     measured=f"mean |loop area| aka {a:.1f} mm², uku {u:.1f} mm²",
                     tolerance="aka > uku", holds=bool(a > u), aspect="size",
                     **margin_of([("aka − uku", a - u, "mm²")])))
    r = results["iki"]
    ext = {s: float(np.ptp(results[s].tracked_path_mm()[..., 0], axis=0).mean())
           for s in ("aka", "uku", "iki")}
    if r.closure_index is None:
        out.append(Claim("fig8_iki_backward", "§3.2.1, Fig 8",
                         "[iki]: backward movement during the whole closure, smaller horizontal "
                         "extent", measured="not measured: [iki] makes no palatal contact"))
    else:
        i0, i1 = r.closure_index
        dx = np.diff(r.tracked_path_mm()[i0:i1 + 1, :, 0], axis=0)
        worst_forward = float(max(0.0, -dx.min())) if len(dx) else 0.0
        net = -r.forward_slide_mm()
        st = ("[iki]: backward movement during the whole closure; smaller horizontal extent "
              "than [aka], [uku]")
        # the direction and the size (the horizontal extent) are separate verdicts of one claim
        ok_dir = bool((net > 0).all() and worst_forward < 0.05)
        out.append(Claim("fig8_iki_backward", "§3.2.1, Fig 8", st,
                         measured=f"backward slide nodes 1–4 {nodes_fmt(net)}; largest forward "
                                  f"step during closure {worst_forward:.3f} mm",
                         tolerance="all nodes backward, no forward step > 0.05 mm",
                         holds=ok_dir, aspect="direction",
                         **margin_of([(f"node {n + 1} backward slide", v, "mm")
                                    for n, v in enumerate(net)]
                                   + [("0.05 mm − largest forward step", 0.05 - worst_forward, "mm")])))
        out.append(Claim("fig8_iki_backward_extent", "§3.2.1, Fig 8", st,
                         measured=f"mean x extent of the paths iki {ext['iki']:.1f}, aka "
                                  f"{ext['aka']:.1f}, uku {ext['uku']:.1f} mm",
                         tolerance="iki extent smallest",
                         holds=bool(ext["iki"] < min(ext["aka"], ext["uku"])), aspect="size",
                         **margin_of([("smallest other extent − iki extent",
                                       min(ext["aka"], ext["uku"]) - ext["iki"], "mm")])))
    return out


def claims_ika(results):
    st = "[ika]: no reversal; the tongue slides continuously backward ≈ 2 mm during closure"
    if missing_runs(results, "ika"):
        return [Claim("fig9_ika_backward_2mm", "§3.2.2, Fig 9", st, measured=NOT_RUN.format("[ika]"))]
    r = results["ika"]
    if r.closure_index is None:
        return [Claim("fig9_ika_backward_2mm", "§3.2.2, Fig 9", st,
                      measured="not measured: [ika] makes no palatal contact")]
    i0, i1 = r.closure_index
    dx = np.diff(r.tracked_path_mm()[i0:i1 + 1, NODE3, 0])
    worst_forward = float(max(0.0, -dx.min())) if len(dx) else 0.0
    back = float(-r.forward_slide_mm()[NODE3])
    # the direction (backward, continuously) and the size (≈ 2 mm) are separate verdicts
    return [Claim("fig9_ika_backward_2mm_direction", "§3.2.2, Fig 9", st,
                  measured=f"node 3 slide {-back:+.2f} mm; largest forward step "
                           f"{worst_forward:.3f} mm",
                  tolerance="slide < 0 (backward), no forward step > 0.05 mm",
                  holds=bool(back > 0 and worst_forward < 0.05), aspect="direction",
                  **margin_of([("backward slide", back, "mm"),
                               ("0.05 mm − largest forward step", 0.05 - worst_forward, "mm")])),
            Claim("fig9_ika_backward_2mm", "§3.2.2, Fig 9", st,
                  measured=f"node 3 slide {-back:+.2f} mm (size {abs(back):.2f} mm)",
                  tolerance="size 1–3 mm", holds=bool(1.0 <= back <= 3.0), aspect="size",
                  **margin_of([("size − 1 mm", back - 1.0, "mm"),
                               ("3 mm − size", 3.0 - back, "mm")]))]


# the paper's slide during closure by V1 (§3.3.1.3): its direction (+1 forward, −1 backward:
# forward loops for [a] and [u], backward for [i], §3.2) and its size ≈ goal mm, judged within
# the band (lo, hi)
_V1_SLIDE = {"a": (+1, 5.0, 3.5, 6.5), "u": (+1, 3.0, 2.0, 4.0), "i": (-1, 2.0, 1.0, 3.0)}
_DIRECTION = {+1: "forward", -1: "backward"}


def _v1_statement(v1) -> str:
    sign, goal, _, _ = _V1_SLIDE[v1]
    return f"the tongue slides {_DIRECTION[sign]}, ≈ {goal:g} mm, during closure for V1 = [{v1}]"


def claims_slide_by_v1(results):
    """Node 3's slide (``SimulationResult.forward_slide_mm``) by V1: its direction and its size
    as separate claims, and the order of the sizes."""
    out = []
    seqs = [s for s in SEQUENCES if s in (results or {})]
    if len(seqs) < len(SEQUENCES):
        miss = [s for s in SEQUENCES if s not in (results or {})]
        reason = NOT_RUN.format("all nine sequences (missing " + ", ".join(miss) + ")")
        for v1, (sign, goal, _, _) in _V1_SLIDE.items():
            st = _v1_statement(v1)
            out.append(Claim(f"slide_v1_{v1}_direction", "§3.3.1.3", st, measured=reason,
                             aspect="direction", claim=f"slide_v1_{v1}"))
            out.append(Claim(f"slide_v1_{v1}", "§3.3.1.3", st, measured=reason, aspect="size",
                             claim=f"slide_v1_{v1}"))
        out.append(Claim("slide_order_a_u_i", "§3.3.1.3",
                         "slide size ordered a > u > i for every V2 (set by V1)", measured=reason,
                         aspect="size"))
        return out
    fwd = forward_slides_mm(results)
    size = {k: abs(v) for k, v in fwd.items()}
    for v1, (sign, goal, lo, hi) in _V1_SLIDE.items():
        vals = {s: fwd[s] for s in seqs if s[0] == v1}
        listed = ", ".join(f"{s} {format_measure(v, '')}" for s, v in vals.items())
        closed = [v for v in vals.values() if np.isfinite(v)]
        ok_dir = None if len(closed) < len(vals) else all(sign * v > 0 for v in closed)
        out.append(Claim(f"slide_v1_{v1}_direction", "§3.3.1.3", _v1_statement(v1),
                         aspect="direction", claim=f"slide_v1_{v1}",
                         measured=f"node 3 slide (+ forward) {listed} mm"
                                  + ("" if ok_dir is not None else " (some make no contact)"),
                         tolerance=f"{_DIRECTION[sign]} (slide {'>' if sign > 0 else '<'} 0) "
                                   "in all three", holds=ok_dir,
                         **(margin_of([(f"{s} {_DIRECTION[sign]} slide", sign * v, "mm")
                                     for s, v in vals.items()]) if ok_dir is not None else {})))
        m = float(np.mean([abs(v) for v in closed])) if closed else float("nan")
        out.append(Claim(f"slide_v1_{v1}", "§3.3.1.3", _v1_statement(v1),
                         aspect="size", claim=f"slide_v1_{v1}",
                         measured=f"node 3 slide size |slide|, mean {format_measure(m)} ("
                                  + ", ".join(f"{s} {format_measure(size[s], '')}" for s in vals) + ")",
                         tolerance=f"{lo:g}–{hi:g} mm (size; the direction is the row above)",
                         holds=None if not np.isfinite(m) else bool(lo <= m <= hi),
                         **margin_of([(f"mean − {lo:g} mm", m - lo, "mm"),
                                    (f"{hi:g} mm − mean", hi - m, "mm")])))
    parts, ok, measurable, gaps = [], True, True, []
    for v2 in ("i", "a", "u"):
        a, u, i = size[f"ak{v2}"], size[f"uk{v2}"], size[f"ik{v2}"]
        parts.append(f"V2=[{v2}]: a {format_measure(a, '')}, u {format_measure(u, '')}, i {format_measure(i, '')}")
        if not all(np.isfinite([a, u, i])):
            measurable = False
        else:
            ok &= bool(a > u > i)
            gaps += [(f"ak{v2} − uk{v2}", a - u, "mm"), (f"uk{v2} − ik{v2}", u - i, "mm")]
    out.append(Claim("slide_order_a_u_i", "§3.3.1.3",
                     "slide size ordered a > u > i for every V2 (set by V1)",
                     aspect="size",
                     measured="node 3 |slide| " + "; ".join(parts) + " mm"
                              + ("" if measurable else " (some sequences make no contact)"),
                     tolerance="strict order for all three V2",
                     holds=bool(ok) if measurable else None,
                     **(margin_of(gaps) if measurable else {})))
    return out


def claims_release(results):
    st = ("after release the first movement is forward for [aka], [uku] (slightly for [iki])")
    miss = missing_runs(results, "aka", "uku", "iki")
    if miss:
        return [Claim("release_forward", "§3.3.1.2", st,
                      measured=NOT_RUN.format(", ".join(f"[{s}]" for s in miss)))]
    noc = no_closure(results, ("aka", "uku", "iki"))
    if noc:
        return [Claim("release_forward", "§3.3.1.2", st,
                      measured="not measured: no closure in " + ", ".join(f"[{s}]" for s in noc))]
    fm = {s: float(-results[s].first_move_after_release_mm()[:, 0].mean())
          for s in ("aka", "uku", "iki")}
    ok = all(v > 0 for v in fm.values())
    return [Claim("release_forward", "§3.3.1.2", st,
                  measured="mean forward (−x) motion of nodes 1–4 in the 20 ms after release: "
                           + ", ".join(f"{s} {v:+.2f} mm" for s, v in fm.items()),
                  tolerance="> 0 for all three", holds=bool(ok), aspect="direction",
                  **margin_of([(f"{s} forward motion", v, "mm") for s, v in fm.items()]))]


def claims_fig11(results, model=None):
    st = ("the sliding length grows with the distance between the tongue at closure onset (C) "
          "and the virtual consonant target (V)")
    miss = missing_runs(results, "aka", "uku", "iki")
    if miss:
        return [Claim("fig11_distance_vs_slide", "§3.3.1.3, Fig 11", st,
                      measured=NOT_RUN.format(", ".join(f"[{s}]" for s in miss)))]
    noc = no_closure(results, ("aka", "uku", "iki"))
    if noc:
        return [Claim("fig11_distance_vs_slide", "§3.3.1.3, Fig 11", st,
                      measured="not measured: no closure in " + ", ".join(f"[{s}]" for s in noc))]
    dist = closure_target_distances_mm({s: results[s] for s in ("aka", "uku", "iki")}, model)
    # the slide's size, |slide| (its direction is judged in the slide_by_v1 group)
    amp = {s: abs(v) for s, v in forward_slides_mm({s: results[s] for s in
                                                    ("aka", "uku", "iki")}).items()}
    order_d = sorted(dist, key=dist.get)
    order_a = sorted(amp, key=amp.get)
    return [Claim("fig11_distance_vs_slide", "§3.3.1.3, Fig 11", st,
                  measured=", ".join(f"{s}: C–V {dist[s]:.1f} mm, slide size {amp[s]:.1f} mm"
                                     for s in ("aka", "uku", "iki")),
                  tolerance="same ranking of C–V distance and slide size",
                  holds=order_d == order_a, aspect="size",
                  **margin_of(_ranking_margins(dist, amp)))]


def _ranking_margins(dist, amp):
    """Per pair of sequences: ±(the smaller of its C–V distance gap and its slide gap), + where
    both rank the pair alike; a pair flips with the smaller change."""
    seqs, out = list(dist), []
    for j, s in enumerate(seqs):
        for t in seqs[j + 1:]:
            dd, da = dist[s] - dist[t], amp[s] - amp[t]
            out.append((f"{s}/{t} ranking", np.sign(dd * da) * min(abs(dd), abs(da)), "mm"))
    return out


def closure_target_distances_mm(results: dict, model=None) -> dict:
    """{sequence: RMS distance (mm) between the dorsum at closure onset and the dorsum of the
    sequence's virtual [k] target (no-palate equilibrium)} (nan without closure)."""
    from ..model.mesh import dorsal_contour
    from ..engine.simulate import SimulationDiverged, equilibrium

    model = model_or_default(model)
    out = {}
    for s, r in results.items():
        idx = r.closure_index
        if idx is None:
            out[s] = float("nan")
            continue
        name = (r.config or {}).get("k_target") or ("k_front" if s[0] == "i" else "k_back")
        lam = (r.config or {}).get("targets", {}).get(name)
        try:
            eq = equilibrium(lam if lam is not None else name, palate=False, model=model)
        except SimulationDiverged:
            out[s] = float("nan")
            continue
        a = dorsal_contour(r.nodes_mm[idx[0]], model.mesh)
        b = dorsal_contour(eq.nodes_mm, model.mesh)
        out[s] = float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))
    return out


# what Figures 6–9 show for one sequence: the loops of the four tracked nodes (None: the paper
# states none) and node 3's slide (the claims page's table, claims_table.PAPER_SLIDES_MM)
_FIGURE_OF = {"aka": ("Fig 6", "counter-clockwise"), "uku": ("Fig 7", "counter-clockwise"),
              "iki": ("Fig 8", "clockwise"), "ika": ("Fig 9", None)}
_SHORT = {"counter-clockwise": "ccw", "clockwise": "cw", "none": "none"}


def sequence_comparison(result):
    """What the paper's figure of this sequence shows next to what the model gives, for the
    table under Figures 6–9: node 3's slide (direction and size) and the four loops.

    Parameters
    ----------
    result : SimulationResult
        An [aka], [uku], [iki] or [ika] run.

    Returns
    -------
    header : list of str
    rows : list of list of str
        (measure, the paper, the model, same direction?); empty for another sequence.  The
        claims themselves are judged on the claims page (§3.2–3.3.1 rows).
    """
    from .claims_table import PAPER_SLIDES_MM

    s = result.sequence
    header = ["measure", "the paper", "the model", "same direction?"]
    if s not in _FIGURE_OF:
        return header, []
    fig, loop = _FIGURE_OF[s]
    paper = PAPER_SLIDES_MM[s]
    fw = float(result.forward_slide_mm()[NODE3])
    side = "forward" if paper > 0 else "backward"
    rows = [["node 3 slide (mm, + forward)", f"≈ {paper:+g} ({side}; {fig})",
             "no closure" if not np.isfinite(fw) else f"{fw:+.2f}",
             "—" if not np.isfinite(fw) else ("yes" if fw * paper > 0 else "no")]]
    orient = result.loop_orientation()
    model = ", ".join(_SHORT.get(o, o) for o in orient)
    if loop is None:
        rows.append(["loops, nodes 1–4", f"no reversal ({fig})", model, "—"])
    else:
        k = sum(o == loop for o in orient)
        word = "forward" if loop == "counter-clockwise" else "backward"
        rows.append(["loops, nodes 1–4", f"{_SHORT[loop]} ({word}) at all four ({fig})", model,
                     f"{k} of {len(orient)}"])
    return header, rows
