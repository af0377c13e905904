"""E2 (model_research.md): GGp on columns 1-5 or 1-6 only (layouts ggp1to5, ggp1to6 of
research/data/), alone at 0.85, 0.75, 0.65 x rest λ and with STY (+ IL at rest), no palate.

    python research/e2_ggp.py [--layouts ggp1to5 ggp1to6] [--max-time 1.5]
"""
import argparse

from exp import add_settle_args, make_model, report, settle_many


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--layouts", nargs="+", default=["ggp1to5", "ggp1to6"],
                    help="layouts (names of research/data/layout_NAME.json or paths)")
    add_settle_args(ap, layout=False)
    a = ap.parse_args(argv)
    X = make_model().mesh.nodes
    print("dorsal rest xy:", {c: X[13*c+12].round(1).tolist() for c in range(0, 12)})
    print("row-11 rest xy:", {c: X[13*c+11].round(1).tolist() for c in range(0, 9)})
    for name in a.layouts:
        model = make_model(layout=name)
        frs = [{"GGp": f} for f in (0.85, 0.75, 0.65)] + [
            {"GGp": g, "STY": s, "IL": 1.0} for g, s in ((0.75, 0.75), (0.7, 0.7), (0.65, 0.75))]
        print("layout", name, "rest λ", model.muscles.rest_lambda_mm().round(1))
        sim, _ = settle_many(model, frs, max_time_s=a.max_time)
        report(model, sim, frs)


if __name__ == "__main__":
    main()
