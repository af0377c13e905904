"""S13: node-3 forward slides of the nine VCVs for several closure touch distances, default /
tight / dt/2 / dt/4 runs (docs/model_research.md S13).  Run: python docs/research/s13_touch_distance.py"""
import numpy as np, tongue_ti, tongue_ti.results as R
from tongue_ti.paper import SEQUENCES
tongue_ti.init("cpu")
seqs = list(SEQUENCES)
runs = {"default": tongue_ti.simulate_batch(seqs),
        "tight": tongue_ti.simulate_batch([dict(sequence=s, cg_tol=1e-10, newton_tol_mm=1e-7, newton_iterations=30) for s in seqs]),
        "dt/2": tongue_ti.simulate_batch([dict(sequence=s, dt_s=2.5e-4) for s in seqs]),
        "dt/4": tongue_ti.simulate_batch([dict(sequence=s, dt_s=1.25e-4) for s in seqs])}
print("node-3 forward slide (mm): default / tight / dt/2 / dt/4")
print("| touch distance | " + " | ".join(seqs) + " | worst spread |")
for thr in (1e-3, 3e-3, 1e-2, 2e-2, 5e-2):
    R.CLOSURE_DISTANCE_MM = thr
    vals = np.array([[r.forward_slide_mm()[2] for r in runs[k]] for k in runs])  # (4, 9)
    spread = np.ptp(vals, axis=0)
    print(f"| {thr*1e3:g} µm | " + " | ".join(" / ".join(f"{v:.2f}" for v in vals[:, j]) for j in range(len(seqs))) + f" | {spread.max():.2f} |")
