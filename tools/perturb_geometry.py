"""Perturb the packaged rest geometry by a tiny random amount, in place (a portability check).

    python tools/perturb_geometry.py [--mm 1e-12] [--seed 0] [FILE]

Adds independent uniform noise in [-mm, +mm] to every mesh node coordinate and every palate
point of ``FILE`` (default: the package's ``tongue_ti/data/geometry.json``), keeping the file's
layout. A change of 1e-12 mm is what another CPU's maths library can make of the generator's
floats; ``make test`` must pass on the perturbed geometry as it does on the shipped one. Run it in
a scratch clone, never on the checkout you commit from (tools/portability.sh does that).
"""
import argparse
import json
import math
import random
from pathlib import Path

DEFAULT = Path(__file__).resolve().parents[1] / "tongue_ti" / "data" / "geometry.json"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file", nargs="?", type=Path, default=DEFAULT)
    ap.add_argument("--mm", type=float, default=1e-12, help="largest change per coordinate (mm)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    if not (a.mm > 0 and math.isfinite(a.mm)):
        ap.error(f"--mm must be a positive finite length, got {a.mm}")
    doc = json.loads(a.file.read_text())
    rng = random.Random(a.seed)  # plain Python: runs before the clone has its virtualenv
    for block, key in (("mesh", "nodes"), ("vocal_tract", "palate")):
        doc[block][key] = [[float(c) + rng.uniform(-a.mm, a.mm) for c in point]
                           for point in doc[block][key]]
    a.file.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"perturbed {a.file} by up to {a.mm:g} mm (seed {a.seed})")


if __name__ == "__main__":
    main()
