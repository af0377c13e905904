"""The command schedule and the prescribed motion of the jaw and the hyoid in the time step.

The schedule ``lam_t`` (B, K), ``lam_v`` (B, K, LAM_WIDTH) holds at each knot the seven λ and
the jaw angle θ (rad) and hyoid offset h (mm) (columns layout.LV_*), piecewise linear between
the knots.  When ``par[b, P_MOTION]`` is set the jaw rotates by θ(t) about the condyle c
(P_CONDYLE_*), which glides by θ·g (P_GLIDE_*, mm/rad), and the hyoid translates by h(t).  A
point p carried with weights (w_m, w_h) by the mandible and the hyoid is displaced by

    d(p) = w_m·((R(θ) − I)(p − c) + θ·g) + w_h·h,

exactly zero at θ = 0, h = 0.  The fixed nodes follow X + d (a step of size h from the base xo
gives them the velocity (X + d(t_end) − xo)/h, which the Newton corrections do not change), a
floor node's one-sided floor lies at its rest level + d_y (``state.support``), and a bony
fibre point carried by the mandible or the hyoid (``pt_node`` PT_MANDIBLE, PT_HYOID, or both:
PT_HYOID_JAW) lies at pt_xy + d.  Without P_MOTION none of this runs: the fixed nodes stay where they are, at rest
velocity 0, the floors at their rest level.
"""
import taichi as ti

from .layout import (LV_HYOID_X, LV_HYOID_Y, LV_JAW, NO_FLOOR_MM, P_CONDYLE_X, P_CONDYLE_Y,
                     P_GLIDE_X, P_GLIDE_Y, P_MOTION, PT_HYOID, PT_HYOID_JAW, PT_MANDIBLE,
                     SUP_FLOOR, SUP_HYOID, SUP_MANDIBLE)

# the motion at one time: (on, condyle x, y, cos θ − 1, sin θ, glide x, y (θ·g), hyoid x, y)
Carry = ti.types.vector(9, ti.f64)
M_ON, M_CX, M_CY, M_COSM1, M_SIN, M_GX, M_GY, M_HX, M_HY = range(9)


@ti.func
def lambda_at(lam_t: ti.template(), lam_v: ti.template(), b, m, t):
    """Column m of the schedule at time t, piecewise linear (held constant outside the knots):
    λ of muscle m for m < 7, the jaw angle and the hyoid offset after (layout.LV_*)."""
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


@ti.func
def motion_at(lam_t: ti.template(), lam_v: ti.template(), par: ti.template(), b, t):
    """The jaw and hyoid of simulation b at time t (a Carry; all zero without P_MOTION)."""
    out = Carry(0.0)
    if par[b, P_MOTION] != 0.0:
        th = lambda_at(lam_t, lam_v, b, LV_JAW, t)
        half = ti.sin(0.5 * th)
        out = Carry(1.0, par[b, P_CONDYLE_X], par[b, P_CONDYLE_Y], -2.0 * half * half,
                    ti.sin(th), th * par[b, P_GLIDE_X], th * par[b, P_GLIDE_Y],
                    lambda_at(lam_t, lam_v, b, LV_HYOID_X, t),
                    lambda_at(lam_t, lam_v, b, LV_HYOID_Y, t))
    return out


@ti.func
def carried(mv, px, py, wm, wh):
    """d(p) of the module docstring: the displacement (mm) of rest point (px, py) carried with
    weights wm by the mandible and wh by the hyoid."""
    rx = px - mv[M_CX]
    ry = py - mv[M_CY]
    return ti.Vector([wm * (mv[M_COSM1] * rx - mv[M_SIN] * ry + mv[M_GX]) + wh * mv[M_HX],
                      wm * (mv[M_SIN] * rx + mv[M_COSM1] * ry + mv[M_GY]) + wh * mv[M_HY]])


@ti.func
def bony_point(pt_node: ti.template(), pt_xy: ti.template(), mv, j):
    """Where bony fibre point j lies: pt_xy, carried by its bone when the motion is on."""
    out = ti.Vector([pt_xy[j, 0], pt_xy[j, 1]])
    if mv[M_ON] != 0.0:
        code = pt_node[j]
        wm = 0.0
        wh = 0.0
        if code == PT_MANDIBLE or code == PT_HYOID_JAW:
            wm = 1.0
        if code == PT_HYOID or code == PT_HYOID_JAW:
            wh = 1.0
        out += carried(mv, out[0], out[1], wm, wh)
    return out


@ti.func
def prescribe(mesh: ti.template(), control: ti.template(), state: ti.template(), b, h, t_end):
    """A (sub-)step of size h from the base xo ending at t_end: the fixed DOFs' velocity that
    brings them to their carried position X + d(t_end), and the floor levels at t_end (only
    with P_MOTION; otherwise nothing changes)."""
    if control.par[b, P_MOTION] != 0.0:
        mv = motion_at(control.lam_t, control.lam_v, control.par, b, t_end)
        for n in range(state.x.shape[1]):
            wm = state.support[b, n, SUP_MANDIBLE]
            wh = state.support[b, n, SUP_HYOID]
            d = carried(mv, mesh.X[n, 0], mesh.X[n, 1], wm, wh)
            for k in ti.static(range(2)):
                if mesh.free[n, k] == 0.0:
                    state.v[b, n, k] = (mesh.X[n, k] + d[k] - state.xo[b, n, k]) / h
            if mesh.floor_y[n] > 0.5 * NO_FLOOR_MM:
                state.support[b, n, SUP_FLOOR] = mesh.floor_y[n] + d[1]
