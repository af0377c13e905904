"""The integrator: one fused kernel that advances a batch of simulations by many time steps.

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

The arrays and their columns: :mod:`tongue_ti.kernels.layout`.
"""
import taichi as ti

from .fe import deformation_gradient
from .layout import (ARMIJO_C, CRUSHED_AREA_RATIO, C_P_BASE, C_P_CHORD, MAX_BACKTRACKS, MIN_SUBSTEP,
                     P_ALPHA, P_BDF2, P_BETA, P_CGTOL, P_CHORD, P_KFLOOR, P_MOTION,
                     P_MAXCG, P_NEWTON, P_NEWTON_DT, P_NEWTON_TOL, P_PENMAX,
                     P_POTENTIAL, P_PRECOND, P_REFACTOR, P_TIME0, P_VMAX,
                     STATUS_CRUSHED, STATUS_NEWTON_DIVERGED, STATUS_NON_FINITE,
                     STATUS_NO_DESCENT, STATUS_OK, STATUS_PENETRATION, ST_CODE,
                     ST_CRUSHED, ST_RATIO, ST_STEP, ST_VALUE, ST_WHERE,
                     SV_FACTOR_AGE, SV_FACTOR_SET, SV_H, SV_WOODBURY_PENDING,
                     S_BACKTRACK, S_CG, S_CHORD, S_FACTOR, S_MAX_CG, S_NEWTON,
                     S_RISE, S_SPLIT, S_STEPS, S_UNCONV, S_WORST_CG, W_F)
from .motion import motion_at, prescribe
from .packs import Coef, Contact, Control, Mesh, Muscles, Precond, Records, State
from .solver import band_assemble, pcg
from .system import (active_set, add_step_inertia, gauss_fold, record, set_step_base,
                     total_force, update_state)

# The integrator's own state for one simulation during a launch: the settings read from par,
# the counters that end in ``stats``, the preconditioner's bookkeeping (carried over launches
# in ``solver``), the current step (its index ``s`` in the launch, ``phase`` 0 at its start
# and 1 at a Newton iterate), its size ``h`` and operator ``a_sys``, and the line search and
# sub-steps of the incremental potential.  The functions below take it as a template
# argument, which Taichi passes by reference.
StepLoop = ti.types.struct(
    # settings (par)
    use_band=ti.i32, refactor_its=ti.i32, max_cg=ti.i32, cg_tol=ti.f64, chord=ti.i32,
    k_floor=ti.f64, t0=ti.f64, max_newton=ti.i32, newton_tol=ti.f64, bdf2=ti.i32,
    use_potential=ti.i32,
    # counters (stats)
    total_cg=ti.i32, total_newton=ti.i32, n_factor=ti.i32, n_chord=ti.i32,
    n_unconverged=ti.i32, worst=ti.f64, max_it=ti.i32, n_bt=ti.i32, n_split=ti.i32,
    rise=ti.f64,  # the largest relative rise of Φ from one accepted iterate to the next
    # the preconditioner (solver): solves since the factorisation (−1: none), the h it was
    # built for, its pending Woodbury part, the active_set() it was built with
    factor_age=ti.i32, h_prev=ti.f64, wb_pending=ti.i32, factor_sig=ti.f64,
    # the step: its index in the launch, phase, size and operator, its start time and the run's dt
    s=ti.i32, phase=ti.i32, h=ti.f64, a_sys=Coef, n_solves=ti.i32, step_done=ti.i32,
    t_step=ti.f64, dt=ti.f64,
    # the line search and the sub-steps of the incremental potential (use_potential != 0)
    ls_alpha=ti.f64,  # the fraction of the Newton step dv taken by the current trial
    phi_acc=ti.f64,  # Φ at the last accepted iterate
    gd=ti.f64,  # ∇Φ·dv at it
    in_split=ti.i32,  # the step is being done as backward-Euler sub-steps from x_n
    sub_t=ti.f64,  # time of the current sub-step's base within the step
    n_bt_step=ti.i32,
    from_base=ti.i32,  # the step's Newton iterations restarted from v = 0 (x = xo)
    base_folded=ti.i32,
)


@ti.func
def step_operator(par: ti.template(), b, h):
    """The implicit step's coefficients a·(M, K_t, K_floor, K_muscle, C_muscle, K_contact,
    C_contact) for a step of size h: M (1 + hα) + h(β + h) K_t + h² (K_floor + K_muscle
    + K_contact) + h (C_muscle + C_contact)."""
    return Coef(1.0 + h * par[b, P_ALPHA], h * par[b, P_BETA] + h * h, h * h, h * h, h, h * h, h)


@ti.func
def start_loop(loop: ti.template(), control: ti.template(), precond: ti.template(), b, dt):
    """The loop's settings from par and the preconditioner's state from the previous launch
    (``solver``), so that a run does not depend on how it is cut into launches."""
    loop.use_band = ti.cast(control.par[b, P_PRECOND], ti.i32)
    loop.refactor_its = ti.cast(control.par[b, P_REFACTOR], ti.i32)
    loop.factor_age = ti.cast(precond.solver[b, SV_FACTOR_AGE], ti.i32)
    loop.max_cg = ti.cast(control.par[b, P_MAXCG], ti.i32)
    loop.cg_tol = control.par[b, P_CGTOL]
    loop.chord = ti.cast(control.par[b, P_CHORD], ti.i32)
    loop.worst = 0.0
    loop.k_floor = control.par[b, P_KFLOOR]
    loop.t0 = control.par[b, P_TIME0]
    loop.max_newton = ti.cast(control.par[b, P_NEWTON], ti.i32)
    # the tolerance holds for steps of length par[P_NEWTON_DT]; shorter steps scale it with dt
    loop.newton_tol = control.par[b, P_NEWTON_TOL] * ti.min(1.0, dt / control.par[b, P_NEWTON_DT])
    loop.bdf2 = ti.cast(control.par[b, P_BDF2], ti.i32)
    loop.use_potential = ti.cast(control.par[b, P_POTENTIAL], ti.i32)
    loop.h_prev = precond.solver[b, SV_H]
    loop.ls_alpha = 1.0
    loop.h = dt
    loop.dt = dt
    loop.wb_pending = ti.cast(precond.solver[b, SV_WOODBURY_PENDING], ti.i32)
    loop.factor_sig = precond.solver[b, SV_FACTOR_SET]


@ti.func
def set_status(records: ti.template(), b, code, step, where, value):
    """The first failure of simulation b: its code (layout.STATUS_*), step, node or element
    and value; a later one is not recorded."""
    if records.status[b, ST_CODE] == STATUS_OK:
        records.status[b, ST_CODE] = code
        records.status[b, ST_STEP] = step
        records.status[b, ST_WHERE] = where
        records.status[b, ST_VALUE] = value


@ti.func
def prescribe_step(loop: ti.template(), mesh: ti.template(), control: ti.template(),
                   state: ti.template(), b):
    """The jaw and hyoid motion of the current (sub-)step from xo (kernels.motion.prescribe):
    its end is t_step + dt, or t_step + sub_t + h for a sub-step."""
    t_end = loop.t_step + loop.dt
    if loop.in_split != 0:
        t_end = loop.t_step + loop.sub_t + loop.h
    prescribe(mesh, control, state, b, loop.h, t_end)


@ti.func
def record_step_start(loop: ti.template(), contact: ti.template(), control: ti.template(),
                      state: ti.template(), records: ti.template(), b, g, n_steps, rec_every):
    """Phase 0: the state at the start of step g, recorded every rec_every steps and checked
    for runaway penetration.  Returns 1 when the launch of this simulation ends here."""
    for d in range(contact.n_contact):
        # p0 of the contact chord (contact_update)
        state.cstate[b, d, C_P_CHORD] = state.pen[b, d]
    if g % rec_every == 0 and g // rec_every < records.rec.shape[1]:
        record(state.x, state.E, state.mforce, state.cstate, state.pen, contact.n_contact,
               records.rec, b, g // rec_every)
    # runaway penetration, checked on the state the step starts from (= recorded)
    for d in range(contact.n_contact):
        if state.pen[b, d] > control.par[b, P_PENMAX]:
            set_status(records, b, STATUS_PENETRATION, g, contact.con_node[d], state.pen[b, d])
    stop = 0
    if loop.s == n_steps or records.status[b, ST_CODE] != STATUS_OK:
        stop = 1
    return stop


@ti.func
def prepare_implicit_step(loop: ti.template(), mesh: ti.template(), muscles: ti.template(),
                          contact: ti.template(), control: ti.template(), state: ti.template(),
                          b, g, dt, moving: ti.template()):
    """The base of implicit step g.  Backward Euler: x = xo + h·v, M (v − vo) = h·f with xo,
    vo the step's start and h = dt; BDF2 (from the second step of a run on):
    xo = (4 x_n − x_n−1)/3, vo = (4 v_n − v_n−1)/3 and h = 2 dt/3 — the same Newton system.
    The fixed nodes' velocity then carries them with the jaw and the hyoid (prescribe_step)."""
    use_bdf2 = loop.bdf2 != 0 and g > 0
    loop.t_step = loop.t0 + g * dt
    loop.h = dt
    if use_bdf2:
        loop.h = dt * 2.0 / 3.0
    if loop.use_potential != 0:
        # l_s, p_s from x_n (and x_n−1 = xp, before it is overwritten)
        cq = 0.0
        if use_bdf2:
            cq = 1.0 / 3.0
        set_step_base(state.x, state.xp, cq, muscles.fib_start, muscles.pt_node, muscles.pt_xy,
                      state.fstate, contact.con_node, contact.palate, contact.n_contact,
                      state.cstate, b,
                      motion_at(control.lam_t, control.lam_v, control.par, b, loop.t_step),
                      motion_at(control.lam_t, control.lam_v, control.par, b, loop.t_step - dt),
                      moving)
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
    if loop.h != loop.h_prev:
        loop.factor_age = -1  # the matrix scales with h
    loop.h_prev = loop.h
    loop.a_sys = step_operator(control.par, b, loop.h)
    loop.n_solves = 0
    loop.phase = 1
    if loop.use_potential != 0:
        loop.in_split = 0
        loop.sub_t = 0.0
        loop.ls_alpha = 1.0
        loop.from_base = 0
    prescribe_step(loop, mesh, control, state, b)


@ti.func
def explicit_step(loop: ti.template(), mesh: ti.template(), muscles: ti.template(),
                  contact: ti.template(), control: ti.template(), state: ti.template(), b, g,
                  dt):
    """Symplectic Euler (tests only: the implicit=False instance); the fixed nodes move with
    the jaw and the hyoid to the end of the step."""
    loop.t_step = loop.t0 + g * dt
    loop.h = dt
    if control.par[b, P_MOTION] != 0.0:
        for n in range(state.x.shape[1]):
            for k in ti.static(range(2)):
                state.xo[b, n, k] = state.x[b, n, k]
    total_force(state.w, state.x, state.v, mesh.X, mesh.quads, mesh.khat, mesh.grad0, state.E,
                state.lin, mesh.mass, state.support, state.f_ext, muscles.fib_start,
                muscles.pt_node, state.seg, state.fstate, contact.con_node, contact.n_contact,
                state.cstate, control.par, b, True, 0, 0.0)
    for n in range(state.x.shape[1]):
        for k in ti.static(range(2)):
            state.v[b, n, k] = ((state.v[b, n, k] + dt * state.w[b, W_F, n, k] / mesh.mass[n])
                                * mesh.free[n, k])
            state.x[b, n, k] = state.x[b, n, k] + dt * state.v[b, n, k]
    if control.par[b, P_MOTION] != 0.0:
        prescribe_step(loop, mesh, control, state, b)
        for n in range(state.x.shape[1]):
            for k in ti.static(range(2)):
                state.x[b, n, k] = state.xo[b, n, k] + dt * state.v[b, n, k]


@ti.func
def take_back(loop: ti.template(), mesh: ti.template(), state: ti.template(), b):
    """v ← v − ls_alpha·dv: the trial moves back along the Newton step."""
    for n in range(state.x.shape[1]):
        for k in ti.static(range(2)):
            state.v[b, n, k] = (state.v[b, n, k]
                                - loop.ls_alpha * state.dv[b, n, k] * mesh.free[n, k])


@ti.func
def accept_iterate(loop: ti.template(), mesh: ti.template(), control: ti.template(),
                   state: ti.template(), b, tf, phi):
    """The incremental potential's test of a Newton iterate: accepted when feasible (no folded
    element) and, after the first solve, of sufficient decrease (Armijo); otherwise the first
    guess restarts from the step's base, a later trial backtracks, or the step must be split.
    Returns (solve now, split the step)."""
    solve_now = 1
    do_split = 0
    feasible = tf[1] > 0.0 and phi == phi and phi < 1.0e300
    if feasible:
        feasible = gauss_fold(state.x, mesh.quads, b) > 0.0
    accept = feasible
    if loop.n_solves > 0 and feasible:
        # Armijo on the trial v_acc + a·dv (round-off allowance 1e-12·|Φ|)
        accept = (phi <= loop.phi_acc + ARMIJO_C * loop.ls_alpha * loop.gd
                  + 1.0e-12 * ti.abs(loop.phi_acc))
    if accept:
        if loop.n_solves > 0 and phi > loop.phi_acc:
            # Armijo's round-off allowance let Φ rise: by how much (relative)
            loop.rise = ti.max(loop.rise,
                               (phi - loop.phi_acc) / ti.max(ti.abs(loop.phi_acc), 1.0e-300))
        loop.phi_acc = phi
    else:
        solve_now = 0
        if loop.n_solves == 0 and loop.from_base == 1:
            # x = xo itself folds: the step cannot start (a folded state given to the run);
            # the end-of-step check names the element
            solve_now = 0
            loop.step_done = 1
            loop.base_folded = 1
        elif loop.n_solves == 0 and loop.from_base == 0:
            # the first guess folds an element: start from the state the step or sub-step
            # starts from, which does not (x_n = xp, or the sub-step's base xo; a BDF2 base xo
            # itself is extrapolated)
            loop.from_base = 1
            for n in range(state.x.shape[1]):
                for k in ti.static(range(2)):
                    state.v[b, n, k] = 0.0
                    if loop.in_split == 0:
                        state.v[b, n, k] = ((state.xp[b, n, k] - state.xo[b, n, k])
                                            / loop.h * mesh.free[n, k])
            prescribe_step(loop, mesh, control, state, b)
        elif loop.n_solves > 0 and loop.n_bt_step < MAX_BACKTRACKS:
            loop.ls_alpha *= 0.5
            loop.n_bt += 1
            loop.n_bt_step += 1
            take_back(loop, mesh, state, b)
        else:
            do_split = 1  # no step along dv lowers Φ
    return solve_now, do_split


@ti.func
def restart_substep(loop: ti.template(), muscles: ti.template(), contact: ti.template(),
                    control: ti.template(), state: ti.template(), b, moving: ti.template()):
    """A (sub-)step of size loop.h from (xo, vo): its operator and its base (fibre lengths and
    penetrations at xo)."""
    loop.a_sys = step_operator(control.par, b, loop.h)
    mv = motion_at(control.lam_t, control.lam_v, control.par, b, loop.t_step + loop.sub_t)
    set_step_base(state.xo, state.xo, 0.0, muscles.fib_start, muscles.pt_node, muscles.pt_xy,
                  state.fstate, contact.con_node, contact.palate, contact.n_contact,
                  state.cstate, b, mv, mv, moving)


@ti.func
def split_step(loop: ti.template(), mesh: ti.template(), muscles: ti.template(),
               contact: ti.template(), control: ti.template(), state: ti.template(),
               records: ti.template(), b, g, dt, moving: ti.template()):
    """Split the step: backward Euler from x_n in halves, or the current sub-step in halves;
    below dt·MIN_SUBSTEP the run fails (STATUS_NO_DESCENT)."""
    h_new = 0.5 * loop.h
    if loop.in_split == 0:
        h_new = 0.5 * dt
        loop.sub_t = 0.0
        for n in range(state.x.shape[1]):
            for k in ti.static(range(2)):
                state.xo[b, n, k] = state.xp[b, n, k]
                state.vo[b, n, k] = state.vp[b, n, k]
    loop.in_split = 1
    loop.n_split += 1
    if h_new < dt * MIN_SUBSTEP:
        set_status(records, b, STATUS_NO_DESCENT, g, 0, h_new)
    loop.h = h_new
    loop.h_prev = loop.h
    loop.factor_age = -1
    for n in range(state.x.shape[1]):
        for k in ti.static(range(2)):
            state.v[b, n, k] = state.vo[b, n, k] * mesh.free[n, k]  # the first guess v = vo
    prescribe_step(loop, mesh, control, state, b)
    restart_substep(loop, muscles, contact, control, state, b, moving)
    loop.n_solves = 0
    loop.n_bt_step = 0
    loop.ls_alpha = 1.0
    loop.from_base = 0


@ti.func
def newton_solve(loop: ti.template(), mesh: ti.template(), muscles: ti.template(),
                 contact: ti.template(), state: ti.template(), precond: ti.template(), b,
                 jacobi: ti.template()):
    """One linear solve of the Newton iteration, (M + h C + h² K) dv = −∇Φ, by PCG.  A stale
    factor that has not converged after refactor_its iterations is refreshed and the solve
    goes on from where it stopped."""
    it = 0
    rel = 0.0
    warm = 0
    # an inexact solve is corrected by the next Newton iteration; the last one allowed (all of
    # them with newton_iterations = 1) is solved to 1e-6
    tol_k = loop.cg_tol
    if loop.n_solves == loop.max_newton - 1:
        tol_k = ti.min(loop.cg_tol, 1.0e-6)
    sig = active_set(state.x, state.support, state.cstate, contact.n_contact, b)
    while True:
        if loop.use_band != 0 and loop.factor_age < 0:
            loop.factor_sig = sig
            ok = band_assemble(precond.chol, state.x, mesh.quads, mesh.khat, state.E, state.lin,
                               mesh.mass, mesh.free, state.support, muscles.fib_start,
                               muscles.pt_node, state.seg, state.fstate, contact.con_node,
                               contact.n_contact, state.cstate, loop.k_floor, b, loop.a_sys,
                               precond.fib_long, precond.seg_long, precond.slot_fib,
                               precond.slot_seg, precond.ut, precond.wb, precond.sfac)
            if ti.static(jacobi):
                loop.use_band = ok  # not SPD: the Jacobi diagonal from now on
            loop.n_factor += 1
            loop.factor_age = 0
            loop.wb_pending = 1
        stale = loop.use_band != 0 and loop.factor_age > 0
        limit = loop.max_cg - it
        if stale:
            limit = ti.min(limit, loop.refactor_its)
        # after the first solve, a preconditioned residual below the Newton tolerance is
        # applied as it is (a chord step) and ends the iterations — only with a factor of the
        # same active set (see active_set) — and on a step's first solve when the whole
        # correction is below a tenth of the tolerance (a quiet step: no CG iteration at all)
        early = 0.0
        if warm == 0 and loop.use_band != 0 and loop.chord != 0 and sig == loop.factor_sig:
            early = loop.newton_tol / loop.h
            if loop.n_solves == 0:
                early = 0.1 * loop.newton_tol / loop.h
        it_k, rel_k, chorded, pending = pcg(
            state.w, state.dv, state.v, state.x, mesh.quads, mesh.khat, state.E, state.lin,
            mesh.mass, mesh.free, state.support, muscles.fib_start, muscles.pt_node, state.seg,
            state.fstate, contact.con_node, contact.n_contact, state.cstate, loop.k_floor, b,
            loop.a_sys, tol_k, limit, precond.chol, precond.ut, precond.wb, precond.sfac,
            loop.use_band, warm, early, jacobi, loop.wb_pending)
        loop.wb_pending = pending
        rel = rel_k
        loop.n_chord += chorded
        it += it_k
        if not stale or rel <= tol_k:
            break
        loop.factor_age = -1
        warm = 1
    loop.factor_age += 1
    loop.total_cg += it
    loop.total_newton += 1
    loop.max_it = ti.max(loop.max_it, it)
    loop.worst = ti.max(loop.worst, rel)


@ti.func
def apply_correction(loop: ti.template(), mesh: ti.template(), contact: ti.template(),
                     control: ti.template(), state: ti.template(), b):
    """v ← v + dv; the step is done when the correction h·|dv| is below the Newton tolerance.
    With the incremental potential that last, small correction is taken without a new
    evaluation: it must still fold no element (halved until it does not).  A step slow to
    converge (a node entering or leaving the palate) takes the secant through 0 from its
    third solve on, which always converges."""
    corr = 0.0
    loop.gd = 0.0
    for n in range(state.x.shape[1]):
        for k in ti.static(range(2)):
            loop.gd -= state.w[b, W_F, n, k] * state.dv[b, n, k] * mesh.free[n, k]
            state.v[b, n, k] = (state.v[b, n, k] + state.dv[b, n, k]) * mesh.free[n, k]
            corr = ti.max(corr, ti.abs(state.dv[b, n, k]))
    prescribe_step(loop, mesh, control, state, b)  # (the fixed DOFs' velocity, again)
    loop.n_solves += 1
    loop.ls_alpha = 1.0
    loop.n_bt_step = 0
    if loop.use_potential != 0 and corr * loop.h < loop.newton_tol:
        for _ in range(MAX_BACKTRACKS):
            for n in range(state.x.shape[1]):
                for k in ti.static(range(2)):
                    state.x[b, n, k] = state.xo[b, n, k] + loop.h * state.v[b, n, k]
            if gauss_fold(state.x, mesh.quads, b) > 0.0:
                break
            loop.ls_alpha *= 0.5
            loop.n_bt += 1
            take_back(loop, mesh, state, b)
    if corr * loop.h < loop.newton_tol:
        loop.step_done = 1
    elif loop.n_solves == 3:
        for d in range(contact.n_contact):
            state.cstate[b, d, C_P_CHORD] = 0.0


@ti.func
def finish_iterate(loop: ti.template(), mesh: ti.template(), muscles: ti.template(),
                   contact: ti.template(), control: ti.template(), state: ti.template(),
                   records: ti.template(), b, dt, moving: ti.template()):
    """x = xo + h·v at the end of a (sub-)step; a split step goes on with its next sub-step
    from the end of this one."""
    for n in range(state.x.shape[1]):
        for k in ti.static(range(2)):
            state.x[b, n, k] = state.xo[b, n, k] + loop.h * state.v[b, n, k]
    if loop.in_split != 0 and records.status[b, ST_CODE] == STATUS_OK:
        loop.sub_t += loop.h
        if loop.sub_t < dt * (1.0 - 1.0e-9):
            loop.step_done = 0
            for n in range(state.x.shape[1]):
                for k in ti.static(range(2)):
                    state.xo[b, n, k] = state.x[b, n, k]
                    state.vo[b, n, k] = state.v[b, n, k]
            h_new = ti.min(loop.h, dt - loop.sub_t)
            if h_new != loop.h:
                loop.factor_age = -1
            loop.h = h_new
            loop.h_prev = loop.h
            prescribe_step(loop, mesh, control, state, b)
            restart_substep(loop, muscles, contact, control, state, b, moving)
            for d in range(contact.n_contact):
                state.cstate[b, d, C_P_CHORD] = state.cstate[b, d, C_P_BASE]
            loop.n_solves = 0
            loop.n_bt_step = 0
            loop.ls_alpha = 1.0
            loop.from_base = 0


@ti.func
def newton_iterate(loop: ti.template(), mesh: ti.template(), muscles: ti.template(),
                   contact: ti.template(), control: ti.template(), state: ti.template(),
                   records: ti.template(), precond: ti.template(), b, g, dt,
                   jacobi: ti.template(), moving: ti.template()):
    """Phase 1: one Newton iterate of step g at its end time (the state is updated there)."""
    # the step's damping matrix is K_t at its first iterate (lag 2), then kept
    lag = loop.use_potential
    if loop.use_potential != 0 and loop.n_solves == 0:
        lag = 2
    tf = total_force(state.w, state.x, state.v, mesh.X, mesh.quads, mesh.khat, mesh.grad0,
                     state.E, state.lin, mesh.mass, state.support, state.f_ext, muscles.fib_start,
                     muscles.pt_node, state.seg, state.fstate, contact.con_node,
                     contact.n_contact, state.cstate, control.par, b, True, lag, loop.h)
    # −G(v) = h·f − M (v − vo) = −∇Φ(v), with the incremental potential
    # Φ(v) = ½|v − vo|²_M + ½hα|v|²_M + Ψ(xo + h v) (total_force's Ψ)
    phi = add_step_inertia(state.w, state.v, state.vo, mesh.mass, control.par, b, loop.h, tf[0])
    solve_now = 1
    do_split = 0
    if loop.use_potential != 0:
        solve_now, do_split = accept_iterate(loop, mesh, control, state, b, tf, phi)
    if (loop.use_potential != 0 and solve_now != 0 and loop.n_solves >= loop.max_newton
            and loop.max_newton > 1):
        # the iterations did not converge: the step is split too (never accepted unconverged)
        do_split = 1
        solve_now = 0
    if do_split != 0:
        split_step(loop, mesh, muscles, contact, control, state, records, b, g, dt, moving)
    if solve_now == 0:
        pass
    elif loop.n_solves >= loop.max_newton:
        loop.n_unconverged += 1  # the last correction was not below newton_tol_mm
        loop.step_done = 1
    else:
        newton_solve(loop, mesh, muscles, contact, state, precond, b, jacobi)
        apply_correction(loop, mesh, contact, control, state, b)
    if loop.step_done != 0:
        finish_iterate(loop, mesh, muscles, contact, control, state, records, b, dt, moving)


@ti.func
def check_step(loop: ti.template(), mesh: ti.template(), control: ti.template(),
               state: ti.template(), records: ti.template(), b, g):
    """The divergence watch at the end of step g: a non-finite state, a diverged Newton step (a
    node far faster than a tongue moves), a crushed element."""
    fastest = 0.0
    fastest_n = 0
    for n in range(state.x.shape[1]):
        val = state.x[b, n, 0] + state.x[b, n, 1] + state.v[b, n, 0] + state.v[b, n, 1]
        if not (val == val and ti.abs(val) < 1.0e9):
            set_status(records, b, STATUS_NON_FINITE, g + 1, n, val)
        speed = ti.sqrt(state.v[b, n, 0] * state.v[b, n, 0] + state.v[b, n, 1] * state.v[b, n, 1])
        if speed > fastest:
            fastest = speed
            fastest_n = n
    if fastest > control.par[b, P_VMAX]:
        set_status(records, b, STATUS_NEWTON_DIVERGED, g + 1, fastest_n, fastest)
    # the most crushed element is named (when the mesh breaks at once, the first one below the
    # bound is only the lowest-numbered)
    worst_det = 1.0e30
    worst_e = -1
    for e in range(mesh.quads.shape[0]):
        J = deformation_gradient(state.x, mesh.quads, mesh.grad0, b, e)
        detj = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
        if detj < worst_det:
            worst_det = detj
            worst_e = e
    if worst_det <= CRUSHED_AREA_RATIO or loop.base_folded != 0:
        set_status(records, b, STATUS_CRUSHED, g + 1, worst_e, worst_det)
    if (worst_det <= CRUSHED_AREA_RATIO and records.status[b, ST_STEP] == g + 1
            and records.status[b, ST_CRUSHED] == 0):
        records.status[b, ST_CRUSHED] = worst_e + 1
        records.status[b, ST_RATIO] = worst_det


@ti.func
def store_loop(loop: ti.template(), records: ti.template(), precond: ti.template(), b, n_steps):
    """The launch's counters added to ``stats``; the preconditioner's state kept in ``solver``
    for the next launch."""
    records.stats[b, S_STEPS] = records.stats[b, S_STEPS] + n_steps
    records.stats[b, S_CG] = records.stats[b, S_CG] + loop.total_cg
    records.stats[b, S_WORST_CG] = ti.max(records.stats[b, S_WORST_CG], loop.worst)
    records.stats[b, S_MAX_CG] = ti.max(records.stats[b, S_MAX_CG], loop.max_it)
    records.stats[b, S_NEWTON] = records.stats[b, S_NEWTON] + loop.total_newton
    records.stats[b, S_FACTOR] = records.stats[b, S_FACTOR] + loop.n_factor
    records.stats[b, S_CHORD] = records.stats[b, S_CHORD] + loop.n_chord
    records.stats[b, S_UNCONV] = records.stats[b, S_UNCONV] + loop.n_unconverged
    records.stats[b, S_BACKTRACK] = records.stats[b, S_BACKTRACK] + loop.n_bt
    records.stats[b, S_SPLIT] = records.stats[b, S_SPLIT] + loop.n_split
    records.stats[b, S_RISE] = ti.max(records.stats[b, S_RISE], loop.rise)
    precond.solver[b, SV_FACTOR_AGE] = loop.factor_age
    precond.solver[b, SV_FACTOR_SET] = loop.factor_sig
    precond.solver[b, SV_H] = loop.h_prev
    precond.solver[b, SV_WOODBURY_PENDING] = loop.wb_pending


@ti.kernel
def run_steps(mesh: Mesh, muscles: Muscles, contact: Contact, control: Control, state: State,
              records: Records, precond: Precond, step0: ti.i32, n_steps: ti.i32,
              rec_every: ti.i32, dt: ti.f64,
              implicit: ti.template(), jacobi: ti.template(), motion: ti.template()):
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
    preconditioner until the next refresh.  ``motion`` (static) compiles the bony points that
    move with the jaw and the hyoid (kernels.motion) into the instance: needed when a row's
    par[P_MOTION] is set (the fixed nodes and floors follow P_MOTION in both instances).
    """
    for b in range(state.x.shape[0]):
        loop = StepLoop(0)
        start_loop(loop, control, precond, b, dt)
        # One loop over phases keeps each big function at a single call site of the kernel
        # (Taichi inlines every call; LLVM re-optimises the whole kernel at each load):
        # phase 0 is the state at the start of step s (recorded), phase 1 a Newton iterate
        # of step s at its end time.
        while True:
            if records.status[b, ST_CODE] != STATUS_OK:
                break
            g = step0 + loop.s
            t = loop.t0 + g * dt
            t_state = t
            with_moduli = 1
            h_rate = 0.0
            if loop.phase != 0:
                for n in range(state.x.shape[1]):
                    for k in ti.static(range(2)):
                        state.x[b, n, k] = state.xo[b, n, k] + loop.h * state.v[b, n, k]
                t_state = t + dt
                if loop.in_split != 0:
                    t_state = t + loop.sub_t + loop.h
                if loop.use_potential != 0:
                    # the moduli are taken at the step's first iterate (its predictor) and kept
                    if loop.n_solves > 0:
                        with_moduli = 0
                    h_rate = loop.h
            update_state(muscles, contact, control, state, b, t_state, with_moduli, h_rate,
                         motion)
            loop.step_done = 0
            if loop.phase == 0:
                if record_step_start(loop, contact, control, state, records, b, g, n_steps,
                                     rec_every) != 0:
                    break
                if ti.static(implicit):
                    prepare_implicit_step(loop, mesh, muscles, contact, control, state, b, g, dt,
                                          motion)
                else:
                    explicit_step(loop, mesh, muscles, contact, control, state, b, g, dt)
                    loop.step_done = 1
            else:
                newton_iterate(loop, mesh, muscles, contact, control, state, records, precond,
                               b, g, dt, jacobi, motion)
            if loop.step_done != 0:
                check_step(loop, mesh, control, state, records, b, g)
                loop.s += 1
                loop.phase = 0
        store_loop(loop, records, precond, b, n_steps)
