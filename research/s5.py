"""S5 harness: model variants for the tubercle / thinner-tissue study (docs/model_research.md, S5).

Run from the repository root:
    XDG_CACHE_HOME=/tmp/wtfloor-cache PYTHONPATH=. /work/main/.venv/bin/python docs/research/s5.py VARIANT [targets.json]
VARIANT names are the keys of VARIANTS below.
"""
import json, sys, time
from dataclasses import replace
import numpy as np
import tongue_ti
from tongue_ti.model import TongueModel
from tongue_ti.muscles import MUSCLES
from tongue_ti.geometry import tongue_area_mm2, quad_signed_areas_mm2
from tongue_ti.simulate import SimulationDiverged

SEQS = ("aka", "uku", "iki", "ika")
MAIN = ("GGp", "GGa", "STY", "HG")


def with_elements(model, muscle, extra):
    els = dict(model.muscles.elements)
    els[muscle] = np.array(sorted(set(els[muscle].tolist()) | set(extra)), np.int64)
    return replace(model, muscles=replace(model.muscles, elements=els))


def with_end_elements(model, both=False):
    """Add to each muscle's element set every element that has a fibre end node of that muscle
    (the last mesh node of each fibre; with ``both`` also the first one when it is not fixed)."""
    mesh = model.mesh
    fixed = set(mesh.fixed_nodes.tolist())
    els = dict(model.muscles.elements)
    for mu in set(f.muscle for f in model.muscles.fibres):
        ends = set()
        for f in model.muscles.fibres_of(mu):
            mesh_nodes = [int(n) for n in f.nodes if n >= 0]
            if mesh_nodes:
                ends.add(mesh_nodes[-1])
                if both and mesh_nodes[0] not in fixed:
                    ends.add(mesh_nodes[0])
        extra = [e for e, q in enumerate(mesh.quads) if ends & set(int(n) for n in q)]
        els[mu] = np.array(sorted(set(els[mu].tolist()) | set(extra)), np.int64)
    return replace(model, muscles=replace(model.muscles, elements=els))


def with_fixed(model, extra_fixed):
    mesh = model.mesh
    fixed = np.array(sorted(set(mesh.fixed_nodes.tolist()) | set(extra_fixed)), np.int64)
    floor = np.array(sorted(set(mesh.floor_nodes.tolist()) - set(extra_fixed)), np.int64)
    return replace(model, mesh=replace(mesh, fixed_nodes=fixed, floor_nodes=floor))


def thin(model, t):
    p = model.params
    return model.with_params(thickness_mm=t, rho_n_per_mm2=p.rho_n_per_mm2 * t)


def thin_all(model, t):
    """Thickness t with ρ, force cap, contact α and floor stiffness scaled by t: the same model
    as thickness 1 except that the muscle forces are t× smaller relative to F_sat."""
    p = model.params
    return model.with_params(thickness_mm=t, rho_n_per_mm2=p.rho_n_per_mm2 * t,
                             force_cap_n_per_mm2=p.force_cap_n_per_mm2 * t,
                             contact_alpha=p.contact_alpha * t,
                             floor_stiffness_n_per_mm=p.floor_stiffness_n_per_mm * t)


def col0(model, rows):
    return [model.mesh.element_id(0, r) for r in rows]


def old_default():
    """The model of main at 884b3c3 (before S5): 1 mm slice, the force parameters of a 1 mm slice,
    the muscle layout without insertion elements."""
    import os, tempfile
    from tongue_ti.muscles import LAYOUT_PATH, load_layout
    m = TongueModel.default()
    doc = json.load(open(LAYOUT_PATH))
    doc.pop("insertion_elements", None)
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(doc, fh)
    try:
        mus = load_layout(m.mesh, fh.name)
    finally:
        os.unlink(fh.name)
    m = replace(m, muscles=mus)
    return m.with_params(thickness_mm=1.0, rho_n_per_mm2=0.01, force_cap_n_per_mm2=0.22,
                         contact_alpha=60.0, floor_stiffness_n_per_mm=50.0)


def variant(name):
    """'default' = the model before S5 (old_default), tokens joined by '+' modify it; 'new' =
    the package's current default (TongueModel.default())."""
    m = old_default()
    parts = name.split("+")
    for p in parts:
        if p == "default":
            pass
        elif p == "new":
            m = TongueModel.default()
        elif p.startswith("T"):  # T0.5: thickness 0.5 mm, every force parameter scaled alike
            m = thin_all(m, float(p[1:]))
        elif p.startswith("fsat"):  # fsat2: F_sat of every muscle x 2 (== T0.5 with forces read x 2)
            f = float(p[4:])
            m = m.with_params(F_sat_n=tuple(f * v for v in m.params.F_sat_n))
        elif p.startswith("t"):  # t0.5: thickness 0.5 mm with rho scaled alike
            m = thin(m, float(p[1:]))
        elif p.startswith("dt"):  # dt0.000125: the model's time step (s)
            m = m.with_params(dt_s=float(p[2:]))
        elif p.startswith("layout:"):  # layout:docs/research/layout_sty5.json
            from tongue_ti.muscles import load_layout
            m = replace(m, muscles=load_layout(m.mesh, p[7:]))
        elif p == "nostiff":  # no activation stiffening (E = E_passive everywhere)
            m = m.with_params(E_max_pa=m.params.E_passive_pa * 1.0000001)
        elif p.startswith("Emax"):  # Emax40000
            m = m.with_params(E_max_pa=float(p[4:]))
        elif p.startswith("Ep"):  # Ep40000: E_passive
            m = m.with_params(E_passive_pa=float(p[2:]))
        elif p.startswith("mu"):  # mu0.005: reflex damping
            m = m.with_params(mu_reflex_s=float(p[2:]))
        elif p == "jacobi":
            m = m.with_params(preconditioner="jacobi", max_cg_iterations=4000)
        elif p == "nochord":
            m = m.with_params(chord_check=False)
        elif p == "be":
            m = m.with_params(integrator="backward_euler")
        elif p == "linear":
            m = m.with_params(formulation="linear")
        elif p == "styend":  # the elements around STY's insertion node (11,10) belong to STY
            m = with_elements(m, "STY", [m.mesh.element_id(11, 9), m.mesh.element_id(11, 10)])
        elif p == "endsets2":  # both free ends of every fibre
            m = with_end_elements(m, both=True)
        elif p == "endsets":  # every fibre's end node lies inside its muscle's element set
            m = with_end_elements(m)
        elif p.startswith("nmax"):  # nmax0.02: damped Newton (a kernel patch, since reverted)
            m = m.with_params(newton_max_step_mm=float(p[4:]))
        elif p == "lag":  # moduli E(F) held through each step's Newton iterations (kernel patch, reverted)
            m = m.with_params(moduli_update="step")
        elif p == "gg0":  # column-0 elements rows 0-4 belong to GGp
            m = with_elements(m, "GGp", col0(m, range(0, 5)))
        elif p == "gg0all":  # column-0 elements rows 0-9 belong to GGp
            m = with_elements(m, "GGp", col0(m, range(0, 10)))
        elif p.startswith("fix"):  # fix2: floor nodes (0,1..k) attached to bone
            k = int(p[3:])
            m = with_fixed(m, [m.mesh.node_id(0, r) for r in range(1, k + 1)])
        else:
            raise KeyError(p)
    return m


def measure(model, runs, label=""):
    A0 = tongue_area_mm2(model.mesh.nodes, model.mesh)
    qa0 = quad_signed_areas_mm2(model.mesh.nodes, model.mesh.quads)
    out = {}
    for s, r in zip(SEQS, runs):
        if isinstance(r, Exception):
            print(f"[{s}] FAILED: {str(r)[:400]}", flush=True)
            out[s] = dict(failed=str(r))
            continue
        pk = r.peak_muscle_force_n()
        area = max(abs(tongue_area_mm2(n, model.mesh) / A0 - 1) for n in r.nodes_mm[::5])
        pp = model.params
        Emax = {mu: (pp.E_passive_pa + (pp.E_max_pa - pp.E_passive_pa) * min(1.0, pk[mu] / pp.F_sat_n[MUSCLES.index(mu)]) ** pp.stiffening_exponent) / 1e3
                for mu in MAIN}  # E(F) at the muscle's peak force
        minA = min(float((quad_signed_areas_mm2(n, model.mesh.quads) / qa0).min()) for n in r.nodes_mm)
        on, off = r.closure_s
        d = dict(forces={k: round(pk[k], 2) for k in MUSCLES}, E_kpa={k: round(v, 1) for k, v in Emax.items()},
                 area_pct=round(100 * area, 2), slide=np.round(r.forward_slide_mm(), 2).tolist(),
                 loops=[o[0:2] for o in r.loop_orientation()], closure_ms=(float(np.round(1e3 * on)), float(np.round(1e3 * off))),
                 pen=round(r.max_penetration_mm(), 3), unconv=r.stats["unconverged_steps"], minA=round(minA, 3))
        out[s] = d
        print(f"[{s}] {label} F " + " ".join(f"{k} {pk[k]:.2f}" for k in MAIN) + f" | IL {pk['IL']:.2f}"
              f" | Emax " + " ".join(f"{k} {v:.0f}" for k, v in Emax.items()) +
              f" | dA {100*area:.2f}% | slide {d['slide']} | loops {d['loops']} | closure {d['closure_ms']}"
              f" | pen {d['pen']} | unconv {d['unconv']} | minA/A0 {minA:.3f}", flush=True)
    return out


def run(model, targets=None, label=""):
    t0 = time.time()
    import os
    dt = float(os.environ["DT"]) if "DT" in os.environ else None
    specs = [dict(sequence=s, targets=targets, dt_s=dt) for s in SEQS]
    runs = tongue_ti.simulate_batch(specs, model=model, on_failure="return")
    print(f"-- {label}: {time.time()-t0:.0f} s", flush=True)
    return measure(model, runs, label)


def load_targets(path):
    if path is None:
        return None
    doc = json.load(open(path))
    return {k: v["lambda_mm"] for k, v in doc["targets"].items()}


if __name__ == "__main__":
    tongue_ti.init("cpu")
    name = sys.argv[1]
    tg = sys.argv[2] if len(sys.argv) > 2 else None
    res = run(variant(name), load_targets(tg), label=name)
    if len(sys.argv) > 3:
        json.dump(res, open(sys.argv[3], "w"), indent=1)
