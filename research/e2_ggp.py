import sys; sys.path.insert(0, "docs/research")
from exp import *
from layouts import *
import tongue_ti.geometry as G
m0 = make_model()
X = m0.mesh.nodes
print("dorsal rest xy:", {c: X[13*c+12].round(1).tolist() for c in range(0, 12)})
print("row-11 rest xy:", {c: X[13*c+11].round(1).tolist() for c in range(0, 9)})
for name, ed in [("ggp1to5", ggp_cols([1,2,3,4,5])), ("ggp1to6", ggp_cols([1,2,3,4,5,6])), ("ggp0to5", ggp_cols([0,1,2,3,4,5]))]:
    if name == "ggp0to5":
        continue
    p = variant(name, ed)
    model = make_model(layout=p)
    frs = [{"GGp": f} for f in (0.85, 0.75, 0.65)] + [{"GGp": g, "STY": s, "IL": 1.0} for g, s in ((0.75, 0.75), (0.7, 0.7), (0.65, 0.75))]
    print("layout", name, "rest λ", model.muscles.rest_lambda_mm().round(1))
    sim, _ = settle_many(model, frs)
    report(model, sim, frs)
