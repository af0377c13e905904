"""E4 (model_research.md): fix the anterior edge (column 16, rows 1-8) as a stand-in for the
mandible and incisors and settle GGp and [k]-like commands, no palate, with the package's layout
and with GGp on columns 1-5.

    python research/e4_front.py [--layouts none ggp1to5] [--max-time 1.5]
"""
import argparse

from exp import add_settle_args, make_model, report, settle_many, with_mesh


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--layouts", nargs="+", default=["none", "ggp1to5"],
                    help="layouts ('none' = the package's, a name of research/data/layout_NAME.json, or a path)")
    add_settle_args(ap, layout=False)
    a = ap.parse_args(argv)
    for lay in a.layouts:
        for fx in ((), [13*16 + r for r in range(1, 9)]):
            model = with_mesh(make_model(layout=lay), fx)
            frs = [{"GGp": 0.75}, {"GGp": 0.65}, {"GGp": 0.725, "STY": 0.655, "IL": 1.0},
                   {"GGp": 0.65, "STY": 0.7, "IL": 1.0}]
            print("layout", lay, "extra fixed", list(fx))
            sim, _ = settle_many(model, frs, max_time_s=a.max_time)
            rows = report(model, sim, frs, cols=(6, 7, 8, 9, 10, 16))
            for rr in rows[:2]:
                d = rr["x"] - model.mesh.nodes
                print("    dy row12 c5..11:", d[[13*c+12 for c in range(5, 12)], 1].round(1).tolist())


if __name__ == "__main__":
    main()
