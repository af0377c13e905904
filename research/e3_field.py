"""E3 (model_research.md): the displacement field of GGp alone and STY alone (0.65 x rest λ,
no palate) on rows 12, 9, 6, 3, with the package's layout and with GGp on columns 1-5.

    python research/e3_field.py [--layouts none ggp1to5] [--max-time 1.5]
"""
import argparse

from exp import add_settle_args, make_model, settle_many


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--layouts", nargs="+", default=["none", "ggp1to5"],
                    help="layouts ('none' = the package's, a name of research/data/layout_NAME.json, or a path)")
    ap.add_argument("--fraction", type=float, default=0.65, help="command, fraction of rest λ (default 0.65)")
    add_settle_args(ap, layout=False)
    a = ap.parse_args(argv)
    for lay in a.layouts:
        model = make_model(layout=lay)
        X = model.mesh.nodes
        frs = [{"GGp": a.fraction}, {"STY": a.fraction}]
        sim, _ = settle_many(model, frs, max_time_s=a.max_time)
        for b, f in enumerate(frs):
            d = sim.state.x[b] - X
            print(lay, f)
            for r in (12, 9, 6, 3):
                print(f"  row {r:2d}: " + " ".join(f"{d[13*c+r,0]:+5.1f},{d[13*c+r,1]:+5.1f}" for c in range(0, 17)))


if __name__ == "__main__":
    main()
