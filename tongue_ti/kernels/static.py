"""Static solve on any quad mesh (used by tongue_ti.fem.static_solve)."""
from __future__ import annotations

import numpy as np

from . import step
from .fe import ROT_COS, ROT_LINEAR
from .problem import prepare_mesh
from .state import ContactArrays, MuscleArrays, pack


def solve_static(nodes_mm, quads, E_pa, nu, thickness_mm, fixed_nodes, forces_n, formulation,
                 *, tol=1e-10, max_iter=None, integration="selective", floor_nodes=(),
                 k_floor=0.0, max_newton=50):
    mesh = prepare_mesh(nodes_mm, quads, nu, thickness_mm, fixed_nodes=fixed_nodes,
                        floor_nodes=floor_nodes, integration=integration)
    n, n_el = mesh.n_nodes, mesh.n_elements
    x = mesh.X[None].copy()
    E = np.asarray(E_pa, float).reshape(1, n_el).copy()
    rot = np.zeros((1, n_el, ROT_LINEAR))  # the linearisation only: no damping, no barriers
    rot[..., ROT_COS] = 1.0
    work = np.zeros((1, 6, n, 2))
    du = np.zeros((1, n, 2))
    stats = np.zeros((1, 3))
    f = np.asarray(forces_n, float).reshape(1, n, 2).copy()
    corot = int(formulation == "corotational")
    max_cg = int(max_iter) if max_iter is not None else 20 * 2 * n + 100
    mus, con = MuscleArrays.none(n_el), ContactArrays.none()
    # no fibres and no contact nodes: one row each, as wide as the kernel's columns
    seg = np.zeros((1, 1, step.SEG_INV_LENGTH + 1))
    fstate = np.zeros((1, 1, step.FS_PSI + 1))
    cstate = np.zeros((1, 1, step.C_WIDTH))
    step.static_newton(pack("mesh", mesh), x, E, rot, f, work, du, mus.fib_start, mus.pt_node, seg,
                     fstate, con.con_node, cstate, stats, np.zeros((1, 1, 2)), np.zeros((1, 1, 2 * n)),
                     np.zeros((1, 2, 2 * n)), np.zeros((1, 1, 5)), corot, float(k_floor),
                     float(tol) if corot else 0.0, float(tol), int(max_newton) if corot else 2,
                     max_cg)
    info = {"newton_iterations": int(stats[0, step.S_STEPS]),
            "cg_iterations": int(stats[0, step.S_CG]),
            "relative_residual": float(stats[0, step.S_WORST_CG])}
    if not np.all(np.isfinite(x)):
        raise FloatingPointError("static solve produced non-finite displacements")
    return x[0] - mesh.X, info
