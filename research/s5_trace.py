"""S5.1 (model_research.md): trace a VCV of an s5.py variant step by step up to its failure:
most crushed element, column 0's area ratios, the fastest node, forces, and (after --dense-from-ms)
the solver's counts and the fibres above 0.3 N.

    python research/s5_trace.py T0.5 iki [--from-ms 150] [--targets FILE] [--dense-from-ms 194] [--no-palate]
"""
import argparse

import numpy as np

from s5 import load_targets, start_vcv, variant


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variant", help="an s5.py variant (e.g. T0.5, T0.5+endsets2, new)")
    ap.add_argument("sequence", help="e.g. aka, iki")
    ap.add_argument("--from-ms", type=float, default=150.0, help="run silently up to here (default 150)")
    ap.add_argument("--until-ms", type=float, default=460.0, help="stop here (default 460)")
    ap.add_argument("--targets", default=None, help="a targets JSON (path or name of research/data/)")
    ap.add_argument("--dense-from-ms", type=float, default=1e9,
                    help="print every step, the solver's counts and the loaded fibres from here on")
    ap.add_argument("--no-palate", action="store_true", help="run without the palate")
    a = ap.parse_args(argv)
    import tongue_ti
    from tongue_ti.model.geometry import quad_signed_areas_mm2

    tongue_ti.init("cpu")
    m = variant(a.variant)
    sim, dt = start_vcv(m, a.sequence, load_targets(a.targets), palate=not a.no_palate)
    n0 = int(round(a.from_ms * 1e-3 / dt))
    sim.run(n0, dt, raise_on_failure=False)
    me = m.mesh
    qa0 = quad_signed_areas_mm2(me.nodes, me.quads)
    watch = [me.node_id(c, r) for c, r in ((0, 1), (0, 2), (1, 0), (1, 1))]
    step = n0
    dense = a.dense_from_ms
    while step < int(round(a.until_ms * 1e-3 / dt)):
        sim.run(1, dt, start_step=step, raise_on_failure=False)
        step += 1
        t_ms = step * dt * 1e3
        x = sim.state.x[0]
        ra = quad_signed_areas_mm2(x, me.quads) / qa0
        e = int(np.argmin(ra))
        F = sim.state.mforce[0]
        v = np.linalg.norm(sim.state.v[0], axis=1)
        nv = int(np.argmax(v))
        if step % 4 == 0 or t_ms > dense or ra[e] < 0.5 or sim.state.status[0, 0] != 0:
            print(f"t={t_ms:6.1f} minA {ra[e]:.3f}@e{e}(c{e//12},r{e%12}) col0 r0-4 "
                  f"{np.round(ra[:5],2).tolist()} | vmax {v[nv]:.0f} at n{nv}(c{nv//13},r{nv%13}) | "
                  f"GGp {F[0]:.2f} GGa {F[1]:.2f} HG {F[2]:.2f} STY {F[3]:.2f} IL {F[5]:.2f} | "
                  + " ".join(f"n{w}:{np.round(x[w]-me.nodes[w],2).tolist()}" for w in watch), flush=True)
        if t_ms > dense:
            st = sim.state.stats[0]
            print(f"      stats: newton {int(st[4])} cg {int(st[1])} worst_rel {st[2]:.2e} max_it {int(st[3])} "
                  f"factor {int(st[5])} chord {int(st[6])} unconv {int(st[7])} | inverted elements "
                  f"{int((ra <= 0).sum())}", flush=True)
            T = sim.state.fstate[0, :, 0]
            print("      fibres>0.3N: " + " ".join(f"{f}:{m.muscles.fibres[f].muscle}:{T[f]:.2f}"
                                                  for f in range(len(T)) if T[f] > 0.3)
                  + f" | pen {sim.state.pen[0].max():.4f} | v n153 {np.round(sim.state.v[0,153]).tolist()} "
                  f"n154 {np.round(sim.state.v[0,154]).tolist()}", flush=True)
        if sim.state.status[0, 0] != 0:
            print(sim.failures(dt))
            break


if __name__ == "__main__":
    main()
