"""S5: the remaining tests/test_vcv.py checks for a variant + target table: dt halving of [aka],
[aka] without palate against the k_back equilibrium, virtual k targets, where the targets lie.

    PYTHONPATH=. python docs/research/s5_checks.py VARIANT [targets.json]
"""
import sys; sys.path.insert(0, "docs/research")
import numpy as np, tongue_ti
from tongue_ti.geometry import palate_gap_mm
from s5 import variant, load_targets

tongue_ti.init("cpu")
m = variant(sys.argv[1])
tg = load_targets(sys.argv[2]) if len(sys.argv) > 2 else None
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
    print(f"{k}: min palate gap {np.nanmin(g):+.2f} mm at column {int(np.nanargmin(g))}; node 3 at {np.round(e.nodes_mm[tr[2]], 1).tolist()}")
for v in ("a", "u", "i"):
    e = tongue_ti.equilibrium(v, palate=True, targets=tg, model=m)
    g = palate_gap_mm(e.nodes_mm, m.mesh, m.vocal_tract)
    print(f"[{v}]: min palate gap {np.nanmin(g):+.2f} mm; node 3 at {np.round(e.nodes_mm[tr[2]], 1).tolist()}")
