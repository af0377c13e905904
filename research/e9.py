import sys; sys.path.insert(0, "docs/research")
from exp import *
import itertools
for lay in sys.argv[1:]:
    model = make_model(layout=lay)
    n3 = 13*7+12
    frs = [{"STY": 0.6}] + [{"GGp": g, "STY": s, "IL": 1.0} for g, s in itertools.product((0.8, 0.7), (0.7, 0.6, 0.5))]
    print("layout", lay)
    sim, _ = settle_many(model, frs, palate=False)
    rows = report(model, sim, frs, cols=(6, 7, 8, 9))
    for f, r in zip(frs, rows):
        print("  ", f, "node3", r["x"][n3].round(2).tolist())
