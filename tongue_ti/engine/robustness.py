"""The time step's robustness grid: strong commands settled with and without the palate.

Each command is settled by :meth:`tongue_ti.engine.Simulator.settle` as
:func:`tongue_ti.engine.simulate.equilibria` settles (:data:`SETTLE`, the engine's
:class:`~tongue_ti.engine.SettleSettings`: λ ramped over 0.1 s from rest, then held until every
node is slower than 0.05 mm/s, 3 s at most, dt 1 ms), all commands of a grid in one batch:

* k_back-like commands: STY × GGp at fractions of their rest λ (0.40–0.72 × 0.40–0.90, a 6 × 6
  grid; ``quick``: its four corners), the other muscles silent at 1.1 × rest;
* each muscle alone at 0.5 × rest (``quick``: GGp and HG), and all seven at 0.6 × rest;

plus a [k] reached with 1 ms transitions (an [aka] whose VC and CV transitions last 1 ms).
Each row says whether the run finished, whether it settled, its smallest Gauss-point det J
ratio (≤ 0: a folded element) and the solver's counts.  ``benchmarks/robustness.py`` prints
the table; ``tests/test_potential.py`` runs the quick grid.
"""
from __future__ import annotations

import numpy as np

from ..model import geometry
from .simulator import SettleSettings
from ..model.muscles import MUSCLES

STY_AXIS = tuple(np.round(np.linspace(0.40, 0.72, 6), 4))
GGP_AXIS = tuple(np.round(np.linspace(0.40, 0.90, 6), 4))
SINGLE_FRACTION = 0.5
ALL_FRACTION = 0.6
SETTLE = SettleSettings()  # as equilibria settle
# Φ is a sum of ~10³ terms: a rise below this (relative) is its evaluation's round-off, which
# the Armijo test allows (kernels.step)
POTENTIAL_ROUND_OFF = 1e-12


def commands(model, quick=False):
    """[(label, λ (7,) mm)]: the k_back-like grid, each muscle alone, all seven together."""
    from ..model.control import SILENT_FRACTION

    rest = model.muscles.rest_lambda_mm()
    sty_axis = (STY_AXIS[0], STY_AXIS[-1]) if quick else STY_AXIS
    ggp_axis = (GGP_AXIS[0], GGP_AXIS[-1]) if quick else GGP_AXIS
    out = []
    for sty in sty_axis:
        for ggp in ggp_axis:
            lam = rest * SILENT_FRACTION
            lam[MUSCLES.index("STY")] = sty * rest[MUSCLES.index("STY")]
            lam[MUSCLES.index("GGp")] = ggp * rest[MUSCLES.index("GGp")]
            out.append((f"STY {sty:.2f} GGp {ggp:.2f}", lam))
    for m in (("GGp", "HG") if quick else MUSCLES):
        lam = rest * SILENT_FRACTION
        lam[MUSCLES.index(m)] = SINGLE_FRACTION * rest[MUSCLES.index(m)]
        out.append((f"{m} alone {SINGLE_FRACTION:.2f}", lam))
    out.append((f"all seven {ALL_FRACTION:.2f}", rest * ALL_FRACTION))
    return out


def _stat_row(stats):
    return dict(steps=int(stats["steps"]), newton_iterations=int(stats["newton_iterations"]),
                line_search_backtracks=int(stats["line_search_backtracks"]),
                split_steps=int(stats["split_steps"]),
                unconverged_steps=int(stats["unconverged_steps"]),
                potential_rise_rel=float(stats["potential_rise_rel"]))


def settle_all(model, cmds, palate):
    """One row (dict) per command of ``cmds``, all settled in one batch."""
    from .simulate import Simulator, solver_stats

    sim = Simulator(model, batch=len(cmds), palate=palate)
    lam = np.array([c for _, c in cmds])
    t, speed = sim.settle(lam, SETTLE, raise_on_failure=False)
    failed = sim.failures(SETTLE.dt_s, labels=[label for label, _ in cmds])
    rows = []
    for b, (label, _) in enumerate(cmds):
        st = sim.state.stats[b]
        ratio = geometry.worst_jacobian_ratio(sim.state.x[b][None], model.mesh)["ratio"]
        rows.append(dict(command=label, palate=bool(palate), finished=b not in failed,
                         settled=bool(b not in failed and speed[b] < SETTLE.tol_mm_s),
                         error=str(failed[b]) if b in failed else "",
                         worst_jacobian_ratio=float(ratio), residual_speed_mm_s=float(speed[b]),
                         settle_time_s=float(t[b]), **_stat_row(solver_stats(st))))
    return rows


def fast_k(model):
    """The row of an [aka] with 1 ms VC and CV transitions (palate on)."""
    from .simulate import SimulationDiverged, simulate

    row = dict(command="[aka], 1 ms transitions", palate=True, residual_speed_mm_s=float("nan"),
               settle_time_s=float("nan"))
    try:
        r = simulate("aka", model=model, timing_ms={"trans": 1.0})
    except SimulationDiverged as exc:
        return dict(row, finished=False, settled=False, error=str(exc),
                    worst_jacobian_ratio=float("nan"))
    return dict(row, finished=True, settled=True, error="",
                worst_jacobian_ratio=float(r.stats["worst_jacobian_ratio"]), **_stat_row(r.stats))


def grid(model, quick=False):
    """Every row: the commands without and with the palate, then the fast [k]."""
    cmds = commands(model, quick)
    return settle_all(model, cmds, False) + settle_all(model, cmds, True) + [fast_k(model)]


def sound(row) -> bool:
    """A run the issue-14 robustness standard accepts: finished, settled, no element folded
    (Gauss-point det J ratio > 0), no step accepted unconverged, and no accepted Newton iterate
    that raised its step's incremental potential beyond round-off (POTENTIAL_ROUND_OFF)."""
    return bool(row["finished"] and row["settled"] and row["worst_jacobian_ratio"] > 0
                and row.get("unconverged_steps", 0) == 0
                and row.get("potential_rise_rel", 0.0) <= POTENTIAL_ROUND_OFF)
