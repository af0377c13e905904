"""S5 harness (model_research.md S5): model variants for the tubercle / thinner-tissue study.

    python research/s5.py VARIANT [TARGETS.json] [--out RESULTS.json] [--dt S]

runs [aka], [uku], [iki], [ika] in one batch on the variant and prints the measures of
tests/test_vcv.py (peak forces, E(F) at the peak force, area change, node slides, loops, closure,
penetration, unconverged steps, smallest element area ratio).  The other s5_*.py scripts import
``variant`` and ``load_targets`` from here.

VARIANT is '+'-joined tokens applied in order to ``old_default()`` (the S5-era 1 mm slice: 1 mm
force parameters, no insertion elements) or, with the token ``new``, to the package's default:
  T0.5        thickness 0.5 mm, every per-slice force parameter scaled (ρ, force cap, contact α, floor)
  t0.5        thickness 0.5 mm with ρ scaled alike        fsat2     F_sat of every muscle x 2
  dt0.000125  the model's time step (s)                   layout:F  a layout (path or research/data/ name)
  nostiff     no activation stiffening                     Emax…, Ep…, mu…  E_max, E_passive, μ reflex
  jacobi, nochord, be, linear   preconditioner, chord check, backward Euler, linear formulation
  styend      STY's insertion elements (11, 9), (11, 10)   endsets, endsets2  insertion elements (S5.2)
  gg0, gg0all column-0 elements rows 0-4 / 0-9 in GGp      fix2      floor nodes (0, 1), (0, 2) fixed
The tokens ``nmax…`` (damped Newton) and ``lag`` (moduli held through a step) of S5.1 needed kernel
patches that were reverted; they are gone.  ``old_default()`` is today's model with S5's 1 mm
parameters, not the whole model of 884b3c3: later changes (the solver of S6 and S9, node (16, 1)
fixed in S10, the concave stiffening law and F_sat of S13, ...) are in it, so the S5 tables are not
reproduced to the digit; with the default targets ``new`` is the shipped model.
"""
import argparse
import json
import os
import time
from dataclasses import replace

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")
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
    """The S5-era 1 mm slice (the model of main at 884b3c3 in S5): the package's model with the
    force parameters of a 1 mm slice and the muscle layout without insertion elements."""
    import tempfile
    from tongue_ti.model import TongueModel
    from tongue_ti.model.muscles import LAYOUT_PATH, load_layout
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
    from tongue_ti.model import TongueModel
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
        elif p.startswith("layout:"):  # layout:sty5 or layout:research/data/layout_sty5.json
            from tongue_ti.model.muscles import load_layout
            m = replace(m, muscles=load_layout(m.mesh, layout_file(p[7:])))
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


def layout_file(name):
    """A layout path, or a name of research/data/ (``sty5``, ``layout_sty5.json``)."""
    for cand in (name, os.path.join(DATA, name), os.path.join(DATA, f"layout_{name}.json")):
        if os.path.exists(cand):
            return cand
    raise FileNotFoundError(f"layout {name!r}")


def measure(model, runs, label="", seqs=SEQS):
    from tongue_ti.model.geometry import quad_signed_areas_mm2, tongue_area_mm2
    from tongue_ti.model.muscles import MUSCLES
    A0 = tongue_area_mm2(model.mesh.nodes, model.mesh)
    qa0 = quad_signed_areas_mm2(model.mesh.nodes, model.mesh.quads)
    out = {}
    for s, r in zip(seqs, runs):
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


def run(model, targets=None, label="", dt=None, seqs=SEQS):
    import tongue_ti
    t0 = time.time()
    specs = [dict(sequence=s, targets=targets, dt_s=dt) for s in seqs]
    runs = tongue_ti.simulate_batch(specs, model=model, on_failure="return")
    print(f"-- {label}: {time.time()-t0:.0f} s", flush=True)
    return measure(model, runs, label, seqs)


def load_targets(path):
    """{target: λ (mm)} of a targets JSON (a path or a name of research/data/); None for None/"-"."""
    if path in (None, "-"):
        return None
    if not os.path.exists(path) and os.path.exists(os.path.join(DATA, path)):
        path = os.path.join(DATA, path)
    with open(path) as fh:
        doc = json.load(fh)
    return {k: v["lambda_mm"] for k, v in doc["targets"].items()}


def system_matrices(sim, t_s, h_s):
    """The implicit step's matrix A = M + h C + h² K and the preconditioner's inverse at the state of
    simulation 0 of ``sim`` (full 2N x 2N, fixed DOFs included), from the kernel's diagnostic
    (``BatchState.system_matrices``)."""
    return sim.state.system_matrices(t_s, h_s)[1:]


def start_vcv(m, seqname, targets=None, palate=True):
    """A one-simulation Simulator at the start of sequence ``seqname`` (its V1 equilibrium) on model
    ``m``: (sim, dt)."""
    from tongue_ti.model.control import Timing, parse_sequence, resolve_targets, sequence_schedule
    from tongue_ti.engine.simulate import Simulator, equilibria
    seq = parse_sequence(seqname)
    knots, lam = sequence_schedule(seq, resolve_targets(targets, m.muscles.rest_lambda_mm()), Timing())
    eq = equilibria([lam[0]], palate=palate, model=m, names=[seq.v1])[0]
    sim = Simulator(m, batch=1, palate=palate, n_records=1)
    sim.set_schedule(0, knots, lam)
    sim.set_positions(0, eq.nodes_mm)
    return sim, m.params.dt_s


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 epilog=__doc__[__doc__.index("VARIANT is"):],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variant", help="'+'-joined tokens, e.g. T0.5+endsets2, new, default (see below)")
    ap.add_argument("targets", nargs="?", default=None,
                    help="a targets JSON (path or name of research/data/, e.g. targets_884b3c3.json)")
    ap.add_argument("--out", default=None, help="write the measures as JSON here")
    ap.add_argument("--dt", type=float, default=None, help="time step of the runs, s (default: the model's)")
    ap.add_argument("--sequences", nargs="+", default=list(SEQS), help="default: aka uku iki ika")
    a = ap.parse_args(argv)
    import tongue_ti
    tongue_ti.init("cpu")
    res = run(variant(a.variant), load_targets(a.targets), label=a.variant, dt=a.dt, seqs=a.sequences)
    if a.out:
        with open(a.out, "w") as fh:
            json.dump(res, fh, indent=1)


if __name__ == "__main__":
    main()
