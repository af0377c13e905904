"""S21: does halving the time step change the slides? The nine VCVs at two time steps; prints,
per sequence, each tracked node's forward slide at the first step, its change at the second and
the closure onsets. Options override the model (damping) and the closure's touch distance."""
import argparse


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--alpha", type=float, default=None, help="Rayleigh alpha (1/s); default: the model's")
    ap.add_argument("--dt-ms", type=float, nargs=2, default=(0.5, 0.25), help="the two time steps (ms)")
    ap.add_argument("--touch-mm", type=float, default=None,
                    help="the closure's touch distance (mm); default results.CLOSURE_DISTANCE_MM")
    a = ap.parse_args(argv)

    import numpy as np

    import tongue_ti
    import tongue_ti.engine.results as results
    from tongue_ti.paper.measures import SEQUENCES

    if a.touch_mm is not None:
        results.CLOSURE_DISTANCE_MM = a.touch_mm
    over = {} if a.alpha is None else {"rayleigh_alpha_per_s": a.alpha}
    runs = {}
    for dt in a.dt_ms:
        rs = tongue_ti.simulate_batch([{"sequence": s, "dt_s": dt * 1e-3, **over} for s in SEQUENCES])
        runs[dt] = dict(zip(SEQUENCES, rs))
    worst = 0.0
    d0, d1 = a.dt_ms
    for s in SEQUENCES:
        f0, f1 = runs[d0][s].forward_slide_mm(), runs[d1][s].forward_slide_mm()
        worst = max(worst, float(np.nanmax(np.abs(f1 - f0))))
        on = [1e3 * runs[d][s].closure_s[0] for d in a.dt_ms]
        print(f"[{s}] forward slide nodes 1-4 {np.round(f0, 3).tolist()} mm; change at dt "
              f"{d1:g} ms {np.round(f1 - f0, 3).tolist()}; onset {on[0]:.2f} / {on[1]:.2f} ms")
    print(f"largest change of a tracked node's slide: {worst:.3f} mm")


if __name__ == "__main__":
    main()
