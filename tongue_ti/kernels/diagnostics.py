"""Diagnostic kernels for the tests: the implicit step's matrix and preconditioner as dense
matrices, and one incremental potential with its gradient."""
import taichi as ti

from .motion import motion_at
from .layout import LIN_BASE, LIN_COLUMNS, P_KFLOOR, P_POTENTIAL, W_P, W_Q, W_R, W_Z
from .packs import NDF, Contact, Control, Mesh, Muscles, Precond, Records, State
from .solver import apply_operator, band_assemble, precondition
from .step import step_operator
from .system import add_step_inertia, gauss_fold, set_step_base, total_force, update_state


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
        a = step_operator(control.par, b, dt)
        # with the incremental potential (par[P_POTENTIAL]), its form: rates by the step's
        # difference from the base stored by step_potential, moduli as they are
        use_potential = ti.cast(control.par[b, P_POTENTIAL], ti.i32)
        h_rate = 0.0
        if use_potential != 0:
            h_rate = dt
        update_state(muscles, contact, control, state, b, t, 1 - use_potential, h_rate, False)
        total_force(state.w, state.x, state.v, mesh.X, mesh.quads, mesh.khat, mesh.grad0, state.E,
                    state.lin, mesh.mass, state.support, state.f_ext, muscles.fib_start,
                    muscles.pt_node, state.seg, state.fstate, contact.con_node, contact.n_contact,
                    state.cstate, control.par, b, True, use_potential, dt)
        ok = band_assemble(precond.chol, state.x, mesh.quads, mesh.khat, state.E, state.lin,
                           mesh.mass, mesh.free, state.support, muscles.fib_start, muscles.pt_node,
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
            apply_operator(state.w, W_Q, W_P, state.x, mesh.quads, mesh.khat, state.E, state.lin,
                           mesh.mass, mesh.free, state.support, muscles.fib_start, muscles.pt_node,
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
    and the damping matrix from the current ``lin`` (as a step's start does)."""
    for _ in range(1):
        b = 0
        if set_base != 0:
            for e in range(mesh.quads.shape[0]):
                for k in ti.static(range(LIN_COLUMNS)):
                    state.lin[b, e, LIN_BASE + k] = state.lin[b, e, k]
            mv = motion_at(control.lam_t, control.lam_v, control.par, b, t - h)
            set_step_base(state.xo, state.xo, 0.0, muscles.fib_start, muscles.pt_node,
                          muscles.pt_xy, state.fstate, contact.con_node, contact.palate,
                          contact.n_contact, state.cstate, b, mv, mv, False)
        for n in range(state.x.shape[1]):
            for k in ti.static(range(2)):
                state.x[b, n, k] = state.xo[b, n, k] + h * state.v[b, n, k]
        update_state(muscles, contact, control, state, b, t, 0, h, False)
        tf = total_force(state.w, state.x, state.v, mesh.X, mesh.quads, mesh.khat, mesh.grad0,
                         state.E, state.lin, mesh.mass, state.support, state.f_ext,
                         muscles.fib_start, muscles.pt_node, state.seg, state.fstate,
                         contact.con_node, contact.n_contact, state.cstate, control.par, b, True, 1,
                         h)
        phi = add_step_inertia(state.w, state.v, state.vo, mesh.mass, control.par, b, h, tf[0])
        out_phi[0] = phi
        out_phi[1] = tf[1]
        out_phi[2] = gauss_fold(state.x, mesh.quads, b)
