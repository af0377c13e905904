"""The fused time step: tissue, muscles (Feldman λ model), tongue–palate contact, PCG.

One launch of :func:`run_steps` advances every simulation of a batch by ``n_steps`` linearly
implicit steps and records the state every ``rec_every`` steps; simulation ``b`` is owned by one
thread of the outermost loop, everything inside runs serially (see ``fe.py``).

Backward-Euler linearisation of M dv/dt = f(x, v), with K = −∂f/∂x and C = −∂f/∂v:

    (M + dt·C + dt²·K) Δv = dt·(f(x, v) − dt·K v),   v ← v + Δv,   x ← x + dt·v.

f = f_ext − f_int − f_floor − (αM + βK_t) v + f_muscle + f_contact.  K and C gather the tissue
(warped stiffness K_t, Rayleigh damping), the one-sided floor, the muscles (dT/dl·g gᵀ plus the
geometric term T·∂²l/∂x², and reflex damping dT/dl̇·g gᵀ) and the contact (k kᵀ times the
chord of p^n from the step's start penetration p0 — near the tangent in steady contact; the
secant F/p through 0 when the step started out of contact and after three slow iterations,
since with n < 1 the tangent of p^n makes Newton jump out of the palate and back forever —
and dF/dṗ).  Every operator
application is matrix-free; the preconditioner is the banded Cholesky + Woodbury factor of the
same matrix (band.py), refreshed only when a solve needs it.

Array arguments (internal units N, mm, s), passed as one argpack per group (PACK_MEMBERS;
the kernel bodies name them pack.member, e.g. state.x, mesh.free):
  mesh     X (N,2), quads (E,4) i32, khat (E,8,8), grad0 (E,5,2), mass (N,), free (N,2),
           floor_y (N,)
  muscles  fib_start (F+1,) i32 first point of each fibre; pt_node (P,) i32 mesh node of each
           fibre point or −1 for a bony point at pt_xy (P,2); fib_muscle (F,) i32;
           fib_scale (F,) λ scale (rest length / longest rest fibre of the muscle);
           fib_share (F,) share of the muscle's capacity; elem_muscle (E,7) membership 0/1
  contact  con_node (D,) i32 dorsal nodes tested; palate (S+1,2) polyline front→back;
           n_contact the number of them tested (0 without a palate)
  control  lam_t (B,K) knot times s, lam_v (B,K,7) λ at the knots in mm (piecewise linear);
           par (B, N_PAR) see P_*; mpar (B,7,3) per muscle: ρ (N), force cap (N), F_sat (N)
  state    x, v, dv (B,N,2), xo, vo (B,N,2) the step's base state (start of step, or the BDF2
           combination); xp, vp (B,N,2) the start of the previous step (BDF2 history);
           E (B,E) Pa; rot (B,E,fe.ROT_WIDTH) each element's linearisation
           (fe.add_internal_force); w (B,6,N,2) CG scratch; f_ext (B,N,2);
           seg (B,P,3) unit tangent and 1/length of the segment from point j to j+1;
           fstate (B,F,5) tension T, dT/dl, dT/dl̇, l at the step's base, Ψ_f; mforce (B,7);
           cstate (B,D,C_WIDTH) per contact node, columns C_*: 0–1 k (the gradient of the
           signed palate distance, into the mouth), 2 force F, 3 dF/dp, 4 dF/dṗ, 5 the
           penetration p0 of the contact chord, 6 signed distance to the palate (mm, < 0
           inside), 7 p at the step's base, 8 Ψ_c, 9 tangential stiffness F/p at a palate
           vertex; pen (B,D) penetration mm
  records  rec (B,R,W) one row per record (record(), kernels.state.record_layout): node
           positions, muscle forces, contact forces, penetrations, moduli and the smallest
           signed palate distance of a contact node (mm);
           status (B,ST_WIDTH), columns ST_*: code (0 ok, 1 non-finite state, 2 penetration
           beyond limit, 3 an element's area ratio det F below 0.05 at its centre, 4 a Newton
           step diverged, 5 no sub-step lowers the incremental potential), step, node or
           element, value, the crushed element + 1 of a diverged step, its area ratio;
           stats (B,len(STATS)), columns S_* named by STATS: steps, CG iterations, worst CG
           residual, max CG its per solve, Newton iterations (solves), band factorisations,
           chord steps that ended a time step's iterations, steps whose Newton iterations
           stopped at P_NEWTON without converging, line-search back-tracks, step splits, the
           largest relative rise of the incremental potential from one accepted Newton iterate
           to the next (round-off: Armijo allows 1e-12·|Φ|)
  precond  chol (B, 2N, 2(hb+1)) banded Cholesky factor by rows and by columns (band.py);
           fib_long (F,), seg_long (P,) i32 Woodbury slot of a fibre's g gᵀ or a segment's
           geometric term too wide for the band, else −1 (state.long_terms); slot_fib (m,)
           the fibre of each slot, slot_seg (m,) its segment (−1: the fibre's g gᵀ term);
           ut (B,m,2N) Ũ, wb (B,m+1,2N) (L Lᵀ)⁻¹Ũ and a flat scratch row; sfac (B,m,m+4)
           Cholesky factor of I + ŨᵀW, scratch, flags; solver (B,4) the factor's age, its
           active set, its h, a pending Woodbury set-up
"""
import taichi as ti

from ..muscles import SEGMENT_EPS_MM
from .band import band_add_block, band_add_tissue, band_clear, band_factor, band_precondition
from .fe import (NDF, NDI, ROT_BASE, ROT_LINEAR, add_internal_force, add_stiffness_action,
                 add_stiffness_diagonal, deformation_gradient)
from .problem import N_MUSCLES

W_R, W_Z, W_P, W_Q, W_DIAG, W_F = 0, 1, 2, 3, 4, 5

# par columns
P_ALPHA, P_BETA, P_KFLOOR, P_EPASS, P_EMAX, P_C, P_MU = 0, 1, 2, 3, 4, 5, 6
P_CALPHA, P_CMU, P_CN, P_PENMAX, P_CORO, P_CGTOL, P_MAXCG, P_TIME0 = 7, 8, 9, 10, 11, 12, 13, 14
P_NEWTON, P_NEWTON_TOL, P_PRECOND, P_REFACTOR, P_CHORD, P_BDF2 = 15, 16, 17, 18, 19, 20
P_ONSET = 21
P_NEWTON_DT = 22
P_VMAX = 23
P_EEXP = 24  # activation-stiffening exponent p: E = E_p + (E_max − E_p)·min(1, F/F_sat)^p
P_POTENTIAL = 25  # 1: each implicit step minimises its incremental potential (line search)
P_VOLUME = 26  # volumetric energy: 0 ½(J − 1)², 1 the barrier J − 1 − ln J (fe.volumetric_energy)
N_PAR = 27
# columns of the state arrays (the header says what each holds)
(C_KX, C_KY, C_F, C_DFDP, C_DFDV, C_P_CHORD, C_GAP, C_P_BASE, C_PSI, C_KT) = range(10)
C_WIDTH = 10  # cstate (B, D, C_WIDTH): per contact node
# seg (B, P, 3): the unit tangent and 1/length of the segment from fibre point j to j+1
SEG_TX, SEG_TY, SEG_INV_LENGTH = 0, 1, 2
# fstate (B, F, 5): per fibre, the tension T, dT/dl, dT/dl̇, the length at the step's base, Ψ_f
FS_T, FS_DT_DL, FS_DT_DV, FS_L_BASE, FS_PSI = 0, 1, 2, 3, 4
# solver (B, 4): the preconditioner factor's age in solves (−1: none), the active set it was
# built with, its h, whether its Woodbury set-up is pending (kernels.state.reset_solver)
SV_FACTOR_AGE, SV_FACTOR_SET, SV_H, SV_WOODBURY_PENDING = 0, 1, 2, 3
(ST_CODE, ST_STEP, ST_WHERE, ST_VALUE, ST_CRUSHED, ST_RATIO) = range(6)
ST_WIDTH = 6  # status (B, ST_WIDTH)
STATS = ("steps", "cg_iterations", "worst_cg_residual", "max_cg_per_solve", "newton_iterations",
         "factorizations", "chord_steps", "unconverged_steps", "line_search_backtracks",
         "split_steps", "potential_rise_rel")  # stats (B, len(STATS)), by column
(S_STEPS, S_CG, S_WORST_CG, S_MAX_CG, S_NEWTON, S_FACTOR, S_CHORD, S_UNCONV, S_BACKTRACK,
 S_SPLIT, S_RISE) = range(len(STATS))
ARMIJO_C = 1.0e-4  # sufficient decrease: Φ(v + a·dv) ≤ Φ(v) + c·a·∇Φ·dv
MAX_BACKTRACKS = 20  # halvings of a Newton step before the time step is split
MAX_SPLITS = 8  # a step is split into sub-steps down to dt / 2^MAX_SPLITS
MIN_SUBSTEP = 0.5 ** MAX_SPLITS
# Gauss points of the 2×2 rule (ξ, η = ±1/√3): a quad folds when det ∂x/∂ξ ≤ 0 at one of them
GAUSS_XI = 0.5773502691896257
GAUSS_SIGN_XI = (-1.0, 1.0, 1.0, -1.0)
GAUSS_SIGN_ETA = (-1.0, -1.0, 1.0, 1.0)
PRECOND_JACOBI, PRECOND_BAND = 0, 1
SEG_EPS_MM = SEGMENT_EPS_MM  # smoothing length of a fibre segment (muscle_update)
GAP_NONE_MM = 1.0e3  # recorded palate distance of a node beyond the ends of the palate
PEN_FLOOR_MM = 1.0e-4  # p^(n−1) in dF/dp is evaluated at max(p, this) (it is singular at 0)

Coef = ti.types.vector(7, ti.f64)  # a_m, a_kt, a_floor, a_mk, a_mc, a_ck, a_cc

# The kernels' arguments, grouped as in the module docstring: one argpack per group, whose
# member names are the names the kernel bodies use (kernels.state.pack fills them from
# MeshArrays, MuscleArrays, ContactArrays and BatchState).  Taichi counts each pack and each
# member as one of the 64 argument slots of the x64 backend: run_steps uses 63.
PACK_MEMBERS = {
    "mesh": ("X", "quads", "khat", "grad0", "mass", "free", "floor_y"),
    "muscles": ("fib_start", "pt_node", "pt_xy", "fib_muscle", "fib_scale", "fib_share",
                "elem_muscle"),
    "contact": ("con_node", "palate", "n_contact"),
    "control": ("lam_t", "lam_v", "par", "mpar"),
    "state": ("x", "v", "dv", "xo", "vo", "xp", "vp", "E", "rot", "w", "f_ext", "seg", "fstate",
              "mforce", "cstate", "pen"),
    "records": ("rec", "status", "stats"),
    "precond": ("chol", "fib_long", "seg_long", "slot_fib", "slot_seg", "ut", "wb", "sfac",
                "solver"),
}
_INT_MEMBERS = {"quads", "fib_start", "pt_node", "fib_muscle", "con_node", "fib_long",
                "seg_long", "slot_fib", "slot_seg"}


def _pack_type(group):
    return ti.types.argpack(**{name: ti.i32 if name == "n_contact" else
                               NDI if name in _INT_MEMBERS else NDF
                               for name in PACK_MEMBERS[group]})


Mesh, Muscles, Contact, Control, State, Records, Precond = (_pack_type(g) for g in PACK_MEMBERS)
PACK_TYPES = dict(zip(PACK_MEMBERS, (Mesh, Muscles, Contact, Control, State, Records, Precond)))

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
def active_set(x: ti.template(), floor_y: ti.template(), cstate: ti.template(), n_contact, b):
    """A signature of which nodes lean on the floor and which touch the palate: a factor
    built with another active set lacks (or has) a stiff one-sided term, so its P⁻¹r can be
    off by the floor-to-tissue stiffness ratio (and a chord check then stops too early)."""
    sig = 0.0
    for n in range(x.shape[1]):
        if floor_active(x, floor_y, b, n):
            sig += n + 1.0
    for d in range(n_contact):
        if cstate[b, d, C_DFDP] > 0.0:
            sig += 1000.0 * (d + 1.0)
    return sig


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
        g += ti.Vector([seg[b, j - 1, SEG_TX], seg[b, j - 1, SEG_TY]])
    if j < last:
        g -= ti.Vector([seg[b, j, SEG_TX], seg[b, j, SEG_TY]])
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
                  seg: ti.template(), fstate: ti.template(), mforce: ti.template(), b, t, h_fd):
    """Fibre lengths, rates and tensions T = ρ_f (exp(c·s(A)) − 1), A = l − λ_f + μ l̇,
    s the C¹ recruitment ramp of width δ = par[P_ONSET] (s = 0 for A ≤ 0), capped.

    With ``h_fd`` > 0 the rate is the step's difference l̇ = (l − l_s)/h_fd from the length
    l_s = fstate[b, f, FS_L_BASE] at the step's base, so that the tension is the gradient of the
    fibre potential Ψ_f(l) = ∫_{l_s}^{l} T ds, stored in fstate[b, f, FS_PSI] (N·mm); else
    l̇ = ∂l/∂x · v and no potential."""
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
        if h_fd > 0.0:
            rate = (length - l_s) / h_fd
        act = length - lam + mu * rate
        rho = mpar[b, mi, 0] * fib_share[f]
        cap = mpar[b, mi, 1] * fib_share[f]
        energy = 0.0
        if h_fd > 0.0:
            # A is linear in l: A = k·l − const, k = 1 + μ/h, so Ψ_f = (Θ(A) − Θ(A_s))/k
            k = 1.0 + mu / h_fd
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


# --------------------------------------------------------------------------------------------
# Contact (paper eq. 1, Marhefka & Orin)
# --------------------------------------------------------------------------------------------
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
                   pen: ti.template(), b, h_fd):
    """Penetration p of each dorsal node beyond the palatal polyline (segment projection),
    normal k into the oral cavity, F = p^n (α + μ ṗ) ≥ 0 and its derivatives, with ṗ = −k·v,
    or with ``h_fd`` > 0 the step's difference ṗ = (p − p_s)/h_fd from the penetration p_s =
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
            if h_fd > 0.0:
                p_s = cstate[b, d, C_P_BASE]
                pdot = (p - p_s) / h_fd
                # F(q) = q^n (a0 + bc q) on [q*, p], zero below q* (the damping's pull clamped)
                bc = mu / h_fd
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
def fibre_length(xa: ti.template(), pt_node: ti.template(), pt_xy: ti.template(), b, f,
                 fib_start: ti.template()):
    """Length (mm) of fibre f at the positions xa[b], its segments smoothed as in muscle_update."""
    length = 0.0
    for j in range(fib_start[f], fib_start[f + 1] - 1):
        d = point_xy(xa, pt_node, pt_xy, b, j + 1) - point_xy(xa, pt_node, pt_xy, b, j)
        length += ti.sqrt(d.dot(d) + SEG_EPS_MM * SEG_EPS_MM) - SEG_EPS_MM
    return length


@ti.func
def set_step_base(xa: ti.template(), xq: ti.template(), cq, fib_start: ti.template(),
                  pt_node: ti.template(), pt_xy: ti.template(), fstate: ti.template(),
                  con_node: ti.template(), palate: ti.template(), n_contact,
                  cstate: ti.template(), b):
    """The fibre lengths l_s and penetrations p_s at the step's base, from which the
    incremental potential measures the reflex and contact damping: (1 + cq)·l(xa) − cq·l(xq),
    i.e. l at xa (cq = 0, backward Euler from xa), or BDF2's (4 l_n − l_n−1)/3 (xa = x_n,
    xq = x_n−1, cq = 1/3): its rate (l − l_s)/h is then BDF2's second-order derivative of l,
    which the length at the combined positions (4 x_n − x_n−1)/3 is not (l is not linear)."""
    for f in range(fib_start.shape[0] - 1):
        length = fibre_length(xa, pt_node, pt_xy, b, f, fib_start)
        if cq != 0.0:
            length = (1.0 + cq) * length - cq * fibre_length(xq, pt_node, pt_xy, b, f, fib_start)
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


# --------------------------------------------------------------------------------------------
# The banded preconditioner matrix (see band.py)
# --------------------------------------------------------------------------------------------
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


@ti.func
def band_assemble(chol: ti.template(), x: ti.template(), quads: ti.template(),
                  khat: ti.template(), E: ti.template(), rot: ti.template(),
                  mass: ti.template(), free: ti.template(), floor_y: ti.template(),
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
            chol[b, 2 * n + k, 0] = a[0] * mass[n] * free[n, k]
        if floor_active(x, floor_y, b, n):
            chol[b, 2 * n + 1, 0] = chol[b, 2 * n + 1, 0] + a[2] * k_floor * free[n, 1]
    band_add_tissue(chol, quads, khat, E, rot, free, b, a[1])
    band_add_muscles(chol, fib_start, pt_node, fib_long, seg_long, seg, fstate, free, b, a[3],
                     a[4])
    for d in range(n_contact):
        k = a[5] * cstate[b, d, C_DFDP] + a[6] * cstate[b, d, C_DFDV]
        kt = a[5] * cstate[b, d, C_KT]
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
            k_gg = a[3] * fstate[b, f, FS_DT_DL] + a[4] * fstate[b, f, FS_DT_DV]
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
            h = a[3] * fstate[b, f, FS_T] * seg[b, j, SEG_INV_LENGTH]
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


# --------------------------------------------------------------------------------------------
# The system operator and the PCG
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
def pcg(w: ti.template(), sol: ti.template(), v: ti.template(), x: ti.template(),
        quads: ti.template(), khat: ti.template(), E: ti.template(), rot: ti.template(),
        mass: ti.template(), free: ti.template(), floor_y: ti.template(),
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
            operator_diagonal(w, x, quads, khat, E, rot, mass, free, floor_y, fib_start,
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
        apply_operator(w, W_Q, W_P, x, quads, khat, E, rot, mass, free, floor_y, fib_start,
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
        if floor_active(x, floor_y, b, n):
            w[b, W_F, n, 1] = w[b, W_F, n, 1] + k_floor * (floor_y[n] - x[b, n, 1])
            psi += 0.5 * k_floor * (floor_y[n] - x[b, n, 1]) ** 2
    tissue = add_internal_force(w, W_F, x, X, quads, khat, grad0, E, rot, b,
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
def update_state(x: ti.template(), v: ti.template(), E: ti.template(), fib_start: ti.template(),
                 pt_node: ti.template(), pt_xy: ti.template(), fib_muscle: ti.template(),
                 fib_scale: ti.template(), fib_share: ti.template(), elem_muscle: ti.template(),
                 con_node: ti.template(), palate: ti.template(), n_contact,
                 lam_t: ti.template(), lam_v: ti.template(), par: ti.template(),
                 mpar: ti.template(), seg: ti.template(), fstate: ti.template(),
                 mforce: ti.template(), cstate: ti.template(), pen: ti.template(), b, t,
                 with_moduli, h_fd):
    """Muscle tensions, the activation-stiffened moduli (unless ``with_moduli`` is 0: the
    incremental potential keeps them at the step's start), contact state; ``h_fd`` > 0
    measures the reflex and contact rates by the step's difference (muscle_update)."""
    muscle_update(x, v, fib_start, pt_node, pt_xy, fib_muscle, fib_scale, fib_share, lam_t,
                  lam_v, par, mpar, seg, fstate, mforce, b, t, h_fd)
    if with_moduli != 0:
        update_moduli(E, elem_muscle, mforce, par, mpar, b)
    contact_update(x, v, con_node, palate, n_contact, par, cstate, pen, b, h_fd)


@ti.kernel
def run_steps(mesh: Mesh, muscles: Muscles, contact: Contact, control: Control, state: State,
              records: Records, precond: Precond, step0: ti.i32, n_steps: ti.i32,
              rec_every: ti.i32, dt: ti.f64,
              implicit: ti.template(), jacobi: ti.template()):
    """Advance every simulation b by n_steps (global step index step0 …) and record the state
    at every global step divisible by rec_every (index step / rec_every).

    Implicit: backward Euler for the unknown end-of-step velocity v, x = xo + dt·v, solved by
    Newton iterations on G(v) = M (v − vo) − dt·f(xo + dt·v, v) with the Jacobian
    M + dt·C + dt²·K (P_NEWTON iterations at most, until the position correction dt·|Δv| is
    below P_NEWTON_TOL · min(1, dt / P_NEWTON_DT) mm).  One iteration is the linearly implicit step
    (M + dt C + dt² K) Δv = dt (f(x) − dt K v) with f evaluated at the predictor x + dt·v.

    The first iterate of a BDF2 step takes the velocity extrapolated linearly from the last two
    steps.  Preconditioner (P_PRECOND): Jacobi, or the banded Cholesky factor of the Jacobian
    (band.py), kept while it works, also from one launch to the next (``solver``: its age,
    active set, h and pending Woodbury set-up): a solve with an older factor that has not
    converged after P_REFACTOR iterations refactors and goes on from where it stopped.
    ``jacobi`` (static) compiles the Jacobi path into the instance: needed when a
    row asks for it, and then a factorisation that finds a non-positive pivot switches its row
    to Jacobi.  The default instance (0) has the band path only (a smaller kernel to load); a
    failed factor (non-positive pivots replaced by 1, so L Lᵀ stays SPD) then stays the
    preconditioner until the next refresh.
    """
    for b in range(state.x.shape[0]):
        total_cg = 0
        total_newton = 0
        n_factor = 0
        use_band = ti.cast(control.par[b, P_PRECOND], ti.i32)
        refactor_its = ti.cast(control.par[b, P_REFACTOR], ti.i32)
        # the preconditioner's state carries over from the previous launch (``solver``), so
        # that a run does not depend on how it is cut into launches
        # solves since the factorisation; −1: none
        factor_age = ti.cast(precond.solver[b, SV_FACTOR_AGE], ti.i32)
        max_cg = ti.cast(control.par[b, P_MAXCG], ti.i32)
        cg_tol = control.par[b, P_CGTOL]
        chord = ti.cast(control.par[b, P_CHORD], ti.i32)
        n_chord = 0
        n_unconverged = 0
        worst = 0.0
        max_it = 0
        k_floor = control.par[b, P_KFLOOR]
        t0 = control.par[b, P_TIME0]
        max_newton = ti.cast(control.par[b, P_NEWTON], ti.i32)
        # the tolerance holds for steps of length par[P_NEWTON_DT]; shorter steps scale it with dt
        newton_tol = control.par[b, P_NEWTON_TOL] * ti.min(1.0, dt / control.par[b, P_NEWTON_DT])
        bdf2 = ti.cast(control.par[b, P_BDF2], ti.i32)
        pot = ti.cast(control.par[b, P_POTENTIAL], ti.i32)
        h_prev = precond.solver[b, SV_H]
        # the line search and the sub-steps of the incremental potential (pot != 0)
        ls_alpha = 1.0  # the fraction of the Newton step dv taken by the current trial
        phi_acc = 0.0  # Φ at the last accepted iterate
        gd = 0.0  # ∇Φ·dv at it
        in_split = 0  # the step is being done as backward-Euler sub-steps from x_n
        sub_t = 0.0  # time of the current sub-step's base within the step
        n_bt = 0
        n_bt_step = 0
        still = 0  # the step's Newton iterations restarted from v = 0 (x = xo)
        base_folded = 0
        n_split = 0
        rise = 0.0  # the largest relative rise of Φ from one accepted iterate to the next
        # One loop over phases keeps each big function at a single call site of the kernel
        # (Taichi inlines every call; LLVM re-optimises the whole kernel at each load):
        # phase 0 is the state at the start of step s (recorded), phase 1 a Newton iterate
        # of step s at its end time.
        s = 0
        phase = 0
        h = dt
        a_sys = Coef(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        n_solves = 0
        # a new factor's Woodbury part is pending
        wb_pending = ti.cast(precond.solver[b, SV_WOODBURY_PENDING], ti.i32)
        factor_sig = precond.solver[b, SV_FACTOR_SET]  # active_set() when the factor was built
        while True:
            if records.status[b, ST_CODE] != 0:
                break
            g = step0 + s
            t = t0 + g * dt
            t_state = t
            with_moduli = 1
            h_fd = 0.0
            if phase != 0:
                for n in range(state.x.shape[1]):
                    for k in ti.static(range(2)):
                        state.x[b, n, k] = state.xo[b, n, k] + h * state.v[b, n, k]
                t_state = t + dt
                if in_split != 0:
                    t_state = t + sub_t + h
                if pot != 0:
                    # the moduli are taken at the step's first iterate (its predictor) and kept
                    if n_solves > 0:
                        with_moduli = 0
                    h_fd = h
            update_state(state.x, state.v, state.E, muscles.fib_start, muscles.pt_node,
                         muscles.pt_xy, muscles.fib_muscle, muscles.fib_scale, muscles.fib_share,
                         muscles.elem_muscle, contact.con_node, contact.palate, contact.n_contact,
                         control.lam_t, control.lam_v, control.par, control.mpar, state.seg,
                         state.fstate, state.mforce, state.cstate, state.pen, b, t_state,
                         with_moduli, h_fd)
            step_done = 0
            if phase == 0:
                for d in range(contact.n_contact):
                    # p0 of the contact chord (contact_update)
                    state.cstate[b, d, C_P_CHORD] = state.pen[b, d]
                if g % rec_every == 0 and g // rec_every < records.rec.shape[1]:
                    record(state.x, state.E, state.mforce, state.cstate, state.pen,
                           contact.n_contact, records.rec, b, g // rec_every)
                # runaway penetration, checked on the state the step starts from (= recorded)
                for d in range(contact.n_contact):
                    if (state.pen[b, d] > control.par[b, P_PENMAX]
                            and records.status[b, ST_CODE] == 0):
                        records.status[b, ST_CODE] = 2
                        records.status[b, ST_STEP] = g
                        records.status[b, ST_WHERE] = contact.con_node[d]
                        records.status[b, ST_VALUE] = state.pen[b, d]
                if s == n_steps or records.status[b, ST_CODE] != 0:
                    break
                if ti.static(implicit):
                    # backward Euler: x = xo + h·v, M (v − vo) = h·f with xo, vo the step's
                    # start and h = dt; BDF2 (from the second step of a run on):
                    # xo = (4 x_n − x_n−1)/3, vo = (4 v_n − v_n−1)/3 and h = 2 dt/3 — the
                    # same Newton system.
                    use_bdf2 = bdf2 != 0 and g > 0
                    h = dt
                    if use_bdf2:
                        h = dt * 2.0 / 3.0
                    if pot != 0:
                        # l_s, p_s from x_n (and x_n−1 = xp, before it is overwritten)
                        cq = 0.0
                        if use_bdf2:
                            cq = 1.0 / 3.0
                        set_step_base(state.x, state.xp, cq, muscles.fib_start, muscles.pt_node,
                                      muscles.pt_xy, state.fstate, contact.con_node, contact.palate,
                                      contact.n_contact, state.cstate, b)
                    for n in range(state.x.shape[1]):
                        for k in ti.static(range(2)):
                            xn = state.x[b, n, k]
                            vn = state.v[b, n, k]
                            if use_bdf2:
                                state.xo[b, n, k] = (4.0 * xn - state.xp[b, n, k]) / 3.0
                                state.vo[b, n, k] = (4.0 * vn - state.vp[b, n, k]) / 3.0
                            else:
                                state.xo[b, n, k] = xn
                                state.vo[b, n, k] = vn
                            if use_bdf2:
                                state.v[b, n, k] = 2.0 * vn - state.vp[b, n, k]  # predictor
                            state.xp[b, n, k] = xn
                            state.vp[b, n, k] = vn
                    if h != h_prev:
                        factor_age = -1  # the matrix scales with h
                    h_prev = h
                    a_sys = Coef(1.0 + h * control.par[b, P_ALPHA],
                                 h * control.par[b, P_BETA] + h * h, h * h, h * h, h, h * h, h)
                    n_solves = 0
                    phase = 1
                    if pot != 0:
                        in_split = 0
                        sub_t = 0.0
                        ls_alpha = 1.0
                        still = 0
                else:
                    total_force(state.w, state.x, state.v, mesh.X, mesh.quads, mesh.khat,
                                mesh.grad0, state.E, state.rot, mesh.mass, mesh.floor_y,
                                state.f_ext, muscles.fib_start, muscles.pt_node, state.seg,
                                state.fstate, contact.con_node, contact.n_contact, state.cstate,
                                control.par, b, True, 0, 0.0)
                    for n in range(state.x.shape[1]):
                        for k in ti.static(range(2)):
                            state.v[b, n, k] = ((state.v[b, n, k]
                                                 + dt * state.w[b, W_F, n, k] / mesh.mass[n])
                                                * mesh.free[n, k])
                            state.x[b, n, k] = state.x[b, n, k] + dt * state.v[b, n, k]
                    step_done = 1
            else:
                # the step's damping matrix is K_t at its first iterate (lag 2), then kept
                lag = pot
                if pot != 0 and n_solves == 0:
                    lag = 2
                tf = total_force(state.w, state.x, state.v, mesh.X, mesh.quads, mesh.khat,
                                 mesh.grad0, state.E, state.rot, mesh.mass, mesh.floor_y,
                                 state.f_ext, muscles.fib_start, muscles.pt_node, state.seg,
                                 state.fstate, contact.con_node, contact.n_contact, state.cstate,
                                 control.par, b, True, lag, h)
                # −G(v) = h·f − M (v − vo) = −∇Φ(v), with the incremental potential
                # Φ(v) = ½|v − vo|²_M + ½hα|v|²_M + Ψ(xo + h v) (total_force's Ψ)
                phi = add_step_inertia(state.w, state.v, state.vo, mesh.mass, control.par, b, h,
                                       tf[0])
                solve_now = 1
                do_split = 0
                if pot != 0:
                    feasible = tf[1] > 0.0 and phi == phi and phi < 1.0e300
                    if feasible:
                        feasible = gauss_fold(state.x, mesh.quads, b) > 0.0
                    accept = feasible
                    if n_solves > 0 and feasible:
                        # Armijo on the trial v_acc + a·dv (round-off allowance 1e-12·|Φ|)
                        accept = phi <= phi_acc + ARMIJO_C * ls_alpha * gd + 1.0e-12 * ti.abs(phi_acc)
                    if accept:
                        if n_solves > 0 and phi > phi_acc:
                            # Armijo's round-off allowance let Φ rise: by how much (relative)
                            rise = ti.max(rise, (phi - phi_acc) / ti.max(ti.abs(phi_acc), 1.0e-300))
                        phi_acc = phi
                    else:
                        solve_now = 0
                        if n_solves == 0 and still == 1:
                            # x = xo itself folds: the step cannot start (a folded state
                            # given to the run); the end-of-step check names the element
                            solve_now = 0
                            step_done = 1
                            base_folded = 1
                        elif n_solves == 0 and still == 0:
                            # the first guess folds an element: start from the state the
                            # step or sub-step starts from, which does not (x_n = xp, or the
                            # sub-step's base xo; a BDF2 base xo itself is extrapolated)
                            still = 1
                            for n in range(state.x.shape[1]):
                                for k in ti.static(range(2)):
                                    state.v[b, n, k] = 0.0
                                    if in_split == 0:
                                        state.v[b, n, k] = ((state.xp[b, n, k] - state.xo[b, n, k])
                                                            / h * mesh.free[n, k])
                        elif n_solves > 0 and n_bt_step < MAX_BACKTRACKS:
                            ls_alpha *= 0.5
                            n_bt += 1
                            n_bt_step += 1
                            for n in range(state.x.shape[1]):
                                for k in ti.static(range(2)):
                                    state.v[b, n, k] = (state.v[b, n, k] - ls_alpha
                                                        * state.dv[b, n, k] * mesh.free[n, k])
                        else:
                            do_split = 1  # no step along dv lowers Φ
                if pot != 0 and solve_now != 0 and n_solves >= max_newton and max_newton > 1:
                    # the iterations did not converge: the step is split too (never
                    # accepted unconverged)
                    do_split = 1
                    solve_now = 0
                if do_split != 0:
                    # split the step (backward Euler from x_n in halves, or the current
                    # sub-step in halves)
                    h_new = 0.5 * h
                    if in_split == 0:
                        h_new = 0.5 * dt
                        sub_t = 0.0
                        for n in range(state.x.shape[1]):
                            for k in ti.static(range(2)):
                                state.xo[b, n, k] = state.xp[b, n, k]
                                state.vo[b, n, k] = state.vp[b, n, k]
                    in_split = 1
                    n_split += 1
                    if h_new < dt * MIN_SUBSTEP and records.status[b, ST_CODE] == 0:
                        records.status[b, ST_CODE] = 5
                        records.status[b, ST_STEP] = g
                        records.status[b, ST_WHERE] = 0
                        records.status[b, ST_VALUE] = h_new
                    h = h_new
                    h_prev = h
                    factor_age = -1
                    a_sys = Coef(1.0 + h * control.par[b, P_ALPHA],
                                 h * control.par[b, P_BETA] + h * h, h * h, h * h, h, h * h, h)
                    for n in range(state.x.shape[1]):
                        for k in ti.static(range(2)):
                            state.v[b, n, k] = state.vo[b, n, k] * mesh.free[n, k]
                    set_step_base(state.xo, state.xo, 0.0, muscles.fib_start, muscles.pt_node,
                                  muscles.pt_xy, state.fstate, contact.con_node, contact.palate,
                                  contact.n_contact, state.cstate, b)
                    n_solves = 0
                    n_bt_step = 0
                    ls_alpha = 1.0
                    still = 0
                if solve_now == 0:
                    pass
                elif n_solves >= max_newton:
                    n_unconverged += 1  # the last correction was not below newton_tol_mm
                    step_done = 1
                else:
                    # one solve; a stale factor that has not converged after refactor_its
                    # iterations is refreshed and the solve goes on from where it stopped
                    it = 0
                    rel = 0.0
                    warm = 0
                    # an inexact solve is corrected by the next Newton iteration; the last one
                    # allowed (all of them with newton_iterations = 1) is solved to 1e-6
                    tol_k = cg_tol
                    if n_solves == max_newton - 1:
                        tol_k = ti.min(cg_tol, 1.0e-6)
                    sig = active_set(state.x, mesh.floor_y, state.cstate, contact.n_contact, b)
                    while True:
                        if use_band != 0 and factor_age < 0:
                            factor_sig = sig
                            ok = band_assemble(precond.chol, state.x, mesh.quads, mesh.khat,
                                               state.E, state.rot, mesh.mass, mesh.free,
                                               mesh.floor_y, muscles.fib_start, muscles.pt_node,
                                               state.seg, state.fstate, contact.con_node,
                                               contact.n_contact, state.cstate, k_floor, b, a_sys,
                                               precond.fib_long, precond.seg_long, precond.slot_fib,
                                               precond.slot_seg, precond.ut, precond.wb,
                                               precond.sfac)
                            if ti.static(jacobi):
                                use_band = ok  # not SPD: the Jacobi diagonal from now on
                            n_factor += 1
                            factor_age = 0
                            wb_pending = 1
                        stale = use_band != 0 and factor_age > 0
                        limit = max_cg - it
                        if stale:
                            limit = ti.min(limit, refactor_its)
                        # after the first solve, a preconditioned residual below the Newton
                        # tolerance is applied as it is (a chord step) and ends the iterations
                        # — only with a factor of the same active set (see active_set)
                        # — and on a step's first solve when the whole correction is below a
                        # tenth of the tolerance (a quiet step: no CG iteration at all)
                        early = 0.0
                        if warm == 0 and use_band != 0 and chord != 0 and sig == factor_sig:
                            early = newton_tol / h
                            if n_solves == 0:
                                early = 0.1 * newton_tol / h
                        it_k, rel_k, chorded, wb_pending = pcg(state.w, state.dv, state.v, state.x,
                                                               mesh.quads, mesh.khat, state.E,
                                                               state.rot, mesh.mass, mesh.free,
                                                               mesh.floor_y, muscles.fib_start,
                                                               muscles.pt_node, state.seg,
                                                               state.fstate, contact.con_node,
                                                               contact.n_contact, state.cstate,
                                                               k_floor, b, a_sys, tol_k, limit,
                                                               precond.chol, precond.ut, precond.wb,
                                                               precond.sfac, use_band, warm, early,
                                                               jacobi, wb_pending)
                        rel = rel_k
                        n_chord += chorded
                        it += it_k
                        if not stale or rel <= tol_k:
                            break
                        factor_age = -1
                        warm = 1
                    factor_age += 1
                    total_cg += it
                    total_newton += 1
                    max_it = ti.max(max_it, it)
                    worst = ti.max(worst, rel)
                    corr = 0.0
                    gd = 0.0
                    for n in range(state.x.shape[1]):
                        for k in ti.static(range(2)):
                            gd -= state.w[b, W_F, n, k] * state.dv[b, n, k] * mesh.free[n, k]
                            state.v[b, n, k] = ((state.v[b, n, k] + state.dv[b, n, k])
                                                * mesh.free[n, k])
                            corr = ti.max(corr, ti.abs(state.dv[b, n, k]))
                    n_solves += 1
                    ls_alpha = 1.0
                    n_bt_step = 0
                    if pot != 0 and corr * h < newton_tol:
                        # the last, small correction is taken without a new evaluation: it
                        # must still fold no element (halved until it does not)
                        for _ in range(MAX_BACKTRACKS):
                            for n in range(state.x.shape[1]):
                                for k in ti.static(range(2)):
                                    state.x[b, n, k] = state.xo[b, n, k] + h * state.v[b, n, k]
                            if gauss_fold(state.x, mesh.quads, b) > 0.0:
                                break
                            ls_alpha *= 0.5
                            n_bt += 1
                            for n in range(state.x.shape[1]):
                                for k in ti.static(range(2)):
                                    state.v[b, n, k] = (state.v[b, n, k] - ls_alpha
                                                        * state.dv[b, n, k] * mesh.free[n, k])
                    if corr * h < newton_tol:
                        step_done = 1
                    elif n_solves == 3:
                        # slow to converge (a node entering or leaving the palate): the rest
                        # of the step takes the secant through 0, which always converges
                        for d in range(contact.n_contact):
                            state.cstate[b, d, C_P_CHORD] = 0.0
                if step_done != 0:
                    for n in range(state.x.shape[1]):
                        for k in ti.static(range(2)):
                            state.x[b, n, k] = state.xo[b, n, k] + h * state.v[b, n, k]
                    if in_split != 0 and records.status[b, ST_CODE] == 0:
                        sub_t += h
                        if sub_t < dt * (1.0 - 1.0e-9):
                            # the next sub-step, from the end of this one
                            step_done = 0
                            for n in range(state.x.shape[1]):
                                for k in ti.static(range(2)):
                                    state.xo[b, n, k] = state.x[b, n, k]
                                    state.vo[b, n, k] = state.v[b, n, k]
                            h_new = ti.min(h, dt - sub_t)
                            if h_new != h:
                                factor_age = -1
                            h = h_new
                            h_prev = h
                            a_sys = Coef(1.0 + h * control.par[b, P_ALPHA],
                                         h * control.par[b, P_BETA] + h * h, h * h, h * h, h, h * h,
                                         h)
                            set_step_base(state.xo, state.xo, 0.0, muscles.fib_start,
                                          muscles.pt_node, muscles.pt_xy, state.fstate,
                                          contact.con_node, contact.palate, contact.n_contact,
                                          state.cstate, b)
                            for d in range(contact.n_contact):
                                state.cstate[b, d, C_P_CHORD] = state.cstate[b, d, C_P_BASE]
                            n_solves = 0
                            n_bt_step = 0
                            ls_alpha = 1.0
                            still = 0
            if step_done != 0:
                # divergence watch: non-finite state, a diverged Newton step (a node far faster
                # than a tongue moves), crushed element
                fastest = 0.0
                fastest_n = 0
                for n in range(state.x.shape[1]):
                    val = state.x[b, n, 0] + state.x[b, n, 1] + state.v[b, n, 0] + state.v[b, n, 1]
                    if not (val == val and ti.abs(val) < 1.0e9):
                        if records.status[b, ST_CODE] == 0:
                            records.status[b, ST_CODE] = 1
                            records.status[b, ST_STEP] = g + 1
                            records.status[b, ST_WHERE] = n
                            records.status[b, ST_VALUE] = val
                    speed = ti.sqrt(state.v[b, n, 0] * state.v[b, n, 0]
                                    + state.v[b, n, 1] * state.v[b, n, 1])
                    if speed > fastest:
                        fastest = speed
                        fastest_n = n
                if fastest > control.par[b, P_VMAX] and records.status[b, ST_CODE] == 0:
                    records.status[b, ST_CODE] = 4
                    records.status[b, ST_STEP] = g + 1
                    records.status[b, ST_WHERE] = fastest_n
                    records.status[b, ST_VALUE] = fastest
                # the most crushed element is named (when the mesh breaks at once, the
                # first one below the bound is only the lowest-numbered)
                worst_det = 1.0e30
                worst_e = -1
                for e in range(mesh.quads.shape[0]):
                    J = deformation_gradient(state.x, mesh.quads, mesh.grad0, b, e)
                    detj = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
                    if detj < worst_det:
                        worst_det = detj
                        worst_e = e
                if (worst_det <= 0.05 or base_folded != 0) and records.status[b, ST_CODE] == 0:
                    records.status[b, ST_CODE] = 3
                    records.status[b, ST_STEP] = g + 1
                    records.status[b, ST_WHERE] = worst_e
                    records.status[b, ST_VALUE] = worst_det
                if (worst_det <= 0.05 and records.status[b, ST_STEP] == g + 1
                        and records.status[b, ST_CRUSHED] == 0):
                    records.status[b, ST_CRUSHED] = worst_e + 1
                    records.status[b, ST_RATIO] = worst_det
                s += 1
                phase = 0
        records.stats[b, S_STEPS] = records.stats[b, S_STEPS] + n_steps
        records.stats[b, S_CG] = records.stats[b, S_CG] + total_cg
        records.stats[b, S_WORST_CG] = ti.max(records.stats[b, S_WORST_CG], worst)
        records.stats[b, S_MAX_CG] = ti.max(records.stats[b, S_MAX_CG], max_it)
        records.stats[b, S_NEWTON] = records.stats[b, S_NEWTON] + total_newton
        records.stats[b, S_FACTOR] = records.stats[b, S_FACTOR] + n_factor
        records.stats[b, S_CHORD] = records.stats[b, S_CHORD] + n_chord
        records.stats[b, S_UNCONV] = records.stats[b, S_UNCONV] + n_unconverged
        records.stats[b, S_BACKTRACK] = records.stats[b, S_BACKTRACK] + n_bt
        records.stats[b, S_SPLIT] = records.stats[b, S_SPLIT] + n_split
        records.stats[b, S_RISE] = ti.max(records.stats[b, S_RISE], rise)
        precond.solver[b, SV_FACTOR_AGE] = factor_age
        precond.solver[b, SV_FACTOR_SET] = factor_sig
        precond.solver[b, SV_H] = h_prev
        precond.solver[b, SV_WOODBURY_PENDING] = wb_pending


@ti.kernel
def static_newton(mesh: Mesh, x: NDF, E: NDF, rot: NDF, f_ext: NDF, w: NDF, du: NDF,
                  fib_start: NDI, pt_node: NDI, seg: NDF, fstate: NDF, con_node: NDI,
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
                if floor_active(x, mesh.floor_y, b, n):
                    w[b, W_F, n, 1] = w[b, W_F, n, 1] + k_floor * (mesh.floor_y[n] - x[b, n, 1])
            add_internal_force(w, W_F, x, mesh.X, mesh.quads, mesh.khat, mesh.grad0, E, rot, b,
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
            it, rel, _, _ = pcg(w, du, x, x, mesh.quads, mesh.khat, E, rot, mesh.mass, mesh.free,
                                mesh.floor_y, fib_start, pt_node, seg, fstate, con_node, 0, cstate,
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


@ti.kernel
def system_matrices(mesh: Mesh, muscles: Muscles, contact: Contact, control: Control,
                    state: State, records: Records, precond: Precond, t: ti.f64, dt: ti.f64,
                    A_out: NDF, Pinv_out: NDF) -> ti.i32:
    """Diagnostic (tests): the Jacobian A of the implicit step of simulation 0 at state (x, v),
    time t, as a dense matrix by applying the matrix-free operator to unit vectors, and the
    inverse of its preconditioner P (band + Woodbury) the same way.  Returns the factor's ok."""
    ok = 0
    for _ in range(1):
        b = 0
        a = Coef(1.0 + dt * control.par[b, P_ALPHA], dt * control.par[b, P_BETA] + dt * dt, dt * dt,
                 dt * dt, dt, dt * dt, dt)
        # with the incremental potential (par[P_POTENTIAL]), its form: rates by the step's
        # difference from the base stored by step_potential, moduli as they are
        pot = ti.cast(control.par[b, P_POTENTIAL], ti.i32)
        h_fd = 0.0
        if pot != 0:
            h_fd = dt
        update_state(state.x, state.v, state.E, muscles.fib_start, muscles.pt_node, muscles.pt_xy,
                     muscles.fib_muscle, muscles.fib_scale, muscles.fib_share, muscles.elem_muscle,
                     contact.con_node, contact.palate, contact.n_contact, control.lam_t,
                     control.lam_v, control.par, control.mpar, state.seg, state.fstate,
                     state.mforce, state.cstate, state.pen, b, t, 1 - pot, h_fd)
        total_force(state.w, state.x, state.v, mesh.X, mesh.quads, mesh.khat, mesh.grad0, state.E,
                    state.rot, mesh.mass, mesh.floor_y, state.f_ext, muscles.fib_start,
                    muscles.pt_node, state.seg, state.fstate, contact.con_node, contact.n_contact,
                    state.cstate, control.par, b, True, pot, dt)
        ok = band_assemble(precond.chol, state.x, mesh.quads, mesh.khat, state.E, state.rot,
                           mesh.mass, mesh.free, mesh.floor_y, muscles.fib_start, muscles.pt_node,
                           state.seg, state.fstate, contact.con_node, contact.n_contact,
                           state.cstate, control.par[b, P_KFLOOR], b, a, precond.fib_long,
                           precond.seg_long, precond.slot_fib, precond.slot_seg, precond.ut,
                           precond.wb, precond.sfac)
        n_dof = 2 * state.x.shape[1]
        for j in range(n_dof):
            for n in range(state.x.shape[1]):
                for k in ti.static(range(2)):
                    state.w[b, W_P, n, k] = 0.0
                    state.w[b, W_R, n, k] = 0.0
            state.w[b, W_P, j // 2, j % 2] = 1.0
            state.w[b, W_R, j // 2, j % 2] = mesh.free[j // 2, j % 2]
            apply_operator(state.w, W_Q, W_P, state.x, mesh.quads, mesh.khat, state.E, state.rot,
                           mesh.mass, mesh.free, mesh.floor_y, muscles.fib_start, muscles.pt_node,
                           state.seg, state.fstate, contact.con_node, contact.n_contact,
                           state.cstate, control.par[b, P_KFLOOR], b, a)
            setup = 0
            if j == 0:
                setup = 1
            precondition(state.w, W_Z, precond.chol, precond.ut, precond.wb, precond.sfac, 1, b,
                         False, setup)
            for i in range(n_dof):
                A_out[i, j] = state.w[b, W_Q, i // 2, i % 2]
                Pinv_out[i, j] = state.w[b, W_Z, i // 2, i % 2]
    return ok


@ti.kernel
def step_potential(mesh: Mesh, muscles: Muscles, contact: Contact, control: Control, state: State,
                   t: ti.f64, h: ti.f64, set_base: ti.i32, out_phi: NDF):
    """Diagnostic (tests): the incremental potential Φ(v) of the step from (xo, vo) of size h
    at the end time t, for simulation 0, with x = xo + h·v: out_phi[0] = Φ, [1] the smallest
    centre det F, [2] the smallest Gauss-point det ∂x/∂ξ; w[0, W_F] = −∇Φ(v) (on every DOF,
    fixed ones included).  ``set_base`` 1 first takes the fibre lengths and penetrations at xo
    and the damping matrix from the current ``rot`` (as a step's start does)."""
    for _ in range(1):
        b = 0
        if set_base != 0:
            for e in range(mesh.quads.shape[0]):
                for k in ti.static(range(ROT_LINEAR)):
                    state.rot[b, e, ROT_BASE + k] = state.rot[b, e, k]
            set_step_base(state.xo, state.xo, 0.0, muscles.fib_start, muscles.pt_node,
                          muscles.pt_xy, state.fstate, contact.con_node, contact.palate,
                          contact.n_contact, state.cstate, b)
        for n in range(state.x.shape[1]):
            for k in ti.static(range(2)):
                state.x[b, n, k] = state.xo[b, n, k] + h * state.v[b, n, k]
        update_state(state.x, state.v, state.E, muscles.fib_start, muscles.pt_node, muscles.pt_xy,
                     muscles.fib_muscle, muscles.fib_scale, muscles.fib_share, muscles.elem_muscle,
                     contact.con_node, contact.palate, contact.n_contact, control.lam_t,
                     control.lam_v, control.par, control.mpar, state.seg, state.fstate,
                     state.mforce, state.cstate, state.pen, b, t, 0, h)
        tf = total_force(state.w, state.x, state.v, mesh.X, mesh.quads, mesh.khat, mesh.grad0,
                         state.E, state.rot, mesh.mass, mesh.floor_y, state.f_ext,
                         muscles.fib_start, muscles.pt_node, state.seg, state.fstate,
                         contact.con_node, contact.n_contact, state.cstate, control.par, b, True, 1,
                         h)
        phi = add_step_inertia(state.w, state.v, state.vo, mesh.mass, control.par, b, h, tf[0])
        out_phi[0] = phi
        out_phi[1] = tf[1]
        out_phi[2] = gauss_fold(state.x, mesh.quads, b)
