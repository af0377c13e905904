"""S5.3 (docs/model_research.md): the k_back or k_front calibration grid of an s5.py variant, settled
without the palate: each command's goal cost, deepest palate gap, forces, and whether it failed.

    python research/s5_kgrid.py T0.5+endsets2 [k_back | k_front] [--max-time 1.5]
"""
import argparse
import itertools

import numpy as np

from s5 import variant


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variant", help="an s5.py variant (e.g. T0.5+endsets2, new)")
    ap.add_argument("target", nargs="?", default="k_back", choices=("k_back", "k_front"))
    ap.add_argument("--max-time", type=float, default=1.5, help="longest settle, s (default 1.5)")
    a = ap.parse_args(argv)
    import tongue_ti
    from tongue_ti.calibration import DEFAULT_GOALS, _cost, _lambda_for
    from tongue_ti.geometry import palate_gap_mm
    from tongue_ti.simulate import Simulator

    tongue_ti.init("cpu")
    m = variant(a.variant)
    goal = [g for g in DEFAULT_GOALS if g.target == a.target][0]
    grid = [dict(zip(goal.recruits, v)) for v in itertools.product(goal.grid, repeat=len(goal.recruits))]
    rest = m.muscles.rest_lambda_mm()
    lams = np.array([_lambda_for(rest, f) for f in grid])
    sim = Simulator(m, batch=len(lams), palate=False)
    sim.settle(lams, dt_s=1e-3, tol_mm_s=0.1, max_time_s=a.max_time, raise_on_failure=False)
    fails = sim.failures(1e-3)
    for b, f in enumerate(grid):
        x = sim.state.x[b]
        gap = palate_gap_mm(x, m.mesh, m.vocal_tract)
        st = "FAIL " + str(fails[b])[40:120] if b in fails else ""
        print(f"{f}  cost {_cost(x, m.mesh, goal.goals):7.1f}  mingap {np.nanmin(gap):+.2f} "
              f"(col {int(np.nanargmin(gap))}) F GGp {sim.state.mforce[b,0]:.2f} STY {sim.state.mforce[b,3]:.2f} {st}")


if __name__ == "__main__":
    main()
