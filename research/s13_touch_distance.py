"""S13 (model_research.md): node-3 forward slides of the nine VCVs for several closure touch
distances, each for the default / tight (cg_tol 1e-10, newton_tol_mm 1e-7, 30 iterations) / dt/2 /
dt/4 runs, and the worst spread across the four.

    python research/s13_touch_distance.py [--distances-um 1 3 10 20 50] [--sequences aka uku]
"""
import argparse

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--distances-um", type=float, nargs="+", default=[1, 3, 10, 20, 50],
                    help="touch distances to tabulate, µm (default 1 3 10 20 50)")
    ap.add_argument("--sequences", nargs="+", default=None, help="default: the nine of tongue_ti.paper.SEQUENCES")
    a = ap.parse_args(argv)
    import tongue_ti
    import tongue_ti.engine.results as R
    from tongue_ti.paper import SEQUENCES

    tongue_ti.init("cpu")
    seqs = list(a.sequences or SEQUENCES)
    runs = {"default": tongue_ti.simulate_batch(seqs),
            "tight": tongue_ti.simulate_batch([dict(sequence=s, cg_tol=1e-10, newton_tol_mm=1e-7, newton_iterations=30)
                                               for s in seqs]),
            "dt/2": tongue_ti.simulate_batch([dict(sequence=s, dt_s=2.5e-4) for s in seqs]),
            "dt/4": tongue_ti.simulate_batch([dict(sequence=s, dt_s=1.25e-4) for s in seqs])}
    shipped = R.CLOSURE_DISTANCE_MM
    print("node-3 forward slide (mm): default / tight / dt/2 / dt/4")
    print("| touch distance | " + " | ".join(seqs) + " | worst spread |")
    try:
        for thr_um in a.distances_um:
            R.CLOSURE_DISTANCE_MM = thr_um * 1e-3  # read by the closure measure at each call
            vals = np.array([[r.forward_slide_mm()[2] for r in runs[k]] for k in runs])  # (4, n)
            spread = np.ptp(vals, axis=0)
            print(f"| {thr_um:g} µm | " + " | ".join(" / ".join(f"{v:.2f}" for v in vals[:, j]) for j in range(len(seqs)))
                  + f" | {spread.max():.2f} |")
    finally:
        R.CLOSURE_DISTANCE_MM = shipped


if __name__ == "__main__":
    main()
