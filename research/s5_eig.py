"""S5: smallest eigenvalues of the implicit step's Jacobian A (and of the stiffness part) at the
state one step before the blow-up.

    PYTHONPATH=. python docs/research/s5_eig.py VARIANT SEQ T_MS
"""
import sys; sys.path.insert(0, "docs/research")
import numpy as np, tongue_ti
from tongue_ti.simulate import Simulator, equilibria
from tongue_ti.control import parse_sequence, resolve_targets, sequence_schedule, Timing
from tongue_ti.kernels import step as st
from s5 import variant

tongue_ti.init("cpu")
name, seqname, t_ms = sys.argv[1], sys.argv[2], float(sys.argv[3])
m = variant(name)
seq = parse_sequence(seqname)
knots, lam = sequence_schedule(seq, resolve_targets(None, m.muscles.rest_lambda_mm()), Timing())
eq = equilibria([lam[0]], palate=True, model=m, names=[seq.v1])[0]
sim = Simulator(m, batch=1, palate=True, n_records=1)
sim.set_schedule(0, knots, lam)
sim.set_positions(0, eq.nodes_mm)
dt = m.params.dt_s
n = int(round(t_ms * 1e-3 / dt))
sim.run(n, dt, raise_on_failure=False)
s, mesh, mu, c = sim.state, sim.state.mesh, sim.state.muscles, sim.state.contact
N = 2 * mesh.n_nodes


def mats(dtx):
    A, P = np.zeros((N, N)), np.zeros((N, N))
    st.system_matrices(
        s.x, s.v, s.E, s.rot, s.w, mesh.X, mesh.quads, mesh.khat, mesh.grad0, mesh.mass,
        mesh.free, mesh.floor_y, s.f_ext, mu.fib_start, mu.pt_node, mu.pt_xy, mu.fib_muscle,
        mu.fib_scale, mu.fib_share, mu.elem_muscle, c.con_node, c.palate, int(c.n_contact),
        s.lam_t, s.lam_v, s.par, s.mpar, s.seg, s.fstate, s.mforce, s.cstate, s.pen, s.chol,
        s.fib_long, s.seg_long, s.slot_fib, s.slot_seg, s.ut, s.wb, s.sfac, t_ms * 1e-3, dtx, A, P)
    return A


free = mesh.free.reshape(-1) > 0
A1 = mats(dt)[np.ix_(free, free)]
A2 = mats(dt / 2)[np.ix_(free, free)]
# A(h) = M(1 + h α) + h·C_v + h² K (C_v the velocity terms: β K + reflex); two h give h² K + ...
w1 = np.linalg.eigvalsh(0.5 * (A1 + A1.T))
print(f"t={t_ms} ms status {s.status[0].tolist()} forces {np.round(s.mforce[0], 2).tolist()}")
print("A(dt) smallest eigenvalues:", np.round(w1[:4], 6), " largest", round(w1[-1], 3))
# stiffness-like part: solve A(h)=M a + h b + h² K for K from three h
A3 = mats(dt / 4)[np.ix_(free, free)]
h = np.array([dt, dt / 2, dt / 4])
V = np.stack([A1, A2, A3])  # fit M0 + h B + h^2 K
Vinv = np.linalg.inv(np.stack([np.ones(3), h, h ** 2], 1))
K = np.tensordot(Vinv[2], V, axes=1)
wk, vk = np.linalg.eigh(0.5 * (K + K.T))
print("K smallest eigenvalues (N/mm):", np.round(wk[:5], 5))
ids = np.nonzero(free)[0]
for j in range(2):
    v = vk[:, j]
    top = np.argsort(-np.abs(v))[:5]
    print(f"  mode {j}: " + ", ".join(f"n{ids[i]//2}(c{ids[i]//2//13},r{ids[i]//2%13}){'xy'[ids[i]%2]}:{v[i]:+.2f}" for i in top))

# the first Newton correction of the next step, and the residual it answers (A dv = -G)
from tongue_ti.kernels.step import P_NEWTON
saved = {k: v.copy() for k, v in vars(s).items() if isinstance(v, np.ndarray)}
h = 2 * dt / 3 if m.params.integrator == "bdf2" else dt
Ah = mats(h)
for k, v in saved.items():
    getattr(s, k)[...] = v
s.par[0, P_NEWTON] = 1
v0 = s.v[0].copy()
sim.run(1, dt, start_step=n, raise_on_failure=False)
dv = (s.v[0] - v0).reshape(-1)
Af = Ah[np.ix_(free, free)]
r = Af @ dv[free]
print(f"first correction |dv| max {np.abs(dv).max():.1f} mm/s; h|dv| {h*np.abs(dv).max():.3f} mm")
top = np.argsort(-np.abs(dv[free]))[:4]
print("  largest dv:", ", ".join(f"n{ids[i]//2}{'xy'[ids[i]%2]} {dv[free][i]:+.0f}" for i in top))
top = np.argsort(-np.abs(r))[:4]
print("  largest residual -G = A dv:", ", ".join(f"n{ids[i]//2}{'xy'[ids[i]%2]} {r[i]:+.2e}" for i in top))
wa = np.linalg.eigvalsh(0.5 * (Af + Af.T))
q = dv[free] @ Af @ dv[free] / (dv[free] @ dv[free])
print(f"  A(h) eigen range {wa[0]:.3e} .. {wa[-1]:.3e}; Rayleigh quotient of dv {q:.3e}")
