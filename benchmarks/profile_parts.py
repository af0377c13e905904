"""Cost of each part of the implicit step, in µs per call: `python benchmarks/profile_parts.py`.

Runs [aka] for 200 ms, then calls each Taichi function of the step `reps` times inside one
kernel launch (so launch overhead is negligible) on that state.  Not run by CI.
"""
import importlib
import time

import taichi as ti

import tongue_ti
from tongue_ti.model.control import Timing, parse_sequence, resolve_targets, sequence_schedule
from tongue_ti.kernels.packs import NDF, NDI
from tongue_ti.kernels.band import band_factor
from tongue_ti.kernels.layout import P_ALPHA, P_BETA, P_KFLOOR, W_P, W_Q, W_Z
from tongue_ti.kernels.packs import Coef
from tongue_ti.kernels.solver import apply_operator, band_assemble, precondition
from tongue_ti.kernels.system import total_force, update_state

simulate_module = importlib.import_module("tongue_ti.engine.simulate")
NAMES = ["apply_operator", "precondition", "update_state", "total_force", "band_assemble+factor",
         "band_factor alone", "Woodbury set-up (first precondition)"]


@ti.kernel
def profile(x: NDF, v: NDF, E: NDF, lin: NDF, w: NDF, X: NDF, quads: NDI, khat: NDF,
            grad0: NDF, mass: NDF, free: NDF, floor_y: NDF, f_ext: NDF, fib_start: NDI,
            pt_node: NDI, pt_xy: NDF, fib_muscle: NDI, fib_scale: NDF, fib_share: NDF,
            elem_muscle: NDF, con_node: NDI, palate: NDF, n_contact: ti.i32, lam_t: NDF,
            lam_v: NDF, par: NDF, mpar: NDF, seg: NDF, fstate: NDF, mforce: NDF, cstate: NDF,
            pen: NDF, chol: NDF, fib_long: NDI, seg_long: NDI, slot_fib: NDI, slot_seg: NDI,
            ut: NDF, wb: NDF, sfac: NDF, t: ti.f64, dt: ti.f64, what: ti.i32,
            reps: ti.i32) -> ti.f64:
    acc = 0.0
    for _ in range(1):
        b = 0
        a = Coef(1.0 + dt * par[b, P_ALPHA], dt * par[b, P_BETA] + dt * dt, dt * dt, dt * dt,
                 dt, dt * dt, dt)
        for r in range(reps):
            if what == 0:
                apply_operator(w, W_Q, W_P, x, quads, khat, E, lin, mass, free, floor_y,
                               fib_start, pt_node, seg, fstate, con_node, n_contact, cstate,
                               par[b, P_KFLOOR], b, a)
            elif what == 1:
                acc += precondition(w, W_Z, chol, ut, wb, sfac, 1, b, False, 0)
            elif what == 2:
                update_state(x, v, E, fib_start, pt_node, pt_xy, fib_muscle, fib_scale,
                             fib_share, elem_muscle, con_node, palate, n_contact, lam_t, lam_v,
                             par, mpar, seg, fstate, mforce, cstate, pen, b, t, 1, 0.0)
            elif what == 3:
                total_force(w, x, v, X, quads, khat, grad0, E, lin, mass, floor_y, f_ext,
                            fib_start, pt_node, seg, fstate, con_node, n_contact, cstate, par, b, True,
                            0, 0.0)
            elif what == 4:
                acc += band_assemble(chol, x, quads, khat, E, lin, mass, free, floor_y,
                                     fib_start, pt_node, seg, fstate, con_node, n_contact,
                                     cstate, par[b, P_KFLOOR], b, a, fib_long, seg_long,
                                     slot_fib, slot_seg, ut, wb, sfac)
            elif what == 5:
                acc += band_factor(chol, free, b)
            elif what == 6:
                acc += precondition(w, W_Z, chol, ut, wb, sfac, 1, b, False, 1)
    return acc


def main():
    tongue_ti.init("cpu")
    model = tongue_ti.TongueModel.default()
    dt = model.params.dt_s
    table = resolve_targets(None, model.muscles.rest_lambda_mm())
    knots, lam = sequence_schedule(parse_sequence("aka", None), table, Timing())
    sim = simulate_module.Simulator(model, 1, palate=True, n_records=1)
    sim.set_schedule(0, knots, lam)
    sim.set_positions(0, tongue_ti.equilibrium("a").nodes_mm)
    sim.state.run(0, 400, dt, rec_every=1 << 30)
    s, mesh, mu, c = sim.state, sim.state.mesh, sim.state.muscles, sim.state.contact
    args = (s.x, s.v, s.E, s.lin, s.w, mesh.X, mesh.quads, mesh.khat, mesh.grad0, mesh.mass,
            mesh.free, mesh.floor_y, s.f_ext, mu.fib_start, mu.pt_node, mu.pt_xy, mu.fib_muscle,
            mu.fib_scale, mu.fib_share, mu.elem_muscle, c.con_node, c.palate, int(c.n_contact),
            s.lam_t, s.lam_v, s.par, s.mpar, s.seg, s.fstate, s.mforce, s.cstate, s.pen, s.chol,
            s.fib_long, s.seg_long, s.slot_fib, s.slot_seg, s.ut, s.wb, s.sfac, 400 * dt, dt)
    for what, name in enumerate(NAMES):
        profile(*args, what, 1)  # compile / warm up
        if what >= 5:  # a valid factor to work on again
            profile(*args, 4, 1)
        reps = 2000 if what < 4 or what == 6 else 200
        t0 = time.perf_counter()
        profile(*args, what, reps)
        print(f"{name:22s} {(time.perf_counter() - t0) / reps * 1e6:7.1f} µs")
    print(f"Woodbury slots: {len(s.slot_fib)}")


if __name__ == "__main__":
    main()
