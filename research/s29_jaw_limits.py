"""S29: jaw and hyoid motion as inputs (issue 29 item 1): how far the mesh follows them.

`postures` settles [a] with the jaw open 10° (and with the hyoid lowered 5 mm) for both
``jaw_carries`` and prints the dorsum's top, the centroid and the blade against plain [a];
`vcv` runs [aka] with the jaw at a° for [a] and k° for [k] (a = 2, 4, 6, 10; k = 0, 2, 4), both
ramps and both carriages, and prints which run (the worst Gauss-point Jacobian ratio, the
closure, node 3's slide) and which fold (docs/model.md, Jaw and hyoid)."""
import argparse


def postures():
    import numpy as np

    import tongue_ti
    from tongue_ti.model.mesh import tongue_centroid_mm

    for carries in ("tongue", "mandible"):
        model = tongue_ti.TongueModel.default().with_params(jaw_carries=carries)
        d = model.mesh.dorsal_nodes
        e0 = tongue_ti.equilibrium("a", model=model)
        for kw in (dict(jaw_deg=5.0), dict(jaw_deg=10.0), dict(jaw_deg=10.0, hyoid_mm=(0, -5))):
            e = tongue_ti.equilibrium("a", model=model, **kw)
            top = e0.nodes_mm[d, 1].max() - e.nodes_mm[d, 1].max()
            cen = tongue_centroid_mm(e0.nodes_mm, model.mesh) - tongue_centroid_mm(e.nodes_mm,
                                                                                   model.mesh)
            blade = e0.nodes_mm[d[-3:], 1] - e.nodes_mm[d[-3:], 1]
            print(f"{carries:<9} {kw}: dorsum top down {top:5.2f} mm, centroid down "
                  f"{cen[1]:5.2f} mm, blade down {np.round(blade, 1).tolist()} mm")


def vcv():
    import tongue_ti

    specs = [dict(sequence="aka", jaw_deg={"a": a, "k": k}, motion_ramp=ramp, jaw_carries=c)
             for c in ("tongue", "mandible") for ramp in ("linear", "cosine")
             for a in (2, 4, 6, 10) for k in (0, 2, 4)]
    for s, r in zip(specs, tongue_ti.simulate_batch(specs, on_failure="return")):
        head = f"{s['jaw_carries']:<9} {s['motion_ramp']:<7} {s['jaw_deg']['a']:>2}° → {s['jaw_deg']['k']}°"
        if isinstance(r, Exception):
            print(f"{head}  FAILED {r.reason}")
        else:
            on, off = r.closure_s
            print(f"{head}  ok, worst det J/rest {r.stats['worst_jacobian_ratio']:.3f}, closure "
                  f"{1e3 * on:.0f}–{1e3 * off:.0f} ms, node 3 slide {r.forward_slide_mm()[2]:+.2f} mm")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("postures", "vcv"))
    args = ap.parse_args(argv)
    postures() if args.what == "postures" else vcv()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
