"""E9 (model_research.md): STY alone 0.6 and the grid GGp {0.8, 0.7} x STY {0.7, 0.6, 0.5}
(+ IL at rest), no palate, on alternative insertion layouts (sty_e5, g5_sty_e5, sty_e6, g5_sty5).

    python research/e9.py sty_e5 g5_sty_e5 sty_e6 g5_sty5 [--max-time 1.5]
"""
import argparse
import itertools

from exp import add_settle_args, make_model, report, settle_many


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("layouts", nargs="*", default=["sty_e5", "g5_sty_e5", "sty_e6", "g5_sty5"],
                    help="layouts: names of research/data/layout_NAME.json, paths, or 'none'")
    add_settle_args(ap, layout=False)
    a = ap.parse_args(argv)
    n3 = 13*7+12
    for lay in a.layouts:
        model = make_model(layout=lay)
        frs = [{"STY": 0.6}] + [{"GGp": g, "STY": s, "IL": 1.0}
                                for g, s in itertools.product((0.8, 0.7), (0.7, 0.6, 0.5))]
        print("layout", lay)
        sim, _ = settle_many(model, frs, palate=False, max_time_s=a.max_time)
        rows = report(model, sim, frs, cols=(6, 7, 8, 9))
        for f, r in zip(frs, rows):
            print("  ", f, "node3", r["x"][n3].round(2).tolist())


if __name__ == "__main__":
    main()
