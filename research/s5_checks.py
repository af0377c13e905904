"""S5.3 (model_research.md): the remaining tests/test_vcv.py checks for an s5.py variant and
target table: dt halving of [aka], [aka] without the palate against the k_back equilibrium,
virtual [k] targets, and where the targets lie.

    python research/s5_checks.py T0.5+endsets2 [TARGETS.json]
"""
import argparse

import numpy as np

from s5 import load_targets, variant


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variant", help="an s5.py variant (e.g. T0.5+endsets2, new)")
    ap.add_argument("targets", nargs="?", default=None, help="a targets JSON (path or name of research/data/)")
    a = ap.parse_args(argv)
    import tongue_ti
    from tongue_ti.model.geometry import palate_gap_mm

    tongue_ti.init("cpu")
    m = variant(a.variant)
    tg = load_targets(a.targets)
    tr = list(m.tracked_nodes)
    coarse, fine = tongue_ti.simulate_batch([dict(sequence="aka", targets=tg),
                                             dict(sequence="aka", targets=tg, dt_s=m.params.dt_s / 2)], model=m)
    print(f"dt halving: max tracked-node difference {np.abs(coarse.tracked_path_mm() - fine.tracked_path_mm()).max():.4f} mm; "
          f"node-3 slide {coarse.forward_slide_mm()[2]:.2f} -> {fine.forward_slide_mm()[2]:.2f} mm; unconverged "
          f"{coarse.stats['unconverged_steps']}/{fine.stats['unconverged_steps']}")
    r = tongue_ti.simulate("aka", palate=False, targets=tg, model=m)
    eq = tongue_ti.equilibrium("k_back", palate=False, targets=tg, model=m)
    i = int(np.searchsorted(r.time_s, 0.28))
    print(f"no palate: |aka(280 ms) - k_back eq| at tracked nodes {np.abs(r.nodes_mm[i, tr] - eq.nodes_mm[tr]).max():.3f} mm (< 1.5)")
    for k in ("k_back", "k_front"):
        e = tongue_ti.equilibrium(k, palate=False, targets=tg, model=m)
        g = palate_gap_mm(e.nodes_mm, m.mesh, m.vocal_tract)
        print(f"{k}: min palate gap {np.nanmin(g):+.2f} mm at column {int(np.nanargmin(g))}; "
              f"node 3 at {np.round(e.nodes_mm[tr[2]], 1).tolist()}")
    for v in ("a", "u", "i"):
        e = tongue_ti.equilibrium(v, palate=True, targets=tg, model=m)
        g = palate_gap_mm(e.nodes_mm, m.mesh, m.vocal_tract)
        print(f"[{v}]: min palate gap {np.nanmin(g):+.2f} mm; node 3 at {np.round(e.nodes_mm[tr[2]], 1).tolist()}")


if __name__ == "__main__":
    main()
