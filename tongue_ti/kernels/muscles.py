"""The muscles in the time step: Feldman's λ model on macro-fibres (tension, its derivatives and
potential), activation stiffening of the muscle elements, the fibres' force and operator terms
and their part of the banded preconditioner.

A fibre is a polyline of points (``pt_node``: a mesh node, or < 0 for a bony point at ``pt_xy``,
carried by the jaw or the hyoid when they move: kernels.motion);
``seg`` holds each segment's unit tangent and inverse length, ``fstate`` each fibre's tension and
derivatives (layout.FS_*).  Every function sees only its arguments and works on simulation ``b``.
"""
import taichi as ti

from .band import band_add_block
from .motion import Carry, bony_point, lambda_at, motion_at
from .layout import (FS_DT_DL, FS_DT_DV, FS_L_BASE, FS_PSI, FS_T, N_MUSCLES, P_C, P_EEXP, P_EMAX,
                     P_EPASS, P_MU, P_ONSET, SEG_EPS_MM, SEG_INV_LENGTH,
                     SEG_TX, SEG_TY, W_DIAG)


@ti.func
def point_xy(x: ti.template(), pt_node: ti.template(), pt_xy: ti.template(), mv, b, j,
             moving: ti.template()):
    """Fibre point j: its mesh node's position, or its bony point's, where the motion ``mv``
    (a motion.Carry) carries it in the kernel instance with jaw and hyoid motion (``moving``;
    the instance without has the bony points where they are)."""
    n = pt_node[j]
    out = ti.Vector([pt_xy[j, 0], pt_xy[j, 1]])
    if n >= 0:
        out = ti.Vector([x[b, n, 0], x[b, n, 1]])
    if ti.static(moving):
        if n < 0:
            out = bony_point(pt_node, pt_xy, mv, j)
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
        g += ti.Vector([seg[b, j - 1, SEG_TX], seg[b, j - 1, SEG_TY]])
    if j < last:
        g -= ti.Vector([seg[b, j, SEG_TX], seg[b, j, SEG_TY]])
    return g


@ti.func
def muscle_update(x: ti.template(), v: ti.template(), fib_start: ti.template(),
                  pt_node: ti.template(), pt_xy: ti.template(), fib_muscle: ti.template(),
                  fib_scale: ti.template(), fib_share: ti.template(), lam_t: ti.template(),
                  lam_v: ti.template(), par: ti.template(), mpar: ti.template(),
                  seg: ti.template(), fstate: ti.template(), mforce: ti.template(), b, t, h_rate,
                  moving: ti.template()):
    """Fibre lengths, rates and tensions T = ρ_f (exp(c·s(A)) − 1), A = l − λ_f + μ l̇,
    s the C¹ recruitment ramp of width δ = par[P_ONSET] (s = 0 for A ≤ 0), capped.

    With ``h_rate`` > 0 the rate is the step's difference l̇ = (l − l_s)/h_rate from the length
    l_s = fstate[b, f, FS_L_BASE] at the step's base, so that the tension is the gradient of the
    fibre potential Ψ_f(l) = ∫_{l_s}^{l} T ds, stored in fstate[b, f, FS_PSI] (N·mm); else
    l̇ = ∂l/∂x · v and no potential."""
    c = par[b, P_C]
    mu = par[b, P_MU]
    mv = Carry(0.0)
    if ti.static(moving):
        mv = motion_at(lam_t, lam_v, par, b, t)
    for m in ti.static(range(N_MUSCLES)):
        mforce[b, m] = 0.0
    for f in range(fib_start.shape[0] - 1):
        first = fib_start[f]
        last = fib_start[f + 1] - 1
        length = 0.0
        rate = 0.0
        for j in range(first, last):
            d = (point_xy(x, pt_node, pt_xy, mv, b, j + 1, moving)
                 - point_xy(x, pt_node, pt_xy, mv, b, j, moving))
            # smoothed length √(|d|² + ε²) − ε: a segment whose two nodes meet (a crushed
            # element edge) has no kink; ε²/2L ≈ 5e-7 mm for the shortest rest segment
            rho_d = ti.sqrt(d.dot(d) + SEG_EPS_MM * SEG_EPS_MM)
            L = rho_d - SEG_EPS_MM
            tang = d / rho_d
            seg[b, j, SEG_TX] = tang[0]
            seg[b, j, SEG_TY] = tang[1]
            seg[b, j, SEG_INV_LENGTH] = 1.0 / rho_d
            length += L
            rate += tang.dot(point_vec(v, pt_node, b, j + 1) - point_vec(v, pt_node, b, j))
        mi = fib_muscle[f]
        lam = lambda_at(lam_t, lam_v, b, mi, t) * fib_scale[f]
        l_s = fstate[b, f, FS_L_BASE]
        if h_rate > 0.0:
            rate = (length - l_s) / h_rate
        act = length - lam + mu * rate
        rho = mpar[b, mi, 0] * fib_share[f]
        cap = mpar[b, mi, 1] * fib_share[f]
        energy = 0.0
        if h_rate > 0.0:
            # A is linear in l: A = k·l − const, k = 1 + μ/h, so Ψ_f = (Θ(A) − Θ(A_s))/k
            k = 1.0 + mu / h_rate
            energy = (tension_integral(act, rho, cap, c, par[b, P_ONSET])
                      - tension_integral(l_s - lam, rho, cap, c, par[b, P_ONSET])) / k
        T = 0.0
        dT = 0.0
        if act > 0.0:
            # C¹ recruitment: s(A) = A²/2δ below δ, A − δ/2 above (δ = 0 is the sharp λ model);
            # the kink of [A]⁺ made Newton cycle when a fibre sat at its threshold
            d = par[b, P_ONSET]
            s = act - 0.5 * d
            ds = 1.0
            if act < d:
                s = 0.5 * act * act / d
                ds = act / d
            e = ti.exp(c * s)
            T = rho * (e - 1.0)
            dT = rho * c * e * ds
            if T > cap:
                T = cap
                dT = 0.0
        fstate[b, f, FS_T] = T
        fstate[b, f, FS_DT_DL] = dT
        fstate[b, f, FS_DT_DV] = mu * dT
        fstate[b, f, FS_PSI] = energy
        mforce[b, mi] = mforce[b, mi] + T


@ti.func
def tension_integral(A, rho, cap, c, d):
    """Θ(A) = ∫_0^A T(a) da of the capped tension law of muscle_update (N·mm): the C¹ ramp
    a²/2δ below δ by its exponential series (10 terms: exact to 1e-12 for c·δ ≤ 1), the
    exponential closed form above, and cap·(A − A_cap) past the force cap."""
    out = 0.0
    if A > 0.0:
        # where T reaches the cap: in the exponential part (the usual case) or in the ramp
        a_cap = 0.5 * d + ti.log(1.0 + cap / rho) / c
        if d > 0.0 and a_cap < d:
            a_cap = ti.sqrt(2.0 * d * ti.log(1.0 + cap / rho) / c)
        top = ti.min(A, a_cap)
        if d > 0.0:
            a1 = ti.min(top, d)
            kap = c / (2.0 * d)
            term = a1  # κ^k a^(2k+1) / k!, summed over k ≥ 1 with weights 1/(2k+1)
            z = kap * a1 * a1
            for k in ti.static(range(1, 11)):
                term *= z / k
                out += rho * term / (2.0 * k + 1.0)
        if top > d:
            lo = d
            out += rho * ((ti.exp(c * (top - 0.5 * d)) - ti.exp(c * (lo - 0.5 * d))) / c
                          - (top - lo))
        if A > a_cap:
            out += cap * (A - a_cap)
    return out


@ti.func
def update_moduli(E: ti.template(), elem_muscle: ti.template(), mforce: ti.template(),
                  par: ti.template(), mpar: ti.template(), b):
    """E = E_passive + (E_max − E_passive)·min(1, F/F_sat)^p, the largest over an element's
    muscles (p = P_EEXP; 1 is the linear law)."""
    ep = par[b, P_EPASS]
    em = par[b, P_EMAX]
    pw = par[b, P_EEXP]
    for e in range(E.shape[1]):
        s = 0.0
        for m in ti.static(range(N_MUSCLES)):
            if elem_muscle[e, m] > 0.0:
                s = ti.max(s, ti.min(1.0, mforce[b, m] / mpar[b, m, 2]))
        sp = 0.0
        if s > 0.0:
            sp = ti.pow(s, pw)
        E[b, e] = ep + (em - ep) * sp


@ti.func
def add_muscle_force(w: ti.template(), slot, fib_start: ti.template(), pt_node: ti.template(),
                     seg: ti.template(), fstate: ti.template(), b):
    """w[b, slot] += −T ∂l/∂x for every fibre."""
    for f in range(fib_start.shape[0] - 1):
        T = fstate[b, f, FS_T]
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
        T = fstate[b, f, FS_T]
        k_gg = a_mk * fstate[b, f, FS_DT_DL] + a_mc * fstate[b, f, FS_DT_DV]
        if a_mk * T != 0.0 or k_gg != 0.0:
            first = fib_start[f]
            last = fib_start[f + 1] - 1
            s = 0.0
            if ti.static(not diag_only):
                for j in range(first, last + 1):
                    s += fibre_gradient(seg, b, j, first, last).dot(
                        point_slot(w, pslot, pt_node, b, j))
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
                h = a_mk * T * seg[b, j, SEG_INV_LENGTH]
                tx = seg[b, j, SEG_TX]
                ty = seg[b, j, SEG_TY]
                if ti.static(diag_only):
                    for jj in ti.static(range(2)):
                        n = pt_node[j + jj]
                        if n >= 0:
                            w[b, W_DIAG, n, 0] = w[b, W_DIAG, n, 0] + h * (1.0 - tx * tx)
                            w[b, W_DIAG, n, 1] = w[b, W_DIAG, n, 1] + h * (1.0 - ty * ty)
                else:
                    d = point_slot(w, pslot, pt_node, b, j) - point_slot(w, pslot, pt_node, b,
                                                                         j + 1)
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


@ti.func
def fibre_length(xa: ti.template(), pt_node: ti.template(), pt_xy: ti.template(), mv, b, f,
                 fib_start: ti.template(), moving: ti.template()):
    """Length (mm) of fibre f at the positions xa[b] and the motion mv (its bony points),
    its segments smoothed as in muscle_update."""
    length = 0.0
    for j in range(fib_start[f], fib_start[f + 1] - 1):
        d = (point_xy(xa, pt_node, pt_xy, mv, b, j + 1, moving)
             - point_xy(xa, pt_node, pt_xy, mv, b, j, moving))
        length += ti.sqrt(d.dot(d) + SEG_EPS_MM * SEG_EPS_MM) - SEG_EPS_MM
    return length


@ti.func
def band_add_muscles(chol: ti.template(), fib_start: ti.template(), pt_node: ti.template(),
                     fib_long: ti.template(), seg_long: ti.template(), seg: ti.template(),
                     fstate: ti.template(), free: ti.template(), b, a_mk, a_mc):
    """A += a_mk·K_m + a_mc·C_m within the band: each fibre's k·g gᵀ and each segment's
    geometric T/L (I − t tᵀ), except the terms too wide for the band (``fib_long``,
    ``seg_long`` ≥ 0), which go to the Woodbury part."""
    for f in range(fib_start.shape[0] - 1):
        T = fstate[b, f, FS_T]
        k_gg = a_mk * fstate[b, f, FS_DT_DL] + a_mc * fstate[b, f, FS_DT_DV]
        if T != 0.0 or k_gg != 0.0:
            first = fib_start[f]
            last = fib_start[f + 1] - 1
            # every 2×2 block of the fibre through one band_add_block call site (it is
            # inlined: fewer copies, a smaller kernel): first the n_gg point pairs (i, j) of
            # k·g gᵀ, then per segment its two diagonal blocks and the off-diagonal one
            n_pts = last - first + 1
            n_gg = 0
            if k_gg != 0.0 and fib_long[f] < 0:
                n_gg = n_pts * n_pts
            for q in range(n_gg + 3 * (last - first)):
                ni = -1
                nj = -1
                m00 = 0.0
                m01 = 0.0
                m10 = 0.0
                m11 = 0.0
                if q < n_gg:
                    i = first + q // n_pts
                    j = first + q % n_pts
                    ni = pt_node[i]
                    nj = pt_node[j]
                    if ni < nj:  # the band keeps the lower triangle: its mirror pair adds it
                        ni = -1
                    if ni >= 0 and nj >= 0:
                        gi = fibre_gradient(seg, b, i, first, last)
                        gj = fibre_gradient(seg, b, j, first, last)
                        m00 = k_gg * gi[0] * gj[0]
                        m01 = k_gg * gi[0] * gj[1]
                        m10 = k_gg * gi[1] * gj[0]
                        m11 = k_gg * gi[1] * gj[1]
                else:
                    j = first + (q - n_gg) // 3
                    part = (q - n_gg) % 3
                    if seg_long[j] < 0:
                        h = a_mk * T * seg[b, j, SEG_INV_LENGTH]
                        tx = seg[b, j, SEG_TX]
                        ty = seg[b, j, SEG_TY]
                        m00 = h * (1.0 - tx * tx)
                        m01 = -h * tx * ty
                        m10 = m01
                        m11 = h * (1.0 - ty * ty)
                        n0 = pt_node[j]
                        n1 = pt_node[j + 1]
                        if part == 0:
                            ni = n0
                            nj = n0
                        elif part == 1:
                            ni = n1
                            nj = n1
                        elif n0 >= 0 and n1 >= 0:
                            ni = ti.max(n0, n1)
                            nj = ti.min(n0, n1)
                            m00 = -m00
                            m01 = -m01
                            m10 = -m10
                            m11 = -m11
                if ni >= 0 and nj >= 0:
                    band_add_block(chol, b, ni, nj, m00, m01, m10, m11, free[ni, 0],
                                   free[ni, 1], free[nj, 0], free[nj, 1])
