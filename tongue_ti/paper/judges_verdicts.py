"""How a claim's verdict is stated: its margin to the threshold, whether it lies near the edge
(:data:`EDGE_BAND`), and the wording of a claim whose inputs were not run.  Shared by the
claim judges (:mod:`tongue_ti.paper.judges` and the ``judges_*`` modules beside it)."""
from __future__ import annotations

import numpy as np

__all__ = ["EDGE_BAND"]

NOT_RUN = "not measured: this report did not run {}"


# A verdict is "near the edge" when a deciding value lies closer to its threshold than this
# (per unit). Last-bit differences between CPUs reach a trajectory mostly through the solver's
# discrete decisions (Newton stops at its 1e-3 mm tolerance, a factor is refreshed or not), so
# lengths are banded at 10x the Newton tolerance, areas at 0.05 mm² (a loop of 5 mm by 0.01 mm),
# forces at 0.01 N, moduli at 0.5 kPa, λ changes at 0.1 % of rest, det J ratios at 0.01.
EDGE_BAND = {"mm": 0.01, "mm²": 0.05, "N": 0.01, "kPa": 0.5, "%": 0.1, "": 0.01}


def margin_of(conditions) -> dict:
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


def format_measure(x, unit="mm", nd=2):
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.{nd}f} {unit}".strip()


def nodes_fmt(v, unit="mm"):
    return "[" + ", ".join("n/a" if not np.isfinite(a) else f"{a:+.2f}" for a in v) + f"] {unit}"


def missing_runs(results, *seqs):
    return [s for s in seqs if s not in (results or {})]


def no_closure(results, seqs):
    return [s for s in seqs if results[s].closure_index is None]
