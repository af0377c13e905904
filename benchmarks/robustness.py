"""Robustness grid of the time step: strong commands settled with and without the palate.

    python benchmarks/robustness.py [--quick] [--steps incremental_potential newton] [--json F]

Each command is settled by :func:`tongue_ti.simulate.equilibria` (λ ramped over 0.1 s from
rest, then held until every node is slower than 0.05 mm/s, 3 s at most, dt 1 ms):

* k_back-like commands: STY × GGp at fractions of their rest λ (0.40–0.72 × 0.40–0.90; the full
  grid 6 × 6 = 36 commands, ``--quick`` 2 × 2), the other muscles silent at 1.1 × rest;
* each muscle alone at 0.5 × rest, and all seven at 0.6 × rest together;

and a [k] reached with a 1 ms transition (an [aka] whose VC and CV transitions last 1 ms).
For each run it prints whether it finished, whether it settled, the smallest Gauss-point det J
ratio (≤ 0: a folded element), and the solver's counts: Newton iterations, line-search
back-tracks, split steps, unconverged steps. Every time step named by ``--steps`` runs the same
grid (``newton`` is the plain Newton iteration kept for comparison).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

import tongue_ti
from tongue_ti import geometry
from tongue_ti.calibration import SILENT_FRACTION
from tongue_ti.muscles import MUSCLES
from tongue_ti.simulate import SimulationDiverged, Simulator

STEPS = {"incremental_potential": dict(time_step="incremental_potential",
                                       volumetric_energy="log_barrier"),
         "newton": dict(time_step="newton", volumetric_energy="quadratic")}


def commands(model, quick=False):
    """[(label, λ (7,))]: the k_back-like grid, each muscle alone, all seven together."""
    rest = model.muscles.rest_lambda_mm()
    sty_axis = (0.40, 0.72) if quick else np.linspace(0.40, 0.72, 6)
    ggp_axis = (0.40, 0.90) if quick else np.linspace(0.40, 0.90, 6)
    out = []
    for sty in sty_axis:
        for ggp in ggp_axis:
            lam = rest * SILENT_FRACTION
            lam[MUSCLES.index("STY")] = sty * rest[MUSCLES.index("STY")]
            lam[MUSCLES.index("GGp")] = ggp * rest[MUSCLES.index("GGp")]
            out.append((f"STY {sty:.2f} GGp {ggp:.2f}", lam))
    for k, m in enumerate(MUSCLES if not quick else ("GGp", "HG")):
        lam = rest * SILENT_FRACTION
        lam[MUSCLES.index(m)] = 0.5 * rest[MUSCLES.index(m)]
        out.append((f"{m} alone 0.50", lam))
    out.append(("all seven 0.60", rest * 0.6))
    return out


def settle_all(model, cmds, palate):
    sim = Simulator(model, batch=len(cmds), palate=palate)
    lam = np.array([c for _, c in cmds])
    t, speed = sim.settle(lam, dt_s=1e-3, tol_mm_s=0.05, raise_on_failure=False)
    failed = sim.failures(1e-3, labels=[label for label, _ in cmds])
    rows = []
    for b, (label, _) in enumerate(cmds):
        st = sim.state.stats[b]
        ratio = geometry.worst_jacobian_ratio(sim.state.x[b][None], model.mesh)["ratio"]
        rows.append(dict(command=label, palate=palate, finished=b not in failed,
                         settled=bool(b not in failed and speed[b] < 0.05),
                         error=str(failed[b]) if b in failed else "",
                         worst_jacobian_ratio=float(ratio), residual_speed_mm_s=float(speed[b]),
                         settle_time_s=float(t[b]), newton_iterations=int(st[4]),
                         line_search_backtracks=int(st[8]), split_steps=int(st[9]),
                         unconverged_steps=int(st[7])))
    return rows


def fast_k(model):
    """[aka] with 1 ms VC and CV transitions."""
    try:
        r = tongue_ti.simulate("aka", model=model, timing_ms={"trans": 1.0})
    except SimulationDiverged as exc:
        return dict(command="[aka], 1 ms transitions", palate=True, finished=False, settled=False,
                    error=str(exc), worst_jacobian_ratio=float("nan"))
    return dict(command="[aka], 1 ms transitions", palate=True, finished=True, settled=True,
                error="", worst_jacobian_ratio=float(r.stats["worst_jacobian_ratio"]),
                residual_speed_mm_s=float("nan"), settle_time_s=float("nan"),
                newton_iterations=r.stats["newton_iterations"],
                line_search_backtracks=r.stats["line_search_backtracks"],
                split_steps=r.stats["split_steps"], unconverged_steps=r.stats["unconverged_steps"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a 2 x 2 grid and two single muscles")
    ap.add_argument("--steps", nargs="+", default=["incremental_potential"], choices=sorted(STEPS))
    ap.add_argument("--json", help="also write the rows to this JSON file")
    a = ap.parse_args(argv)
    all_rows = []
    for step in a.steps:
        model = tongue_ti.TongueModel.default().with_params(**STEPS[step])
        cmds = commands(model, a.quick)
        t0 = time.perf_counter()
        rows = settle_all(model, cmds, False) + settle_all(model, cmds, True) + [fast_k(model)]
        wall = time.perf_counter() - t0
        for r in rows:
            r["time_step"] = step
        all_rows += rows
        ok = sum(r["finished"] and r["worst_jacobian_ratio"] > 0 for r in rows)
        print(f"\n{step}: {ok}/{len(rows)} runs finished without a folded element "
              f"({sum(r['settled'] for r in rows)} settled) in {wall:.0f} s")
        print(f"{'command':24} {'palate':6} {'result':9} {'det J':>6} {'Newton':>7} "
              f"{'backtr.':>7} {'splits':>6} {'unconv.':>7}")
        for r in rows:
            res = ("settled" if r["settled"] else "moving") if r["finished"] else "FAILED"
            print(f"{r['command']:24} {str(r['palate']):6} {res:9} {r['worst_jacobian_ratio']:6.2f} "
                  f"{r.get('newton_iterations', 0):7d} {r.get('line_search_backtracks', 0):7d} "
                  f"{r.get('split_steps', 0):6d} {r.get('unconverged_steps', 0):7d}"
                  + (f"  {r['error'][:70]}" if r["error"] else ""))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(all_rows, fh, indent=1)


if __name__ == "__main__":
    main()
