"""The layout of the kernels' arrays: column constants, status codes and argpack members.

Plain Python (no Taichi): the engine, the state and the tests read the recorded arrays through
these names; the kernels index their arrays with them (a module-level int is a compile-time
constant to Taichi).

Array arguments (internal units N, mm, s), passed as one argpack per group (PACK_MEMBERS;
the kernel bodies name them pack.member, e.g. state.x, mesh.free):
  mesh     X (N,2), quads (E,4) i32, khat (E,8,8), grad0 (E,5,2), mass (N,), free (N,2),
           floor_y (N,) the rest level of a node's one-sided floor (NO_FLOOR_MM: none)
  muscles  fib_start (F+1,) i32 first point of each fibre; pt_node (P,) i32 mesh node of each
           fibre point, or < 0 for a bony point at pt_xy (P,2) (PT_SKULL, PT_MANDIBLE,
           PT_HYOID: the bone that carries it); fib_muscle (F,) i32;
           fib_scale (F,) λ scale (rest length / longest rest fibre of the muscle);
           fib_share (F,) share of the muscle's capacity; elem_muscle (E,7) membership 0/1
  contact  con_node (D,) i32 dorsal nodes tested; palate (S+1,2) polyline front→back;
           n_contact the number of them tested (0 without a palate)
  control  lam_t (B,K) knot times s, lam_v (B,K,LAM_WIDTH) at the knots (piecewise linear):
           λ of the 7 muscles in mm, then the jaw angle (rad) and the hyoid offset (mm),
           columns LV_*;
           par (B, N_PAR) see P_*; mpar (B,7,3) per muscle: ρ (N), force cap (N), F_sat (N)
  state    x, v, dv (B,N,2), xo, vo (B,N,2) the step's base state (start of step, or the BDF2
           combination); xp, vp (B,N,2) the start of the previous step (BDF2 history);
           E (B,E) Pa; lin (B,E,LIN_WIDTH) each element's linearisation (corotation, volumetric
           gradient, Gauss barriers: fe.add_internal_force); w (B,6,N,2) CG scratch, slots W_*;
           f_ext (B,N,2); support (B,N,SUP_WIDTH) each node's floor level now and the
           weights with which the mandible and the hyoid carry it (SUP_*); seg (B,P,3) unit
           tangent and 1/length of the segment from point j to j+1 (SEG_*); fstate (B,F,5)
           per fibre (FS_*); mforce (B,7); cstate (B,D,C_WIDTH) per contact node (C_*);
           pen (B,D) penetration mm
  records  rec (B,R,W) one row per record (system.record, kernels.state.record_layout): node
           positions, muscle forces, contact forces, penetrations, moduli and the smallest
           signed palate distance of a contact node (mm); status (B,ST_WIDTH), columns ST_*,
           its code one of STATUS_*; stats (B,len(STATS)), columns S_* named by STATS
  precond  chol (B, 2N, 2(hb+1)) banded Cholesky factor by rows and by columns (band.py);
           fib_long (F,), seg_long (P,) i32 Woodbury slot of a fibre's g gᵀ or a segment's
           geometric term too wide for the band, else −1 (state.long_terms); slot_fib (m,)
           the fibre of each slot, slot_seg (m,) its segment (−1: the fibre's g gᵀ term);
           ut (B,m,2N) Ũ, wb (B,m+1,2N) (L Lᵀ)⁻¹Ũ and a flat scratch row; sfac (B,m,m+4)
           Cholesky factor of I + ŨᵀW in columns 0..m−1, then SF_* past m; solver (B,4)
           columns SV_*
"""

N_MUSCLES = 7  # GGp, GGa, HG, STY, SL, IL, VERT (tongue_ti.model.muscles.MUSCLES); unrolled over

# scratch slots of w (B, 6, N, 2): CG residual, preconditioned residual, direction, operator
# times direction, the operator's diagonal (Jacobi), the force
W_R, W_Z, W_P, W_Q, W_DIAG, W_F = 0, 1, 2, 3, 4, 5

# par (B, N_PAR): one simulation's parameters (kernels.state.PARAM_COLUMNS says which
# ModelParams field fills which column)
P_ALPHA, P_BETA, P_KFLOOR, P_EPASS, P_EMAX, P_C, P_MU = 0, 1, 2, 3, 4, 5, 6
P_CALPHA, P_CMU, P_CN, P_PENMAX, P_CORO, P_CGTOL, P_MAXCG, P_TIME0 = 7, 8, 9, 10, 11, 12, 13, 14
P_NEWTON, P_NEWTON_TOL, P_PRECOND, P_REFACTOR, P_CHORD, P_BDF2 = 15, 16, 17, 18, 19, 20
P_ONSET = 21
P_NEWTON_DT = 22
P_VMAX = 23
P_EEXP = 24  # activation-stiffening exponent p: E = E_p + (E_max − E_p)·min(1, F/F_sat)^p
P_POTENTIAL = 25  # 1: each implicit step minimises its incremental potential (line search)
P_VOLUME = 26  # volumetric energy: 0 ½(J − 1)², 1 the barrier J − 1 − ln J (fe.volumetric_energy)
# prescribed jaw and hyoid motion (kernels.motion), set by the engine, not by ModelParams: 1 when
# the run moves them, the condyle (mm) and its glide per radian of jaw rotation (mm/rad)
P_MOTION, P_CONDYLE_X, P_CONDYLE_Y, P_GLIDE_X, P_GLIDE_Y = 27, 28, 29, 30, 31
N_PAR = 32
ENGINE_COLUMNS = (P_TIME0, P_MOTION, P_CONDYLE_X, P_CONDYLE_Y, P_GLIDE_X, P_GLIDE_Y)
PRECOND_JACOBI, PRECOND_BAND = 0, 1  # values of par[P_PRECOND]

# lam_v (B, K, LAM_WIDTH): at each knot the 7 λ (mm), then the jaw angle about the condyle
# (rad, positive = opening: counter-clockwise in the model frame, x posterior, y up) and the
# hyoid's offset from rest (mm)
LV_JAW, LV_HYOID_X, LV_HYOID_Y = N_MUSCLES, N_MUSCLES + 1, N_MUSCLES + 2
LAM_WIDTH = N_MUSCLES + 3
# support (B, N, SUP_WIDTH): per node its one-sided floor level now (mm, NO_FLOOR_MM: none) and
# the weights (0..1) with which the mandible and the hyoid carry it: a fixed node's prescribed
# position, a floor node's level (kernels.motion)
SUP_FLOOR, SUP_MANDIBLE, SUP_HYOID = 0, 1, 2
SUP_WIDTH = 3
NO_FLOOR_MM = -1.0e30  # floor level of a node without the one-sided support
# pt_node of a bony fibre point: which bone carries it (a mesh node is >= 0); PT_HYOID_JAW: the
# hyoid and the mandible both (jaw_carries="tongue")
PT_SKULL, PT_MANDIBLE, PT_HYOID, PT_HYOID_JAW = -1, -2, -3, -4

# cstate (B, D, C_WIDTH), per contact node: 0–1 k (the gradient of the signed palate distance,
# into the mouth), 2 force F, 3 dF/dp, 4 dF/dṗ, 5 the penetration p0 of the contact chord,
# 6 signed distance to the palate (mm, < 0 inside), 7 p at the step's base, 8 Ψ_c,
# 9 tangential stiffness F/p at a palate vertex
(C_KX, C_KY, C_F, C_DFDP, C_DFDV, C_P_CHORD, C_GAP, C_P_BASE, C_PSI, C_KT) = range(10)
C_WIDTH = 10
# seg (B, P, 3): the unit tangent and 1/length of the segment from fibre point j to j+1
SEG_TX, SEG_TY, SEG_INV_LENGTH = 0, 1, 2
# fstate (B, F, 5): per fibre, the tension T, dT/dl, dT/dl̇, the length at the step's base, Ψ_f
FS_T, FS_DT_DL, FS_DT_DV, FS_L_BASE, FS_PSI = 0, 1, 2, 3, 4
# solver (B, 4): the preconditioner factor's age in solves (−1: none), the active set it was
# built with, its h, whether its Woodbury set-up is pending (kernels.state.reset_solver)
SV_FACTOR_AGE, SV_FACTOR_SET, SV_H, SV_WOODBURY_PENDING = 0, 1, 2, 3
# sfac (B, m, m + 4): past the m columns of the dense factor, column m + SF_SCRATCH is scratch,
# m + SF_NONZERO marks a non-zero column ũ_i, and m + SF_K0 … m + SF_K1 its range of rows
SF_SCRATCH, SF_NONZERO, SF_K0, SF_K1 = 0, 1, 2, 3

# status (B, ST_WIDTH): the code, the step, the node or element, the value, the crushed
# element + 1 of a diverged step and its area ratio
(ST_CODE, ST_STEP, ST_WHERE, ST_VALUE, ST_CRUSHED, ST_RATIO) = range(6)
ST_WIDTH = 6
# status codes (status[b, ST_CODE]); the kernel skips a simulation whose code is not STATUS_OK
STATUS_OK = 0
STATUS_NON_FINITE = 1  # a non-finite state
STATUS_PENETRATION = 2  # palate penetration beyond par[P_PENMAX]
STATUS_CRUSHED = 3  # an element's area ratio det F below CRUSHED_AREA_RATIO at its centre
STATUS_NEWTON_DIVERGED = 4  # a node faster than par[P_VMAX] after a Newton step
STATUS_NO_DESCENT = 5  # no sub-step down to dt·MIN_SUBSTEP lowers the incremental potential
STATUS_PAUSED = -1  # set by the engine: a run paused (settled, or at its end) is skipped
CRUSHED_AREA_RATIO = 0.05

STATS = ("steps", "cg_iterations", "worst_cg_residual", "max_cg_per_solve", "newton_iterations",
         "factorizations", "chord_steps", "unconverged_steps", "line_search_backtracks",
         "split_steps", "potential_rise_rel")  # stats (B, len(STATS)), by column
(S_STEPS, S_CG, S_WORST_CG, S_MAX_CG, S_NEWTON, S_FACTOR, S_CHORD, S_UNCONV, S_BACKTRACK,
 S_SPLIT, S_RISE) = range(len(STATS))

# the coefficients of the implicit step's operator a·(M, K_t, K_floor, K_muscle, C_muscle,
# K_contact, C_contact): the columns of packs.Coef
(A_MASS, A_TISSUE, A_FLOOR, A_MUSCLE_K, A_MUSCLE_C, A_CONTACT_K, A_CONTACT_C) = range(7)

ARMIJO_C = 1.0e-4  # sufficient decrease: Φ(v + a·dv) ≤ Φ(v) + c·a·∇Φ·dv
MAX_BACKTRACKS = 20  # halvings of a Newton step before the time step is split
MAX_SPLITS = 8  # a step is split into sub-steps down to dt / 2^MAX_SPLITS
MIN_SUBSTEP = 0.5 ** MAX_SPLITS
# Gauss points of the 2×2 rule (ξ, η = ±1/√3): a quad folds when det ∂x/∂ξ ≤ 0 at one of them
GAUSS_XI = 0.5773502691896257
GAUSS_SIGN_XI = (-1.0, 1.0, 1.0, -1.0)
GAUSS_SIGN_ETA = (-1.0, -1.0, 1.0, 1.0)
SEG_EPS_MM = 1.0e-3  # smoothing length of a fibre segment: √(|d|² + ε²) − ε (muscles.muscle_update)
GAP_NONE_MM = 1.0e3  # recorded palate distance of a node beyond the ends of the palate
PEN_FLOOR_MM = 1.0e-4  # p^(n−1) in dF/dp is evaluated at max(p, this) (it is singular at 0)

# the columns of lin[b, e] (fe.add_internal_force): the element's linearisation, cos θ, sin θ,
# the volumetric gradient q (8) and k_v·u'' (LIN_KV); the same 11 at the step's start from
# LIN_BASE (the damping matrix's); the number of active Gauss barriers; then per Gauss point
# b''(r) and ∂r/∂x (8), from LIN_GAUSS
LIN_COS, LIN_SIN, LIN_Q, LIN_KV = 0, 1, 2, 10
LIN_COLUMNS = 11  # columns of one linearisation
LIN_BASE = LIN_COLUMNS
LIN_BARRIER = 2 * LIN_COLUMNS  # 22
LIN_GAUSS = LIN_BARRIER + 1
LIN_WIDTH = LIN_GAUSS + 4 * 9

# The kernels' arguments, grouped as in the module docstring: one argpack per group, whose
# member names are the names the kernel bodies use (kernels.state.pack fills them from
# MeshArrays, MuscleArrays, ContactArrays and BatchState).  Taichi counts each pack and each
# member as one of the 64 argument slots of the x64 backend (templates do not count): run_steps
# uses 61 (7 packs, 50 members, 4 scalars).
PACK_MEMBERS = {
    "mesh": ("X", "quads", "khat", "grad0", "mass", "free", "floor_y"),
    "muscles": ("fib_start", "pt_node", "pt_xy", "fib_muscle", "fib_scale", "fib_share",
                "elem_muscle"),
    "contact": ("con_node", "palate", "n_contact"),
    "control": ("lam_t", "lam_v", "par", "mpar"),
    "state": ("x", "v", "dv", "xo", "vo", "xp", "vp", "E", "lin", "w", "f_ext", "support", "seg",
              "fstate", "mforce", "cstate", "pen"),
    "records": ("rec", "status", "stats"),
    "precond": ("chol", "fib_long", "seg_long", "slot_fib", "slot_seg", "ut", "wb", "sfac",
                "solver"),
}
INT_MEMBERS = frozenset({"quads", "fib_start", "pt_node", "fib_muscle", "con_node", "fib_long",
                         "seg_long", "slot_fib", "slot_seg"})  # i32 arrays; the others f64
