"""S5: the k_back / k_front calibration grid of a variant: cost, failure, deepest palate gap.

    PYTHONPATH=. python docs/research/s5_kgrid.py VARIANT [k_back|k_front]
"""
import sys, itertools; sys.path.insert(0, "docs/research")
import numpy as np, tongue_ti
from tongue_ti.calibration import DEFAULT_GOALS, evaluate
from tongue_ti.geometry import palate_gap_mm
from tongue_ti.simulate import Simulator
from s5 import variant

tongue_ti.init("cpu")
m = variant(sys.argv[1])
name = sys.argv[2] if len(sys.argv) > 2 else "k_back"
goal = [g for g in DEFAULT_GOALS if g.target == name][0]
grid = [dict(zip(goal.recruits, v)) for v in itertools.product(goal.grid, repeat=2)]
rest = m.muscles.rest_lambda_mm()
from tongue_ti.calibration import _lambda_for
lams = np.array([_lambda_for(rest, f) for f in grid])
sim = Simulator(m, batch=len(lams), palate=False)
sim.settle(lams, dt_s=1e-3, tol_mm_s=0.1, max_time_s=1.5, raise_on_failure=False)
fails = sim.failures(1e-3)
from tongue_ti.calibration import _cost
for b, f in enumerate(grid):
    x = sim.state.x[b]
    gap = palate_gap_mm(x, m.mesh, m.vocal_tract)
    st = "FAIL " + str(fails[b])[40:120] if b in fails else ""
    print(f"{f}  cost {_cost(x, m.mesh, goal.goals):7.1f}  mingap {np.nanmin(gap):+.2f} (col {int(np.nanargmin(gap))}) "
          f"F GGp {sim.state.mforce[b,0]:.2f} STY {sim.state.mforce[b,3]:.2f} {st}")
