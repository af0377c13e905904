"""E6 and E9 (model_research.md): the [k] grid GGp {0.85, 0.8, 0.75, 0.7} x STY {0.7, 0.65,
0.6, 0.55} x rest λ (+ IL at rest), no palate: which commands tear the mesh, with the package's
layout or a variant (E9: sty5).

    python research/e6_kgrid.py [none | sty5 | LAYOUT.json] [--max-time 1.5]
"""
import argparse
import itertools

from exp import add_settle_args, make_model, report, settle_many


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("layout", nargs="?", default="none",
                    help="'none' (the package's layout), a name of research/data/layout_NAME.json, or a path")
    ap.add_argument("--ggp", type=float, nargs="+", default=[0.85, 0.8, 0.75, 0.7], help="GGp fractions")
    ap.add_argument("--sty", type=float, nargs="+", default=[0.7, 0.65, 0.6, 0.55], help="STY fractions")
    add_settle_args(ap, layout=False)
    a = ap.parse_args(argv)
    model = make_model(layout=a.layout)
    n3 = 13*7+12
    frs = [{"GGp": g, "STY": s, "IL": 1.0} for g, s in itertools.product(a.ggp, a.sty)]
    sim, _ = settle_many(model, frs, palate=False, max_time_s=a.max_time)
    rows = report(model, sim, frs, cols=(6, 7, 8, 9))
    for f, r in zip(frs, rows):
        print("  ", f, "node3", r["x"][n3].round(2).tolist())


if __name__ == "__main__":
    main()
