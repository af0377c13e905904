"""S5.3 (model_research.md): the solver-tolerance checks of tests/test_band.py on the package's
default model: [aka] at several newton_tol_mm against a converged run, and the Jacobi / refactoring
preconditioner agreement at tight tolerances.

    python research/s5_tol.py [--tols 1e-3 5e-4 3e-4] [--no-preconditioners]
"""
import argparse
import time

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tols", type=float, nargs="+", default=[1e-3, 5e-4, 3e-4], help="newton_tol_mm values")
    ap.add_argument("--no-preconditioners", action="store_true", help="skip the preconditioner agreement")
    a = ap.parse_args(argv)
    import tongue_ti

    tongue_ti.init("cpu")
    ref = tongue_ti.simulate("aka", cg_tol=1e-10, newton_tol_mm=1e-7, newton_iterations=30)
    for tol in a.tols:
        t0 = time.time()
        run = tongue_ti.simulate("aka", newton_tol_mm=tol)
        d = np.abs(run.nodes_mm - ref.nodes_mm)
        i = np.unravel_index(np.argmax(d), d.shape)
        print(f"newton_tol {tol:g}: max |run - converged| {d.max():.4f} mm at t={run.time_s[i[0]]*1e3:.0f} ms "
              f"node {i[1]}; tracked {np.abs(run.tracked_path_mm() - ref.tracked_path_mm()).max():.4f}; "
              f"newton {run.stats['newton_iterations']} cg {run.stats['cg_iterations']} ({time.time()-t0:.1f} s)")
    if a.no_preconditioners:
        return
    short = dict(hold=40, trans=30, k_hold=40)
    tight = dict(cg_tol=1e-11, newton_tol_mm=1e-6, newton_iterations=30, timing_ms=short)
    r0 = tongue_ti.simulate("aka", **tight)
    r1 = tongue_ti.simulate("aka", **{**tight, "newton_tol_mm": 1e-7})
    for kw in (dict(preconditioner="jacobi"), dict(refactor_cg_iterations=50)):
        o = tongue_ti.simulate("aka", **tight, **kw)
        print(kw, f"{np.abs(o.nodes_mm - r0.nodes_mm).max():.2e}")
        o = tongue_ti.simulate("aka", **{**tight, "newton_tol_mm": 1e-7}, **kw)
        print(kw, "newton_tol 1e-7:", f"{np.abs(o.nodes_mm - r1.nodes_mm).max():.2e}")


if __name__ == "__main__":
    main()
