import sys; sys.path.insert(0, "docs/research")
from exp import *
from vcv import run_vcv
import json
lay = sys.argv[1] if sys.argv[1] != "none" else None
a = json.loads(sys.argv[2]); k = json.loads(sys.argv[3])
model = make_model(layout=lay)
targets = {"a": lam_of(model, a), "k_back": lam_of(model, k)}
print(lay, "a", a, "k_back", k)
run_vcv(model=model, targets=targets, seqs=("aka",))
