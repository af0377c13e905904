"""S16: accuracy of the default time step on the nine VCVs — every node at every recorded ms
against a run converged 10⁴ × tighter, a run at dt/2, and the old Newton step (quadratic
volumetric energy); with each run's solver counts."""
import argparse


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("sequences", nargs="*", help="VCVs (default: the paper's nine)")
    a = ap.parse_args(argv)

    import numpy as np

    import tongue_ti
    from tongue_ti.paper import SEQUENCES

    tight = dict(cg_tol=1e-10, newton_tol_mm=1e-7, newton_iterations=30)
    old = dict(step_solver="newton", volumetric_energy="quadratic")
    seqs = a.sequences or list(SEQUENCES)
    specs = [dict(sequence=s) for s in seqs]

    def every(x, y):
        return float(np.abs(x.nodes_mm - y.nodes_mm).max())

    def tracked(x, y):
        t = list(x.tracked_nodes)
        return float(np.linalg.norm(x.nodes_mm[:, t] - y.nodes_mm[:, t], axis=-1).max())

    base = tongue_ti.simulate_batch(specs)
    runs = {"tight": tongue_ti.simulate_batch([dict(s, **tight) for s in specs]),
            "dt/2": tongue_ti.simulate_batch([dict(s, dt_s=base[0].dt_s / 2) for s in specs]),
            "old step": tongue_ti.simulate_batch([dict(s, **old) for s in specs])}
    for i, s in enumerate(seqs):
        st = base[i].stats
        cols = "; ".join(f"{k} {every(base[i], r[i]):.4f} (tracked {tracked(base[i], r[i]):.4f}) mm"
                         for k, r in runs.items())
        print(f"{s}: {cols}; Newton {st['newton_iterations']}, back-tracks "
              f"{st['line_search_backtracks']}, splits {st['split_steps']}, unconverged "
              f"{st['unconverged_steps']}")


if __name__ == "__main__":
    main()
