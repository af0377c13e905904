"""S22 (issue 26, docs/model.md Targets and control): which k_back grid points allow levels 1-3 of
the calibration together with some [a] and [u] of their grids, and where each touches the palate
(mm from the hard palate / velum junction) and how far beyond it it reaches. Postures only."""
import argparse


def main(argv=None):
    argparse.ArgumentParser(description=__doc__).parse_args(argv)

    import numpy as np

    from tongue_ti.studies import calibration as C
    from tongue_ti.model import TongueModel

    model = TongueModel.default()
    cands = {k: C.settle_candidates(k, model) for k in ("k", "a", "u")}
    arrays = {n: C._broadcast(cands[C.GRID_OF[n]], i, 3) for i, n in enumerate(C.BACK_GROUP)}
    shape = (len(cands["k"].measures), len(cands["a"].measures), len(cands["u"].measures))
    ok = np.ones(shape, bool)
    for n in C.BACK_GROUP:
        ok &= ~np.broadcast_to(arrays[n]["_unsettled"], shape)
    with np.errstate(invalid="ignore"):
        for c in C.CRITERIA:
            if c.level <= 3 and all(t in arrays for t in c.targets):
                s = np.nan_to_num(c.shortfall(*(arrays[t] for t in c.targets)), nan=C.NOT_MEASURED)
                ok &= np.broadcast_to(s, shape) <= 0
    feasible = np.flatnonzero(ok.any(axis=(1, 2)))
    print(f"{len(feasible)} k_back grid points allow levels 1-3")
    for i in feasible:
        m = cands["k"].measures[i]
        print(f"  {cands['k'].fractions[i]}: contact {m['contact_regions']} mm, nearest the junction "
              f"{m['contact_junction']:.2f} mm, {m['depth']:.2f} mm beyond the palate")


if __name__ == "__main__":
    main()
