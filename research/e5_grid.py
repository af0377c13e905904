"""E5 (model_research.md): where [a]-like commands put node 3 (HG x GGa grid, with the
palate), against the [k] targets: an HG-dominated [a] is back and low.

    python research/e5_grid.py [--hg 0.95 0.9 0.85 0.8] [--gga 1.1 0.9 0.8] [--max-time 1.5]
"""
import argparse
import itertools

from exp import add_settle_args, make_model, report, settle_many


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hg", type=float, nargs="+", default=[0.95, 0.9, 0.85, 0.8], help="HG fractions of rest λ")
    ap.add_argument("--gga", type=float, nargs="+", default=[1.1, 0.9, 0.8], help="GGa fractions of rest λ")
    add_settle_args(ap)
    a = ap.parse_args(argv)
    model = make_model(layout=a.layout)
    n3 = 13*7+12
    frs = [{"HG": h, "GGa": g} for h, g in itertools.product(a.hg, a.gga)]
    sim, _ = settle_many(model, frs, palate=True, max_time_s=a.max_time)
    rows = report(model, sim, frs, cols=(3, 6, 7, 8, 9))
    for f, r in zip(frs, rows):
        print("  ", f, "node3", r["x"][n3].round(2).tolist(), "col3", r["x"][13*3+12].round(1).tolist())


if __name__ == "__main__":
    main()
