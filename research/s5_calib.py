"""S5: recalibrate every target for a model variant (tongue_ti.calibration's goals) into a file.

    PYTHONPATH=. python docs/research/s5_calib.py VARIANT OUT.json [names...]
"""
import sys, time; sys.path.insert(0, "docs/research")
import json, shutil, os
import tongue_ti
from tongue_ti.calibration import calibrate_targets
from tongue_ti.control import TARGETS_PATH
from s5 import variant

tongue_ti.init("cpu")
name, out = sys.argv[1], sys.argv[2]
only = sys.argv[3:] or None
if only and not os.path.exists(out):
    shutil.copy(TARGETS_PATH, out)
t0 = time.time()
from dataclasses import replace
from tongue_ti.calibration import DEFAULT_GOALS
kgap = float(os.environ["KGAP"]) if "KGAP" in os.environ else None  # k targets: gap <= KGAP mm
goals = tuple(replace(g, max_gap_mm=kgap) if g.target.startswith("k") else g for g in DEFAULT_GOALS)
doc = calibrate_targets(goals=goals, model=variant(name), path=out, only=only, verbose=True)
print(f"{time.time() - t0:.0f} s")
for k, v in doc["targets"].items():
    print(k, v["fractions_of_rest"], v["goal_cost_mm2"])
