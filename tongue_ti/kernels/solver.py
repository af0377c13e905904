"""The linear solver of the implicit step: the matrix-free operator
a·(M, K_t, K_floor, K_muscle, C_muscle, K_contact, C_contact) (coefficients packs.Coef, columns
layout.A_*), its diagonal, the banded Cholesky + Woodbury preconditioner's assembly and
application, and preconditioned conjugate gradients.
"""
import taichi as ti

from .band import band_add_block, band_add_tissue, band_clear, band_factor, band_precondition
from .contact import add_contact_operator
from .fe import add_stiffness_action, add_stiffness_diagonal
from .layout import (A_CONTACT_C, A_CONTACT_K, A_FLOOR, A_MASS, A_MUSCLE_C, A_MUSCLE_K, A_TISSUE,
                     C_DFDP, C_DFDV, C_KT, C_KX, C_KY, FS_DT_DL, FS_DT_DV,
                     FS_T, SEG_INV_LENGTH, SEG_TX, SEG_TY, W_DIAG, W_F, W_P,
                     W_Q, W_R, W_Z)
from .muscles import add_muscle_operator, band_add_muscles, fibre_gradient
from .system import floor_active


@ti.func
def slot_dot(w: ti.template(), b, s1, s2):
    acc = 0.0
    for n in range(w.shape[2]):
        acc += w[b, s1, n, 0] * w[b, s2, n, 0] + w[b, s1, n, 1] * w[b, s2, n, 1]
    return acc


@ti.func
def band_assemble(chol: ti.template(), x: ti.template(), quads: ti.template(),
                  khat: ti.template(), E: ti.template(), lin: ti.template(),
                  mass: ti.template(), free: ti.template(), support: ti.template(),
                  fib_start: ti.template(), pt_node: ti.template(), seg: ti.template(),
                  fstate: ti.template(), con_node: ti.template(), n_contact,
                  cstate: ti.template(), k_floor, b, a, fib_long: ti.template(),
                  seg_long: ti.template(), slot_fib: ti.template(), slot_seg: ti.template(),
                  ut: ti.template(), wb: ti.template(), sfac: ti.template()):
    """The preconditioner of the operator of apply_operator: chol[b] = Cholesky factor of its
    banded part, plus the Woodbury terms of the long fibres in ut (band.py), whose set-up
    the next preconditioner application does (``setup``).  Returns 1 on success, 0 if a pivot
    was not positive."""
    band_clear(chol, b)
    for n in range(x.shape[1]):
        for k in ti.static(range(2)):
            chol[b, 2 * n + k, 0] = a[A_MASS] * mass[n] * free[n, k]
        if floor_active(x, support, b, n):
            chol[b, 2 * n + 1, 0] = chol[b, 2 * n + 1, 0] + a[A_FLOOR] * k_floor * free[n, 1]
    band_add_tissue(chol, quads, khat, E, lin, free, b, a[A_TISSUE])
    band_add_muscles(chol, fib_start, pt_node, fib_long, seg_long, seg, fstate, free, b,
                     a[A_MUSCLE_K], a[A_MUSCLE_C])
    for d in range(n_contact):
        k = a[A_CONTACT_K] * cstate[b, d, C_DFDP] + a[A_CONTACT_C] * cstate[b, d, C_DFDV]
        kt = a[A_CONTACT_K] * cstate[b, d, C_KT]
        if k != 0.0 or kt != 0.0:
            n = con_node[d]
            kx = cstate[b, d, C_KX]
            ky = cstate[b, d, C_KY]
            kd = k - kt
            band_add_block(chol, b, n, n, kd * kx * kx + kt, kd * kx * ky, kd * kx * ky,
                           kd * ky * ky + kt, free[n, 0], free[n, 1], free[n, 0], free[n, 1])
    ok = band_factor(chol, free, b)
    for i in range(slot_fib.shape[0]):
        for k in range(ut.shape[2]):
            ut[b, i, k] = 0.0
        f = slot_fib[i]
        j = slot_seg[i]
        if f >= 0 and j < 0:  # dT/dl·g gᵀ of a long fibre: ũ = √k·g
            k_gg = a[A_MUSCLE_K] * fstate[b, f, FS_DT_DL] + a[A_MUSCLE_C] * fstate[b, f, FS_DT_DV]
            if k_gg > 0.0:
                sk = ti.sqrt(k_gg)
                first = fib_start[f]
                last = fib_start[f + 1] - 1
                for jj in range(first, last + 1):
                    n = pt_node[jj]
                    if n >= 0:
                        g = fibre_gradient(seg, b, jj, first, last)
                        ut[b, i, 2 * n] = ut[b, i, 2 * n] + sk * g[0] * free[n, 0]
                        ut[b, i, 2 * n + 1] = ut[b, i, 2 * n + 1] + sk * g[1] * free[n, 1]
        elif j >= 0:  # geometric T/L·(I − t tᵀ) of a wide segment = h·ν νᵀ on (e_n0 − e_n1)
            h = a[A_MUSCLE_K] * fstate[b, f, FS_T] * seg[b, j, SEG_INV_LENGTH]
            if h > 0.0:
                sh = ti.sqrt(h)
                nx = -seg[b, j, SEG_TY]
                ny = seg[b, j, SEG_TX]
                n0 = pt_node[j]
                n1 = pt_node[j + 1]
                ut[b, i, 2 * n0] = sh * nx * free[n0, 0]
                ut[b, i, 2 * n0 + 1] = sh * ny * free[n0, 1]
                ut[b, i, 2 * n1] = -sh * nx * free[n1, 0]
                ut[b, i, 2 * n1 + 1] = -sh * ny * free[n1, 1]
    return ok


@ti.func
def apply_operator(w: ti.template(), yslot, pslot, x: ti.template(), quads: ti.template(),
                   khat: ti.template(), E: ti.template(), lin: ti.template(),
                   mass: ti.template(), free: ti.template(), support: ti.template(),
                   fib_start: ti.template(), pt_node: ti.template(), seg: ti.template(),
                   fstate: ti.template(), con_node: ti.template(), n_contact,
                   cstate: ti.template(), k_floor, b, a):
    """w[b, yslot] = (a_m M + a_kt K_t + a_floor K_floor + a_mk K_m + a_mc C_m + a_ck K_c
    + a_cc C_c) w[b, pslot], zero on fixed DOFs."""
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            w[b, yslot, n, k] = a[A_MASS] * mass[n] * w[b, pslot, n, k]
        if floor_active(x, support, b, n):
            w[b, yslot, n, 1] = w[b, yslot, n, 1] + a[A_FLOOR] * k_floor * w[b, pslot, n, 1]
    add_stiffness_action(w, yslot, w, pslot, quads, khat, E, lin, b, a[A_TISSUE])
    add_muscle_operator(w, yslot, pslot, fib_start, pt_node, seg, fstate, b, a[A_MUSCLE_K],
                        a[A_MUSCLE_C], False)
    add_contact_operator(w, yslot, pslot, con_node, n_contact, cstate, b, a[A_CONTACT_K],
                         a[A_CONTACT_C], False)
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            w[b, yslot, n, k] = w[b, yslot, n, k] * free[n, k]


@ti.func
def operator_diagonal(w: ti.template(), x: ti.template(), quads: ti.template(),
                      khat: ti.template(), E: ti.template(), lin: ti.template(),
                      mass: ti.template(), free: ti.template(), support: ti.template(),
                      fib_start: ti.template(), pt_node: ti.template(), seg: ti.template(),
                      fstate: ti.template(), con_node: ti.template(), n_contact,
                      cstate: ti.template(), k_floor, b, a):
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            w[b, W_DIAG, n, k] = a[A_MASS] * mass[n]
        if floor_active(x, support, b, n):
            w[b, W_DIAG, n, 1] = w[b, W_DIAG, n, 1] + a[A_FLOOR] * k_floor
    add_stiffness_diagonal(w, W_DIAG, quads, khat, E, lin, b, a[A_TISSUE])
    add_muscle_operator(w, W_DIAG, W_DIAG, fib_start, pt_node, seg, fstate, b, a[A_MUSCLE_K],
                        a[A_MUSCLE_C], True)
    add_contact_operator(w, W_DIAG, W_DIAG, con_node, n_contact, cstate, b, a[A_CONTACT_K],
                         a[A_CONTACT_C], True)
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            if free[n, k] == 0.0:
                w[b, W_DIAG, n, k] = 1.0


@ti.func
def pcg(w: ti.template(), sol: ti.template(), v: ti.template(), x: ti.template(),
        quads: ti.template(), khat: ti.template(), E: ti.template(), lin: ti.template(),
        mass: ti.template(), free: ti.template(), support: ti.template(),
        fib_start: ti.template(), pt_node: ti.template(), seg: ti.template(),
        fstate: ti.template(), con_node: ti.template(), n_contact, cstate: ti.template(),
        k_floor, b, a, tol, max_iter, chol: ti.template(), ut: ti.template(),
        wb: ti.template(), sfac: ti.template(), use_band, warm, early_tol,
        jacobi: ti.template(), setup):
    """Preconditioned CG for A·sol[b] = w[b, W_F] on the free DOFs, from sol[b] when ``warm``
    (else from zero).  With ``early_tol`` > 0, a first preconditioned residual z = P⁻¹r with
    max|z| < early_tol is returned as the solution (chorded = 1) without iterating;
    stops when ‖r‖ ≤ tol·‖rhs‖.  The preconditioner is the banded Cholesky factor in ``chol``
    when ``use_band`` (factored by the caller), else the Jacobi diagonal; ``setup``: the
    factor is new (its Woodbury part is set up at the first preconditioner application).
    Returns (iterations, ‖r‖/‖rhs‖, chorded, setup still pending)."""
    if ti.static(jacobi):  # the Jacobi path is compiled only into the kernels that use it
        if use_band == 0:
            operator_diagonal(w, x, quads, khat, E, lin, mass, free, support, fib_start,
                              pt_node, seg, fstate, con_node, n_contact, cstate, k_floor, b, a)
    # one operator call site (keeps the kernel small) serves two passes, by mode:
    # 3 the residual r = f − A·sol of a warm start, 2 the CG iterations; mode 1 sets up the
    # right-hand side and goes on to 3 or 2
    mode = 1
    rhs2 = 0.0
    rr = 0.0
    thresh = 0.0
    first = 1
    chorded = 0
    rz = 0.0
    it = 0
    while True:
        if mode == 1:
            for n in range(w.shape[2]):
                for k in ti.static(range(2)):
                    fk = w[b, W_F, n, k] * free[n, k]
                    rhs2 += fk * fk
                    w[b, W_R, n, k] = fk
                    if warm != 0:
                        sol[b, n, k] = sol[b, n, k] * free[n, k]
                    else:
                        sol[b, n, k] = 0.0
                    w[b, W_P, n, k] = sol[b, n, k]
            rr = rhs2
            thresh = tol * tol * rhs2
            mode = 2
            if warm != 0:
                mode = 3
        if mode == 2:
            if not (it < max_iter and rr > thresh and rr > 0.0):
                break
            rz_new = precondition(w, W_Z, chol, ut, wb, sfac, use_band, b, jacobi, setup)
            setup = 0
            if first != 0 and early_tol > 0.0:
                zmax = 0.0
                for n in range(w.shape[2]):
                    for k in ti.static(range(2)):
                        zmax = ti.max(zmax, ti.abs(w[b, W_Z, n, k]))
                if zmax < early_tol:
                    for n in range(w.shape[2]):
                        for k in ti.static(range(2)):
                            sol[b, n, k] = w[b, W_Z, n, k]
                    chorded = 1
                    rr = 0.0
                    break
            beta = 0.0
            if first == 0:
                beta = rz_new / rz
            first = 0
            rz = rz_new
            for n in range(w.shape[2]):
                for k in ti.static(range(2)):
                    w[b, W_P, n, k] = w[b, W_Z, n, k] + beta * w[b, W_P, n, k]
        apply_operator(w, W_Q, W_P, x, quads, khat, E, lin, mass, free, support, fib_start,
                       pt_node, seg, fstate, con_node, n_contact, cstate, k_floor, b, a)
        if mode == 3:
            rr = 0.0
            for n in range(w.shape[2]):
                for k in ti.static(range(2)):
                    r = w[b, W_R, n, k] - w[b, W_Q, n, k]
                    w[b, W_R, n, k] = r
                    rr += r * r
            mode = 2
        else:
            alpha = rz / slot_dot(w, b, W_P, W_Q)
            rr = 0.0
            for n in range(w.shape[2]):
                for k in ti.static(range(2)):
                    sol[b, n, k] = sol[b, n, k] + alpha * w[b, W_P, n, k]
                    r = w[b, W_R, n, k] - alpha * w[b, W_Q, n, k]
                    w[b, W_R, n, k] = r
                    rr += r * r
            it += 1
    rel = 0.0
    if rhs2 > 0.0:
        rel = ti.sqrt(rr / rhs2)
    return it, rel, chorded, setup


@ti.func
def precondition(w: ti.template(), zslot, chol: ti.template(), ut: ti.template(),
                 wb: ti.template(), sfac: ti.template(), use_band, b, jacobi: ti.template(),
                 setup):
    """w[b, zslot] = P⁻¹ w[b, W_R]; returns r·z.  The band solve runs on the flat scratch
    row wb[b, m] (interleaved DOFs, cheaper to index than the (node, axis) slots); ``setup``:
    first set up the Woodbury part of a new factor (band_precondition)."""
    if use_band != 0:
        m = ut.shape[1]
        for n in range(w.shape[2]):
            for k in ti.static(range(2)):
                wb[b, m, 2 * n + k] = w[b, W_R, n, k]
        band_precondition(chol, ut, wb, sfac, b, setup)
        for n in range(w.shape[2]):
            for k in ti.static(range(2)):
                w[b, zslot, n, k] = wb[b, m, 2 * n + k]
    elif ti.static(jacobi):
        for n in range(w.shape[2]):
            for k in ti.static(range(2)):
                w[b, zslot, n, k] = w[b, W_R, n, k] / w[b, W_DIAG, n, k]
    return slot_dot(w, b, W_R, zslot)
