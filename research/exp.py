"""Experiment harness (scratch, not part of the package)."""
import json, sys, time, numpy as np
import tongue_ti
from tongue_ti.model import TongueModel
from tongue_ti.simulate import Simulator
from tongue_ti.muscles import MUSCLES, load_layout
from tongue_ti import geometry as G

M = {m: i for i, m in enumerate(MUSCLES)}

def make_model(layout=None, **params):
    base = TongueModel.default()
    mus = base.muscles if layout is None else load_layout(base.mesh, layout)
    m = TongueModel(mesh=base.mesh, vocal_tract=base.vocal_tract, muscles=mus, params=base.params)
    return m.with_params(**params) if params else m

def lam_of(model, fr, silent=1.1):
    rest = model.muscles.rest_lambda_mm()
    lam = rest * silent
    for k, v in fr.items():
        lam[M[k]] = rest[M[k]] * v
    return lam

def settle_many(model, frs, palate=False, max_time_s=1.5):
    lams = np.array([lam_of(model, f) if isinstance(f, dict) else f for f in frs])
    sim = Simulator(model, batch=len(lams), palate=palate)
    sim.settle(lams, dt_s=1e-3, tol_mm_s=0.1, max_time_s=max_time_s, raise_on_failure=False)
    return sim, lams

def report(model, sim, frs, cols=(5, 6, 7, 8, 9, 10)):
    mesh, vt = model.mesh, model.vocal_tract
    X = mesh.nodes
    A0 = G.quad_signed_areas_mm2(X, mesh.quads)
    gap0 = G.palate_gap_mm(X, mesh, vt)
    fails = sim.failures(1e-3)
    rows = []
    for b, f in enumerate(frs):
        x = sim.state.x[b]
        r = G.quad_signed_areas_mm2(x, mesh.quads) / A0
        e = int(np.argmin(r))
        gap = G.palate_gap_mm(x, mesh, vt)
        da = 100 * (G.tongue_area_mm2(x, mesh) / G.tongue_area_mm2(X, mesh) - 1)
        F = sim.state.mforce[b]
        st = "FAIL" if b in fails else "ok"
        lab = f if isinstance(f, dict) else "lam"
        s = (f"{str(lab):40s} {st:4s} minA {r[e]:.2f}@e{e}(c{e//12},r{e%12}) dA {da:+.2f}% "
             f"mingap(c5-11) {min(gap[c] for c in range(5, 12)):+.2f} | " +
             " ".join(f"c{c}:{gap[c]:+.1f}/dx{x[13*c+12,0]-X[13*c+12,0]:+.1f}" for c in cols) +
             f" | GGp {F[0]:.2f} STY {F[3]:.2f} GGa {F[1]:.2f} HG {F[2]:.2f} IL {F[5]:.2f}")
        print(s, flush=True)
        rows.append(dict(ok=st == "ok", minA=float(r[e]), mingap=float(min(gap[c] for c in range(5, 12))), x=x.copy()))
    return rows

def with_mesh(model, extra_fixed=(), remove_floor=()):
    from dataclasses import replace
    mesh = model.mesh
    fixed = np.array(sorted(set(mesh.fixed_nodes.tolist()) | set(extra_fixed)), np.int64)
    floor = np.array(sorted(set(mesh.floor_nodes.tolist()) - set(fixed.tolist()) - set(remove_floor)), np.int64)
    m2 = replace(mesh, fixed_nodes=fixed, floor_nodes=floor)
    from tongue_ti.muscles import load_layout
    return replace(model, mesh=m2)
