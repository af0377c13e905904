"""S5.1 (model_research.md): smallest eigenvalues of the implicit step's matrix A (and of its
stiffness part) one step before a blow-up, and the first Newton correction of the next step with
the residual it answers.

    python research/s5_eig.py T0.5 iki 194.0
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
    from tongue_ti.kernels.layout import P_NEWTON

    tongue_ti.init("cpu")
    m = variant(a.variant)
    sim, dt = start_vcv(m, a.sequence)
    n = int(round(a.t_ms * 1e-3 / dt))
    sim.run(n, dt, raise_on_failure=False)
    s, mesh = sim.state, sim.state.mesh
    free = mesh.free.reshape(-1) > 0
    ids = np.nonzero(free)[0]
    t_s = a.t_ms * 1e-3

    def mats(h):
        return system_matrices(sim, t_s, h)[0][np.ix_(free, free)]

    A1, A2, A3 = mats(dt), mats(dt / 2), mats(dt / 4)
    # A(h) = M(1 + h α) + h·C_v + h² K (C_v the velocity terms: β K + reflex): three h give K
    w1 = np.linalg.eigvalsh(0.5 * (A1 + A1.T))
    print(f"t={a.t_ms} ms status {s.status[0].tolist()} forces {np.round(s.mforce[0], 2).tolist()}")
    print("A(dt) smallest eigenvalues:", np.round(w1[:4], 6), " largest", round(w1[-1], 3))
    h = np.array([dt, dt / 2, dt / 4])
    V = np.stack([A1, A2, A3])  # fit M0 + h B + h^2 K
    Vinv = np.linalg.inv(np.stack([np.ones(3), h, h ** 2], 1))
    K = np.tensordot(Vinv[2], V, axes=1)
    wk, vk = np.linalg.eigh(0.5 * (K + K.T))
    print("K smallest eigenvalues (N/mm):", np.round(wk[:5], 5))
    for j in range(2):
        v = vk[:, j]
        top = np.argsort(-np.abs(v))[:5]
        print(f"  mode {j}: " + ", ".join(f"n{ids[i]//2}(c{ids[i]//2//13},r{ids[i]//2%13}){'xy'[ids[i]%2]}:{v[i]:+.2f}"
                                          for i in top))

    # the first Newton correction of the next step, and the residual it answers (A dv = -G)
    saved = {k: v.copy() for k, v in vars(s).items() if isinstance(v, np.ndarray)}
    hstep = 2 * dt / 3 if m.params.integrator == "bdf2" else dt
    Af = mats(hstep)
    for k, v in saved.items():
        getattr(s, k)[...] = v
    s.par[0, P_NEWTON] = 1
    v0 = s.v[0].copy()
    sim.run(1, dt, start_step=n, raise_on_failure=False)
    dv = (s.v[0] - v0).reshape(-1)
    r = Af @ dv[free]
    print(f"first correction |dv| max {np.abs(dv).max():.1f} mm/s; h|dv| {hstep*np.abs(dv).max():.3f} mm")
    top = np.argsort(-np.abs(dv[free]))[:4]
    print("  largest dv:", ", ".join(f"n{ids[i]//2}{'xy'[ids[i]%2]} {dv[free][i]:+.0f}" for i in top))
    top = np.argsort(-np.abs(r))[:4]
    print("  largest residual -G = A dv:", ", ".join(f"n{ids[i]//2}{'xy'[ids[i]%2]} {r[i]:+.2e}" for i in top))
    wa = np.linalg.eigvalsh(0.5 * (Af + Af.T))
    q = dv[free] @ Af @ dv[free] / (dv[free] @ dv[free])
    print(f"  A(h) eigen range {wa[0]:.3e} .. {wa[-1]:.3e}; Rayleigh quotient of dv {q:.3e}")


if __name__ == "__main__":
    main()
