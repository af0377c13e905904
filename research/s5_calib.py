"""S5.3 (docs/model_research.md): recalibrate the targets of an s5.py variant with the package's
calibration goals (tongue_ti.calibration) into a targets JSON (never the package's own file).

    python research/s5_calib.py T0.5+endsets OUT.json [--kgap -1] [--only k_back k_front]

The research/data/targets_T*_endsets_kgap1.json tables were made with ``--kgap -1`` (the [k]
targets at least 1 mm beyond the palate, now the package's K_MAX_GAP_MM).
"""
import argparse
import os
import shutil
import time
from dataclasses import replace

from s5 import variant


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variant", help="an s5.py variant (e.g. T0.5+endsets)")
    ap.add_argument("out", help="the targets JSON to write")
    ap.add_argument("--only", nargs="+", default=None, help="recalibrate only these targets (others kept from OUT, "
                                                            "or from the package's table when OUT is new)")
    ap.add_argument("--kgap", type=float, default=None,
                    help="[k] targets: reject candidates whose deepest gap is above this (mm; default: the "
                         "package's goals)")
    a = ap.parse_args(argv)
    import tongue_ti
    from tongue_ti.calibration import DEFAULT_GOALS, calibrate_targets
    from tongue_ti.control import TARGETS_PATH

    if os.path.abspath(a.out) == os.path.abspath(TARGETS_PATH):
        ap.error("OUT must not be the package's targets.json")
    tongue_ti.init("cpu")
    if a.only and not os.path.exists(a.out):
        shutil.copy(TARGETS_PATH, a.out)
    goals = DEFAULT_GOALS
    if a.kgap is not None:
        goals = tuple(replace(g, max_gap_mm=a.kgap) if g.target.startswith("k") else g for g in DEFAULT_GOALS)
    t0 = time.time()
    doc = calibrate_targets(goals=goals, model=variant(a.variant), path=a.out, only=a.only, verbose=True)
    print(f"{time.time() - t0:.0f} s")
    for k, v in doc["targets"].items():
        print(k, v["fractions_of_rest"], v["goal_cost_mm2"])


if __name__ == "__main__":
    main()
