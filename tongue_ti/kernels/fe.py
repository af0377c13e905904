"""Taichi functions of the plane-strain Q4 element: internal force, tangent action (the
one-off element set-up is NumPy, ``tongue_ti.kernels.problem.element_setup``).

Every function sees only its arguments.  Arrays are Taichi ndarrays (or NumPy arrays on the CPU)
with a leading batch index ``b`` wherever a quantity differs between simulations:

* mesh (shared): ``X`` (N, 2) rest positions mm; ``quads`` (E, 4) i32; ``khat`` (E, 8, 8)
  2×2-Gauss element stiffness for E = 1 Pa (N/mm per Pa; the shear part only under selective
  integration); ``grad0`` (E, 5, 2): rows 0–3 the shape-function gradients at the element
  centre, row 4 = (centre-point volumetric coefficient λ·t·A0 per Pa, 0); ``mass`` (N,) lumped nodal mass in N·s²/mm (= tonnes); ``free`` (N, 2)
  1.0 for a free DOF, 0.0 for a fixed one.
* state (batched): ``x`` (B, N, 2) mm; ``E`` (B, E) Young's modulus in Pa; ``lin`` (B, E, 11)
  each element's linearisation: cos/sin of its corotation, q = ∂e_v/∂x (8), U''(J)·E·k_v; the
  time step keeps a copy of those taken at the step's start in columns 11–21 (B, E, 22) for
  its Rayleigh damping matrix.  Force and vector arguments carry a slot index after
  the batch index (see ``tongue_ti.kernels.layout``).

Loops inside a ``@ti.func`` run serially for one simulation ``b``; the kernels put the batch
index in the outermost (parallel) loop, so one launch advances every simulation by many steps.
Because each simulation is owned by one thread, plain ``a[i] = a[i] + v`` accumulations are
race-free (``+=`` on a global would compile to an atomic).
"""

import taichi as ti

from .layout import (GAUSS_SIGN_ETA, GAUSS_SIGN_XI, GAUSS_XI, LIN_BARRIER, LIN_BASE, LIN_COS,
                     LIN_GAUSS, LIN_KV, LIN_Q, LIN_SIN, LIN_WIDTH)
from .packs import NDF, NDI

# Gauss-point barrier of the barrier law: below this ratio of a Gauss point's det ∂x/∂ξ to its
# rest value the element gains the energy (k_v/4)·b(r), b = −(r − r̂)² ln(r / r̂), C² at r̂ and
# unbounded as r → 0, so that no Gauss point can fold (the centre-point volumetric term alone
# guards only the centre); above r̂ it is zero (the default runs stay above 0.18; a barrier at
# the corners instead would act in them: their corner ratios go below 0 in [iki], [ika]).
FOLD_BARRIER_RATIO = 0.1


@ti.func
def gauss_jacobian(p0, p1, p2, p3, gi: ti.template(), at: ti.template()):
    """(det ∂x/∂ξ at (ξ, η) = ``at``·(±1, ±1), point gi (the Gauss point for at = 1/√3, the
    corner for 1) of the quad p0..p3 (corners (−1,−1), (1,−1), (1,1), (−1,1)), then its
    gradient with respect to the corners (8)) as one vector of 9."""
    xi = at * GAUSS_SIGN_XI[gi]
    eta = at * GAUSS_SIGN_ETA[gi]
    ca = ti.Vector([-0.25 * (1.0 - eta), 0.25 * (1.0 - eta), 0.25 * (1.0 + eta), -0.25 * (1.0 + eta)])
    cb = ti.Vector([-0.25 * (1.0 - xi), -0.25 * (1.0 + xi), 0.25 * (1.0 + xi), 0.25 * (1.0 - xi)])
    a = ca[0] * p0 + ca[1] * p1 + ca[2] * p2 + ca[3] * p3
    bb = cb[0] * p0 + cb[1] * p1 + cb[2] * p2 + cb[3] * p3
    out = ti.Vector.zero(ti.f64, 9)
    out[0] = a[0] * bb[1] - a[1] * bb[0]
    for i in ti.static(range(4)):
        out[1 + 2 * i] = ca[i] * bb[1] - cb[i] * a[1]
        out[2 + 2 * i] = -ca[i] * bb[0] + cb[i] * a[0]
    return out


# --------------------------------------------------------------------------------------------
# Element force and tangent action (per simulation b, called serially)
# --------------------------------------------------------------------------------------------
@ti.func
def deformation_gradient(x: ti.template(), quads: ti.template(), grad0: ti.template(), b, e):
    """F = Σ_i x_i ⊗ ∇N_i at the centre of element e of simulation b."""
    F = ti.Matrix.zero(ti.f64, 2, 2)
    for i in ti.static(range(4)):
        n = quads[e, i]
        for k in ti.static(range(2)):
            for l in ti.static(range(2)):
                F[k, l] += x[b, n, k] * grad0[e, i, l]
    return F


@ti.func
def volumetric_energy(J, volume_law):
    """U(J) per unit E k_v, its slope and curvature: ½(J − 1)² (volume_law 0), or the barrier
    J − 1 − ln J (1), equal to it to second order at J = 1 and unbounded as J → 0 (+inf for
    J ≤ 0: an inverted element has no energy)."""
    U = 0.5 * (J - 1.0) * (J - 1.0)
    dU = J - 1.0
    d2U = 1.0
    if volume_law == 1:
        if J > 0.0:
            U = J - 1.0 - ti.log(J)
            dU = 1.0 - 1.0 / J
            d2U = 1.0 / (J * J)
        else:
            U = ti.math.inf
    return ti.Vector([U, dU, d2U])


@ti.func
def add_internal_force(fout: ti.template(), slot, x: ti.template(), X: ti.template(),
                       quads: ti.template(), khat: ti.template(), grad0: ti.template(),
                       E: ti.template(), lin: ti.template(), b, corotational: ti.i32, sign,
                       v: ti.template(), beta, damping: ti.template(), volume_law,
                       lag_damping):
    """fout[b, slot] += sign · f_int(x), storing each element's linearisation in ``lin``; with
    ``damping`` (static) also sign · β K v (the stiffness-proportional damping force, in the
    same element loop), with K the current K_t, or with ``lag_damping`` the one stored at the
    step's start in lin[b, e, LIN_BASE:LIN_BARRIER] (a constant matrix, so that damping is a dissipation
    potential of the step); ``lag_damping`` 2 stores the current one there first (the first
    evaluation of a step, at its predictor: the matrix is then second-order accurate).  Returns (W, D, smallest centre det F): the elastic energy and
    D = ½ β vᵀK v (N·mm·s⁻¹ — the step multiplies it by its h).

    Energy per element: W = ½ u_lᵀ (E K̂) u_l + E k_v U(e_v + 1), with
    corotational: u_l = Rᵀx − X (R the polar rotation of F at the centre) and e_v = det F − 1,
    the exact area change (so large stretches cannot lose area as they do with tr ε);
    linear: u_l = x − X and e_v = m·B(0)(x − X) (always U = ½ e_v²).  U is
    :func:`volumetric_energy` by ``volume_law``.  The force is the exact gradient of W,
    including the rotation's dependence on x.  ``lin[b, e]`` = (cos θ, sin θ, q (8),
    U''·E k_v) with q = ∂e_v/∂x, used by the Gauss–Newton tangent.
    """
    W = 0.0
    D = 0.0
    jmin = 1.0e30
    barrier = 0
    if corotational != 0 and volume_law == 1 and lin.shape[2] >= LIN_WIDTH:
        barrier = 1
    cor = 0.0
    if corotational != 0:
        cor = 1.0
    for e in range(quads.shape[0]):
        F = deformation_gradient(x, quads, grad0, b, e)
        fa = cor * (F[1, 0] - F[0, 1])
        fb = cor * (F[0, 0] + F[1, 1]) + (1.0 - cor)
        r = ti.sqrt(fa * fa + fb * fb)
        c = fb / r
        s = fa / r
        lin[b, e, LIN_COS] = c
        lin[b, e, LIN_SIN] = s
        ul = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            n = quads[e, i]
            ul[2 * i] = c * x[b, n, 0] + s * x[b, n, 1] - X[n, 0]
            ul[2 * i + 1] = -s * x[b, n, 0] + c * x[b, n, 1] - X[n, 1]
        vl = ti.Vector.zero(ti.f64, 8)
        cd = c  # the damping matrix's rotation: the current one or the step's start's
        sdm = s
        if ti.static(damping):
            if lag_damping == 2:  # this evaluation fixes the step's damping matrix
                lin[b, e, LIN_BASE + LIN_COS] = c
                lin[b, e, LIN_BASE + LIN_SIN] = s
            if lag_damping != 0:
                cd = lin[b, e, LIN_BASE + LIN_COS]
                sdm = lin[b, e, LIN_BASE + LIN_SIN]
            for i in ti.static(range(4)):
                n = quads[e, i]
                vl[2 * i] = cd * v[b, n, 0] + sdm * v[b, n, 1]
                vl[2 * i + 1] = -sdm * v[b, n, 0] + cd * v[b, n, 1]
        fl = ti.Vector.zero(ti.f64, 8)
        dl = ti.Vector.zero(ti.f64, 8)
        Ee = E[b, e]
        for i in ti.static(range(8)):
            acc = 0.0
            accv = 0.0
            for j in ti.static(range(8)):
                acc += khat[e, i, j] * ul[j]
                if ti.static(damping):
                    accv += khat[e, i, j] * vl[j]
            fl[i] = Ee * acc
            dl[i] = beta * Ee * accv
        for i in ti.static(range(8)):
            W += 0.5 * ul[i] * fl[i]
            if ti.static(damping):
                D += 0.5 * vl[i] * dl[i]
        moment = 0.0
        for i in ti.static(range(4)):
            n = quads[e, i]
            # d(Rᵀ)/dθ x = (−s x + c y, −c x − s y); zero weight in the linear formulation
            moment += cor * (fl[2 * i] * (-s * x[b, n, 0] + c * x[b, n, 1]) + fl[2 * i + 1] * (
                -c * x[b, n, 0] - s * x[b, n, 1]))
        # volumetric (centre point): q_i = ∂e_v/∂x_i
        kv = Ee * grad0[e, 4, 0]
        ev_lin = 0.0
        q = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            n = quads[e, i]
            g0 = grad0[e, i, 0]
            g1 = grad0[e, i, 1]
            q[2 * i] = cor * (F[1, 1] * g0 - F[1, 0] * g1) + (1.0 - cor) * g0  # cofactor(F)·g
            q[2 * i + 1] = cor * (-F[0, 1] * g0 + F[0, 0] * g1) + (1.0 - cor) * g1
            ev_lin += g0 * (x[b, n, 0] - X[n, 0]) + g1 * (x[b, n, 1] - X[n, 1])
        ev = cor * (F[0, 0] * F[1, 1] - F[0, 1] * F[1, 0] - 1.0) + (1.0 - cor) * ev_lin
        jmin = ti.min(jmin, ev + 1.0)
        law = 0
        if corotational != 0:
            law = volume_law
        u = volumetric_energy(ev + 1.0, law)
        W += kv * u[0]
        for k in ti.static(range(8)):
            lin[b, e, LIN_Q + k] = q[k]
        lin[b, e, LIN_KV] = kv * u[2]
        if ti.static(damping):
            if lag_damping == 2:
                for k in ti.static(range(9)):
                    lin[b, e, LIN_BASE + LIN_Q + k] = lin[b, e, LIN_Q + k]
        inv = 1.0 / (fa * fa + fb * fb)
        pv = kv * u[1]  # the volumetric pressure term
        pd = 0.0  # β k_v (q·v) of the damping, along q (the current or the start's)
        qd = ti.Vector.zero(ti.f64, 8)
        if ti.static(damping):
            kvd = kv
            for k in ti.static(range(8)):
                qd[k] = q[k]
            if lag_damping != 0:
                kvd = lin[b, e, LIN_BASE + LIN_KV]
                for k in ti.static(range(8)):
                    qd[k] = lin[b, e, LIN_BASE + LIN_Q + k]
            qv = 0.0
            for i in ti.static(range(4)):
                n = quads[e, i]
                qv += qd[2 * i] * v[b, n, 0] + qd[2 * i + 1] * v[b, n, 1]
            pd = beta * kvd * qv
            D += 0.5 * pd * qv
        # the Gauss-point fold barrier (its force joins pv's loop below as gb)
        gb = ti.Vector.zero(ti.f64, 8)
        if barrier != 0:
            n_active = 0
            n0, n1, n2, n3 = quads[e, 0], quads[e, 1], quads[e, 2], quads[e, 3]
            x0 = ti.Vector([x[b, n0, 0], x[b, n0, 1]])
            x1 = ti.Vector([x[b, n1, 0], x[b, n1, 1]])
            x2 = ti.Vector([x[b, n2, 0], x[b, n2, 1]])
            x3 = ti.Vector([x[b, n3, 0], x[b, n3, 1]])
            X0 = ti.Vector([X[n0, 0], X[n0, 1]])
            X1 = ti.Vector([X[n1, 0], X[n1, 1]])
            X2 = ti.Vector([X[n2, 0], X[n2, 1]])
            X3 = ti.Vector([X[n3, 0], X[n3, 1]])
            for gi in ti.static(range(4)):
                d_rest = gauss_jacobian(X0, X1, X2, X3, gi, GAUSS_XI)[0]
                gj = gauss_jacobian(x0, x1, x2, x3, gi, GAUSS_XI)
                r = gj[0] / d_rest
                col = LIN_GAUSS + 9 * gi
                lin[b, e, col] = 0.0
                if r < FOLD_BARRIER_RATIO:
                    kap = 0.25 * kv
                    rh = FOLD_BARRIER_RATIO
                    if r > 0.0:
                        lg = ti.log(r / rh)
                        W += -kap * (r - rh) * (r - rh) * lg
                        db = kap * (-2.0 * (r - rh) * lg - (r - rh) * (r - rh) / r)
                        d2b = kap * (-2.0 * lg - 4.0 * (r - rh) / r + (r - rh) * (r - rh) / (r * r))
                        lin[b, e, col] = d2b
                        for k in ti.static(range(8)):
                            gb[k] += db * gj[1 + k] / d_rest
                            lin[b, e, col + 1 + k] = gj[1 + k] / d_rest
                        n_active += 1
                    else:
                        W = ti.math.inf
            lin[b, e, LIN_BARRIER] = n_active
        for i in ti.static(range(4)):
            n = quads[e, i]
            g0 = grad0[e, i, 0]
            g1 = grad0[e, i, 1]
            fx = gb[2 * i] + c * fl[2 * i] - s * fl[2 * i + 1] + cd * dl[2 * i] - sdm * dl[2 * i + 1] + pv * q[2 * i] + pd * qd[2 * i] + moment * (fb * (-g1) - fa * g0) * inv
            fy = gb[2 * i + 1] + s * fl[2 * i] + c * fl[2 * i + 1] + sdm * dl[2 * i] + cd * dl[2 * i + 1] + pv * q[2 * i + 1] + pd * qd[2 * i + 1] + moment * (fb * g0 - fa * g1) * inv
            fout[b, slot, n, 0] = fout[b, slot, n, 0] + sign * fx
            fout[b, slot, n, 1] = fout[b, slot, n, 1] + sign * fy
    return ti.Vector([W, D, jmin])


@ti.func
def add_stiffness_action(yout: ti.template(), yslot, p: ti.template(), pslot,
                         quads: ti.template(), khat: ti.template(), E: ti.template(),
                         lin: ti.template(), b, scale):
    """yout[b, yslot] += scale · K_t p with K_t = Σ_e R_e (E_e K̂_e) R_eᵀ + E_e k_v q qᵀ (warped
    shear stiffness plus the Gauss–Newton volumetric term; ``lin`` from add_internal_force)."""
    for e in range(quads.shape[0]):
        # every load of the element first: a store to yout could alias any array, so a load
        # after the first store would be repeated (the compiler cannot prove otherwise)
        c = lin[b, e, LIN_COS]
        s = lin[b, e, LIN_SIN]
        nd = ti.Vector([quads[e, 0], quads[e, 1], quads[e, 2], quads[e, 3]])
        pg = ti.Vector.zero(ti.f64, 8)
        q = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            pg[2 * i] = p[b, pslot, nd[i], 0]
            pg[2 * i + 1] = p[b, pslot, nd[i], 1]
            q[2 * i] = lin[b, e, LIN_Q + 2 * i]
            q[2 * i + 1] = lin[b, e, LIN_Q + 2 * i + 1]
        pl = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            pl[2 * i] = c * pg[2 * i] + s * pg[2 * i + 1]
            pl[2 * i + 1] = -s * pg[2 * i] + c * pg[2 * i + 1]
        w = scale * E[b, e]
        sv = 0.0
        for i in ti.static(range(4)):
            sv += q[2 * i] * pg[2 * i] + q[2 * i + 1] * pg[2 * i + 1]
        sv *= scale * lin[b, e, LIN_KV]
        out = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            ax = 0.0
            ay = 0.0
            for j in ti.static(range(8)):
                ax += khat[e, 2 * i, j] * pl[j]
                ay += khat[e, 2 * i + 1, j] * pl[j]
            out[2 * i] = w * (c * ax - s * ay) + sv * q[2 * i]
            out[2 * i + 1] = w * (s * ax + c * ay) + sv * q[2 * i + 1]
        if lin.shape[2] >= LIN_WIDTH:
            if lin[b, e, LIN_BARRIER] > 0.0:  # Gauss–Newton part b''(r) ∇r ∇rᵀ of the barrier
                for gi in ti.static(range(4)):
                    col = LIN_GAUSS + 9 * gi
                    d2b = lin[b, e, col]
                    if d2b != 0.0:
                        gp = 0.0
                        for k in ti.static(range(8)):
                            gp += lin[b, e, col + 1 + k] * pg[k]
                        for k in ti.static(range(8)):
                            out[k] += scale * d2b * gp * lin[b, e, col + 1 + k]
        for i in ti.static(range(4)):
            yout[b, yslot, nd[i], 0] = yout[b, yslot, nd[i], 0] + out[2 * i]
            yout[b, yslot, nd[i], 1] = yout[b, yslot, nd[i], 1] + out[2 * i + 1]


@ti.func
def add_stiffness_diagonal(dout: ti.template(), dslot, quads: ti.template(), khat: ti.template(),
                           E: ti.template(), lin: ti.template(), b, scale):
    """dout[b, dslot] += scale · diag(K_t)."""
    for e in range(quads.shape[0]):
        c = lin[b, e, LIN_COS]
        s = lin[b, e, LIN_SIN]
        w = scale * E[b, e]
        for i in ti.static(range(4)):
            n = quads[e, i]
            kxx = khat[e, 2 * i, 2 * i]
            kxy = khat[e, 2 * i, 2 * i + 1]
            kyy = khat[e, 2 * i + 1, 2 * i + 1]
            # (R k Rᵀ) diagonal of the 2×2 nodal block
            kv = scale * lin[b, e, LIN_KV]
            qx = lin[b, e, LIN_Q + 2 * i]
            qy = lin[b, e, LIN_Q + 2 * i + 1]
            dout[b, dslot, n, 0] = dout[b, dslot, n, 0] + w * (c * c * kxx - 2 * c * s * kxy + s * s * kyy) + kv * qx * qx
            dout[b, dslot, n, 1] = dout[b, dslot, n, 1] + w * (s * s * kxx + 2 * c * s * kxy + c * c * kyy) + kv * qy * qy


# --------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------
@ti.kernel
def internal_force(x: NDF, X: NDF, quads: NDI, khat: NDF, grad0: NDF, E: NDF, lin: NDF,
                   corotational: ti.i32, out: NDF):
    """out[b, 0] = f_int(x[b]) for every simulation b (out has shape (B, 1, N, 2))."""
    for b in range(x.shape[0]):
        for n in range(x.shape[1]):
            out[b, 0, n, 0] = 0.0
            out[b, 0, n, 1] = 0.0
        add_internal_force(out, 0, x, X, quads, khat, grad0, E, lin, b, corotational, 1.0,
                           x, 0.0, False, 0, 0)


@ti.kernel
def stiffness_action(p: NDF, quads: NDI, khat: NDF, E: NDF, lin: NDF, out: NDF):
    """out[b, 0] = K_t p[b, 0] (p, out of shape (B, 1, N, 2)), with the rotations in lin."""
    for b in range(p.shape[0]):
        for n in range(p.shape[2]):
            out[b, 0, n, 0] = 0.0
            out[b, 0, n, 1] = 0.0
        add_stiffness_action(out, 0, p, 0, quads, khat, E, lin, b, 1.0)
