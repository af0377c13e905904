import sys; sys.path.insert(0, "docs/research")
from exp import *
dtarg = float(sys.argv[1]) if len(sys.argv) > 1 else 1e-3
model = make_model()
X = model.mesh.nodes; A0 = G.quad_signed_areas_mm2(X, model.mesh.quads)
fr = {"GGp": 0.75, "STY": 0.6, "IL": 1.0}
lam = lam_of(model, fr)
sim = Simulator(model, batch=1, palate=False)
s = sim.state
rest = model.muscles.rest_lambda_mm()
sim.set_schedule(0, [0.0, 0.1], np.array([np.maximum(rest, lam), lam]))
dt = dtarg; step = 0; fl = model.muscles
n = int(round(0.085 / dt)); s.run(0, n, dt, rec_every=1 << 30); step = n
prev = s.stats[0].copy()
for k in range(int(0.03 / dt)):
    s.run(step, 1, dt, rec_every=1 << 30); step += 1
    x = s.x[0]; r = G.quad_signed_areas_mm2(x, model.mesh.quads) / A0; e = int(np.argmin(r))
    sp = np.abs(s.v[0]); nmax = int(np.argmax(sp.max(axis=1)))
    st = s.stats[0] - prev; prev = s.stats[0].copy()
    print(f"t={step*dt*1e3:6.1f} st={s.status[0,0]:.0f} minA {r[e]:.3f}@c{e//12}r{e%12} vmax {sp.max():8.2f} at node {nmax} (c{nmax//13},r{nmax%13}) cg {st[1]:.0f} newton {st[4]:.0f} res {s.stats[0,2]:.1e} F GGp {s.mforce[0,0]:.2f} GGa {s.mforce[0,1]:.2f} STY {s.mforce[0,3]:.2f} VERT {s.mforce[0,6]:.2f} SL {s.mforce[0,4]:.2f}")
    if s.status[0, 0]: break
