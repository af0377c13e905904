"""Tongue–palate contact in the time step: the signed distance to the palate polyline and the
Marhefka–Orin force F = k·p^n·(1 + μ·ṗ) of each dorsal node, its potential and its operator.

``cstate`` holds each contact node's gradient, force and derivatives (layout.C_*).  Every function
sees only its arguments and works on simulation ``b``.
"""
import taichi as ti

from .layout import (C_DFDP, C_DFDV, C_F, C_GAP, C_KT, C_KX, C_KY, C_PSI, C_P_BASE, C_P_CHORD,
                     GAP_NONE_MM, PEN_FLOOR_MM, P_CALPHA, P_CMU, P_CN, W_DIAG)


@ti.func
def palate_distance(palate: ti.template(), px, py):
    """(signed distance to the palatal polyline, > 0 on the oral side, 1e30 beyond the palate's
    ends; its gradient k (unit, into the oral cavity); 1/distance where the nearest point is an
    interior vertex, else 0) of the point (px, py).

    The distance is the true one, continuous in (px, py): along a segment's normal where the
    nearest point is inside that segment, |x − v| where it is a vertex v (signed by the
    pseudo-normal, the mean of the two segments' normals).  Taking the nearest segment's normal
    distance there instead jumps where the nearest segment switches, which is no potential: a
    line search on a node near a vertex could then never lower it (docs S15).  The curvature
    (I − k kᵀ)/|x − v| of the vertex distance is the contact's tangential stiffness."""
    S = palate.shape[0] - 1
    best = 1.0e30
    best_s = 0
    best_u = 0.0
    beyond = 0
    for s in range(S):
        ax = palate[s, 0]
        ay = palate[s, 1]
        ex = palate[s + 1, 0] - ax
        ey = palate[s + 1, 1] - ay
        u = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)
        out = 0
        if u < 0.0:
            u = 0.0
            if s == 0:
                out = 1
        if u > 1.0:
            u = 1.0
            if s == S - 1:
                out = 1
        qx = ax + u * ex - px
        qy = ay + u * ey - py
        dist = ti.sqrt(qx * qx + qy * qy)
        if dist < best:
            best = dist
            best_s = s
            best_u = u
            beyond = out
    s = best_s
    ax = palate[s, 0]
    ay = palate[s, 1]
    ex = palate[s + 1, 0] - ax
    ey = palate[s + 1, 1] - ay
    L = ti.sqrt(ex * ex + ey * ey)
    nx = ey / L  # normal pointing to the oral side (below a front→back palate)
    ny = -ex / L
    sd = 1.0e30
    kx = nx
    ky = ny
    curv = 0.0
    if beyond == 0:
        vtx = -1  # the nearest point is vertex vtx (interior), else inside segment s
        if best_u == 0.0:
            vtx = s
        elif best_u == 1.0:
            vtx = s + 1
        if vtx < 0:
            sd = (px - ax) * nx + (py - ay) * ny
        else:
            # pseudo-normal at the vertex: the mean of its two segments' normals
            ox = palate[vtx, 0] - palate[vtx - 1, 0]
            oy = palate[vtx, 1] - palate[vtx - 1, 1]
            lo = ti.sqrt(ox * ox + oy * oy)
            fx = palate[vtx + 1, 0] - palate[vtx, 0]
            fy = palate[vtx + 1, 1] - palate[vtx, 1]
            lf = ti.sqrt(fx * fx + fy * fy)
            mx = oy / lo + fy / lf
            my = -ox / lo - fx / lf
            dx = px - palate[vtx, 0]
            dy = py - palate[vtx, 1]
            sign = 1.0
            if dx * mx + dy * my < 0.0:
                sign = -1.0
            sd = sign * best
            if best > 1.0e-12:
                kx = sign * dx / best
                ky = sign * dy / best
                curv = 1.0 / best
            else:
                ml = ti.sqrt(mx * mx + my * my)
                kx = mx / ml
                ky = my / ml
    return ti.Vector([sd, kx, ky, curv])


@ti.func
def contact_update(x: ti.template(), v: ti.template(), con_node: ti.template(),
                   palate: ti.template(), n_contact, par: ti.template(), cstate: ti.template(),
                   pen: ti.template(), b, h_rate):
    """Penetration p of each dorsal node beyond the palatal polyline (segment projection),
    normal k into the oral cavity, F = p^n (α + μ ṗ) ≥ 0 and its derivatives, with ṗ = −k·v,
    or with ``h_rate`` > 0 the step's difference ṗ = (p − p_s)/h_rate from the penetration p_s =
    cstate[b, d, C_P_BASE] at the step's base; then F = dΨ_c/dp with Ψ_c = ∫_0^p F stored in
    cstate[b, d, C_PSI] (N·mm)."""
    alpha = par[b, P_CALPHA]
    mu = par[b, P_CMU]
    ne = par[b, P_CN]
    for d in range(n_contact):
        n = con_node[d]
        near = palate_distance(palate, x[b, n, 0], x[b, n, 1])
        sd = near[0]
        kx = near[1]
        ky = near[2]
        p = 0.0
        F = 0.0
        Fp = 0.0
        Fv = 0.0
        Ft = 0.0
        energy = 0.0
        if sd < 0.0:
            p = -sd
            pdot = -(kx * v[b, n, 0] + ky * v[b, n, 1])
            if h_rate > 0.0:
                p_s = cstate[b, d, C_P_BASE]
                pdot = (p - p_s) / h_rate
                # F(q) = q^n (a0 + bc q) on [q*, p], zero below q* (the damping's pull clamped)
                bc = mu / h_rate
                a0 = alpha - bc * p_s
                q_lo = 0.0
                if bc > 0.0:
                    q_lo = ti.max(0.0, -a0 / bc)
                if p > q_lo:
                    energy = contact_primitive(p, a0, bc, ne) - contact_primitive(q_lo, a0, bc, ne)
            pn = ti.pow(p, ne)
            F = pn * (alpha + mu * pdot)
            if F > 0.0:
                # chord of p^n from the step's start penetration p0 (the secant through 0
                # when the step started out of contact): close to the tangent in steady
                # contact (fast Newton), never shallower than the tangent at p0
                p0 = cstate[b, d, C_P_CHORD]
                slope = ti.pow(ti.max(p, PEN_FLOOR_MM), ne - 1.0)
                if p0 > 0.0:
                    if ti.abs(p - p0) > 1.0e-3 * p0:
                        slope = (pn - ti.pow(p0, ne)) / (p - p0)
                    else:
                        slope = ne * ti.pow(ti.max(p, PEN_FLOOR_MM), ne - 1.0)
                Fp = slope * (alpha + mu * pdot)
                Fv = mu * pn
                Fp = ti.max(Fp, 0.0)
                if near[3] > 0.0:
                    # a vertex's distance turns its force with the node: F (I − k kᵀ)/p
                    Ft = F / ti.max(p, PEN_FLOOR_MM)
            else:
                F = 0.0
        cstate[b, d, C_KX] = kx
        cstate[b, d, C_KY] = ky
        cstate[b, d, C_F] = F
        cstate[b, d, C_DFDP] = Fp
        cstate[b, d, C_DFDV] = Fv
        cstate[b, d, C_GAP] = ti.min(sd, GAP_NONE_MM)
        cstate[b, d, C_PSI] = energy
        cstate[b, d, C_KT] = Ft
        pen[b, d] = p


@ti.func
def contact_primitive(q, a0, bc, ne):
    """∫_0^q s^n (a0 + bc·s) ds."""
    out = 0.0
    if q > 0.0:
        qn1 = ti.pow(q, ne + 1.0)
        out = a0 * qn1 / (ne + 1.0) + bc * qn1 * q / (ne + 2.0)
    return out


@ti.func
def add_contact_operator(w: ti.template(), yslot, pslot, con_node: ti.template(), n_contact,
                         cstate: ti.template(), b, a_ck, a_cc, diag_only: ti.template()):
    for d in range(n_contact):
        k = a_ck * cstate[b, d, C_DFDP] + a_cc * cstate[b, d, C_DFDV]
        kt = a_ck * cstate[b, d, C_KT]  # tangential: k_t (I − k kᵀ) at a palate vertex
        if k != 0.0 or kt != 0.0:
            n = con_node[d]
            kx = cstate[b, d, C_KX]
            ky = cstate[b, d, C_KY]
            if ti.static(diag_only):
                w[b, W_DIAG, n, 0] = w[b, W_DIAG, n, 0] + k * kx * kx + kt * (1.0 - kx * kx)
                w[b, W_DIAG, n, 1] = w[b, W_DIAG, n, 1] + k * ky * ky + kt * (1.0 - ky * ky)
            else:
                px = w[b, pslot, n, 0]
                py = w[b, pslot, n, 1]
                s = (k - kt) * (kx * px + ky * py)
                w[b, yslot, n, 0] = w[b, yslot, n, 0] + s * kx + kt * px
                w[b, yslot, n, 1] = w[b, yslot, n, 1] + s * ky + kt * py
