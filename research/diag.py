"""Diagnose k_back / k_front no-palate settles: heights, crush, forces."""
import sys, numpy as np
import tongue_ti
from tongue_ti.model import TongueModel
from tongue_ti.simulate import Simulator, EQUILIBRIUM_DT_S
from tongue_ti.control import resolve_targets
from tongue_ti import geometry as G

model = TongueModel.default()
mesh, vt = model.mesh, model.vocal_tract
rest = model.muscles.rest_lambda_mm()
table = resolve_targets(None, rest)
names = sys.argv[1:] or ["k_back", "k_front"]
sim = Simulator(model, batch=len(names), palate=False)
lam = np.array([table[n] for n in names])
t, speed = sim.settle(lam, dt_s=EQUILIBRIUM_DT_S, tol_mm_s=0.05, raise_on_failure=False)
fails = sim.failures(EQUILIBRIUM_DT_S)
X = mesh.nodes
A0 = G.quad_signed_areas_mm2(X, mesh.quads)
for b, n in enumerate(names):
    x = sim.state.x[b]
    print(f"== {n}: t={t[b]:.2f}s speed={speed[b]:.3g}", fails.get(b, "ok"))
    A = G.quad_signed_areas_mm2(x, mesh.quads)
    r = A / A0
    worst = np.argsort(r)[:6]
    for e in worst:
        c, rr = divmod(int(e), 12)
        print(f"   elem {e} (col {c}, row {rr}) area ratio {r[e]:.3f} A0={A0[e]:.2f}")
    print("   tongue area change %.2f%%" % (100 * (G.tongue_area_mm2(x, mesh) / G.tongue_area_mm2(X, mesh) - 1)))
    gap = G.palate_gap_mm(x, mesh, vt)
    gap0 = G.palate_gap_mm(X, mesh, vt)
    for c in range(3, 12):
        nid = 13 * c + 12
        print(f"   col {c}: pos {x[nid].round(2)} disp {(x[nid]-X[nid]).round(2)} gap {gap[c]:.2f} (rest {gap0[c]:.2f})")
    print("   forces", dict(zip(tongue_ti.muscles.MUSCLES, sim.state.mforce[b].round(3))))
    np.save(f"docs/research/eq_{n}.npy", x)
