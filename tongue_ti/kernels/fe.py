"""Taichi functions of the plane-strain Q4 element: internal force, tangent action (the
one-off element set-up is NumPy, ``tongue_ti.kernels.problem.element_setup``).

Every function sees only its arguments.  Arrays are Taichi ndarrays (or NumPy arrays on the CPU)
with a leading batch index ``b`` wherever a quantity differs between simulations:

* mesh (shared): ``X`` (N, 2) rest positions mm; ``quads`` (E, 4) i32; ``khat`` (E, 8, 8)
  2×2-Gauss element stiffness for E = 1 Pa (N/mm per Pa; the shear part only under selective
  integration); ``grad0`` (E, 5, 2): rows 0–3 the shape-function gradients at the element
  centre, row 4 = (centre-point volumetric coefficient λ·t·A0 per Pa, 0); ``mass`` (N,) lumped nodal mass in N·s²/mm (= tonnes); ``free`` (N, 2)
  1.0 for a free DOF, 0.0 for a fixed one.
* state (batched): ``x`` (B, N, 2) mm; ``E`` (B, E) Young's modulus in Pa; ``rot`` (B, E, 11)
  each element's linearisation: cos/sin of its corotation, q = ∂e_v/∂x (8), E·k_v.  Force and vector arguments carry a slot index after
  the batch index (see ``tongue_ti.kernels.step``).

Loops inside a ``@ti.func`` run serially for one simulation ``b``; the kernels put the batch
index in the outermost (parallel) loop, so one launch advances every simulation by many steps.
Because each simulation is owned by one thread, plain ``a[i] = a[i] + v`` accumulations are
race-free (``+=`` on a global would compile to an atomic).
"""

import taichi as ti

NDF = ti.types.ndarray(dtype=ti.f64)
NDI = ti.types.ndarray(dtype=ti.i32)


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
def add_internal_force(fout: ti.template(), slot, x: ti.template(), X: ti.template(),
                       quads: ti.template(), khat: ti.template(), grad0: ti.template(),
                       E: ti.template(), rot: ti.template(), b, corotational: ti.i32, sign,
                       v: ti.template(), beta, damping: ti.template()):
    """fout[b, slot] += sign · f_int(x), storing each element's linearisation in ``rot``; with
    ``damping`` (static) also sign · β K_t v (the stiffness-proportional damping force, with
    the K_t of add_stiffness_action, in the same element loop).

    Energy per element: W = ½ u_lᵀ (E K̂) u_l + ½ (E k_v) e_v², with
    corotational: u_l = Rᵀx − X (R the polar rotation of F at the centre) and e_v = det F − 1,
    the exact area change (so large stretches cannot lose area as they do with tr ε);
    linear: u_l = x − X and e_v = m·B(0)(x − X).  The force is the exact gradient of W,
    including the rotation's dependence on x.  ``rot[b, e]`` = (cos θ, sin θ, q (8), E k_v) with
    q = ∂e_v/∂x, used by the Gauss–Newton tangent.
    """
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
        rot[b, e, 0] = c
        rot[b, e, 1] = s
        ul = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            n = quads[e, i]
            ul[2 * i] = c * x[b, n, 0] + s * x[b, n, 1] - X[n, 0]
            ul[2 * i + 1] = -s * x[b, n, 0] + c * x[b, n, 1] - X[n, 1]
        vl = ti.Vector.zero(ti.f64, 8)
        if ti.static(damping):
            for i in ti.static(range(4)):
                n = quads[e, i]
                vl[2 * i] = c * v[b, n, 0] + s * v[b, n, 1]
                vl[2 * i + 1] = -s * v[b, n, 0] + c * v[b, n, 1]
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
        for k in ti.static(range(8)):
            rot[b, e, 2 + k] = q[k]
        rot[b, e, 10] = kv
        inv = 1.0 / (fa * fa + fb * fb)
        pv = kv * ev  # the volumetric pressure term, plus β k_v (q·v) with damping
        if ti.static(damping):
            qv = 0.0
            for i in ti.static(range(4)):
                n = quads[e, i]
                qv += q[2 * i] * v[b, n, 0] + q[2 * i + 1] * v[b, n, 1]
            pv += beta * kv * qv
        for i in ti.static(range(4)):
            n = quads[e, i]
            g0 = grad0[e, i, 0]
            g1 = grad0[e, i, 1]
            fx = c * (fl[2 * i] + dl[2 * i]) - s * (fl[2 * i + 1] + dl[2 * i + 1]) + pv * q[2 * i] + moment * (fb * (-g1) - fa * g0) * inv
            fy = s * (fl[2 * i] + dl[2 * i]) + c * (fl[2 * i + 1] + dl[2 * i + 1]) + pv * q[2 * i + 1] + moment * (fb * g0 - fa * g1) * inv
            fout[b, slot, n, 0] = fout[b, slot, n, 0] + sign * fx
            fout[b, slot, n, 1] = fout[b, slot, n, 1] + sign * fy


@ti.func
def add_stiffness_action(yout: ti.template(), yslot, p: ti.template(), pslot,
                         quads: ti.template(), khat: ti.template(), E: ti.template(),
                         rot: ti.template(), b, scale):
    """yout[b, yslot] += scale · K_t p with K_t = Σ_e R_e (E_e K̂_e) R_eᵀ + E_e k_v q qᵀ (warped
    shear stiffness plus the Gauss–Newton volumetric term; ``rot`` from add_internal_force)."""
    for e in range(quads.shape[0]):
        # every load of the element first: a store to yout could alias any array, so a load
        # after the first store would be repeated (the compiler cannot prove otherwise)
        c = rot[b, e, 0]
        s = rot[b, e, 1]
        nd = ti.Vector([quads[e, 0], quads[e, 1], quads[e, 2], quads[e, 3]])
        pg = ti.Vector.zero(ti.f64, 8)
        q = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            pg[2 * i] = p[b, pslot, nd[i], 0]
            pg[2 * i + 1] = p[b, pslot, nd[i], 1]
            q[2 * i] = rot[b, e, 2 + 2 * i]
            q[2 * i + 1] = rot[b, e, 3 + 2 * i]
        pl = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            pl[2 * i] = c * pg[2 * i] + s * pg[2 * i + 1]
            pl[2 * i + 1] = -s * pg[2 * i] + c * pg[2 * i + 1]
        w = scale * E[b, e]
        sv = 0.0
        for i in ti.static(range(4)):
            sv += q[2 * i] * pg[2 * i] + q[2 * i + 1] * pg[2 * i + 1]
        sv *= scale * rot[b, e, 10]
        out = ti.Vector.zero(ti.f64, 8)
        for i in ti.static(range(4)):
            ax = 0.0
            ay = 0.0
            for j in ti.static(range(8)):
                ax += khat[e, 2 * i, j] * pl[j]
                ay += khat[e, 2 * i + 1, j] * pl[j]
            out[2 * i] = w * (c * ax - s * ay) + sv * q[2 * i]
            out[2 * i + 1] = w * (s * ax + c * ay) + sv * q[2 * i + 1]
        for i in ti.static(range(4)):
            yout[b, yslot, nd[i], 0] = yout[b, yslot, nd[i], 0] + out[2 * i]
            yout[b, yslot, nd[i], 1] = yout[b, yslot, nd[i], 1] + out[2 * i + 1]


@ti.func
def add_stiffness_diagonal(dout: ti.template(), dslot, quads: ti.template(), khat: ti.template(),
                           E: ti.template(), rot: ti.template(), b, scale):
    """dout[b, dslot] += scale · diag(K_t)."""
    for e in range(quads.shape[0]):
        c = rot[b, e, 0]
        s = rot[b, e, 1]
        w = scale * E[b, e]
        for i in ti.static(range(4)):
            n = quads[e, i]
            kxx = khat[e, 2 * i, 2 * i]
            kxy = khat[e, 2 * i, 2 * i + 1]
            kyy = khat[e, 2 * i + 1, 2 * i + 1]
            # (R k Rᵀ) diagonal of the 2×2 nodal block
            kv = scale * rot[b, e, 10]
            qx = rot[b, e, 2 + 2 * i]
            qy = rot[b, e, 3 + 2 * i]
            dout[b, dslot, n, 0] = dout[b, dslot, n, 0] + w * (c * c * kxx - 2 * c * s * kxy + s * s * kyy) + kv * qx * qx
            dout[b, dslot, n, 1] = dout[b, dslot, n, 1] + w * (s * s * kxx + 2 * c * s * kxy + c * c * kyy) + kv * qy * qy


# --------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------
@ti.kernel
def internal_force(x: NDF, X: NDF, quads: NDI, khat: NDF, grad0: NDF, E: NDF, rot: NDF,
                   corotational: ti.i32, out: NDF):
    """out[b, 0] = f_int(x[b]) for every simulation b (out has shape (B, 1, N, 2))."""
    for b in range(x.shape[0]):
        for n in range(x.shape[1]):
            out[b, 0, n, 0] = 0.0
            out[b, 0, n, 1] = 0.0
        add_internal_force(out, 0, x, X, quads, khat, grad0, E, rot, b, corotational, 1.0,
                           x, 0.0, False)


@ti.kernel
def stiffness_action(p: NDF, quads: NDI, khat: NDF, E: NDF, rot: NDF, out: NDF):
    """out[b, 0] = K_t p[b, 0] (p, out of shape (B, 1, N, 2)), with the rotations in rot."""
    for b in range(p.shape[0]):
        for n in range(p.shape[2]):
            out[b, 0, n, 0] = 0.0
            out[b, 0, n, 1] = 0.0
        add_stiffness_action(out, 0, p, 0, quads, khat, E, rot, b, 1.0)
