"""The fused time step: tissue, muscles (Feldman λ model), tongue–palate contact, Jacobi-PCG.

One launch of :func:`run_steps` advances every simulation of a batch by ``n_steps`` linearly
implicit steps and records the state every ``rec_every`` steps; simulation ``b`` is owned by one
thread of the outermost loop, everything inside runs serially (see ``fe.py``).

Backward-Euler linearisation of M dv/dt = f(x, v), with K = −∂f/∂x and C = −∂f/∂v:

    (M + dt·C + dt²·K) Δv = dt·(f(x, v) − dt·K v),   v ← v + Δv,   x ← x + dt·v.

f = f_ext − f_int − f_floor − (αM + βK_t) v + f_muscle + f_contact.  K and C gather the tissue
(warped stiffness K_t, Rayleigh damping), the one-sided floor, the muscles (dT/dl·g gᵀ plus the
geometric term T·∂²l/∂x², and reflex damping dT/dl̇·g gᵀ) and the contact (dF/dp·k kᵀ and
dF/dṗ·k kᵀ).  Every operator application is matrix-free.

Array arguments (internal units N, mm, s):
  mesh     X (N,2), quads (E,4) i32, khat (E,8,8), grad0 (E,4,2), mass (N,), free (N,2),
           floor_y (N,)
  muscles  fib_start (F+1,) i32 first point of each fibre; pt_node (P,) i32 mesh node of each
           fibre point or −1 for a bony point at pt_xy (P,2); fib_muscle (F,) i32;
           fib_scale (F,) λ scale (rest length / longest rest fibre of the muscle);
           fib_share (F,) share of the muscle's capacity; elem_muscle (E,7) membership 0/1
  contact  con_node (D,) i32 dorsal nodes tested; palate (S+1,2) polyline front→back
  control  lam_t (B,K) knot times s, lam_v (B,K,7) λ at the knots in mm (piecewise linear)
  params   par (B, N_PAR) see P_*; mpar (B,7,3) per muscle: ρ (N), force cap (N), F_sat (N)
  state    x, v, dv (B,N,2), xo, vo (B,N,2) start-of-step copies; E (B,E) Pa; rot (B,E,2); w (B,6,N,2) CG scratch;
           seg (B,P,3) unit tangent and 1/length of the segment from point j to j+1;
           fstate (B,F,3) tension T, dT/dl, dT/dl̇; mforce (B,7); cstate (B,D,5) normal k,
           force F, dF/dp, dF/dṗ; pen (B,D) penetration mm
  records  rec_x (B,R,N,2), rec_m (B,R,7), rec_cf (B,R,D), rec_pen (B,R,D), rec_E (B,R,E)
  out      status (B,4): code (0 ok, 1 non-finite state, 2 penetration beyond limit, 3 an
           element's area ratio det F below 0.05 at its centre), step, node or element,
           node, value; stats (B,5): steps, CG iterations, worst CG residual, max CG its per
           solve, Newton iterations
"""
import taichi as ti

from .fe import (NDF, NDI, add_internal_force, add_stiffness_action, add_stiffness_diagonal,
                 deformation_gradient)

W_R, W_Z, W_P, W_Q, W_DIAG, W_F = 0, 1, 2, 3, 4, 5

# par columns
P_ALPHA, P_BETA, P_KFLOOR, P_EPASS, P_EMAX, P_C, P_MU = 0, 1, 2, 3, 4, 5, 6
P_CALPHA, P_CMU, P_CN, P_PENMAX, P_CORO, P_CGTOL, P_MAXCG, P_TIME0 = 7, 8, 9, 10, 11, 12, 13, 14
P_NEWTON, P_NEWTON_TOL = 15, 16
N_PAR = 18
N_MUSCLES = 7
PEN_FLOOR_MM = 1.0e-4  # p^(n−1) in dF/dp is evaluated at max(p, this) (it is singular at 0)

Coef = ti.types.vector(7, ti.f64)  # a_m, a_kt, a_floor, a_mk, a_mc, a_ck, a_cc


# --------------------------------------------------------------------------------------------
# Small helpers
# --------------------------------------------------------------------------------------------
@ti.func
def slot_dot(w: ti.template(), b, s1, s2):
    acc = 0.0
    for n in range(w.shape[2]):
        acc += w[b, s1, n, 0] * w[b, s2, n, 0] + w[b, s1, n, 1] * w[b, s2, n, 1]
    return acc


@ti.func
def floor_active(x: ti.template(), floor_y: ti.template(), b, n):
    return x[b, n, 1] < floor_y[n]


@ti.func
def point_xy(x: ti.template(), pt_node: ti.template(), pt_xy: ti.template(), b, j):
    n = pt_node[j]
    out = ti.Vector([pt_xy[j, 0], pt_xy[j, 1]])
    if n >= 0:
        out = ti.Vector([x[b, n, 0], x[b, n, 1]])
    return out


@ti.func
def point_vec(v: ti.template(), pt_node: ti.template(), b, j):
    """Velocity-like vector of fibre point j (zero at bony points)."""
    n = pt_node[j]
    out = ti.Vector([0.0, 0.0])
    if n >= 0:
        out = ti.Vector([v[b, n, 0], v[b, n, 1]])
    return out


@ti.func
def point_slot(w: ti.template(), slot, pt_node: ti.template(), b, j):
    n = pt_node[j]
    out = ti.Vector([0.0, 0.0])
    if n >= 0:
        out = ti.Vector([w[b, slot, n, 0], w[b, slot, n, 1]])
    return out


@ti.func
def fibre_gradient(seg: ti.template(), b, j, first, last):
    """∂l/∂x at fibre point j: t_{j−1} − t_j (one-sided at the ends)."""
    g = ti.Vector([0.0, 0.0])
    if j > first:
        g += ti.Vector([seg[b, j - 1, 0], seg[b, j - 1, 1]])
    if j < last:
        g -= ti.Vector([seg[b, j, 0], seg[b, j, 1]])
    return g


@ti.func
def lambda_at(lam_t: ti.template(), lam_v: ti.template(), b, m, t):
    """Piecewise-linear λ of muscle m at time t (held constant outside the knots)."""
    K = lam_t.shape[1]
    val = lam_v[b, 0, m]
    if t >= lam_t[b, K - 1]:
        val = lam_v[b, K - 1, m]
    elif t > lam_t[b, 0]:
        for k in range(K - 1):
            t0 = lam_t[b, k]
            t1 = lam_t[b, k + 1]
            if t0 <= t and t < t1:
                s = 0.0
                if t1 > t0:
                    s = (t - t0) / (t1 - t0)
                val = (1.0 - s) * lam_v[b, k, m] + s * lam_v[b, k + 1, m]
    return val


# --------------------------------------------------------------------------------------------
# Muscles
# --------------------------------------------------------------------------------------------
@ti.func
def muscle_update(x: ti.template(), v: ti.template(), fib_start: ti.template(),
                  pt_node: ti.template(), pt_xy: ti.template(), fib_muscle: ti.template(),
                  fib_scale: ti.template(), fib_share: ti.template(), lam_t: ti.template(),
                  lam_v: ti.template(), par: ti.template(), mpar: ti.template(),
                  seg: ti.template(), fstate: ti.template(), mforce: ti.template(), b, t):
    """Fibre lengths, rates and tensions T = ρ_f (exp(c·A) − 1), A = [l − λ_f + μ l̇]⁺."""
    c = par[b, P_C]
    mu = par[b, P_MU]
    for m in ti.static(range(N_MUSCLES)):
        mforce[b, m] = 0.0
    for f in range(fib_start.shape[0] - 1):
        first = fib_start[f]
        last = fib_start[f + 1] - 1
        length = 0.0
        rate = 0.0
        for j in range(first, last):
            d = point_xy(x, pt_node, pt_xy, b, j + 1) - point_xy(x, pt_node, pt_xy, b, j)
            L = d.norm()
            tang = d / L
            seg[b, j, 0] = tang[0]
            seg[b, j, 1] = tang[1]
            seg[b, j, 2] = 1.0 / L
            length += L
            rate += tang.dot(point_vec(v, pt_node, b, j + 1) - point_vec(v, pt_node, b, j))
        mi = fib_muscle[f]
        lam = lambda_at(lam_t, lam_v, b, mi, t) * fib_scale[f]
        act = length - lam + mu * rate
        rho = mpar[b, mi, 0] * fib_share[f]
        cap = mpar[b, mi, 1] * fib_share[f]
        T = 0.0
        dT = 0.0
        if act > 0.0:
            e = ti.exp(c * act)
            T = rho * (e - 1.0)
            dT = rho * c * e
            if T > cap:
                T = cap
                dT = 0.0
        fstate[b, f, 0] = T
        fstate[b, f, 1] = dT
        fstate[b, f, 2] = mu * dT
        mforce[b, mi] = mforce[b, mi] + T


@ti.func
def update_moduli(E: ti.template(), elem_muscle: ti.template(), mforce: ti.template(),
                  par: ti.template(), mpar: ti.template(), b):
    """E = E_passive + (E_max − E_passive)·min(1, F/F_sat), the largest over an element's muscles."""
    ep = par[b, P_EPASS]
    em = par[b, P_EMAX]
    for e in range(E.shape[1]):
        s = 0.0
        for m in ti.static(range(N_MUSCLES)):
            if elem_muscle[e, m] > 0.0:
                s = ti.max(s, ti.min(1.0, mforce[b, m] / mpar[b, m, 2]))
        E[b, e] = ep + (em - ep) * s


@ti.func
def add_muscle_force(w: ti.template(), slot, fib_start: ti.template(), pt_node: ti.template(),
                     seg: ti.template(), fstate: ti.template(), b):
    """w[b, slot] += −T ∂l/∂x for every fibre."""
    for f in range(fib_start.shape[0] - 1):
        T = fstate[b, f, 0]
        if T != 0.0:
            first = fib_start[f]
            last = fib_start[f + 1] - 1
            for j in range(first, last + 1):
                n = pt_node[j]
                if n >= 0:
                    g = fibre_gradient(seg, b, j, first, last)
                    w[b, slot, n, 0] = w[b, slot, n, 0] - T * g[0]
                    w[b, slot, n, 1] = w[b, slot, n, 1] - T * g[1]


@ti.func
def add_muscle_operator(w: ti.template(), yslot, pslot, fib_start: ti.template(),
                        pt_node: ti.template(), seg: ti.template(), fstate: ti.template(), b,
                        a_mk, a_mc, diag_only: ti.template()):
    """y += a_mk·K_m p + a_mc·C_m p (or their diagonals into W_DIAG when diag_only)."""
    for f in range(fib_start.shape[0] - 1):
        T = fstate[b, f, 0]
        k_gg = a_mk * fstate[b, f, 1] + a_mc * fstate[b, f, 2]
        if T != 0.0 or k_gg != 0.0:
            first = fib_start[f]
            last = fib_start[f + 1] - 1
            s = 0.0
            if ti.static(not diag_only):
                for j in range(first, last + 1):
                    s += fibre_gradient(seg, b, j, first, last).dot(point_slot(w, pslot, pt_node, b, j))
            for j in range(first, last + 1):
                n = pt_node[j]
                if n >= 0:
                    g = fibre_gradient(seg, b, j, first, last)
                    if ti.static(diag_only):
                        w[b, W_DIAG, n, 0] = w[b, W_DIAG, n, 0] + k_gg * g[0] * g[0]
                        w[b, W_DIAG, n, 1] = w[b, W_DIAG, n, 1] + k_gg * g[1] * g[1]
                    else:
                        w[b, yslot, n, 0] = w[b, yslot, n, 0] + k_gg * s * g[0]
                        w[b, yslot, n, 1] = w[b, yslot, n, 1] + k_gg * s * g[1]
            # geometric stiffness T/L (I − t tᵀ) on each segment
            for j in range(first, last):
                h = a_mk * T * seg[b, j, 2]
                tx = seg[b, j, 0]
                ty = seg[b, j, 1]
                if ti.static(diag_only):
                    for jj in ti.static(range(2)):
                        n = pt_node[j + jj]
                        if n >= 0:
                            w[b, W_DIAG, n, 0] = w[b, W_DIAG, n, 0] + h * (1.0 - tx * tx)
                            w[b, W_DIAG, n, 1] = w[b, W_DIAG, n, 1] + h * (1.0 - ty * ty)
                else:
                    d = point_slot(w, pslot, pt_node, b, j) - point_slot(w, pslot, pt_node, b, j + 1)
                    dn = d[0] * tx + d[1] * ty
                    hx = h * (d[0] - dn * tx)
                    hy = h * (d[1] - dn * ty)
                    n0 = pt_node[j]
                    n1 = pt_node[j + 1]
                    if n0 >= 0:
                        w[b, yslot, n0, 0] = w[b, yslot, n0, 0] + hx
                        w[b, yslot, n0, 1] = w[b, yslot, n0, 1] + hy
                    if n1 >= 0:
                        w[b, yslot, n1, 0] = w[b, yslot, n1, 0] - hx
                        w[b, yslot, n1, 1] = w[b, yslot, n1, 1] - hy


# --------------------------------------------------------------------------------------------
# Contact (paper eq. 1, Marhefka & Orin)
# --------------------------------------------------------------------------------------------
@ti.func
def contact_update(x: ti.template(), v: ti.template(), con_node: ti.template(),
                   palate: ti.template(), n_contact, par: ti.template(), cstate: ti.template(),
                   pen: ti.template(), b):
    """Penetration p of each dorsal node beyond the palatal polyline (segment projection),
    normal k into the oral cavity, F = p^n (α + μ ṗ) ≥ 0 with ṗ = −k·v, and its derivatives."""
    alpha = par[b, P_CALPHA]
    mu = par[b, P_CMU]
    ne = par[b, P_CN]
    S = palate.shape[0] - 1
    for d in range(n_contact):
        n = con_node[d]
        px = x[b, n, 0]
        py = x[b, n, 1]
        best = 1.0e30
        sd = 1.0e30
        kx = 0.0
        ky = -1.0
        for s in range(S):
            ax = palate[s, 0]
            ay = palate[s, 1]
            ex = palate[s + 1, 0] - ax
            ey = palate[s + 1, 1] - ay
            L2 = ex * ex + ey * ey
            u = ((px - ax) * ex + (py - ay) * ey) / L2
            inside = 1
            if u < 0.0:
                if s == 0:
                    inside = 0
                u = 0.0
            if u > 1.0:
                if s == S - 1:
                    inside = 0
                u = 1.0
            qx = ax + u * ex - px
            qy = ay + u * ey - py
            dist = ti.sqrt(qx * qx + qy * qy)
            if dist < best:
                best = dist
                L = ti.sqrt(L2)
                nx = ey / L  # normal pointing to the oral side (below a front→back palate)
                ny = -ex / L
                signed = (px - (ax + u * ex)) * nx + (py - (ay + u * ey)) * ny
                sd = 1.0e30
                if inside == 1:
                    sd = signed
                kx = nx
                ky = ny
        p = 0.0
        F = 0.0
        Fp = 0.0
        Fv = 0.0
        if sd < 0.0:
            p = -sd
            pdot = -(kx * v[b, n, 0] + ky * v[b, n, 1])
            pn = ti.pow(p, ne)
            F = pn * (alpha + mu * pdot)
            if F > 0.0:
                Fp = ne * ti.pow(ti.max(p, PEN_FLOOR_MM), ne - 1.0) * (alpha + mu * pdot)
                Fv = mu * pn
                Fp = ti.max(Fp, 0.0)
            else:
                F = 0.0
        cstate[b, d, 0] = kx
        cstate[b, d, 1] = ky
        cstate[b, d, 2] = F
        cstate[b, d, 3] = Fp
        cstate[b, d, 4] = Fv
        pen[b, d] = p


@ti.func
def add_contact_operator(w: ti.template(), yslot, pslot, con_node: ti.template(), n_contact,
                         cstate: ti.template(), b, a_ck, a_cc, diag_only: ti.template()):
    for d in range(n_contact):
        k = a_ck * cstate[b, d, 3] + a_cc * cstate[b, d, 4]
        if k != 0.0:
            n = con_node[d]
            kx = cstate[b, d, 0]
            ky = cstate[b, d, 1]
            if ti.static(diag_only):
                w[b, W_DIAG, n, 0] = w[b, W_DIAG, n, 0] + k * kx * kx
                w[b, W_DIAG, n, 1] = w[b, W_DIAG, n, 1] + k * ky * ky
            else:
                s = k * (kx * w[b, pslot, n, 0] + ky * w[b, pslot, n, 1])
                w[b, yslot, n, 0] = w[b, yslot, n, 0] + s * kx
                w[b, yslot, n, 1] = w[b, yslot, n, 1] + s * ky


# --------------------------------------------------------------------------------------------
# The system operator and the Jacobi-PCG
# --------------------------------------------------------------------------------------------
@ti.func
def apply_operator(w: ti.template(), yslot, pslot, x: ti.template(), quads: ti.template(),
                   khat: ti.template(), E: ti.template(), rot: ti.template(),
                   mass: ti.template(), free: ti.template(), floor_y: ti.template(),
                   fib_start: ti.template(), pt_node: ti.template(), seg: ti.template(),
                   fstate: ti.template(), con_node: ti.template(), n_contact,
                   cstate: ti.template(), k_floor, b, a):
    """w[b, yslot] = (a_m M + a_kt K_t + a_floor K_floor + a_mk K_m + a_mc C_m + a_ck K_c
    + a_cc C_c) w[b, pslot], zero on fixed DOFs."""
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            w[b, yslot, n, k] = a[0] * mass[n] * w[b, pslot, n, k]
        if floor_active(x, floor_y, b, n):
            w[b, yslot, n, 1] = w[b, yslot, n, 1] + a[2] * k_floor * w[b, pslot, n, 1]
    add_stiffness_action(w, yslot, w, pslot, quads, khat, E, rot, b, a[1])
    add_muscle_operator(w, yslot, pslot, fib_start, pt_node, seg, fstate, b, a[3], a[4], False)
    add_contact_operator(w, yslot, pslot, con_node, n_contact, cstate, b, a[5], a[6], False)
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            w[b, yslot, n, k] = w[b, yslot, n, k] * free[n, k]


@ti.func
def operator_diagonal(w: ti.template(), x: ti.template(), quads: ti.template(),
                      khat: ti.template(), E: ti.template(), rot: ti.template(),
                      mass: ti.template(), free: ti.template(), floor_y: ti.template(),
                      fib_start: ti.template(), pt_node: ti.template(), seg: ti.template(),
                      fstate: ti.template(), con_node: ti.template(), n_contact,
                      cstate: ti.template(), k_floor, b, a):
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            w[b, W_DIAG, n, k] = a[0] * mass[n]
        if floor_active(x, floor_y, b, n):
            w[b, W_DIAG, n, 1] = w[b, W_DIAG, n, 1] + a[2] * k_floor
    add_stiffness_diagonal(w, W_DIAG, quads, khat, E, rot, b, a[1])
    add_muscle_operator(w, W_DIAG, W_DIAG, fib_start, pt_node, seg, fstate, b, a[3], a[4], True)
    add_contact_operator(w, W_DIAG, W_DIAG, con_node, n_contact, cstate, b, a[5], a[6], True)
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            if free[n, k] == 0.0:
                w[b, W_DIAG, n, k] = 1.0


@ti.func
def pcg(w: ti.template(), sol: ti.template(), x: ti.template(), quads: ti.template(),
        khat: ti.template(), E: ti.template(), rot: ti.template(), mass: ti.template(),
        free: ti.template(), floor_y: ti.template(), fib_start: ti.template(),
        pt_node: ti.template(), seg: ti.template(), fstate: ti.template(),
        con_node: ti.template(), n_contact, cstate: ti.template(), k_floor, b, a, tol,
        max_iter):
    """Jacobi-preconditioned CG for A·sol[b] = w[b, W_F] on the free DOFs, warm-started from
    sol[b]; stops when ‖r‖ ≤ tol·‖rhs‖.  Returns (iterations, ‖r‖/‖rhs‖)."""
    operator_diagonal(w, x, quads, khat, E, rot, mass, free, floor_y, fib_start, pt_node, seg,
                      fstate, con_node, n_contact, cstate, k_floor, b, a)
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            sol[b, n, k] = sol[b, n, k] * free[n, k]
            w[b, W_P, n, k] = sol[b, n, k]
    apply_operator(w, W_Q, W_P, x, quads, khat, E, rot, mass, free, floor_y, fib_start,
                   pt_node, seg, fstate, con_node, n_contact, cstate, k_floor, b, a)
    rhs2 = 0.0
    rz = 0.0
    rr = 0.0
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            fk = w[b, W_F, n, k] * free[n, k]
            rhs2 += fk * fk
            r = fk - w[b, W_Q, n, k]
            z = r / w[b, W_DIAG, n, k]
            w[b, W_R, n, k] = r
            w[b, W_P, n, k] = z
            rz += r * z
            rr += r * r
    thresh = tol * tol * rhs2
    it = 0
    while it < max_iter and rr > thresh and rr > 0.0:
        apply_operator(w, W_Q, W_P, x, quads, khat, E, rot, mass, free, floor_y, fib_start,
                       pt_node, seg, fstate, con_node, n_contact, cstate, k_floor, b, a)
        alpha = rz / slot_dot(w, b, W_P, W_Q)
        rr = 0.0
        rz_new = 0.0
        for n in range(w.shape[2]):
            for k in ti.static(range(2)):
                sol[b, n, k] = sol[b, n, k] + alpha * w[b, W_P, n, k]
                r = w[b, W_R, n, k] - alpha * w[b, W_Q, n, k]
                w[b, W_R, n, k] = r
                z = r / w[b, W_DIAG, n, k]
                w[b, W_Z, n, k] = z
                rr += r * r
                rz_new += r * z
        beta = rz_new / rz
        rz = rz_new
        for n in range(w.shape[2]):
            for k in ti.static(range(2)):
                w[b, W_P, n, k] = w[b, W_Z, n, k] + beta * w[b, W_P, n, k]
        it += 1
    rel = 0.0
    if rhs2 > 0.0:
        rel = ti.sqrt(rr / rhs2)
    return it, rel


# --------------------------------------------------------------------------------------------
# Forces
# --------------------------------------------------------------------------------------------
@ti.func
def total_force(w: ti.template(), x: ti.template(), v: ti.template(), X: ti.template(),
                quads: ti.template(), khat: ti.template(), grad0: ti.template(),
                E: ti.template(), rot: ti.template(), mass: ti.template(),
                floor_y: ti.template(), f_ext: ti.template(), fib_start: ti.template(),
                pt_node: ti.template(), seg: ti.template(), fstate: ti.template(),
                con_node: ti.template(), n_contact, cstate: ti.template(), par: ti.template(),
                b):
    """w[b, W_F] = f_ext − f_int − f_floor − (αM + βK_t)v + f_muscle + f_contact."""
    k_floor = par[b, P_KFLOOR]
    alpha_r = par[b, P_ALPHA]
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            w[b, W_F, n, k] = f_ext[b, n, k] - alpha_r * mass[n] * v[b, n, k]
            w[b, W_P, n, k] = v[b, n, k]
        if floor_active(x, floor_y, b, n):
            w[b, W_F, n, 1] = w[b, W_F, n, 1] + k_floor * (floor_y[n] - x[b, n, 1])
    add_internal_force(w, W_F, x, X, quads, khat, grad0, E, rot, b, ti.cast(par[b, P_CORO], ti.i32), -1.0)
    add_stiffness_action(w, W_F, w, W_P, quads, khat, E, rot, b, -par[b, P_BETA])
    add_muscle_force(w, W_F, fib_start, pt_node, seg, fstate, b)
    for d in range(n_contact):
        n = con_node[d]
        F = cstate[b, d, 2]
        w[b, W_F, n, 0] = w[b, W_F, n, 0] + F * cstate[b, d, 0]
        w[b, W_F, n, 1] = w[b, W_F, n, 1] + F * cstate[b, d, 1]


@ti.func
def record(x: ti.template(), E: ti.template(), mforce: ti.template(), cstate: ti.template(),
           pen: ti.template(), n_contact, rec_x: ti.template(), rec_m: ti.template(),
           rec_cf: ti.template(), rec_pen: ti.template(), rec_E: ti.template(), b, r):
    for n in range(x.shape[1]):
        rec_x[b, r, n, 0] = x[b, n, 0]
        rec_x[b, r, n, 1] = x[b, n, 1]
    for m in ti.static(range(N_MUSCLES)):
        rec_m[b, r, m] = mforce[b, m]
    for d in range(n_contact):
        rec_cf[b, r, d] = cstate[b, d, 2]
        rec_pen[b, r, d] = pen[b, d]
    for e in range(E.shape[1]):
        rec_E[b, r, e] = E[b, e]


@ti.func
def update_state(x: ti.template(), v: ti.template(), E: ti.template(), fib_start: ti.template(),
                 pt_node: ti.template(), pt_xy: ti.template(), fib_muscle: ti.template(),
                 fib_scale: ti.template(), fib_share: ti.template(), elem_muscle: ti.template(),
                 con_node: ti.template(), palate: ti.template(), n_contact,
                 lam_t: ti.template(), lam_v: ti.template(), par: ti.template(),
                 mpar: ti.template(), seg: ti.template(), fstate: ti.template(),
                 mforce: ti.template(), cstate: ti.template(), pen: ti.template(), b, t):
    muscle_update(x, v, fib_start, pt_node, pt_xy, fib_muscle, fib_scale, fib_share, lam_t,
                  lam_v, par, mpar, seg, fstate, mforce, b, t)
    update_moduli(E, elem_muscle, mforce, par, mpar, b)
    contact_update(x, v, con_node, palate, n_contact, par, cstate, pen, b)


@ti.kernel
def run_steps(x: NDF, v: NDF, xo: NDF, vo: NDF, dv: NDF, E: NDF, rot: NDF, w: NDF, X: NDF,
              quads: NDI, khat: NDF, grad0: NDF, mass: NDF, free: NDF, floor_y: NDF,
              f_ext: NDF, fib_start: NDI, pt_node: NDI, pt_xy: NDF, fib_muscle: NDI,
              fib_scale: NDF, fib_share: NDF, elem_muscle: NDF, con_node: NDI, palate: NDF,
              n_contact: ti.i32, lam_t: NDF, lam_v: NDF, par: NDF, mpar: NDF, seg: NDF,
              fstate: NDF, mforce: NDF, cstate: NDF, pen: NDF, rec_x: NDF, rec_m: NDF,
              rec_cf: NDF, rec_pen: NDF, rec_E: NDF, status: NDF, stats: NDF, step0: ti.i32,
              n_steps: ti.i32, rec_every: ti.i32, dt: ti.f64, implicit: ti.i32):
    """Advance every simulation b by n_steps (global step index step0 …) and record the state
    at every global step divisible by rec_every (index step / rec_every).

    Implicit: backward Euler for the unknown end-of-step velocity v, x = xo + dt·v, solved by
    Newton iterations on G(v) = M (v − vo) − dt·f(xo + dt·v, v) with the Jacobian
    M + dt·C + dt²·K (P_NEWTON iterations at most, until the position correction dt·|Δv| is
    below P_NEWTON_TOL mm).  One iteration is the linearly implicit step
    (M + dt C + dt² K) Δv = dt (f(x) − dt K v) with f evaluated at the predictor x + dt·v.
    """
    for b in range(x.shape[0]):
        total_cg = 0
        total_newton = 0
        worst = 0.0
        max_it = 0
        k_floor = par[b, P_KFLOOR]
        t0 = par[b, P_TIME0]
        max_newton = ti.cast(par[b, P_NEWTON], ti.i32)
        newton_tol = par[b, P_NEWTON_TOL]
        a_sys = Coef(1.0 + dt * par[b, P_ALPHA], dt * par[b, P_BETA] + dt * dt, dt * dt,
                     dt * dt, dt, dt * dt, dt)
        for s in range(n_steps + 1):
            if status[b, 0] != 0:
                break
            g = step0 + s
            t = t0 + g * dt
            update_state(x, v, E, fib_start, pt_node, pt_xy, fib_muscle, fib_scale, fib_share,
                         elem_muscle, con_node, palate, n_contact, lam_t, lam_v, par, mpar, seg,
                         fstate, mforce, cstate, pen, b, t)
            if g % rec_every == 0 and g // rec_every < rec_x.shape[1]:
                record(x, E, mforce, cstate, pen, n_contact, rec_x, rec_m, rec_cf, rec_pen,
                       rec_E, b, g // rec_every)
            if s == n_steps:
                break
            if implicit != 0:
                for n in range(x.shape[1]):
                    for k in ti.static(range(2)):
                        xo[b, n, k] = x[b, n, k]
                        vo[b, n, k] = v[b, n, k]
                for it_newton in range(max_newton):
                    for n in range(x.shape[1]):
                        for k in ti.static(range(2)):
                            x[b, n, k] = xo[b, n, k] + dt * v[b, n, k]
                    update_state(x, v, E, fib_start, pt_node, pt_xy, fib_muscle, fib_scale,
                                 fib_share, elem_muscle, con_node, palate, n_contact, lam_t,
                                 lam_v, par, mpar, seg, fstate, mforce, cstate, pen, b, t + dt)
                    total_force(w, x, v, X, quads, khat, grad0, E, rot, mass, floor_y, f_ext,
                                fib_start, pt_node, seg, fstate, con_node, n_contact, cstate,
                                par, b)
                    # −G(v) = dt·f − M (v − vo)
                    for n in range(x.shape[1]):
                        for k in ti.static(range(2)):
                            w[b, W_F, n, k] = dt * w[b, W_F, n, k] - mass[n] * (v[b, n, k] - vo[b, n, k])
                    it, rel = pcg(w, dv, x, quads, khat, E, rot, mass, free, floor_y, fib_start,
                                  pt_node, seg, fstate, con_node, n_contact, cstate, k_floor, b,
                                  a_sys, par[b, P_CGTOL], ti.cast(par[b, P_MAXCG], ti.i32))
                    total_cg += it
                    total_newton += 1
                    max_it = ti.max(max_it, it)
                    worst = ti.max(worst, rel)
                    corr = 0.0
                    for n in range(x.shape[1]):
                        for k in ti.static(range(2)):
                            v[b, n, k] = (v[b, n, k] + dv[b, n, k]) * free[n, k]
                            corr = ti.max(corr, ti.abs(dv[b, n, k]))
                    if corr * dt < newton_tol:
                        break
                for n in range(x.shape[1]):
                    for k in ti.static(range(2)):
                        x[b, n, k] = xo[b, n, k] + dt * v[b, n, k]
            else:
                total_force(w, x, v, X, quads, khat, grad0, E, rot, mass, floor_y, f_ext,
                            fib_start, pt_node, seg, fstate, con_node, n_contact, cstate, par, b)
                for n in range(x.shape[1]):
                    for k in ti.static(range(2)):
                        v[b, n, k] = (v[b, n, k] + dt * w[b, W_F, n, k] / mass[n]) * free[n, k]
                        x[b, n, k] = x[b, n, k] + dt * v[b, n, k]
            # divergence watch: non-finite state or runaway penetration
            for n in range(x.shape[1]):
                val = x[b, n, 0] + x[b, n, 1] + v[b, n, 0] + v[b, n, 1]
                if not (val == val and ti.abs(val) < 1.0e9):
                    if status[b, 0] == 0:
                        status[b, 0] = 1
                        status[b, 1] = g + 1
                        status[b, 2] = n
                        status[b, 3] = val
            for e in range(quads.shape[0]):
                J = deformation_gradient(x, quads, grad0, b, e)
                detj = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
                if detj <= 0.05 and status[b, 0] == 0:
                    status[b, 0] = 3
                    status[b, 1] = g + 1
                    status[b, 2] = e
                    status[b, 3] = detj
            for d in range(n_contact):
                if pen[b, d] > par[b, P_PENMAX] and status[b, 0] == 0:
                    status[b, 0] = 2
                    status[b, 1] = g
                    status[b, 2] = con_node[d]
                    status[b, 3] = pen[b, d]
        stats[b, 0] = stats[b, 0] + n_steps
        stats[b, 1] = stats[b, 1] + total_cg
        stats[b, 2] = ti.max(stats[b, 2], worst)
        stats[b, 3] = ti.max(stats[b, 3], max_it)
        stats[b, 4] = stats[b, 4] + total_newton


@ti.kernel
def static_newton(x: NDF, X: NDF, quads: NDI, khat: NDF, grad0: NDF, E: NDF, rot: NDF,
                  mass: NDF, free: NDF, floor_y: NDF, f_ext: NDF, w: NDF, du: NDF,
                  fib_start: NDI, pt_node: NDI, seg: NDF, fstate: NDF, con_node: NDI,
                  cstate: NDF, stats: NDF, corotational: ti.i32, k_floor: ti.f64,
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
                fnorm += (f_ext[b, n, k] * free[n, k]) ** 2
        fnorm = ti.sqrt(fnorm)
        while newton < max_newton:
            for n in range(x.shape[1]):
                for k in ti.static(range(2)):
                    w[b, W_F, n, k] = f_ext[b, n, k]
                if floor_active(x, floor_y, b, n):
                    w[b, W_F, n, 1] = w[b, W_F, n, 1] + k_floor * (floor_y[n] - x[b, n, 1])
            add_internal_force(w, W_F, x, X, quads, khat, grad0, E, rot, b, corotational, -1.0)
            r2 = 0.0
            for n in range(x.shape[1]):
                for k in ti.static(range(2)):
                    r2 += (w[b, W_F, n, k] * free[n, k]) ** 2
            res = ti.sqrt(r2) / ti.max(fnorm, 1e-300)
            if res <= tol or (newton > 0 and corotational == 0):
                break
            for n in range(x.shape[1]):
                du[b, n, 0] = 0.0
                du[b, n, 1] = 0.0
            it, rel = pcg(w, du, x, quads, khat, E, rot, mass, free, floor_y, fib_start,
                          pt_node, seg, fstate, con_node, 0, cstate, k_floor, b,
                          Coef(0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0), cg_tol, max_cg)
            total_cg += it
            for n in range(x.shape[1]):
                for k in ti.static(range(2)):
                    x[b, n, k] = x[b, n, k] + du[b, n, k] * free[n, k]
            newton += 1
        stats[b, 0] = newton
        stats[b, 1] = total_cg
        stats[b, 2] = res
