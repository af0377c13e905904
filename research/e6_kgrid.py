import sys; sys.path.insert(0, "docs/research")
from exp import *
import itertools
lay = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] != "none" else None
model = make_model(layout=lay)
n3 = 13*7+12
frs = [{"GGp": g, "STY": s, "IL": 1.0} for g, s in itertools.product((0.85, 0.8, 0.75, 0.7), (0.7, 0.65, 0.6, 0.55))]
sim, _ = settle_many(model, frs, palate=False)
rows = report(model, sim, frs, cols=(6, 7, 8, 9))
for f, r in zip(frs, rows):
    print("  ", f, "node3", r["x"][n3].round(2).tolist())
