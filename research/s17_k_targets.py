"""S17: the [k] targets of issue 15 — a grid of STY × GGp commands (fractions of rest λ, IL held
at a fixed fraction, every other muscle silent), each settled without and with the palate. Per
candidate: how far the virtual equilibrium reaches beyond the palate, its highest dorsal point,
the dorsal columns the palate stops (and their x), the nearest contact node's distance to the
hard palate–velum junction, the muscle forces and the worst Gauss-point det J ratio. Postures
only: no VCV is run."""
import argparse


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--grid", default="0.4,0.5,0.6,0.7,0.8",
                    help="fractions of rest λ for STY and for GGp (comma separated)")
    ap.add_argument("--sty", default=None, help="STY's fractions, when they differ from --grid")
    ap.add_argument("--ggp", default=None, help="GGp's fractions, when they differ from --grid")
    ap.add_argument("--il", type=float, default=0.95, help="IL's fixed fraction of rest λ")
    ap.add_argument("--max-time-s", type=float, default=2.0, help="settle time limit (s)")
    a = ap.parse_args(argv)

    import itertools

    import numpy as np

    from tongue_ti import TongueModel
    from tongue_ti.model.postures import contact_regions, highest_point_mm
    from tongue_ti.model.geometry import palate_gap_mm, worst_jacobian_ratio
    from tongue_ti.model.muscles import MUSCLES
    from tongue_ti.engine.simulate import Simulator

    model = TongueModel.default()
    rest = model.muscles.rest_lambda_mm()
    grid = [float(v) for v in a.grid.split(",")]
    sty_grid = [float(v) for v in a.sty.split(",")] if a.sty else grid
    ggp_grid = [float(v) for v in a.ggp.split(",")] if a.ggp else grid
    cands = list(itertools.product(sty_grid, ggp_grid))
    lams = []
    for sty, ggp in cands:
        lam = rest * 1.1
        for m, f in (("STY", sty), ("GGp", ggp), ("IL", a.il)):
            lam[MUSCLES.index(m)] = rest[MUSCLES.index(m)] * f
        lams.append(lam)
    lams = np.array(lams)
    out = {}
    for palate in (False, True):
        sim = Simulator(model, batch=len(lams), palate=palate)
        sim.settle(lams, dt_s=1e-3, tol_mm_s=0.1, max_time_s=a.max_time_s, raise_on_failure=False)
        out[palate] = sim
    i = {m: k for k, m in enumerate(MUSCLES)}
    print("STY  GGp  | beyond palate (mm) | top (x, y) | contact along the palate (mm from the "
          "junction) | junction (mm) | F STY, GGp, IL (N) | det J")
    for b, (sty, ggp) in enumerate(cands):
        x0, x1 = out[False].state.x[b], out[True].state.x[b]
        ok = out[False].state.status[b, 0] == 0 and out[True].state.status[b, 0] == 0
        depth = -np.nanmin(palate_gap_mm(x0, model.mesh, model.vocal_tract))
        top = highest_point_mm(x0, model)
        regions = sorted(contact_regions(x1, model), key=lambda r: r.front_mm)
        where = [f"{r.front_mm:+.1f}..{r.back_mm:+.1f}" for r in regions]
        near = min((r.junction_distance_mm() for r in regions), default=None)
        f = np.asarray(out[False].state.mforce)[b]
        detj = min(worst_jacobian_ratio(x0, model.mesh)["ratio"],
                   worst_jacobian_ratio(x1, model.mesh)["ratio"])
        junction = "-" if near is None else f"{near:.1f}"
        print(f"{sty:.2f} {ggp:.2f} | {depth:6.2f} | ({top[0]:.1f}, {top[1]:.1f}) | "
              f"{' '.join(where) or '-'} | {junction} | {f[i['STY']]:.2f}, {f[i['GGp']]:.2f}, "
              f"{f[i['IL']]:.2f} | {detj:.2f}{'' if ok else ' (settle failed)'}")


if __name__ == "__main__":
    main()
