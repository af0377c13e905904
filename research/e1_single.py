"""E1 (model_research.md): what each muscle does alone, no palate: GGp and STY at 0.85, 0.75,
0.65 x rest λ and the k_back command GGp 0.725 + STY 0.655 (+ IL at rest), with activation
stiffening and without it (E_max = E_passive).

    python research/e1_single.py [--no-unstiffened] [--max-time 1.5]
"""
import argparse
import time

from exp import add_settle_args, make_model, report, settle_many


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fractions", type=float, nargs="+", default=[0.85, 0.75, 0.65],
                    help="GGp-alone and STY-alone commands, fractions of rest λ")
    ap.add_argument("--no-unstiffened", action="store_true",
                    help="skip the second pass without activation stiffening")
    add_settle_args(ap, layout=False)
    a = ap.parse_args(argv)
    for stiffening in ([True] if a.no_unstiffened else [True, False]):
        params = {}
        if not stiffening:  # E_max a hair above E_passive: no activation stiffening
            params = {"E_max_pa": make_model().params.E_passive_pa + 1e-4}
        model = make_model(**params)
        frs = ([{"GGp": f} for f in a.fractions] + [{"STY": f} for f in a.fractions]
               + [{"GGp": 0.725, "STY": 0.655, "IL": 1.0}])
        print("params", params)
        t = time.time()
        sim, _ = settle_many(model, frs, max_time_s=a.max_time)
        print("settle", time.time() - t)
        report(model, sim, frs)


if __name__ == "__main__":
    main()
