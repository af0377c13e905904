"""E9, extended grid (model_research.md): GGp {0.65, 0.6, 0.55} x STY {0.75, 0.7, 0.65, 0.6}
(+ IL at rest) without the palate, and three HG-dominated [a] commands with it, on a layout.

    python research/e10.py sty5 [--max-time 1.5]
"""
import argparse
import itertools

from exp import add_settle_args, make_model, report, settle_many


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("layout", nargs="?", default="sty5",
                    help="'none' (the package's layout), a name of research/data/layout_NAME.json, or a path "
                         "(default sty5)")
    add_settle_args(ap, layout=False)
    a = ap.parse_args(argv)
    model = make_model(layout=a.layout)
    n3 = 13*7+12
    k = [{"GGp": g, "STY": s, "IL": 1.0} for g, s in itertools.product((0.65, 0.6, 0.55), (0.75, 0.7, 0.65, 0.6))]
    vowels = [{"HG": h, "GGa": g} for h, g in ((0.8, 1.0), (0.8, 1.1), (0.85, 1.0))]
    for frs, palate in ((k, False), (vowels, True)):
        sim, _ = settle_many(model, frs, palate=palate, max_time_s=a.max_time)
        rows = report(model, sim, frs, cols=(6, 7, 8, 9))
        for f, r in zip(frs, rows):
            print("  ", f, "node3", r["x"][n3].round(2).tolist())


if __name__ == "__main__":
    main()
