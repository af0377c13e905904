import sys; sys.path.insert(0, "docs/research")
from exp import *
for params in ({}, {"E_max_pa": 12250.0001}):
    model = make_model(**params)
    frs = [{"GGp": f} for f in (0.85, 0.75, 0.65)] + [{"STY": f} for f in (0.85, 0.75, 0.65)] + \
          [{"GGp": 0.725, "STY": 0.655, "IL": 1.0}]
    print("params", params)
    t = time.time(); sim, _ = settle_many(model, frs); print("settle", time.time() - t)
    report(model, sim, frs)
