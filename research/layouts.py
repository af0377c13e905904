import json, copy
BASE = json.load(open("tongue_ti/data/muscles.json"))
def variant(name, edit):
    d = copy.deepcopy(BASE); edit(d["muscles"]); p = f"docs/research/layout_{name}.json"
    json.dump(d, open(p, "w"), indent=1); return p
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
        for ed in eds: ed(m)
    return e
