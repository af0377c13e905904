"""S14: how far a last-bit change of the rest geometry moves the nine VCVs and their claims.

    python research/s14_last_bit.py [--mm 1e-12] [--seeds 2]

Runs the nine V1-[k]-V2 sequences on the packaged geometry and on copies whose mesh nodes and
palate points are moved by independent uniform noise in [-mm, +mm] (what another CPU's maths
library can do to the generator's floats), and prints the largest change of every trajectory,
of node 3's forward slide, of the loop areas, of the closure times and of the solver's counts,
then each claim of the VCV groups whose verdict or margin differs.
"""
import argparse
import dataclasses

import numpy as np

import tongue_ti
from tongue_ti import paper
from tongue_ti.model import muscles
from tongue_ti.paper.claims import format_claim
from tongue_ti.model import TongueModel

GROUPS = ["vcv_loops", "ika", "slide_by_v1", "release", "contact", "forces", "mesh"]


def perturbed_model(base, mm, seed):
    rng = np.random.default_rng(seed)
    mesh = dataclasses.replace(base.mesh, nodes=base.mesh.nodes + rng.uniform(-mm, mm, base.mesh.nodes.shape))
    vt = dataclasses.replace(base.vocal_tract, palate=base.vocal_tract.palate
                             + rng.uniform(-mm, mm, base.vocal_tract.palate.shape))
    return TongueModel(mesh=mesh, vocal_tract=vt, muscles=muscles.load_layout(mesh), params=base.params)


def run_all(model):
    return dict(zip(paper.SEQUENCES, tongue_ti.simulate_batch(
        [dict(sequence=s, model=model) for s in paper.SEQUENCES])))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mm", type=float, default=1e-12, help="largest change per coordinate (mm)")
    ap.add_argument("--seeds", type=int, default=2, help="number of perturbed geometries")
    a = ap.parse_args(argv)
    base = TongueModel.default()
    ref = run_all(base)
    ref_claims = {c.id: c for c in paper.claims(ref, groups=GROUPS, model=base)}
    for seed in range(a.seeds):
        model = perturbed_model(base, a.mm, seed)
        runs = run_all(model)
        d_path = max(float(np.abs(runs[s].nodes_mm - ref[s].nodes_mm).max()) for s in ref)
        d_slide = max(float(np.abs(runs[s].forward_slide_mm() - ref[s].forward_slide_mm()).max())
                      for s in ref)
        d_area = max(float(np.abs(runs[s].signed_loop_area_mm2() - ref[s].signed_loop_area_mm2()).max())
                     for s in ref)
        d_closure = max(float(np.abs(np.subtract(runs[s].closure_s, ref[s].closure_s)).max())
                        for s in ref if runs[s].closure_s and ref[s].closure_s)
        d_newton = {s: runs[s].stats["newton_iterations"] - ref[s].stats["newton_iterations"]
                    for s in ref}
        print(f"seed {seed}: largest change of a node position {d_path:.2e} mm, of a forward "
              f"slide {d_slide:.2e} mm, of a loop area {d_area:.2e} mm², of a closure time "
              f"{1e3 * d_closure:.3f} ms; Newton iterations changed by {d_newton}")
        for c in paper.claims(runs, groups=GROUPS, model=model):
            r = ref_claims[c.id]
            if (c.holds, c.margin, c.near_edge) != (r.holds, r.margin, r.near_edge):
                print(f"  {c.id}: {r.status} {r.margin!r} -> {c.status} {c.margin!r}")
    print("verdicts and margins of the reference run:")
    for c in ref_claims.values():
        print("  " + format_claim(c))


if __name__ == "__main__":
    main()
