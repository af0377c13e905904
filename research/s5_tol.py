"""S5: solver-tolerance checks of tests/test_band.py on the current default model."""
import time
import numpy as np, tongue_ti

tongue_ti.init("cpu")
SHORT = dict(hold=40, trans=30, k_hold=40)
ref = tongue_ti.simulate("aka", cg_tol=1e-10, newton_tol_mm=1e-7, newton_iterations=30)
for tol in (1e-3, 5e-4, 3e-4):
    t0 = time.time()
    run = tongue_ti.simulate("aka", newton_tol_mm=tol)
    d = np.abs(run.nodes_mm - ref.nodes_mm)
    i = np.unravel_index(np.argmax(d), d.shape)
    print(f"newton_tol {tol:g}: max |run - converged| {d.max():.4f} mm at t={run.time_s[i[0]]*1e3:.0f} ms node {i[1]}; "
          f"tracked {np.abs(run.tracked_path_mm() - ref.tracked_path_mm()).max():.4f}; newton {run.stats['newton_iterations']} "
          f"cg {run.stats['cg_iterations']} ({time.time()-t0:.1f} s)")
tight = dict(cg_tol=1e-11, newton_tol_mm=1e-6, newton_iterations=30, timing_ms=SHORT)
r0 = tongue_ti.simulate("aka", **tight)
for kw in (dict(preconditioner="jacobi"), dict(refactor_cg_iterations=50)):
    o = tongue_ti.simulate("aka", **tight, **kw)
    print(kw, f"{np.abs(o.nodes_mm - r0.nodes_mm).max():.2e}")
    o = tongue_ti.simulate("aka", **{**tight, "newton_tol_mm": 1e-7}, **kw)
    r1 = tongue_ti.simulate("aka", **{**tight, "newton_tol_mm": 1e-7})
    print(kw, "newton_tol 1e-7:", f"{np.abs(o.nodes_mm - r1.nodes_mm).max():.2e}")
