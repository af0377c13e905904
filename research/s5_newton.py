"""S5: replay the step that blows up with 1..N Newton iterations and show each iterate.

    PYTHONPATH=. python docs/research/s5_newton.py VARIANT SEQ FAIL_MS
"""
import sys; sys.path.insert(0, "docs/research")
import numpy as np, tongue_ti
from tongue_ti.simulate import Simulator, equilibria
from tongue_ti.control import parse_sequence, resolve_targets, sequence_schedule, Timing
from tongue_ti.geometry import quad_signed_areas_mm2
from tongue_ti.kernels.step import P_NEWTON
from s5 import variant, load_targets

tongue_ti.init("cpu")
name, seqname, fail_ms = sys.argv[1], sys.argv[2], float(sys.argv[3])
m = variant(name)
seq = parse_sequence(seqname)
import os
from s5 import load_targets
table = resolve_targets(load_targets(os.environ.get("TARGETS")), m.muscles.rest_lambda_mm())
PAL = os.environ.get("PALATE", "1") != "0"
knots, lam = sequence_schedule(seq, table, Timing())
eq = equilibria([lam[0]], palate=PAL, model=m, names=[seq.v1])[0]
sim = Simulator(m, batch=1, palate=PAL, n_records=1)
sim.set_schedule(0, knots, lam)
sim.set_positions(0, eq.nodes_mm)
dt = m.params.dt_s
me = m.mesh
qa0 = quad_signed_areas_mm2(me.nodes, me.quads)
nfail = int(round(fail_ms * 1e-3 / dt))
sim.run(nfail - 1, dt, raise_on_failure=False)
s = sim.state
saved = {k: v.copy() for k, v in vars(s).items() if isinstance(v, np.ndarray)}
x0 = s.x[0].copy()
print("state before:", "GGp STY IL", s.mforce[0, [0, 3, 5]].round(3), "pen max", s.pen[0].max().round(4))
for it in range(1, 12):
    for k, v in saved.items():
        getattr(s, k)[...] = v
    s.par[0, P_NEWTON] = it
    sim.run(1, dt, start_step=nfail - 1, raise_on_failure=False)
    x = s.x[0]
    d = np.linalg.norm(x - x0, axis=1)
    n = int(np.argmax(d))
    ra = quad_signed_areas_mm2(x, me.quads) / qa0
    e = int(np.argmin(ra))
    print(f"newton {it:2d}: max move {d[n]:.4f} mm at n{n}(c{n//13},r{n%13}) minA {ra[e]:.3f}@e{e}(c{e//12},r{e%12}) "
          f"F GGp {s.mforce[0,0]:.2f} GGa {s.mforce[0,1]:.2f} HG {s.mforce[0,2]:.2f} STY {s.mforce[0,3]:.2f} "
          f"IL {s.mforce[0,5]:.2f} SL {s.mforce[0,4]:.2f} V {s.mforce[0,6]:.2f} pen {s.pen[0].max():.4f} "
          f"unconv {int(s.stats[0,7] - saved['stats'][0,7])}", flush=True)

# detail of the first iterate: fibre tensions and the fastest nodes
from tongue_ti.muscles import MUSCLES
for k, v in saved.items():
    getattr(s, k)[...] = v
T_before = s.fstate[0, :, 0].copy()
s.par[0, P_NEWTON] = 1
sim.run(1, dt, start_step=nfail - 1, raise_on_failure=False)
for f, fib in enumerate(m.muscles.fibres):
    if abs(s.fstate[0, f, 0] - T_before[f]) > 0.05:
        ends = [(int(n) // 13, int(n) % 13) for n in fib.nodes if n >= 0]
        print(f"fibre {f} {fib.muscle} {ends[0]}..{ends[-1]}: T {T_before[f]:.3f} -> {s.fstate[0, f, 0]:.3f}")
d = np.linalg.norm(s.x[0] - x0, axis=1)
for n in np.argsort(d)[::-1][:8]:
    print(f"  n{n}(c{n//13},r{n%13}) moved {d[n]:.3f} mm, v before {np.linalg.norm(saved['v'][0, n]):.0f} mm/s")
