"""Robustness grid of the time step (tongue_ti.engine.robustness): strong commands settled with and
without the palate, and a [k] reached with 1 ms transitions.

    python benchmarks/robustness.py [--quick] [--steps incremental_potential newton] [--json F]

For each run it prints whether it finished, whether it settled, the smallest Gauss-point det J
ratio (≤ 0: a folded element), and the solver's counts: Newton iterations, line-search
back-tracks, split steps, unconverged steps.  Every time step named by ``--steps`` runs the
same grid (``newton`` is the plain Newton iteration with the quadratic volumetric energy, the
default before issue 14, kept for comparison).
"""
from __future__ import annotations

import argparse
import json
import time

import tongue_ti
from tongue_ti.engine import robustness

STEPS = {"incremental_potential": dict(step_solver="incremental_potential",
                                       volumetric_energy="log_barrier"),
         "newton": dict(step_solver="newton", volumetric_energy="quadratic")}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the grid's corners and two single muscles")
    ap.add_argument("--steps", nargs="+", default=["incremental_potential"], choices=sorted(STEPS))
    ap.add_argument("--json", help="also write the rows to this JSON file")
    a = ap.parse_args(argv)
    all_rows = []
    for step in a.steps:
        model = tongue_ti.TongueModel.default().with_params(**STEPS[step])
        t0 = time.perf_counter()
        rows = robustness.grid(model, a.quick)
        wall = time.perf_counter() - t0
        for r in rows:
            r["step_solver"] = step
        all_rows += rows
        unfolded = sum(r["finished"] and r["worst_jacobian_ratio"] > 0 for r in rows)
        print(f"\n{step}: {sum(map(robustness.sound, rows))}/{len(rows)} runs sound (finished, "
              f"settled, unfolded, no unconverged step); {unfolded} finished unfolded, "
              f"{sum(r['settled'] for r in rows)} settled; {wall:.0f} s")
        print(f"{'command':24} {'palate':6} {'result':9} {'det J':>6} {'mm/s':>6} {'steps':>6} "
              f"{'Newton':>7} {'backtr.':>7} {'splits':>6} {'unconv.':>7}")
        for r in rows:
            res = ("settled" if r["settled"] else "moving") if r["finished"] else "FAILED"
            print(f"{r['command']:24} {str(r['palate']):6} {res:9} {r['worst_jacobian_ratio']:6.3f} "
                  f"{r['residual_speed_mm_s']:6.3f} {r.get('steps', 0):6d} "
                  f"{r.get('newton_iterations', 0):7d} {r.get('line_search_backtracks', 0):7d} "
                  f"{r.get('split_steps', 0):6d} {r.get('unconverged_steps', 0):7d}"
                  + (f"  {r['error'][:70]}" if r["error"] else ""))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(all_rows, fh, indent=1)


if __name__ == "__main__":
    main()
