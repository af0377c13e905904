import sys; sys.path.insert(0, "docs/research")
from exp import *
import itertools
model = make_model()
X = model.mesh.nodes
n3 = 13*7+12
frs = [{"HG": h, "GGa": g} for h, g in itertools.product((0.95, 0.9, 0.85, 0.8), (1.1, 0.9, 0.8))]
sim, _ = settle_many(model, frs, palate=True)
rows = report(model, sim, frs, cols=(3, 6, 7, 8, 9))
for f, r in zip(frs, rows):
    print("  ", f, "node3", r["x"][n3].round(2).tolist(), "col3", r["x"][13*3+12].round(1).tolist())
