"""E10 (model_research.md): [aka] with a given [a] and k_back command (fractions of rest λ) on a
layout, e.g. the HG-dominated [a] and the spread STY:

    python research/e11_aka.py sty5 '{"HG": 0.8, "GGa": 1.1}' '{"GGp": 0.6, "STY": 0.65, "IL": 1.0}'
"""
import argparse
import json

from exp import lam_of, make_model
from vcv import run_vcv


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("layout", help="'none' (the package's layout), a name of research/data/layout_NAME.json, or a path")
    ap.add_argument("a", help="the [a] command, JSON {muscle: fraction of rest λ}")
    ap.add_argument("k_back", help="the k_back command, JSON {muscle: fraction of rest λ}")
    ap.add_argument("--sequences", nargs="+", default=["aka"], help="sequences to run (default: aka)")
    ap.add_argument("--quiet", action="store_true", help="only the headline line")
    a = ap.parse_args(argv)
    fa, fk = json.loads(a.a), json.loads(a.k_back)
    model = make_model(layout=a.layout)
    targets = {"a": lam_of(model, fa), "k_back": lam_of(model, fk)}
    print(a.layout, "a", fa, "k_back", fk)
    run_vcv(model=model, targets=targets, seqs=a.sequences, verbose=not a.quiet)


if __name__ == "__main__":
    main()
