import sys; sys.path.insert(0, "docs/research")
from exp import *
from layouts import *
p = "docs/research/layout_ggp1to5.json"
for lay in (None, p):
    model = make_model(layout=lay)
    X = model.mesh.nodes
    frs = [{"GGp": 0.65}, {"STY": 0.65}]
    sim, _ = settle_many(model, frs)
    for b, f in enumerate(frs):
        d = sim.state.x[b] - X
        print(lay, f)
        for r in (12, 9, 6, 3):
            print(f"  row {r:2d}: " + " ".join(f"{d[13*c+r,0]:+5.1f},{d[13*c+r,1]:+5.1f}" for c in range(0, 17)))
