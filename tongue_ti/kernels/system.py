"""The system of one simulation: the state update before an evaluation (muscles, moduli, contact),
the total force and potential, the implicit step's inertia term, the step's base for the
incremental potential, the fold check and the records.
"""
import taichi as ti

from .contact import contact_update, palate_distance
from .fe import add_internal_force
from .layout import (C_DFDP, C_F, C_GAP, C_KX, C_KY, C_PSI, C_P_BASE, FS_L_BASE, FS_PSI,
                     GAP_NONE_MM, GAUSS_SIGN_ETA, GAUSS_SIGN_XI, GAUSS_XI,
                     N_MUSCLES, P_ALPHA, P_BETA, P_CORO, P_KFLOOR, P_VOLUME,
                     SUP_FLOOR, W_F)
from .muscles import add_muscle_force, fibre_length, muscle_update, update_moduli


@ti.func
def floor_active(x: ti.template(), support: ti.template(), b, n):
    """Node n of simulation b below its one-sided floor (``support``: (B, N, SUP_WIDTH))."""
    return x[b, n, 1] < support[b, n, SUP_FLOOR]


@ti.func
def active_set(x: ti.template(), support: ti.template(), cstate: ti.template(), n_contact, b):
    """A signature of which nodes lean on the floor and which touch the palate: a factor
    built with another active set lacks (or has) a stiff one-sided term, so its P⁻¹r can be
    off by the floor-to-tissue stiffness ratio (and a chord check then stops too early)."""
    sig = 0.0
    for n in range(x.shape[1]):
        if floor_active(x, support, b, n):
            sig += n + 1.0
    for d in range(n_contact):
        if cstate[b, d, C_DFDP] > 0.0:
            sig += 1000.0 * (d + 1.0)
    return sig


@ti.func
def set_step_base(xa: ti.template(), xq: ti.template(), cq, fib_start: ti.template(),
                  pt_node: ti.template(), pt_xy: ti.template(), fstate: ti.template(),
                  con_node: ti.template(), palate: ti.template(), n_contact,
                  cstate: ti.template(), b, mv_a, mv_q, moving: ti.template()):
    """The fibre lengths l_s and penetrations p_s at the step's base, from which the
    incremental potential measures the reflex and contact damping: (1 + cq)·l(xa) − cq·l(xq),
    i.e. l at xa (cq = 0, backward Euler from xa), or BDF2's (4 l_n − l_n−1)/3 (xa = x_n,
    xq = x_n−1, cq = 1/3): its rate (l − l_s)/h is then BDF2's second-order derivative of l,
    which the length at the combined positions (4 x_n − x_n−1)/3 is not (l is not linear).
    ``mv_a``, ``mv_q``: the motion (motion.Carry) at the times of xa and xq (where the bony
    points lie in the instance with motion, ``moving``)."""
    for f in range(fib_start.shape[0] - 1):
        length = fibre_length(xa, pt_node, pt_xy, mv_a, b, f, fib_start, moving)
        if cq != 0.0:
            length = ((1.0 + cq) * length
                      - cq * fibre_length(xq, pt_node, pt_xy, mv_q, b, f, fib_start, moving))
        fstate[b, f, FS_L_BASE] = length
    for d in range(n_contact):
        n = con_node[d]
        p_a = ti.max(0.0, -palate_distance(palate, xa[b, n, 0], xa[b, n, 1])[0])
        if cq != 0.0:
            p_q = ti.max(0.0, -palate_distance(palate, xq[b, n, 0], xq[b, n, 1])[0])
            p_a = (1.0 + cq) * p_a - cq * p_q
        cstate[b, d, C_P_BASE] = p_a


@ti.func
def gauss_fold(x: ti.template(), quads: ti.template(), b):
    """The smallest det ∂x/∂ξ over the 2×2 Gauss points of every element (mm², ≤ 0: folded)."""
    worst = 1.0e30
    for e in range(quads.shape[0]):
        p0 = ti.Vector([x[b, quads[e, 0], 0], x[b, quads[e, 0], 1]])
        p1 = ti.Vector([x[b, quads[e, 1], 0], x[b, quads[e, 1], 1]])
        p2 = ti.Vector([x[b, quads[e, 2], 0], x[b, quads[e, 2], 1]])
        p3 = ti.Vector([x[b, quads[e, 3], 0], x[b, quads[e, 3], 1]])
        for gi in ti.static(range(4)):
            xi = GAUSS_XI * GAUSS_SIGN_XI[gi]
            eta = GAUSS_XI * GAUSS_SIGN_ETA[gi]
            # corners (−1,−1), (1,−1), (1,1), (−1,1): ∂x/∂ξ and ∂x/∂η of the bilinear map
            dxi = 0.25 * ((1.0 - eta) * (p1 - p0) + (1.0 + eta) * (p2 - p3))
            deta = 0.25 * ((1.0 - xi) * (p3 - p0) + (1.0 + xi) * (p2 - p1))
            worst = ti.min(worst, dxi[0] * deta[1] - dxi[1] * deta[0])
    return worst


@ti.func
def total_force(w: ti.template(), x: ti.template(), v: ti.template(), X: ti.template(),
                quads: ti.template(), khat: ti.template(), grad0: ti.template(),
                E: ti.template(), lin: ti.template(), mass: ti.template(),
                support: ti.template(), f_ext: ti.template(), fib_start: ti.template(),
                pt_node: ti.template(), seg: ti.template(), fstate: ti.template(),
                con_node: ti.template(), n_contact, cstate: ti.template(), par: ti.template(),
                b, damping: ti.template(), lag_damping, h_damp):
    """w[b, W_F] = f_ext − f_int − f_floor − (αM + βK)v + f_muscle + f_contact; without
    ``damping`` (static) less the βK v term (K the current K_t, or with ``lag_damping`` the
    step's start one).  Returns (Ψ, smallest centre det F): the potential whose gradient is
    minus this force without the αM v term, Ψ = W_tissue + h_damp·½βvᵀKv + Ψ_floor − f_ext·x
    + Σ Ψ_fibre + Σ Ψ_contact (the fibre and contact terms as muscle_update and
    contact_update stored them)."""
    k_floor = par[b, P_KFLOOR]
    alpha_r = par[b, P_ALPHA]
    psi = 0.0
    for n in range(w.shape[2]):
        for k in ti.static(range(2)):
            w[b, W_F, n, k] = f_ext[b, n, k] - alpha_r * mass[n] * v[b, n, k]
            psi -= f_ext[b, n, k] * x[b, n, k]
        if floor_active(x, support, b, n):
            floor = support[b, n, SUP_FLOOR]
            w[b, W_F, n, 1] = w[b, W_F, n, 1] + k_floor * (floor - x[b, n, 1])
            psi += 0.5 * k_floor * (floor - x[b, n, 1]) ** 2
    tissue = add_internal_force(w, W_F, x, X, quads, khat, grad0, E, lin, b,
                                ti.cast(par[b, P_CORO], ti.i32), -1.0, v, par[b, P_BETA], damping,
                                ti.cast(par[b, P_VOLUME], ti.i32), lag_damping)
    psi += tissue[0] + h_damp * tissue[1]
    add_muscle_force(w, W_F, fib_start, pt_node, seg, fstate, b)
    for f in range(fib_start.shape[0] - 1):
        psi += fstate[b, f, FS_PSI]
    for d in range(n_contact):
        n = con_node[d]
        F = cstate[b, d, C_F]
        w[b, W_F, n, 0] = w[b, W_F, n, 0] + F * cstate[b, d, C_KX]
        w[b, W_F, n, 1] = w[b, W_F, n, 1] + F * cstate[b, d, C_KY]
        psi += cstate[b, d, C_PSI]
    return ti.Vector([psi, tissue[2]])


@ti.func
def add_step_inertia(w: ti.template(), v: ti.template(), vo: ti.template(), mass: ti.template(),
                     par: ti.template(), b, h, psi):
    """Turns w[b, W_F] = f (total_force's) into −∇Φ(v) = h·f − M (v − vo) and returns
    Φ(v) = ½|v − vo|²_M + ½hα|v|²_M + ψ, with ψ = Ψ(xo + h v) from total_force (added in this
    order, term by term, so that Φ's rounding is one thing)."""
    phi = psi
    for n in range(v.shape[1]):
        for k in ti.static(range(2)):
            dvo = v[b, n, k] - vo[b, n, k]
            phi += 0.5 * mass[n] * (dvo * dvo + h * par[b, P_ALPHA] * v[b, n, k] ** 2)
            w[b, W_F, n, k] = h * w[b, W_F, n, k] - mass[n] * dvo
    return phi


@ti.func
def record(x: ti.template(), E: ti.template(), mforce: ti.template(), cstate: ti.template(),
           pen: ti.template(), n_contact, rec: ti.template(), b, r):
    # one row of rec per record, laid out as kernels.state.record_layout says: the node
    # positions (2N), the muscle forces (7), the contact forces (D), the penetrations (D), the
    # moduli (E) and the smallest signed palate distance of a contact node (1)
    n_nodes = x.shape[1]
    n_dorsal = cstate.shape[1]
    o_m = 2 * n_nodes
    o_cf = o_m + N_MUSCLES
    o_pen = o_cf + n_dorsal
    o_E = o_pen + n_dorsal
    for n in range(n_nodes):
        rec[b, r, 2 * n] = x[b, n, 0]
        rec[b, r, 2 * n + 1] = x[b, n, 1]
    for m in ti.static(range(N_MUSCLES)):
        rec[b, r, o_m + m] = mforce[b, m]
    for d in range(n_contact):
        rec[b, r, o_cf + d] = cstate[b, d, C_F]
        rec[b, r, o_pen + d] = pen[b, d]
    gap = GAP_NONE_MM
    for d in range(n_contact):
        gap = ti.min(gap, cstate[b, d, C_GAP])
    rec[b, r, o_E + E.shape[1]] = gap
    for e in range(E.shape[1]):
        rec[b, r, o_E + e] = E[b, e]


@ti.func
def update_state(muscles: ti.template(), contact: ti.template(), control: ti.template(),
                 state: ti.template(), b, t, with_moduli, h_rate, moving: ti.template()):
    """Muscle tensions, the activation-stiffened moduli (unless ``with_moduli`` is 0: the
    incremental potential keeps them at the step's start), contact state of simulation ``b``
    at time ``t`` (argpacks as in layout.PACK_MEMBERS); ``h_rate`` > 0 measures the reflex
    and contact rates by the step's difference over h_rate (muscle_update); ``moving``: the
    kernel instance whose bony points move with the jaw and the hyoid."""
    muscle_update(state.x, state.v, muscles.fib_start, muscles.pt_node, muscles.pt_xy,
                  muscles.fib_muscle, muscles.fib_scale, muscles.fib_share, control.lam_t,
                  control.lam_v, control.par, control.mpar, state.seg, state.fstate,
                  state.mforce, b, t, h_rate, moving)
    if with_moduli != 0:
        update_moduli(state.E, muscles.elem_muscle, state.mforce, control.par, control.mpar, b)
    contact_update(state.x, state.v, contact.con_node, contact.palate, contact.n_contact,
                   control.par, state.cstate, state.pen, b, h_rate)
