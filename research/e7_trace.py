import sys; sys.path.insert(0, "docs/research")
from exp import *
lay = None
model = make_model(layout=lay)
X = model.mesh.nodes; A0 = G.quad_signed_areas_mm2(X, model.mesh.quads)
fr = {"GGp": 0.75, "STY": 0.6, "IL": 1.0}
lam = lam_of(model, fr)
sim = Simulator(model, batch=1, palate=False)
s = sim.state
rest = model.muscles.rest_lambda_mm()
sim.set_schedule(0, [0.0, 0.1], np.array([np.maximum(rest, lam), lam]))
dt = 1e-3; step = 0
fl = model.muscles
for k in range(60):
    s.run(step, 10, dt, rec_every=1 << 30); step += 10
    x = s.x[0]
    r = G.quad_signed_areas_mm2(x, model.mesh.quads) / A0
    e = int(np.argmin(r))
    # fibre lengths / rest
    L = np.array([f.length_mm(x) for f in fl.fibres]) / fl.rest_length_mm
    worstfib = int(np.argmax(L))
    print(f"t={step*dt*1e3:5.0f}ms status={s.status[0,0]:.0f} minA {r[e]:.2f}@e{e}(c{e//12},r{e%12}) F=" +
          " ".join(f"{m}:{v:.2f}" for m, v in zip(MUSCLES, s.mforce[0])) +
          f" | max stretch fibre {fl.fibres[worstfib].muscle}#{worstfib} {L[worstfib]:.3f}; GGa fib L/L0 " +
          " ".join(f"{L[i]:.2f}" for i, f in enumerate(fl.fibres) if f.muscle == "GGa") +
          " n3 " + str(x[13*7+12].round(1).tolist()) + " tip " + str(x[13*16+12].round(1).tolist()))
    if s.status[0, 0]:
        print(sim.failures(dt)); break
