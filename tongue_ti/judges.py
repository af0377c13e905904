"""The paper's claims judged from the experiments' results (docs/model.md, Measured outcomes).

:func:`claims` turns the results of :mod:`tongue_ti.paper`'s experiments into
:class:`tongue_ti.claims.Claim` rows, one group (:data:`CLAIM_GROUPS`) per row of the claims
table in docs/model.md, Measured outcomes; a group whose inputs were not run gives
``holds=None`` with the reason.  Each verdict carries its margin to the threshold and whether it
lies within :data:`EDGE_BAND` of it.  :mod:`tongue_ti.paper` re-exports :func:`claims`,
:func:`target_checks`, :data:`CLAIM_GROUPS` …, so ``paper.claims(...)`` keeps working.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .claims import Claim
from .measures import (MAIN_MUSCLES, MUSCLE_ACTION_CLAIMS, NODE3, SEQUENCES, _model,
                       forward_slides_mm, peak_forces_and_moduli)
from .muscles import MUSCLES

__all__ = ["CLAIM_GROUPS", "EDGE_BAND", "LARGE_SHIFT", "SMALL_SHIFT", "STABLE_SHARE",
           "SENSITIVE_SHARE", "claims", "target_checks",
           "closure_target_distances_mm"]

CLAIM_GROUPS = ("vcv_loops", "ika", "slide_by_v1", "release", "fig11", "fig12", "fig13",
                "fig14", "contact", "forces", "fig3", "targets", "mesh", "stability")

_NOT_RUN = "not measured: this report did not run {}"


# A verdict is "near the edge" when a deciding value lies closer to its threshold than this
# (per unit). Last-bit differences between CPUs reach a trajectory mostly through the solver's
# discrete decisions (Newton stops at its 1e-3 mm tolerance, a factor is refreshed or not), so
# lengths are banded at 10x the Newton tolerance, areas at 0.05 mm² (a loop of 5 mm by 0.01 mm),
# forces at 0.01 N, moduli at 0.5 kPa, λ changes at 0.1 % of rest, det J ratios at 0.01.
EDGE_BAND = {"mm": 0.01, "mm²": 0.05, "N": 0.01, "kPa": 0.5, "%": 0.1, "": 0.01}


def _margin(conditions) -> dict:
    """``margin`` and ``near_edge`` of a Claim judged by all of ``conditions``: (label, signed
    distance to the threshold, unit) with the distance > 0 where the condition holds.

    The claim holds iff every distance is positive; the margin shown is the smallest one (the
    condition closest to breaking, or the worst broken one). It is near the edge when it holds
    with some distance within :data:`EDGE_BAND`, or fails with every broken distance within it
    (only then could a tiny change make it hold)."""
    conds = [(lab, float(d), u) for lab, d, u in conditions if np.isfinite(d)]
    if not conds:
        return {}
    lab, d, u = min(conds, key=lambda c: c[1] / EDGE_BAND[c[2]])
    broken = [c for c in conds if c[1] <= 0]
    if broken:
        edge = all(-c[1] <= EDGE_BAND[c[2]] for c in broken)
    else:
        edge = any(c[1] <= EDGE_BAND[c[2]] for c in conds)
    nd = 3 if abs(d) < 0.1 else 2
    return {"margin": f"{d:+.{nd}f} {u}".strip() + f" ({lab})", "near_edge": bool(edge)}


def _fmt(x, unit="mm", nd=2):
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.{nd}f} {unit}".strip()


def _nodes_fmt(v, unit="mm"):
    return "[" + ", ".join("n/a" if not np.isfinite(a) else f"{a:+.2f}" for a in v) + f"] {unit}"


def _need(results, *seqs):
    return [s for s in seqs if s not in (results or {})]


def _no_closure(results, seqs):
    return [s for s in seqs if results[s].closure_index is None]


def _claims_vcv_loops(results):
    out = []
    miss = _need(results, "aka", "uku", "iki")
    if miss:
        reason = _NOT_RUN.format(", ".join(f"[{s}]" for s in miss))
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
                     measured=f"signed loop areas nodes 1–4: aka {_nodes_fmt(areas['aka'], 'mm²')}, "
                              f"uku {_nodes_fmt(areas['uku'], 'mm²')}",
                     tolerance="all eight areas > 0 (counter-clockwise)", holds=bool(ok),
                     **_margin([(f"{s} node {n + 1} area", areas[s][n], "mm²")
                                for s in ("aka", "uku") for n in range(len(areas[s]))])))
    a, u = np.abs(areas["aka"]).mean(), np.abs(areas["uku"]).mean()
    out.append(Claim("fig6_7_a_larger_than_u", "§3.2.1, Fig 6–7",
                     "the loops are clearly larger in [a] context than in [u] context",
                     measured=f"mean |loop area| aka {a:.1f} mm², uku {u:.1f} mm²",
                     tolerance="aka > uku", holds=bool(a > u),
                     **_margin([("aka − uku", a - u, "mm²")])))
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
        ok = bool((net > 0).all() and worst_forward < 0.05 and ext["iki"] < min(ext["aka"], ext["uku"]))
        out.append(Claim("fig8_iki_backward", "§3.2.1, Fig 8",
                         "[iki]: backward movement during the whole closure; smaller horizontal "
                         "extent than [aka], [uku]",
                         measured=f"backward slide nodes 1–4 {_nodes_fmt(net)}; largest forward "
                                  f"step during closure {worst_forward:.3f} mm; mean x extent "
                                  f"iki {ext['iki']:.1f}, aka {ext['aka']:.1f}, uku {ext['uku']:.1f} mm",
                         tolerance="all nodes backward, no forward step > 0.05 mm, iki extent "
                                   "smallest", holds=ok,
                         **_margin([(f"node {n + 1} backward slide", v, "mm")
                                    for n, v in enumerate(net)]
                                   + [("0.05 mm − largest forward step", 0.05 - worst_forward, "mm"),
                                      ("smallest other extent − iki extent",
                                       min(ext["aka"], ext["uku"]) - ext["iki"], "mm")])))
    return out


def _claims_ika(results):
    st = "[ika]: no reversal; the tongue slides continuously backward ≈ 2 mm during closure"
    if _need(results, "ika"):
        return [Claim("fig9_ika_backward_2mm", "§3.2.2, Fig 9", st, measured=_NOT_RUN.format("[ika]"))]
    r = results["ika"]
    if r.closure_index is None:
        return [Claim("fig9_ika_backward_2mm", "§3.2.2, Fig 9", st,
                      measured="not measured: [ika] makes no palatal contact")]
    i0, i1 = r.closure_index
    dx = np.diff(r.tracked_path_mm()[i0:i1 + 1, NODE3, 0])
    worst_forward = float(max(0.0, -dx.min())) if len(dx) else 0.0
    back = float(-r.forward_slide_mm()[NODE3])
    ok = bool(1.0 <= back <= 3.0 and worst_forward < 0.05)
    return [Claim("fig9_ika_backward_2mm", "§3.2.2, Fig 9", st,
                  measured=f"node 3 backward slide {back:.2f} mm; largest forward step "
                           f"{worst_forward:.3f} mm",
                  tolerance="backward slide 1–3 mm, no forward step > 0.05 mm", holds=ok,
                  **_margin([("slide − 1 mm", back - 1.0, "mm"), ("3 mm − slide", 3.0 - back, "mm"),
                             ("0.05 mm − largest forward step", 0.05 - worst_forward, "mm")]))]


# the paper's slide during closure by V1 (§3.3.1.3): its direction (+1 forward, −1 backward:
# forward loops for [a] and [u], backward for [i], §3.2) and its size ≈ goal mm, judged within
# the band (lo, hi)
_V1_SLIDE = {"a": (+1, 5.0, 3.5, 6.5), "u": (+1, 3.0, 2.0, 4.0), "i": (-1, 2.0, 1.0, 3.0)}
_DIRECTION = {+1: "forward", -1: "backward"}


def _claims_slide_by_v1(results):
    """Node 3's slide (``SimulationResult.forward_slide_mm``) by V1: its direction and its size
    as separate claims, and the order of the sizes."""
    out = []
    seqs = [s for s in SEQUENCES if s in (results or {})]
    if len(seqs) < len(SEQUENCES):
        miss = [s for s in SEQUENCES if s not in (results or {})]
        reason = _NOT_RUN.format("all nine sequences (missing " + ", ".join(miss) + ")")
        for v1, (sign, goal, _, _) in _V1_SLIDE.items():
            out.append(Claim(f"slide_v1_{v1}_direction", "§3.3.1.3",
                             f"the tongue slides {_DIRECTION[sign]} during closure for V1 = [{v1}]",
                             measured=reason))
            out.append(Claim(f"slide_v1_{v1}", "§3.3.1.3",
                             f"the slide during closure is ≈ {goal:g} mm for V1 = [{v1}]",
                             measured=reason))
        out.append(Claim("slide_order_a_u_i", "§3.3.1.3",
                         "slide size ordered a > u > i for every V2", measured=reason))
        return out
    fwd = forward_slides_mm(results)
    size = {k: abs(v) for k, v in fwd.items()}
    for v1, (sign, goal, lo, hi) in _V1_SLIDE.items():
        vals = {s: fwd[s] for s in seqs if s[0] == v1}
        listed = ", ".join(f"{s} {_fmt(v, '')}" for s, v in vals.items())
        closed = [v for v in vals.values() if np.isfinite(v)]
        ok_dir = None if len(closed) < len(vals) else all(sign * v > 0 for v in closed)
        out.append(Claim(f"slide_v1_{v1}_direction", "§3.3.1.3",
                         f"the tongue slides {_DIRECTION[sign]} during closure for V1 = [{v1}]",
                         measured=f"node 3 forward slide {listed} mm"
                                  + ("" if ok_dir is not None else " (some make no contact)"),
                         tolerance=f"{_DIRECTION[sign]} (forward slide {'>' if sign > 0 else '<'} 0) "
                                   "in all three", holds=ok_dir,
                         **(_margin([(f"{s} {_DIRECTION[sign]} slide", sign * v, "mm")
                                     for s, v in vals.items()]) if ok_dir is not None else {})))
        m = float(np.mean([abs(v) for v in closed])) if closed else float("nan")
        out.append(Claim(f"slide_v1_{v1}", "§3.3.1.3",
                         f"the slide during closure is ≈ {goal:g} mm for V1 = [{v1}]",
                         measured=f"node 3 slide size |forward slide|, mean {_fmt(m)} ("
                                  + ", ".join(f"{s} {_fmt(size[s], '')}" for s in vals) + ")",
                         tolerance=f"{lo:g}–{hi:g} mm (size; the direction is the row above)",
                         holds=None if not np.isfinite(m) else bool(lo <= m <= hi),
                         **_margin([(f"mean − {lo:g} mm", m - lo, "mm"),
                                    (f"{hi:g} mm − mean", hi - m, "mm")])))
    parts, ok, measurable, gaps = [], True, True, []
    for v2 in ("i", "a", "u"):
        a, u, i = size[f"ak{v2}"], size[f"uk{v2}"], size[f"ik{v2}"]
        parts.append(f"V2=[{v2}]: a {_fmt(a, '')}, u {_fmt(u, '')}, i {_fmt(i, '')}")
        if not all(np.isfinite([a, u, i])):
            measurable = False
        else:
            ok &= bool(a > u > i)
            gaps += [(f"ak{v2} − uk{v2}", a - u, "mm"), (f"uk{v2} − ik{v2}", u - i, "mm")]
    out.append(Claim("slide_order_a_u_i", "§3.3.1.3",
                     "slide size ordered a > u > i for every V2 (set by V1)",
                     measured="|forward slide| " + "; ".join(parts) + " mm"
                              + ("" if measurable else " (some sequences make no contact)"),
                     tolerance="strict order for all three V2",
                     holds=bool(ok) if measurable else None,
                     **(_margin(gaps) if measurable else {})))
    return out


def _claims_release(results):
    st = ("after release the first movement is forward for [aka], [uku] (slightly for [iki])")
    miss = _need(results, "aka", "uku", "iki")
    if miss:
        return [Claim("release_forward", "§3.3.1.2", st,
                      measured=_NOT_RUN.format(", ".join(f"[{s}]" for s in miss)))]
    noc = _no_closure(results, ("aka", "uku", "iki"))
    if noc:
        return [Claim("release_forward", "§3.3.1.2", st,
                      measured="not measured: no closure in " + ", ".join(f"[{s}]" for s in noc))]
    fm = {s: float(-results[s].first_move_after_release_mm()[:, 0].mean())
          for s in ("aka", "uku", "iki")}
    ok = all(v > 0 for v in fm.values())
    return [Claim("release_forward", "§3.3.1.2", st,
                  measured="mean forward (−x) motion of nodes 1–4 in the 20 ms after release: "
                           + ", ".join(f"{s} {v:+.2f} mm" for s, v in fm.items()),
                  tolerance="> 0 for all three", holds=bool(ok),
                  **_margin([(f"{s} forward motion", v, "mm") for s, v in fm.items()]))]


def _claims_fig11(results, model=None):
    st = ("the sliding length grows with the distance between the tongue at closure onset (C) "
          "and the virtual consonant target (V)")
    miss = _need(results, "aka", "uku", "iki")
    if miss:
        return [Claim("fig11_distance_vs_slide", "§3.3.1.3, Fig 11", st,
                      measured=_NOT_RUN.format(", ".join(f"[{s}]" for s in miss)))]
    noc = _no_closure(results, ("aka", "uku", "iki"))
    if noc:
        return [Claim("fig11_distance_vs_slide", "§3.3.1.3, Fig 11", st,
                      measured="not measured: no closure in " + ", ".join(f"[{s}]" for s in noc))]
    dist = closure_target_distances_mm({s: results[s] for s in ("aka", "uku", "iki")}, model)
    # the slide's size, |forward slide| (its direction is judged in the slide_by_v1 group)
    amp = {s: abs(v) for s, v in forward_slides_mm({s: results[s] for s in
                                                    ("aka", "uku", "iki")}).items()}
    order_d = sorted(dist, key=dist.get)
    order_a = sorted(amp, key=amp.get)
    return [Claim("fig11_distance_vs_slide", "§3.3.1.3, Fig 11", st,
                  measured=", ".join(f"{s}: C–V {dist[s]:.1f} mm, slide size {amp[s]:.1f} mm"
                                     for s in ("aka", "uku", "iki")),
                  tolerance="same ranking of C–V distance and slide", holds=order_d == order_a,
                  **_margin(_ranking_margins(dist, amp)))]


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
    from . import geometry
    from .simulate import SimulationDiverged, equilibrium

    model = _model(model)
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
        a = geometry.dorsal_contour(r.nodes_mm[idx[0]], model.mesh)
        b = geometry.dorsal_contour(eq.nodes_mm, model.mesh)
        out[s] = float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))
    return out


LARGE_SHIFT = 0.10  # relative λ change (of rest λ) above which a target change is "large"
SMALL_SHIFT = 0.05  # … below which it is "small"
# the stability maps (tongue_ti.stability): the share of the ±SMALL_SHIFT neighbourhood of the
# shipped [k] target whose node 3 loop keeps its orientation is "very stable" at or above
# STABLE_SHARE and "quite sensitive" at or below SENSITIVE_SHARE
STABLE_SHARE = 0.90
SENSITIVE_SHARE = 0.75


def _claims_reversal(rev, which, model=None):
    if which == "fig12":
        cid, sec = "fig12_aka_reversal", "§3.3.2, Fig 12"
        st = ("[aka]: only a large backward shift of the [k] target (more STY, less GGp) "
              "reverses the loop; the boundary target puts the constriction on the soft palate")
    else:
        cid, sec = "fig13_iki_reversal", "§3.3.2, Fig 13"
        st = ("[iki]: a small forward shift of the [k] target reverses direction and "
              "orientation (forward, counter-clockwise)")
    if rev is None:
        return [Claim(cid, sec, st, measured=_NOT_RUN.format("the target-shift search"))]
    model = _model(model)
    rest = model.muscles.rest_lambda_mm()
    base_f, base_b = rev.forward_mm[0], rev.basis[0]
    if not np.isfinite(base_f) or base_f == 0:
        return [Claim(cid, sec, st, measured="not measured: the unshifted run has no horizontal "
                                             "direction during closure")]
    paper_dir = "backward" if which == "fig12" else "forward"
    if rev.direction != paper_dir:
        # the model's unshifted run already moves the way the paper's shift leads to: the
        # search shifted the other way, the one that can reverse the model's movement
        found = (f"a {rev.direction} shift of {rev.boundary_shift_mm:.2f} mm per muscle "
                 f"reverses it" if rev.found else
                 f"no {rev.direction} shift up to {rev.shifts_mm.max():.1f} mm reverses it")
        return [Claim(cid, sec, st,
                      measured=f"the unshifted run's node 3 already moves "
                               f"{'backward' if base_f < 0 else 'forward'} during closure "
                               f"({base_f:+.2f} mm, {base_b}), the direction the paper's "
                               f"{paper_dir} shift leads to; {found}",
                      tolerance=f"node 3 moving {'forward' if which == 'fig12' else 'backward'} "
                                f"before a {paper_dir} shift reverses it", holds=False,
                      **_margin([("unshifted node 3 movement in the paper's direction",
                                  base_f if which == "fig12" else -base_f, "mm")]))]
    if not rev.found:
        rng = f"{rev.shifts_mm.max():.1f}"
        closed = base_b == "closure" and all(b == "closure" for b in rev.basis)
        return [Claim(cid, sec, st,
                      measured=("" if closed else "not measured during closure: ")
                               + f"no reversal of node 3 within λ shifts up to {rng} mm "
                               f"({rev.direction}); unshifted node 3 forward {base_f:+.2f} mm "
                               f"({base_b}); bases {sorted(set(rev.basis))}",
                      tolerance="a reversal within the allowed λ range",
                      holds=False if closed else None)]
    rel = rev.relative_lambda_change(rest)
    b = rev.boundary
    basis = rev.basis[rev.boundary_index]
    note = "" if basis == "closure" and base_b == "closure" else \
        " (direction measured over the [k] hold: no closure)"
    common = (f"boundary λ shift {rev.boundary_shift_mm:.2f} mm per muscle (GGp "
              f"{rev.lambda_shift_mm[MUSCLES.index('GGp')]:+.2f}, STY "
              f"{rev.lambda_shift_mm[MUSCLES.index('STY')]:+.2f} mm; {100 * rel:.0f}% of rest λ); "
              f"constriction x {rev.constriction_x_mm:.1f} → {rev.boundary_constriction_x_mm:.1f} mm "
              f"(shift {rev.constriction_shift_mm:+.1f} mm; PNS at x = {rev.pns_x_mm:.1f}); node 3 "
              f"forward {base_f:+.2f} → {rev.forward_mm[rev.boundary_index]:+.2f} mm{note}")
    if note:  # the direction was not measured during a closure: not the paper's measure
        return [Claim(cid, sec, st, measured="not measured during closure: " + common,
                      tolerance="needs palatal contact in the unshifted and boundary runs")]
    if which == "fig12":
        ok = bool(rel >= LARGE_SHIFT and rev.boundary_constriction_x_mm > rev.pns_x_mm)
        return [Claim(cid, sec, st, measured=common,
                      tolerance=f"reversal needs ≥ {100 * LARGE_SHIFT:.0f}% λ change; boundary "
                                f"constriction behind the PNS (soft palate)", holds=ok,
                      **_margin([("λ change − 10 %", 100 * (rel - LARGE_SHIFT), "%"),
                                 ("constriction behind PNS",
                                  rev.boundary_constriction_x_mm - rev.pns_x_mm, "mm")]))]
    area = float(b.signed_loop_area_mm2()[NODE3])
    f_b = rev.forward_mm[rev.boundary_index]
    ok = bool(rel <= SMALL_SHIFT and f_b > 0 and area > 0)
    return [Claim(cid, sec, st, measured=common + f"; node 3 loop area {area:+.1f} mm²",
                  tolerance=f"reversal with ≤ {100 * SMALL_SHIFT:.0f}% λ change, then forward "
                            f"and counter-clockwise (area > 0)", holds=ok,
                  **_margin([("5 % − λ change", 100 * (SMALL_SHIFT - rel), "%"),
                             ("node 3 forward", f_b, "mm"), ("node 3 loop area", area, "mm²")]))]


def _claims_fig14(cmp):
    ids = (("fig14_target_reached", "without palate the virtual [k] target is reached"),
           ("fig14_paths_separate", "without palate the VC and CV paths keep their separation "
                                    "(the loop stays open)"),
           ("fig14_differ_after_contact", "with and without palate the trajectories coincide "
                                          "until first contact and differ after it"))
    if cmp is None:
        return [Claim(i, "§3.4, Fig 14", s, measured=_NOT_RUN.format("the no-palate comparison"))
                for i, s in ids]
    # both rows are judged by their own measure (a run whose node 3 stays below the palate line
    # still has an RMS distance to the target and a loop area); the crossing is context
    out = _claims_fig14_reached(cmp, ids)
    if cmp.instants.get("node3_up") is None:
        out[0] = replace(out[0], measured=out[0].measured + " (node 3 itself never passes the "
                                                           "palate line)")
    if cmp.first_contact_index is None:
        out.append(Claim(ids[2][0], "§3.4, Fig 14", ids[2][1],
                         measured="not measured: the palate run makes no contact"))
    else:
        out.append(Claim(ids[2][0], "§3.4, Fig 14", ids[2][1],
                         measured=f"largest tracked-node distance between the runs: before first "
                                  f"contact {cmp.max_gap_before_mm:.2f} mm, after "
                                  f"{cmp.max_gap_after_mm:.2f} mm",
                         tolerance="before < 0.2 mm, after > 0.5 mm",
                         holds=bool(cmp.max_gap_before_mm < 0.2 and cmp.max_gap_after_mm > 0.5),
                         **_margin([("0.2 mm − before", 0.2 - cmp.max_gap_before_mm, "mm"),
                                    ("after − 0.5 mm", cmp.max_gap_after_mm - 0.5, "mm")])))
    return out


def _claims_fig14_reached(cmp, ids):
    out = [Claim(ids[0][0], "§3.4, Fig 14", ids[0][1],
                 measured=f"RMS dorsal distance to the virtual target at the end of the [k] "
                          f"hold {cmp.target_distance_mm:.2f} mm",
                 tolerance="< 1 mm", holds=bool(cmp.target_distance_mm < 1.0),
                 **_margin([("1 mm − distance", 1.0 - cmp.target_distance_mm, "mm")]))]
    a_p, a_n = cmp.loop_area_mm2
    out.append(Claim(ids[1][0], "§3.4, Fig 14", ids[1][1],
                     measured=f"node 3 loop area without palate {a_n:+.1f} mm² (with palate "
                              f"{a_p:+.1f} mm²)",
                     tolerance="|area| ≥ 1 mm²", holds=bool(abs(a_n) >= 1.0),
                     **_margin([("|area| − 1 mm²", abs(a_n) - 1.0, "mm²")])))
    return out


def _claims_contact(results):
    st = "penetration and contact oscillation < 0.1 mm"
    if not results:
        return [Claim("contact_penetration", "§2.2.4", st, measured=_NOT_RUN.format("a VCV"))]
    pen = {s: r.max_penetration_mm() for s, r in results.items() if r.palate}
    osc = {s: r.penetration_oscillation_mm() for s, r in results.items() if r.palate}
    closed = [s for s, r in results.items() if r.palate and r.closure_index is not None]
    if not closed:
        return [Claim("contact_penetration", "§2.2.4", st,
                      measured="not measured: no run made palatal contact ("
                               + ", ".join(results) + ")")]
    ps, os_ = max(pen, key=pen.get), max(osc, key=osc.get)
    return [Claim("contact_penetration", "§2.2.4", st,
                  measured=f"max penetration {pen[ps]:.3f} mm ([{ps}]), max oscillation "
                           f"{osc[os_]:.3f} mm ([{os_}]) over {len(pen)} run(s), "
                           f"{len(closed)} with closure",
                  tolerance="both < 0.1 mm", holds=bool(pen[ps] < 0.1 and osc[os_] < 0.1),
                  **_margin([("0.1 mm − penetration", 0.1 - pen[ps], "mm"),
                             ("0.1 mm − oscillation", 0.1 - osc[os_], "mm")]))]


def _claims_mesh(results, model=None):
    """A model check, not a claim of the paper: no element folds (docs/model.md, Geometry: tests
    ask for positive
    Jacobians at every Gauss point of the rest mesh; a run should keep them)."""
    from .geometry import worst_jacobian_ratio

    st = ("model check (not a claim of the paper): every element's Jacobian stays positive at "
          "every Gauss point (no folded element)")
    if not results:
        return [Claim("mesh_no_folded_element", "model check", st, measured=_NOT_RUN.format("a VCV"))]
    model = _model(model)
    worst = {}
    for s, r in results.items():
        if "worst_jacobian_ratio" in (r.stats or {}):  # recorded by simulate
            e = int(r.stats["worst_jacobian_element"])
            worst[s] = {"ratio": float(r.stats["worst_jacobian_ratio"]), "element": e,
                        "column": e // (model.mesh.n_rows - 1), "row": e % (model.mesh.n_rows - 1),
                        "t_s": float(r.stats["worst_jacobian_time_s"])}
        else:
            w = worst_jacobian_ratio(r.nodes_mm, model.mesh)
            worst[s] = {**w, "t_s": float(r.time_s[w["frame"]])}
    folded = [s for s, w in worst.items() if w["ratio"] <= 0]
    s0 = min(worst, key=lambda s: worst[s]["ratio"])
    w = worst[s0]
    t_ms = 1e3 * w["t_s"]
    measured = (f"smallest Gauss-point det J / rest {w['ratio']:+.2f} in [{s0}] at {t_ms:.0f} ms, "
                f"element {w['element']} (column {w['column']}, row {w['row']}); "
                + (f"folded in {', '.join(f'[{s}]' for s in folded)}" if folded
                   else f"no folded element in {len(worst)} run(s)"))
    return [Claim("mesh_no_folded_element", "model check", st, measured=measured,
                  tolerance="> 0 in every run", holds=not folded,
                  **_margin([(f"[{s}] det J ratio", w["ratio"], "") for s, w in worst.items()]))]


def _claims_forces(results, model=None):
    sts = ("main-muscle forces (GGp, GGa, STY, HG) between 0.5 and 1.5 N",
           "muscle-element moduli 40–75 kPa at those forces")
    if not results:
        return [Claim(i, "§2.2.3", s, measured=_NOT_RUN.format("a VCV"))
                for i, s in zip(("forces_main_muscles", "moduli_main_muscles"), sts)]
    peak = {m: max(peak_forces_and_moduli(r, model)[m][0] for r in results.values())
            for m in MAIN_MUSCLES}
    E_at = {}
    for m in MAIN_MUSCLES:
        best = max(results.values(), key=lambda r: r.muscle_force_n[:, MUSCLES.index(m)].max())
        E_at[m] = peak_forces_and_moduli(best, model)[m][1]
    f_ok = all(0.5 <= f <= 1.5 for f in peak.values())
    # the paper's band is the modulus *at* speech forces (0.5–1.5 N): a muscle that peaks outside
    # them is listed but not judged (its force is judged by the row above)
    judged = [m for m in MAIN_MUSCLES if 0.5 <= peak[m] <= 1.5]
    e_ok = all(40e3 <= E_at[m] <= 75e3 for m in judged) if judged else None
    tag = ", ".join(f"[{s}]" for s in results)
    return [Claim("forces_main_muscles", "§2.2.3", sts[0],
                  measured="peak force " + ", ".join(f"{m} {f:.2f} N" for m, f in peak.items())
                           + f" over {tag}",
                  tolerance="each peak in 0.5–1.5 N", holds=bool(f_ok),
                  **_margin([(f"{m} {'− 0.5 N' if f < 1.0 else 'to 1.5 N'}",
                              min(f - 0.5, 1.5 - f), "N") for m, f in peak.items()])),
            Claim("moduli_main_muscles", "§2.2.3", sts[1],
                  measured="mean element modulus at the peak force " + ", ".join(
                      f"{m} {E_at[m] / 1e3:.0f} kPa" + ("" if m in judged else
                                                        f" (at {peak[m]:.2f} N, not judged)")
                      for m in MAIN_MUSCLES),
                  tolerance="each muscle that peaks in 0.5–1.5 N: 40–75 kPa",
                  holds=None if e_ok is None else bool(e_ok),
                  **_margin([(f"{m} modulus in band",
                              min(E_at[m] - 40e3, 75e3 - E_at[m]) / 1e3, "kPa") for m in judged]))]


def _claims_fig3(actions):
    if actions is None:
        return [Claim(f"fig3_{m}", "Fig 3, §2.1.1", f"{m} alone: {st}",
                      measured=_NOT_RUN.format("the single-muscle equilibria"))
                for m, (st, _) in MUSCLE_ACTION_CLAIMS.items()]
    out = []
    # the command most muscles used (a muscle settled at a weaker one says so)
    common = float(np.median([b["fraction"] for b in actions.values() if "fraction" in b] or [0.0]))
    for m, (st, signs) in MUSCLE_ACTION_CLAIMS.items():
        a = actions.get(m)
        if a is None or a.get("holds") is None:
            out.append(Claim(f"fig3_{m}", "Fig 3, §2.1.1", f"{m} alone: {st}",
                             measured="not measured: " + (a or {}).get("reason", "no result")))
            continue
        meas = ", ".join(f"{d} {a[d]:+.2f} mm" for d, _ in signs)
        if abs(a.get("fraction", common) - common) > 1e-9:
            meas += (f" (at λ = {a['fraction']:.2f} × rest; at the others' {common:.2f} "
                     "its settle failed)")
        tol = ", ".join(f"{d} {'>' if s > 0 else '<'} {'+' if s > 0 else '−'}0.2 mm"
                        for d, s in signs)
        if "vote_margins_mm" not in a:
            out.append(Claim(f"fig3_{m}", "Fig 3, §2.1.1", f"{m} alone: {st}", measured=meas,
                             tolerance=tol, holds=bool(a["holds"]),
                             **_margin([(d, s * a[d] - 0.2, "mm") for d, s in signs])))
            continue
        votes = a["vote_margins_mm"]
        meas += "; sign test at λ / rest λ = " + ", ".join(
            f"{f:.2f}: " + ("no settle" if v is None else "holds" if v > 0 else "fails")
            for f, v in votes.items())
        mg = _margin([(f"median over {sum(v is not None for v in votes.values())} commands",
                       a["vote_median_mm"], "mm")])
        if mg and not a["vote_unanimous"]:
            mg["near_edge"] = True
            mg["margin"] += "; the commands disagree"
        out.append(Claim(f"fig3_{m}", "Fig 3, §2.1.1", f"{m} alone: {st}", measured=meas,
                         tolerance=tol + "; verdict: the majority of the settled commands",
                         holds=a["vote_holds"], **mg))
    return out


def target_checks(vowel_eqs: dict | None, consonant_eqs: dict | None, model=None) -> list:
    """docs/model.md, Targets and control: vowel equilibria (with palate) sit below the palate;
    consonant targets
    (no palate) are virtual, i.e. reach beyond the palatal contour."""
    from . import geometry

    model = _model(model)
    out = []
    st_v = "vowel targets [a], [i], [u]: equilibria below the palate (no contact)"
    st_c = "consonant targets are virtual: without palate their equilibrium lies beyond it"
    if not vowel_eqs:
        out.append(Claim("targets_vowels_below", "§3.1.3", st_v, measured=_NOT_RUN.format("the vowel targets")))
    else:
        gaps = {n: float(np.nanmin(geometry.palate_gap_mm(e.nodes_mm, model.mesh, model.vocal_tract)))
                for n, e in vowel_eqs.items()}
        pen = {n: float(np.max(e.penetration_mm)) for n, e in vowel_eqs.items()}
        ok = all(p <= 0 for p in pen.values())
        out.append(Claim("targets_vowels_below", "§3.1.3", st_v,
                         measured=", ".join(f"[{n}] min gap {g:.2f} mm" for n, g in gaps.items()),
                         tolerance="no penetration at equilibrium", holds=bool(ok),
                         **_margin([(f"[{n}] gap", g, "mm") for n, g in gaps.items()])))
    if not consonant_eqs:
        out.append(Claim("targets_k_virtual", "§3.1.3", st_c, measured=_NOT_RUN.format("the [k] targets")))
    else:
        gaps = {n: float(np.nanmin(geometry.palate_gap_mm(e.nodes_mm, model.mesh, model.vocal_tract)))
                for n, e in consonant_eqs.items()}
        out.append(Claim("targets_k_virtual", "§3.1.3", st_c,
                         measured=", ".join(f"{n}: smallest gap to the palate {g:+.2f} mm (negative: beyond)"
                                            for n, g in gaps.items()),
                         tolerance="each reaches > 0 mm beyond the palate",
                         holds=bool(all(g < 0 for g in gaps.values())),
                         **_margin([(f"{n} beyond the palate", -g, "mm") for n, g in gaps.items()])))
    return out


_CLAIM_TEXT = {
    "stable": ("the loop is very stable when moderate changes are made to the [k] target: near "
               "100 % of the ±5 % neighbourhood keeps node 3's loop orientation"),
    "sensitive": ("the loop's orientation is quite sensitive to small changes of the [k] "
                  "target: clearly less of the ±5 % neighbourhood keeps it"),
}


def _pct(x):
    return "n/a" if x is None or not np.isfinite(x) else f"{100 * x:.1f} %"


def _dist_text(rev, side):
    d = rev[side]
    unm = rev[f"{side}_unmeasured"]
    tail = f" ({unm} point(s) outside the λ range or failed)" if unm else ""
    if d is None:
        return f"{side}: none within {100 * rev[side + '_searched']:.1f} %{tail}"
    return f"{side}: {100 * d:.1f} %{tail}"


def _claims_stability(maps) -> list:
    """Claim rows from the maps of [aka], [uku] (the paper: "very stable") and [iki] ("quite
    sensitive"): the share of the ±5 % neighbourhood keeping node 3's loop orientation, against
    :data:`STABLE_SHARE` (≥ 90 % for "very stable") and :data:`SENSITIVE_SHARE` (≤ 75 % for
    "quite sensitive"), with the distance to the nearest reversal along each axis.  The margin
    is the share's distance to its threshold in percentage points; a verdict is near the edge
    when the points whose loop area lies within the edge band (mm²) could flip it.  A sequence
    whose map was not run, or whose shipped target failed, gives holds=None."""
    out = []
    paper_loop = {"aka": 1, "uku": 1, "iki": -1}
    for seq, kind in (("aka", "stable"), ("uku", "stable"), ("iki", "sensitive")):
        cid = f"stability_{seq}"
        sec = "abstract, §3.3.2 (maps: issue 17)"
        st = f"[{seq}]: " + _CLAIM_TEXT[kind]
        smap = (maps or {}).get(seq)
        if smap is None:
            out.append(Claim(cid, sec, st, measured="not measured: this report did not map "
                                                     f"[{seq}]"))
            continue
        try:
            sh = smap.share()
        except ValueError as exc:  # a grid without the shipped target
            out.append(Claim(cid, sec, st, measured=f"not measured: {exc}"))
            continue
        rev = smap.reversals()["loop"]
        if sh["centre"] == 0 or not sh["measured"]:
            out.append(Claim(cid, sec, st, measured="not measured: the shipped target's run "
                                                     "failed or has no loop"))
            continue
        orient = "counter-clockwise (forward)" if sh["centre"] > 0 else "clockwise (backward)"
        paper = "the paper's" if sh["centre"] == paper_loop[seq] else "not the paper's"
        measured = (f"{sh['kept']} of {sh['measured']} measured points of the ±5 % "
                    f"neighbourhood ({sh['points']} points) keep node 3's loop orientation: "
                    f"{_pct(sh['share'])}; shipped target's loop {orient}, {paper} orientation; "
                    f"{sh.get('uncertain', 0)} point(s) with |loop area| ≤ "
                    f"{sh.get('edge_mm2', float('nan')):g} mm²; nearest reversal along the "
                    "balance " + "; ".join(_dist_text(rev, k) for k in ("backward", "forward"))
                    + "; along the strength " + "; ".join(_dist_text(rev, k)
                                                           for k in ("stronger", "weaker"))
                    + (f"; anywhere on the map {100 * rev['anywhere']:.1f} % at (b, s) = "
                       f"({rev['anywhere_point'][0]:+.3f}, {rev['anywhere_point'][1]:+.3f})"
                       if rev["anywhere"] is not None else "; no reversal on the map")
                    + f" (grid {len(smap.grid.balance)} × {len(smap.grid.strength)}, "
                      f"dt {1e3 * smap.dt_s:g} ms)")
        if kind == "stable":
            tol = f"≥ {100 * STABLE_SHARE:.0f} % keep the orientation"
            d = 100 * (sh["share"] - STABLE_SHARE)
            lo, hi = sh.get("share_low", sh["share"]), sh.get("share_high", sh["share"])
            flips = (lo >= STABLE_SHARE) != (hi >= STABLE_SHARE)
            holds = bool(sh["share"] >= STABLE_SHARE)
            need = math.ceil(STABLE_SHARE * sh["measured"] - 1e-9)  # kept points to hold
            flip = (sh["kept"] - need + 1) if holds else (need - sh["kept"])
        else:
            tol = f"≤ {100 * SENSITIVE_SHARE:.0f} % keep the orientation"
            d = 100 * (SENSITIVE_SHARE - sh["share"])
            lo, hi = sh.get("share_low", sh["share"]), sh.get("share_high", sh["share"])
            flips = (lo <= SENSITIVE_SHARE) != (hi <= SENSITIVE_SHARE)
            holds = bool(sh["share"] <= SENSITIVE_SHARE)
            most = math.floor(SENSITIVE_SHARE * sh["measured"] + 1e-9)  # kept points to hold
            flip = (most - sh["kept"] + 1) if holds else (sh["kept"] - most)
        m = _margin([("share − threshold" if kind == "stable" else "threshold − share", d,
                      "%")])
        m["margin"] += (f"; {flip} of the {sh['measured']} points changing orientation would "
                        "change the verdict")
        if flips:
            m["near_edge"] = True
            m["margin"] += (f"; the {sh['uncertain']} point(s) with |loop area| ≤ "
                            f"{sh['edge_mm2']:g} mm² could change the verdict")
        if sh["measured"] < sh["points"]:
            measured += f"; {sh['points'] - sh['measured']} point(s) not measured (failed runs)"
        out.append(Claim(cid, sec, st, measured=measured, tolerance=tol, holds=holds, **m))
    return out


def claims(results: dict | None = None, *, reversal_aka=None, reversal_iki=None,
           palate=None, muscle_actions_=None, vowel_eqs=None, consonant_eqs=None,
           stability_maps=None, groups=None, model=None, suffix="") -> list:
    """The paper's claims (docs/model.md, Measured outcomes) measured from whatever was run.

    ``results`` {sequence: SimulationResult} (VCV runs with palate); ``reversal_aka`` /
    ``reversal_iki`` :class:`ReversalSearch`; ``palate`` :class:`PalateComparison`;
    ``muscle_actions_`` the dict of :func:`muscle_actions`; ``vowel_eqs`` / ``consonant_eqs``
    {name: Equilibrium} for the ``targets`` group; ``stability_maps`` {sequence:
    :class:`tongue_ti.stability.StabilityMap`} for the ``stability`` group (the abstract's and
    §3.3.2's "very stable" / "quite sensitive").
    ``groups`` selects rows (names in
    :data:`CLAIM_GROUPS`; default all): a group whose inputs are missing gives holds=None with
    the reason.  ``suffix`` is appended to every claim id (e.g. the sequence of a per-run
    report)."""
    results = {s: r for s, r in (results or {}).items() if r is not None}
    groups = CLAIM_GROUPS if groups is None else tuple(groups)
    unknown = [g for g in groups if g not in CLAIM_GROUPS]
    if unknown:
        raise ValueError(f"unknown claim group(s) {unknown}; known: {list(CLAIM_GROUPS)}")
    out = []
    for g in groups:
        if g == "vcv_loops":
            out += _claims_vcv_loops(results)
        elif g == "ika":
            out += _claims_ika(results)
        elif g == "slide_by_v1":
            out += _claims_slide_by_v1(results)
        elif g == "release":
            out += _claims_release(results)
        elif g == "fig11":
            out += _claims_fig11(results, model)
        elif g == "fig12":
            out += _claims_reversal(reversal_aka, "fig12", model)
        elif g == "fig13":
            out += _claims_reversal(reversal_iki, "fig13", model)
        elif g == "fig14":
            out += _claims_fig14(palate)
        elif g == "contact":
            out += _claims_contact({s: r for s, r in results.items() if r.palate})
        elif g == "forces":
            out += _claims_forces(results, model)
        elif g == "fig3":
            out += _claims_fig3(muscle_actions_)
        elif g == "targets":
            out += target_checks(vowel_eqs, consonant_eqs, model)
        elif g == "mesh":
            out += _claims_mesh(results, model)
        elif g == "stability":
            out += _claims_stability(stability_maps)
    if suffix:
        from dataclasses import replace

        out = [replace(c, id=f"{c.id}_{suffix}") for c in out]
    return out
