"""E8 (model_research.md): the same [k]-like settle as E7 (GGp 0.75, STY 0.6, IL at rest, no
palate) step by step from 85 ms for 30 ms: most crushed element, the fastest node, CG and Newton
iterations of the step, and the forces - the point load of STY's fibre end ploughing through.

    python research/e8_trace2.py [--dt 1e-3] [--from-ms 85] [--for-ms 30]
"""
import argparse

import numpy as np

from exp import lam_of, layout_path, make_model


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dt", type=float, default=1e-3, help="time step, s (default 1e-3)")
    ap.add_argument("--ggp", type=float, default=0.75, help="GGp, fraction of rest λ (default 0.75)")
    ap.add_argument("--sty", type=float, default=0.6, help="STY, fraction of rest λ (default 0.6)")
    ap.add_argument("--layout", default=None, help="a name of research/data/layout_NAME.json or a path")
    ap.add_argument("--from-ms", type=float, default=85.0, help="start of the step-by-step trace (default 85)")
    ap.add_argument("--for-ms", type=float, default=30.0, help="its length (default 30)")
    a = ap.parse_args(argv)
    layout_path(a.layout)

    from tongue_ti.model import geometry as G
    from tongue_ti.engine.simulate import Simulator

    model = make_model(layout=a.layout)
    X = model.mesh.nodes
    A0 = G.quad_signed_areas_mm2(X, model.mesh.quads)
    lam = lam_of(model, {"GGp": a.ggp, "STY": a.sty, "IL": 1.0})
    sim = Simulator(model, batch=1, palate=False)
    s = sim.state
    rest = model.muscles.rest_lambda_mm()
    sim.set_schedule(0, [0.0, 0.1], np.array([np.maximum(rest, lam), lam]))
    dt = a.dt
    n = int(round(a.from_ms * 1e-3 / dt))
    sim.run(n, dt, rec_every=1 << 30, raise_on_failure=False)
    step = n
    prev = s.stats[0].copy()
    for _ in range(int(round(a.for_ms * 1e-3 / dt))):
        if s.status[0, 0]:
            break
        sim.run(1, dt, start_step=step, rec_every=1 << 30, raise_on_failure=False)
        step += 1
        x = s.x[0]
        r = G.quad_signed_areas_mm2(x, model.mesh.quads) / A0
        e = int(np.argmin(r))
        sp = np.abs(s.v[0])
        nmax = int(np.argmax(sp.max(axis=1)))
        st = s.stats[0] - prev
        prev = s.stats[0].copy()
        print(f"t={step*dt*1e3:6.1f} st={s.status[0,0]:.0f} minA {r[e]:.3f}@c{e//12}r{e%12} vmax {sp.max():8.2f} "
              f"at node {nmax} (c{nmax//13},r{nmax%13}) cg {st[1]:.0f} newton {st[4]:.0f} res {s.stats[0,2]:.1e} "
              f"F GGp {s.mforce[0,0]:.2f} GGa {s.mforce[0,1]:.2f} STY {s.mforce[0,3]:.2f} VERT {s.mforce[0,6]:.2f} "
              f"SL {s.mforce[0,4]:.2f}")


if __name__ == "__main__":
    main()
