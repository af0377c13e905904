"""The claims on changes of the [k] target (paper abstract and §3.3.2, Figs 12–13): which shift
of the target reverses the loop, and how stable the loop's orientation is over the target's
±5 % neighbourhood (the stability maps of :mod:`tongue_ti.studies.stability`)."""
from __future__ import annotations

import math

import numpy as np

from .claims import Claim
from .judges_verdicts import NOT_RUN, margin_of
from .measures import NODE3, model_or_default
from ..model.muscles import MUSCLES

__all__ = ["LARGE_SHIFT", "SMALL_SHIFT", "STABLE_SHARE", "SENSITIVE_SHARE"]


LARGE_SHIFT = 0.10  # relative λ change (of rest λ) above which a target change is "large"
SMALL_SHIFT = 0.05  # … below which it is "small"
# the stability maps (tongue_ti.studies.stability): the share of the ±SMALL_SHIFT neighbourhood of the
# shipped [k] target whose node 3 loop keeps its orientation is "very stable" at or above
# STABLE_SHARE and "quite sensitive" at or below SENSITIVE_SHARE
STABLE_SHARE = 0.90
SENSITIVE_SHARE = 0.75


def claims_reversal(rev, which, model=None):
    if which == "fig12":
        cid, sec = "fig12_aka_reversal", "§3.3.2, Fig 12"
        st = ("[aka]: only a large backward shift of the [k] target (more STY, less GGp) "
              "reverses the loop; the boundary target puts the constriction on the soft palate")
    else:
        cid, sec = "fig13_iki_reversal", "§3.3.2, Fig 13"
        st = ("[iki]: a small forward shift of the [k] target reverses direction and "
              "orientation (forward, counter-clockwise)")
    if rev is None:
        return [Claim(cid, sec, st, measured=NOT_RUN.format("the target-shift search"))]
    model = model_or_default(model)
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
                      **margin_of([("unshifted node 3 movement in the paper's direction",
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
                      **margin_of([("λ change − 10 %", 100 * (rel - LARGE_SHIFT), "%"),
                                 ("constriction behind PNS",
                                  rev.boundary_constriction_x_mm - rev.pns_x_mm, "mm")]))]
    area = float(b.signed_loop_area_mm2()[NODE3])
    f_b = rev.forward_mm[rev.boundary_index]
    ok = bool(rel <= SMALL_SHIFT and f_b > 0 and area > 0)
    return [Claim(cid, sec, st, measured=common + f"; node 3 loop area {area:+.1f} mm²",
                  tolerance=f"reversal with ≤ {100 * SMALL_SHIFT:.0f}% λ change, then forward "
                            f"and counter-clockwise (area > 0)", holds=ok,
                  **margin_of([("5 % − λ change", 100 * (SMALL_SHIFT - rel), "%"),
                             ("node 3 forward", f_b, "mm"), ("node 3 loop area", area, "mm²")]))]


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


def claims_stability(maps) -> list:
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
        m = margin_of([("share − threshold" if kind == "stable" else "threshold − share", d,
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
