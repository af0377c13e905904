"""Session-1 helpers (model_research.md E0-E10): build a model variant, settle muscle
commands with or without the palate, and print one report line per settle.

The E scripts import this module (``from exp import ...``; Python puts the script's folder on the
path).  As a script it settles the commands given on the command line:

    python research/exp.py '{"GGp": 0.75}' '{"GGp": 0.725, "STY": 0.655, "IL": 1.0}' --palate

A command is {muscle: fraction of its rest λ}; the muscles left out sit at 1.1 x rest (silent), as
in the calibration.  A report line gives the smallest element area ratio A/A0 and its element
(column, row), the tongue's area change, ``mingap`` (the smallest vertical palate gap over columns
5-11; < 0 = beyond the palate), each column's gap and dorsal-node x-displacement (dx > 0 =
backward) and the muscle forces (N).
"""
import argparse
import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.join(HERE, "data")


def layout_path(name):
    """None for ``None``/"none"/"default"; a bare name such as "sty5" for research/data/layout_sty5.json;
    otherwise the path as given."""
    if name in (None, "none", "default"):
        return None
    if os.path.exists(name):
        return name
    for cand in (os.path.join(DATA, name), os.path.join(DATA, f"layout_{name}.json")):
        if os.path.exists(cand):
            return cand
    raise FileNotFoundError(f"layout {name!r}: neither a file nor one of research/data/layout_*.json")


def add_settle_args(ap, layout=True):
    """The options every settle script shares."""
    if layout:
        ap.add_argument("--layout", default=None,
                        help="muscle layout: a JSON path or a name of research/data/layout_NAME.json "
                             "(default: the package's layout)")
    ap.add_argument("--max-time", type=float, default=1.5, metavar="S",
                    help="longest settle, s of model time (default 1.5; smaller for a quick look)")
    return ap


def make_model(layout=None, **params):
    from tongue_ti.model import TongueModel
    from tongue_ti.model.muscles import load_layout

    base = TongueModel.default()
    path = layout_path(layout)
    mus = base.muscles if path is None else load_layout(base.mesh, path)
    m = TongueModel(mesh=base.mesh, vocal_tract=base.vocal_tract, muscles=mus, params=base.params)
    return m.with_params(**params) if params else m


def muscle_index(name):
    from tongue_ti.model.muscles import MUSCLES

    return MUSCLES.index(name)


def lam_of(model, fr, silent=1.1):
    rest = model.muscles.rest_lambda_mm()
    lam = rest * silent
    for k, v in fr.items():
        lam[muscle_index(k)] = rest[muscle_index(k)] * v
    return lam


def settle_many(model, frs, palate=False, max_time_s=1.5):
    """One batched settle at dt = 1 ms, tol 0.1 mm/s (failures do not raise)."""
    from tongue_ti.engine.simulate import Simulator

    lams = np.array([lam_of(model, f) if isinstance(f, dict) else f for f in frs])
    sim = Simulator(model, batch=len(lams), palate=palate)
    sim.settle(lams, dt_s=1e-3, tol_mm_s=0.1, max_time_s=max_time_s, raise_on_failure=False)
    return sim, lams


def report(model, sim, frs, cols=(5, 6, 7, 8, 9, 10)):
    from tongue_ti.model import geometry as G

    mesh, vt = model.mesh, model.vocal_tract
    X = mesh.nodes
    A0 = G.quad_signed_areas_mm2(X, mesh.quads)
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
        rows.append(dict(ok=st == "ok", minA=float(r[e]), mingap=float(min(gap[c] for c in range(5, 12))),
                         x=x.copy()))
    return rows


def with_mesh(model, extra_fixed=(), remove_floor=()):
    """The model with more fixed nodes (taken off the floor set) and/or fewer floor nodes."""
    from dataclasses import replace

    mesh = model.mesh
    fixed = np.array(sorted(set(mesh.fixed_nodes.tolist()) | set(extra_fixed)), np.int64)
    floor = np.array(sorted(set(mesh.floor_nodes.tolist()) - set(fixed.tolist()) - set(remove_floor)),
                     np.int64)
    return replace(model, mesh=replace(mesh, fixed_nodes=fixed, floor_nodes=floor))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("commands", nargs="+", metavar="JSON",
                    help='a command {muscle: fraction of rest λ}, e.g. \'{"GGp": 0.75}\'')
    ap.add_argument("--palate", action="store_true", help="settle against the palate (default: none)")
    add_settle_args(ap)
    a = ap.parse_args(argv)
    frs = [json.loads(c) for c in a.commands]
    model = make_model(layout=a.layout)
    sim, _ = settle_many(model, frs, palate=a.palate, max_time_s=a.max_time)
    report(model, sim, frs)


if __name__ == "__main__":
    main()
