import sys; sys.path.insert(0, "docs/research")
from exp import *
for lay in (None, "docs/research/layout_ggp1to5.json"):
    for fx in ((), [13*16 + r for r in range(1, 9)]):
        model = with_mesh(make_model(layout=lay), fx)
        frs = [{"GGp": 0.75}, {"GGp": 0.65}, {"GGp": 0.725, "STY": 0.655, "IL": 1.0}, {"GGp": 0.65, "STY": 0.7, "IL": 1.0}]
        print("layout", lay, "extra fixed", fx)
        sim, _ = settle_many(model, frs)
        rows = report(model, sim, frs, cols=(6, 7, 8, 9, 10, 16))
        for rr in rows[:2]:
            d = rr["x"] - model.mesh.nodes
            print("    dy row12 c5..11:", d[[13*c+12 for c in range(5, 12)], 1].round(1).tolist())
