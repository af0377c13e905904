"""S5.1 (model_research.md): which term makes the implicit step's matrix A(h) nearly singular
before a blow-up?  Smallest eigenvalues of A against the smallest nodal mass, with the muscles as
they are and with every muscle silenced (their tangent removed), and where the softest mode lives.

    python research/s5_eig2.py T0.5 iki 194.0
"""
import argparse

import numpy as np

from s5 import start_vcv, system_matrices, variant


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("variant", help="an s5.py variant (e.g. T0.5)")
    ap.add_argument("sequence", help="e.g. iki")
    ap.add_argument("t_ms", type=float, help="the state's time (ms): one step before the failure")
    a = ap.parse_args(argv)
    import tongue_ti

    tongue_ti.init("cpu")
    m = variant(a.variant)
    sim, dt = start_vcv(m, a.sequence)
    sim.run(int(round(a.t_ms * 1e-3 / dt)), dt, raise_on_failure=False)
    s, mesh = sim.state, sim.state.mesh
    free = mesh.free.reshape(-1) > 0
    ids = np.nonzero(free)[0]
    h = 2 * dt / 3
    mass = np.repeat(mesh.mass, 2)[free] * (1 + h * m.params.rayleigh_alpha_per_s)
    print(f"t={a.t_ms} ms forces {np.round(s.mforce[0], 2).tolist()}; smallest (1+hα)·nodal mass {mass.min():.3e}")
    for label in ("as is", "muscles silenced"):
        if label == "muscles silenced":
            s.lam_v[...] = m.muscles.rest_lambda_mm() * 2.0
        A = system_matrices(sim, a.t_ms * 1e-3, h)[0][np.ix_(free, free)]
        w, V = np.linalg.eigh(0.5 * (A + A.T))
        print(f"{label}: A(h) smallest eigenvalues {np.array2string(w[:3], precision=3)}; "
              f"eigenvalues below the smallest nodal mass: {(w < mass.min()).sum()}")
        v = V[:, 0]
        top = np.argsort(-np.abs(v))[:6]
        print("   softest mode: " + ", ".join(
            f"n{ids[i]//2}(c{ids[i]//2//13},r{ids[i]//2%13}){'xy'[ids[i]%2]}:{v[i]:+.2f}" for i in top))
        # Rayleigh quotient of the mass-normalised softest mode: < 1 means K < 0 along it
        print(f"   vᵀAv / vᵀMv = {v @ A @ v / (v @ (mass * v)):.4f}")


if __name__ == "__main__":
    main()
