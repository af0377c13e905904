"""S5: which term makes the implicit step's Jacobian A(h) nearly singular before a blow-up?
Smallest eigenvalues of A against the smallest nodal mass, with the muscles as they are and
with every muscle silenced (their tangent removed), and where the softest mode lives.

    PYTHONPATH=. python docs/research/s5_eig2.py VARIANT SEQ T_MS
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
sim.run(int(round(t_ms * 1e-3 / dt)), dt, raise_on_failure=False)
s, mesh, mu, c = sim.state, sim.state.mesh, sim.state.muscles, sim.state.contact
N = 2 * mesh.n_nodes
free = mesh.free.reshape(-1) > 0
ids = np.nonzero(free)[0]


def mats(h):
    A, P = np.zeros((N, N)), np.zeros((N, N))
    st.system_matrices(
        s.x, s.v, s.E, s.rot, s.w, mesh.X, mesh.quads, mesh.khat, mesh.grad0, mesh.mass,
        mesh.free, mesh.floor_y, s.f_ext, mu.fib_start, mu.pt_node, mu.pt_xy, mu.fib_muscle,
        mu.fib_scale, mu.fib_share, mu.elem_muscle, c.con_node, c.palate, int(c.n_contact),
        s.lam_t, s.lam_v, s.par, s.mpar, s.seg, s.fstate, s.mforce, s.cstate, s.pen, s.chol,
        s.fib_long, s.seg_long, s.slot_fib, s.slot_seg, s.ut, s.wb, s.sfac, t_ms * 1e-3, h, A, P)
    return A[np.ix_(free, free)]


h = 2 * dt / 3
mass = np.repeat(mesh.mass, 2)[free] * (1 + h * m.params.rayleigh_alpha_per_s)
print(f"t={t_ms} ms forces {np.round(s.mforce[0], 2).tolist()}; smallest (1+hα)·nodal mass {mass.min():.3e}")
E_saved = s.E.copy()
for label in ("as is", "muscles silenced"):
    if label == "muscles silenced":
        s.lam_v[...] = m.muscles.rest_lambda_mm() * 2.0
    A = mats(h)
    w, V = np.linalg.eigh(0.5 * (A + A.T))
    print(f"{label}: A(h) smallest eigenvalues {np.array2string(w[:3], precision=3)}; "
          f"eigenvalues below the smallest nodal mass: {(w < mass.min()).sum()}")
    v = V[:, 0]
    top = np.argsort(-np.abs(v))[:6]
    print("   softest mode: " + ", ".join(f"n{ids[i]//2}(c{ids[i]//2//13},r{ids[i]//2%13}){'xy'[ids[i]%2]}:{v[i]:+.2f}" for i in top))
    # Rayleigh quotient of the mass-normalised softest mode: < 1 means K < 0 along it
    print(f"   vᵀAv / vᵀMv = {v @ A @ v / (v @ (mass * v)):.4f}")
