"""E7 (model_research.md): trace the settle of the [k]-like command GGp 0.75, STY 0.6 (+ IL at
rest), no palate, every 10 ms up to a failure: most crushed element, muscle forces, the most
stretched fibre, GGa's fibre stretches, node 3 and the tip.

    python research/e7_trace.py [--ggp 0.75 --sty 0.6] [--layout LAYOUT] [--until-ms 600]
"""
import argparse

import numpy as np

from exp import lam_of, layout_path, make_model


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ggp", type=float, default=0.75, help="GGp, fraction of rest λ (default 0.75)")
    ap.add_argument("--sty", type=float, default=0.6, help="STY, fraction of rest λ (default 0.6)")
    ap.add_argument("--layout", default=None, help="a name of research/data/layout_NAME.json or a path")
    ap.add_argument("--until-ms", type=float, default=600.0, help="trace length, ms (default 600)")
    ap.add_argument("--every-ms", type=float, default=10.0, help="print interval, ms (default 10)")
    a = ap.parse_args(argv)
    layout_path(a.layout)  # fail early on a bad name

    from tongue_ti.model import geometry as G
    from tongue_ti.model.muscles import MUSCLES
    from tongue_ti.engine.simulate import Simulator

    model = make_model(layout=a.layout)
    X = model.mesh.nodes
    A0 = G.quad_signed_areas_mm2(X, model.mesh.quads)
    lam = lam_of(model, {"GGp": a.ggp, "STY": a.sty, "IL": 1.0})
    sim = Simulator(model, batch=1, palate=False)
    s = sim.state
    rest = model.muscles.rest_lambda_mm()
    sim.set_schedule(0, [0.0, 0.1], np.array([np.maximum(rest, lam), lam]))
    dt = 1e-3
    every = max(1, int(round(a.every_ms * 1e-3 / dt)))
    fl = model.muscles
    step = 0
    while step * dt * 1e3 < a.until_ms:
        sim.run(every, dt, start_step=step, rec_every=1 << 30, raise_on_failure=False)
        step += every
        x = s.x[0]
        r = G.quad_signed_areas_mm2(x, model.mesh.quads) / A0
        e = int(np.argmin(r))
        L = np.array([f.length_mm(x) for f in fl.fibres]) / fl.rest_length_mm  # fibre length / rest
        worst = int(np.argmax(L))
        print(f"t={step*dt*1e3:5.0f}ms status={s.status[0,0]:.0f} minA {r[e]:.2f}@e{e}(c{e//12},r{e%12}) F=" +
              " ".join(f"{m}:{v:.2f}" for m, v in zip(MUSCLES, s.mforce[0])) +
              f" | max stretch fibre {fl.fibres[worst].muscle}#{worst} {L[worst]:.3f}; GGa fib L/L0 " +
              " ".join(f"{L[i]:.2f}" for i, f in enumerate(fl.fibres) if f.muscle == "GGa") +
              " n3 " + str(x[13*7+12].round(1).tolist()) + " tip " + str(x[13*16+12].round(1).tolist()))
        if s.status[0, 0]:
            print(sim.failures(dt))
            break


if __name__ == "__main__":
    main()
