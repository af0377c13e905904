"""S5.1 (model_research.md): replay the step of a VCV that blows up with 1..N Newton iterations
and show each iterate (largest move, most crushed element, forces), then the first iterate's fibre
tensions and fastest nodes.

    python research/s5_newton.py T0.5 iki 194.5 [--targets FILE] [--no-palate] [--max-iterations 11]
"""
import argparse

import numpy as np

from s5 import load_targets, start_vcv, variant


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variant", help="an s5.py variant (e.g. T0.5)")
    ap.add_argument("sequence", help="e.g. iki")
    ap.add_argument("fail_ms", type=float, help="the time (ms) at the end of the step that fails")
    ap.add_argument("--targets", default=None, help="a targets JSON (path or name of research/data/)")
    ap.add_argument("--no-palate", action="store_true", help="run without the palate")
    ap.add_argument("--max-iterations", type=int, default=11, help="replay with 1..N iterations (default 11)")
    a = ap.parse_args(argv)
    import tongue_ti
    from tongue_ti.model.geometry import quad_signed_areas_mm2
    from tongue_ti.kernels.layout import P_NEWTON

    tongue_ti.init("cpu")
    m = variant(a.variant)
    sim, dt = start_vcv(m, a.sequence, load_targets(a.targets), palate=not a.no_palate)
    me = m.mesh
    qa0 = quad_signed_areas_mm2(me.nodes, me.quads)
    nfail = int(round(a.fail_ms * 1e-3 / dt))
    sim.run(nfail - 1, dt, raise_on_failure=False)
    s = sim.state
    saved = {k: v.copy() for k, v in vars(s).items() if isinstance(v, np.ndarray)}
    x0 = s.x[0].copy()
    print("state before:", "GGp STY IL", s.mforce[0, [0, 3, 5]].round(3), "pen max", s.pen[0].max().round(4))
    for it in range(1, a.max_iterations + 1):
        for k, v in saved.items():
            getattr(s, k)[...] = v
        s.par[0, P_NEWTON] = it
        sim.run(1, dt, start_step=nfail - 1, raise_on_failure=False)
        x = s.x[0]
        d = np.linalg.norm(x - x0, axis=1)
        n = int(np.argmax(d))
        ra = quad_signed_areas_mm2(x, me.quads) / qa0
        e = int(np.argmin(ra))
        print(f"newton {it:2d}: max move {d[n]:.4f} mm at n{n}(c{n//13},r{n%13}) minA {ra[e]:.3f}@e{e}(c{e//12},r{e%12}) "
              f"F GGp {s.mforce[0,0]:.2f} GGa {s.mforce[0,1]:.2f} HG {s.mforce[0,2]:.2f} STY {s.mforce[0,3]:.2f} "
              f"IL {s.mforce[0,5]:.2f} SL {s.mforce[0,4]:.2f} V {s.mforce[0,6]:.2f} pen {s.pen[0].max():.4f} "
              f"unconv {int(s.stats[0,7] - saved['stats'][0,7])}", flush=True)

    # detail of the first iterate: fibre tensions and the fastest nodes
    for k, v in saved.items():
        getattr(s, k)[...] = v
    T_before = s.fstate[0, :, 0].copy()
    s.par[0, P_NEWTON] = 1
    sim.run(1, dt, start_step=nfail - 1, raise_on_failure=False)
    for f, fib in enumerate(m.muscles.fibres):
        if abs(s.fstate[0, f, 0] - T_before[f]) > 0.05:
            ends = [(int(n) // 13, int(n) % 13) for n in fib.nodes if n >= 0]
            print(f"fibre {f} {fib.muscle} {ends[0]}..{ends[-1]}: T {T_before[f]:.3f} -> {s.fstate[0, f, 0]:.3f}")
    d = np.linalg.norm(s.x[0] - x0, axis=1)
    for n in np.argsort(d)[::-1][:8]:
        print(f"  n{n}(c{n//13},r{n%13}) moved {d[n]:.3f} mm, v before {np.linalg.norm(saved['v'][0, n]):.0f} mm/s")


if __name__ == "__main__":
    main()
