"""E0 (model_research.md): settle targets of the shipped table without the palate and print
the most crushed elements, the tongue's area change, each dorsal column's position, displacement
and palate gap, and the muscle forces.

    python research/diag.py k_back k_front [--save-dir DIR]
"""
import argparse
import os

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", default=["k_back", "k_front"],
                    help="targets of the shipped table (default: k_back k_front)")
    ap.add_argument("--tol", type=float, default=0.05, help="settle tolerance, mm/s (default 0.05)")
    ap.add_argument("--max-time", type=float, default=3.0, help="longest settle, s (default 3)")
    ap.add_argument("--save-dir", default=None, help="also save each equilibrium as DIR/eq_NAME.npy")
    a = ap.parse_args(argv)

    from tongue_ti.model import geometry as G
    from tongue_ti.model.control import resolve_targets
    from tongue_ti.model import TongueModel
    from tongue_ti.model.muscles import MUSCLES
    from tongue_ti.engine.simulate import EQUILIBRIUM_DT_S, Simulator

    model = TongueModel.default()
    mesh, vt = model.mesh, model.vocal_tract
    table = resolve_targets(None, model.muscles.rest_lambda_mm())
    names = a.names
    sim = Simulator(model, batch=len(names), palate=False)
    lam = np.array([table[n] for n in names])
    t, speed = sim.settle(lam, dt_s=EQUILIBRIUM_DT_S, tol_mm_s=a.tol, max_time_s=a.max_time,
                          raise_on_failure=False)
    fails = sim.failures(EQUILIBRIUM_DT_S)
    X = mesh.nodes
    A0 = G.quad_signed_areas_mm2(X, mesh.quads)
    gap0 = G.palate_gap_mm(X, mesh, vt)
    for b, n in enumerate(names):
        x = sim.state.x[b]
        print(f"== {n}: t={t[b]:.2f}s speed={speed[b]:.3g}", fails.get(b, "ok"))
        r = G.quad_signed_areas_mm2(x, mesh.quads) / A0
        for e in np.argsort(r)[:6]:
            c, rr = divmod(int(e), 12)
            print(f"   elem {e} (col {c}, row {rr}) area ratio {r[e]:.3f} A0={A0[e]:.2f}")
        print("   tongue area change %.2f%%" % (100 * (G.tongue_area_mm2(x, mesh) / G.tongue_area_mm2(X, mesh) - 1)))
        gap = G.palate_gap_mm(x, mesh, vt)
        for c in range(3, 12):
            nid = 13 * c + 12
            print(f"   col {c}: pos {x[nid].round(2)} disp {(x[nid]-X[nid]).round(2)} gap {gap[c]:.2f} "
                  f"(rest {gap0[c]:.2f})")
        print("   forces", dict(zip(MUSCLES, sim.state.mforce[b].round(3))))
        if a.save_dir:
            os.makedirs(a.save_dir, exist_ok=True)
            np.save(os.path.join(a.save_dir, f"eq_{n}.npy"), x)


if __name__ == "__main__":
    main()
