"""Write the variant muscle layouts of research/model_research.md E2, E9 and S5.2 (the layout_*.json
files in research/data/) from the package's tongue_ti/data/muscles.json.

    python research/layouts.py --list
    python research/layouts.py sty5 ggp1to5 --out-dir /tmp/layouts

Each variant edits the package layout: ``ggp1toN`` puts GGp's fibres on columns 1..N only (E2);
``sty5`` replaces STY's second fibre by four fibres styloid -> (7, 10) -> (c, 10), c = 8..11 (E9);
``sty_e5``/``sty_e6`` enter row 10 at column 5/6 and end on the next four columns, ``g5_*`` add
GGp on columns 1-5 (E9); ``s5_sty1011``/``s5_sty091011`` split STY's second fibre over the end
columns named (S5.2).  The files in research/data/ were written from the layout of their session,
before insertion elements existed (S5.2): with ``--no-insertion-elements`` this script writes the
same muscles again (only the layout's description text has changed since).
"""
import argparse
import copy
import json
import os


def ggp_cols(cols, top=11, elcols=None):
    def e(m):
        m["GGp"]["fibres"] = [[[c, 0], [c, top]] for c in cols]
        m["GGp"]["elements"] = {"columns": list(elcols or [cols[0], cols[-1]]), "rows": [0, 10]}
    return e


def sty_split(first=((5, 10),), row=10, start=7, ends=(8, 9, 10, 11)):
    def e(m):
        fibs = [["styloid", list(p)] for p in first]
        fibs += [["styloid", [start, row], [c, row]] for c in ends]
        m["STY"]["fibres"] = fibs
    return e


def chain(*eds):
    def e(m):
        for ed in eds:
            ed(m)
    return e


VARIANTS = {
    "ggp1to5": ggp_cols([1, 2, 3, 4, 5]),
    "ggp1to6": ggp_cols([1, 2, 3, 4, 5, 6]),
    "sty5": sty_split(),
    "sty_e5": sty_split(first=((5, 10),), start=5, ends=(6, 7, 8, 9)),
    "sty_e6": sty_split(first=((6, 10),), start=6, ends=(7, 8, 9, 10)),
    "g5_sty_e5": chain(ggp_cols([1, 2, 3, 4, 5]), sty_split(first=((5, 10),), start=5, ends=(6, 7, 8, 9))),
    "g5_sty5": chain(ggp_cols([1, 2, 3, 4, 5]), sty_split()),
    "s5_sty1011": sty_split(ends=(10, 11)),
    "s5_sty091011": sty_split(ends=(9, 10, 11)),
}


def variant(name, out_dir=".", base=None, insertion_elements=True):
    """Write layout_NAME.json into out_dir; return its path."""
    from tongue_ti.model.muscles import LAYOUT_PATH

    with open(base or LAYOUT_PATH) as fh:
        d = json.load(fh)
    d = copy.deepcopy(d)
    if not insertion_elements:
        d.pop("insertion_elements", None)
    VARIANTS[name](d["muscles"])
    p = os.path.join(out_dir, f"layout_{name}.json")
    with open(p, "w") as fh:
        json.dump(d, fh, indent=1)
    return p


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("names", nargs="*", metavar="NAME", help=f"variants to write: {', '.join(VARIANTS)}")
    ap.add_argument("--list", action="store_true", help="list the variants and exit")
    ap.add_argument("--out-dir", default=".", help="where to write layout_NAME.json (default: .)")
    ap.add_argument("--base", default=None, help="layout to edit (default: the package's muscles.json)")
    ap.add_argument("--no-insertion-elements", action="store_true",
                    help="drop the package's insertion-element rule, as in the files of research/data/")
    a = ap.parse_args(argv)
    if a.list or not a.names:
        print("\n".join(VARIANTS))
        return
    unknown = [n for n in a.names if n not in VARIANTS]
    if unknown:
        ap.error(f"unknown variant(s) {unknown}; --list shows them")
    os.makedirs(a.out_dir, exist_ok=True)
    for n in a.names:
        print(variant(n, a.out_dir, a.base, insertion_elements=not a.no_insertion_elements))


if __name__ == "__main__":
    main()
