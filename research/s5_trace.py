"""S5: trace a VCV step by step up to the failure (mouth-floor element at the tubercle).

    PYTHONPATH=. python docs/research/s5_trace.py VARIANT SEQ [t_from_ms] [targets.json]
"""
import sys; sys.path.insert(0, "docs/research")
import numpy as np, tongue_ti
from tongue_ti.simulate import Simulator, equilibria
from tongue_ti.control import parse_sequence, resolve_targets, sequence_schedule, Timing
from tongue_ti.geometry import quad_signed_areas_mm2
from s5 import variant, load_targets

tongue_ti.init("cpu")
name, seqname = sys.argv[1], sys.argv[2]
t_from = float(sys.argv[3]) if len(sys.argv) > 3 else 150.0
T_DENSE = float(sys.argv[5]) if len(sys.argv) > 5 else 1e9
m = variant(name)
tg = load_targets(sys.argv[4]) if len(sys.argv) > 4 and sys.argv[4] != "-" else None
seq = parse_sequence(seqname)
table = resolve_targets(tg, m.muscles.rest_lambda_mm())
knots, lam = sequence_schedule(seq, table, Timing())
import os
PAL = os.environ.get("PALATE", "1") != "0"
eq = equilibria([lam[0]], palate=PAL, model=m, names=[seq.v1])[0]
sim = Simulator(m, batch=1, palate=PAL, n_records=1)
sim.set_schedule(0, knots, lam)
sim.set_positions(0, eq.nodes_mm)
dt = m.params.dt_s
n0 = int(round(t_from * 1e-3 / dt))
sim.run(n0, dt, raise_on_failure=False)
me = m.mesh
qa0 = quad_signed_areas_mm2(me.nodes, me.quads)
watch = [me.node_id(c, r) for c, r in ((0, 1), (0, 2), (1, 0), (1, 1), (1, 2), (2, 1))]
step = n0
x_prev = sim.state.x[0].copy()
while step < int(round(0.46 / dt)):
    sim.run(1, dt, start_step=step, raise_on_failure=False)
    step += 1
    x = sim.state.x[0]
    ra = quad_signed_areas_mm2(x, me.quads) / qa0
    e = int(np.argmin(ra))
    F = sim.state.mforce[0]
    v = np.linalg.norm(sim.state.v[0], axis=1)
    nv = int(np.argmax(v))
    if step % 4 == 0 or step*dt*1e3 > T_DENSE or ra[e] < 0.5 or sim.state.status[0, 0] != 0:
        print(f"t={step*dt*1e3:6.1f} minA {ra[e]:.3f}@e{e}(c{e//12},r{e%12}) col0 r0-4 "
              f"{np.round(ra[:5],2).tolist()} | vmax {v[nv]:.0f} at n{nv}(c{nv//13},r{nv%13}) | "
              f"GGp {F[0]:.2f} GGa {F[1]:.2f} HG {F[2]:.2f} STY {F[3]:.2f} IL {F[5]:.2f} | "
              + " ".join(f"n{w}:{np.round(x[w]-me.nodes[w],2).tolist()}" for w in watch[:4]), flush=True)
    st = sim.state.stats[0]
    if step*dt*1e3 > T_DENSE:
        print(f"      stats: newton {int(st[4])} cg {int(st[1])} worst_rel {st[2]:.2e} max_it {int(st[3])} "
              f"factor {int(st[5])} chord {int(st[6])} unconv {int(st[7])} | inverted elements "
              f"{int((ra <= 0).sum())}", flush=True)
    if step*dt*1e3 > T_DENSE:
        T = sim.state.fstate[0, :, 0]
        print("      fibres>0.3N: " + " ".join(f"{f}:{m.muscles.fibres[f].muscle}:{T[f]:.2f}" for f in range(len(T)) if T[f] > 0.3)
              + f" | pen {sim.state.pen[0].max():.4f} | v n153 {np.round(sim.state.v[0,153]).tolist()} n154 {np.round(sim.state.v[0,154]).tolist()}", flush=True)
    if sim.state.status[0, 0] != 0:
        print(sim.failures(dt)); break
