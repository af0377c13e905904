"""S18: can [u] lie behind k_back? The tongue-body centroids (geometry.tongue_centroid_mm, x
grows backwards) of a grid of [u] commands (STY × GGp, settled with the palate; admissible: at
least 1.5 mm below it, no muscle above 1.5 N) and of a grid of k_back commands (STY × GGp, IL
0.95 × rest, settled without the palate; their contact criteria are in
research/data/s18_k_grid_fine.txt). Postures only: no VCV is run."""
import argparse


def _floats(text):
    return [float(v) for v in text.split(",")]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--u-sty", default="0.60,0.65,0.70,0.75,0.80,0.82,0.85,0.88,0.91,0.94,0.97")
    ap.add_argument("--u-ggp", default="0.85,0.90,0.95,1.0,1.05")
    ap.add_argument("--k-sty", default="0.40,0.425,0.45,0.475,0.50,0.525")
    ap.add_argument("--k-ggp", default="0.60,0.65,0.70,0.75,0.80,0.85,0.90,0.95,1.0")
    a = ap.parse_args(argv)

    import itertools

    import numpy as np

    from tongue_ti import TongueModel
    from tongue_ti.studies.calibration import _lambda_for
    from tongue_ti.engine import Simulator
    from tongue_ti.model.geometry import palate_gap_mm, tongue_centroid_mm

    model = TongueModel.default()
    rest = model.muscles.rest_lambda_mm()

    def settle(cands, palate, fixed):
        lams = np.array([_lambda_for(rest, {**fixed, "STY": s, "GGp": g}) for s, g in cands])
        sim = Simulator(model, batch=len(lams), palate=palate)
        sim.settle(lams, dt_s=1e-3, tol_mm_s=0.1, max_time_s=1.5, raise_on_failure=False)
        return sim

    u = list(itertools.product(_floats(a.u_sty), _floats(a.u_ggp)))
    sim = settle(u, True, {})
    print("[u] (with the palate): STY GGp | gap below the palate (mm) | strongest force (N) | "
          "centroid x (mm) | admissible")
    for b, (s, g) in enumerate(u):
        x = sim.state.x[b]
        gap = np.nanmin(palate_gap_mm(x, model.mesh, model.vocal_tract))
        f = float(np.max(sim.state.mforce[b]))
        ok = gap >= 1.5 and f <= 1.5 and sim.state.status[b, 0] == 0
        print(f"{s:.3f} {g:.3f} | {gap:5.2f} | {f:4.2f} | {tongue_centroid_mm(x, model.mesh)[0]:6.2f}"
              f" | {'yes' if ok else 'no'}")
    k = list(itertools.product(_floats(a.k_sty), _floats(a.k_ggp)))
    sim = settle(k, False, {"IL": 0.95})
    print("k_back candidates (without the palate): STY GGp | centroid x (mm)")
    for b, (s, g) in enumerate(k):
        print(f"{s:.3f} {g:.3f} | {tongue_centroid_mm(sim.state.x[b], model.mesh)[0]:6.2f}")


if __name__ == "__main__":
    main()
