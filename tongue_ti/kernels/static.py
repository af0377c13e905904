"""Static solve on any quad mesh (used by tongue_ti.model.fem.static_solve): passive equilibrium by
Newton–CG with the time step's operator and preconditioner."""

import numpy as np
import taichi as ti

from .fe import add_internal_force
from .layout import (C_WIDTH, FS_PSI, LIN_COLUMNS, LIN_COS, S_CG, S_STEPS, S_WORST_CG,
                     SEG_INV_LENGTH, SUP_FLOOR, SUP_WIDTH, W_F)
from .packs import NDF, NDI, Coef, Mesh
from .problem import prepare_mesh
from .solver import pcg
from .state import ContactArrays, MuscleArrays, pack
from .system import floor_active


@ti.kernel
def static_newton(mesh: Mesh, x: NDF, E: NDF, lin: NDF, f_ext: NDF, support: NDF, w: NDF,
                  du: NDF, fib_start: NDI, pt_node: NDI, seg: NDF, fstate: NDF, con_node: NDI,
                  cstate: NDF, stats: NDF, chol: NDF, ut: NDF, wb: NDF, sfac: NDF,
                  corotational: ti.i32, k_floor: ti.f64,
                  tol: ti.f64, cg_tol: ti.f64, max_newton: ti.i32, max_cg: ti.i32):
    """Passive static equilibrium f_int(x) + f_floor(x) = f_ext by Newton–CG (one step when
    linear).  stats[b] = (Newton iterations, total CG iterations, final relative residual)."""
    for b in range(x.shape[0]):
        total_cg = 0
        newton = 0
        res = 1.0
        fnorm = 0.0
        for n in range(x.shape[1]):
            for k in ti.static(range(2)):
                fnorm += (f_ext[b, n, k] * mesh.free[n, k]) ** 2
        fnorm = ti.sqrt(fnorm)
        while newton < max_newton:
            for n in range(x.shape[1]):
                for k in ti.static(range(2)):
                    w[b, W_F, n, k] = f_ext[b, n, k]
                if floor_active(x, support, b, n):
                    w[b, W_F, n, 1] = (w[b, W_F, n, 1]
                                       + k_floor * (support[b, n, SUP_FLOOR] - x[b, n, 1]))
            add_internal_force(w, W_F, x, mesh.X, mesh.quads, mesh.khat, mesh.grad0, E, lin, b,
                               corotational, -1.0, x, 0.0, False, 0, 0)
            r2 = 0.0
            for n in range(x.shape[1]):
                for k in ti.static(range(2)):
                    r2 += (w[b, W_F, n, k] * mesh.free[n, k]) ** 2
            res = ti.sqrt(r2) / ti.max(fnorm, 1e-300)
            if res <= tol or (newton > 0 and corotational == 0):
                break
            for n in range(x.shape[1]):
                du[b, n, 0] = 0.0
                du[b, n, 1] = 0.0
            it, rel, _, _ = pcg(w, du, x, x, mesh.quads, mesh.khat, E, lin, mesh.mass, mesh.free,
                                support, fib_start, pt_node, seg, fstate, con_node, 0, cstate,
                                k_floor, b, Coef(0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0), cg_tol, max_cg,
                                chol, ut, wb, sfac, 0, 0, 0.0, True, 0)
            total_cg += it
            for n in range(x.shape[1]):
                for k in ti.static(range(2)):
                    x[b, n, k] = x[b, n, k] + du[b, n, k] * mesh.free[n, k]
            newton += 1
        stats[b, S_STEPS] = newton
        stats[b, S_CG] = total_cg
        stats[b, S_WORST_CG] = res



def solve_static(nodes_mm, quads, E_pa, nu, thickness_mm, fixed_nodes, forces_n, formulation,
                 *, tol=1e-10, max_iter=None, integration="selective", floor_nodes=(),
                 k_floor=0.0, max_newton=50):
    mesh = prepare_mesh(nodes_mm, quads, nu, thickness_mm, fixed_nodes=fixed_nodes,
                        floor_nodes=floor_nodes, integration=integration)
    n, n_el = mesh.n_nodes, mesh.n_elements
    x = mesh.X[None].copy()
    E = np.asarray(E_pa, float).reshape(1, n_el).copy()
    lin = np.zeros((1, n_el, LIN_COLUMNS))  # the linearisation only: no damping, no barriers
    lin[..., LIN_COS] = 1.0
    work = np.zeros((1, 6, n, 2))
    du = np.zeros((1, n, 2))
    stats = np.zeros((1, 3))
    f = np.asarray(forces_n, float).reshape(1, n, 2).copy()
    corot = int(formulation == "corotational")
    max_cg = int(max_iter) if max_iter is not None else 20 * 2 * n + 100
    mus, con = MuscleArrays.none(n_el), ContactArrays.none()
    # no fibres and no contact nodes: one row each, as wide as the kernel's columns
    seg = np.zeros((1, 1, SEG_INV_LENGTH + 1))
    fstate = np.zeros((1, 1, FS_PSI + 1))
    cstate = np.zeros((1, 1, C_WIDTH))
    support = np.zeros((1, n, SUP_WIDTH))  # the floors at rest (layout.SUP_*)
    support[0, :, SUP_FLOOR] = mesh.floor_y
    static_newton(pack("mesh", mesh), x, E, lin, f, support, work, du, mus.fib_start, mus.pt_node, seg,
                  fstate, con.con_node, cstate, stats, np.zeros((1, 1, 2)),
                  np.zeros((1, 1, 2 * n)), np.zeros((1, 2, 2 * n)), np.zeros((1, 1, 5)), corot,
                  float(k_floor), float(tol) if corot else 0.0, float(tol),
                  int(max_newton) if corot else 2, max_cg)
    info = {"newton_iterations": int(stats[0, S_STEPS]),
            "cg_iterations": int(stats[0, S_CG]),
            "relative_residual": float(stats[0, S_WORST_CG])}
    if not np.all(np.isfinite(x)):
        raise FloatingPointError("static solve produced non-finite displacements")
    return x[0] - mesh.X, info
