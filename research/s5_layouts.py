"""S5: write STY-insertion variants of tongue_ti/data/muscles.json into docs/research/.

layout_s5_sty{ends}.json: STY fibre 2 (styloid -> (7,10) -> along row 10) is split into one fibre
per end column in `ends` (each ends at (c,10)); fibre 1 (styloid -> (5,10)) is kept.
"""
import json
base = json.load(open("tongue_ti/data/muscles.json"))
for ends in ((10, 11), (9, 10, 11), (8, 9, 10, 11)):
    d = json.loads(json.dumps(base))
    d["muscles"]["STY"]["fibres"] = [["styloid", [5, 10]]] + [["styloid", [7, 10], [c, 10]] for c in ends]
    name = "docs/research/layout_s5_sty" + "".join(f"{c:02d}" for c in ends) + ".json"
    json.dump(d, open(name, "w"), indent=1)
    print(name)
