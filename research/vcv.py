"""E0 and E10 (model_research.md): run V1-C-V2 sequences on a model and target table and print
the headline measures (closure, forward slide of tracked nodes 1-4, loops, peak forces, the tongue's
largest area change) and, unless --quiet, node 3 at a few instants.

    python research/vcv.py aka uku [--targets research/data/targets_884b3c3.json] [--layout sty5] [--quiet]
"""
import argparse
import json

import numpy as np


def load_targets(path):
    """{target: λ (mm)} from a targets JSON (tongue_ti/data/targets.json's format); None for None."""
    if path is None:
        return None
    with open(path) as fh:
        doc = json.load(fh)
    return {k: v["lambda_mm"] for k, v in doc["targets"].items()}


def max_area_change_pct(r, mesh):
    """Largest |A/A0 − 1| of the tongue's area over the run's records, in %."""
    from tongue_ti.model.geometry import tongue_area_mm2

    a0 = tongue_area_mm2(mesh.nodes, mesh)
    return 100 * max(abs(tongue_area_mm2(x, mesh) / a0 - 1) for x in r.nodes_mm)


def run_vcv(model=None, targets=None, seqs=("aka",), verbose=True, **kw):
    import tongue_ti
    from tongue_ti.model import TongueModel

    mesh = (model or TongueModel.default()).mesh
    out = {}
    for s in seqs:
        try:
            r = tongue_ti.simulate(s, model=model, targets=targets, **kw)
        except Exception as e:
            print(f"  {s}: FAILED {e}")
            out[s] = None
            continue
        on, off = r.closure_s
        fs = r.forward_slide_mm()
        pk = r.peak_muscle_force_n()
        X = r.nodes_mm
        n3 = r.tracked_nodes[2]
        print(f"  {s}: closure {1e3*on:.0f}-{1e3*off:.0f} ms  fwd slide n1..4 {np.round(fs, 2).tolist()}  "
              f"loops {r.loop_orientation()}  dA max {max_area_change_pct(r, mesh):.2f} %  peak F "
              + " ".join(f"{k} {v:.2f}" for k, v in pk.items() if v > 0.05))
        if verbose:
            t = r.time_s
            for tt in (0.0, 0.15, 0.18, on, 0.21, 0.25, off if off == off else 0.28, 0.31, 0.46):
                if tt != tt:
                    continue
                i = int(np.argmin(abs(t - tt)))
                print(f"     t={1e3*t[i]:5.0f} n3={X[i, n3].round(2).tolist()} pen={r.penetration_mm[i].max():.3f} "
                      f"F(GGp,STY,HG,GGa)={r.muscle_force_n[i, [0, 3, 2, 1]].round(2).tolist()}")
        out[s] = r
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("sequences", nargs="*", default=["aka"], help="V1-C-V2 sequences (default: aka)")
    ap.add_argument("--targets", default=None,
                    help="a targets JSON (e.g. research/data/targets_884b3c3.json; default: the package's)")
    ap.add_argument("--layout", default=None, help="a name of research/data/layout_NAME.json or a path")
    ap.add_argument("--quiet", action="store_true", help="only the headline line of each sequence")
    a = ap.parse_args(argv)
    from exp import make_model

    model = make_model(layout=a.layout) if a.layout else None
    run_vcv(model=model, targets=load_targets(a.targets), seqs=a.sequences, verbose=not a.quiet)


if __name__ == "__main__":
    main()
