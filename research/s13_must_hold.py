"""S13 (model_research.md): issue 3's "must hold" numbers of the default model: slides at dt,
dt/2, dt/4, trajectory changes, area, penetration, mesh, loops, closure, forces and moduli, and the
no-palate [aka] against the k_back equilibrium.

    python research/s13_must_hold.py [--sequences aka uku iki ika]
"""
import argparse

import numpy as np


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sequences", nargs="+", default=["aka", "uku", "iki", "ika"],
                    help="default: aka uku iki ika")
    a = ap.parse_args(argv)
    import tongue_ti
    from tongue_ti.model.geometry import palate_gap_mm, tongue_area_mm2
    from tongue_ti.paper import peak_forces_and_moduli

    tongue_ti.init("cpu")
    m = tongue_ti.TongueModel.default()
    seqs = a.sequences
    base = dict(zip(seqs, tongue_ti.simulate_batch(seqs)))
    half = dict(zip(seqs, tongue_ti.simulate_batch([dict(sequence=s, dt_s=2.5e-4) for s in seqs])))
    quart = dict(zip(seqs, tongue_ti.simulate_batch([dict(sequence=s, dt_s=1.25e-4) for s in seqs])))
    for s in seqs:
        r = base[s]
        a0 = tongue_area_mm2(r.nodes_mm[0], m.mesh)
        area = max(abs(tongue_area_mm2(x, m.mesh) / a0 - 1) for x in r.nodes_mm)
        print(f"[{s}] fwd {np.round(r.forward_slide_mm(),2)} dt/2 {np.round(half[s].forward_slide_mm(),2)} "
              f"dt/4 {np.round(quart[s].forward_slide_mm(),2)}")
        print(f"   |dt - dt/2| {np.abs(r.tracked_path_mm()-half[s].tracked_path_mm()).max():.4f} "
              f"|dt - dt/4| {np.abs(r.tracked_path_mm()-quart[s].tracked_path_mm()).max():.4f} mm; "
              f"area {100*area:.2f} %; pen {r.max_penetration_mm():.4f} osc {r.penetration_oscillation_mm():.4f}; "
              f"worstJ {r.stats['worst_jacobian_ratio']:.3f}; loops {r.loop_orientation()}; "
              f"closure {np.round(np.array(r.closure_s)*1e3)}")
        pm = peak_forces_and_moduli(r, m)
        print("   ", " ".join(f"{k} {v[0]:.2f} N/{v[1]/1e3:.0f} kPa" for k, v in pm.items()))
    r = tongue_ti.simulate("aka", palate=False)
    eq = tongue_ti.equilibrium("k_back", palate=False)
    i = int(np.searchsorted(r.time_s, 0.28))
    tr = list(m.tracked_nodes)
    print("no palate: |x(280ms) - k_back eq| tracked", np.linalg.norm(r.nodes_mm[i, tr] - eq.nodes_mm[tr], axis=1).round(4),
          "gap of eq", np.nanmin(palate_gap_mm(eq.nodes_mm, m.mesh, m.vocal_tract)).round(2))


if __name__ == "__main__":
    main()
