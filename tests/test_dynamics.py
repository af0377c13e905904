"""Time steppers: implicit and explicit agree on a passive run; CG against a direct solve."""
import numpy as np
import pytest

from conftest import structured_quads
from tongue_ti.model import fem


def block(nx=8, ny=4):
    nodes, quads, nid = structured_quads(nx, ny, corners=[[0, 0], [40, 0], [40, 20], [0, 20]],
                                         jitter=0.2, seed=2)
    bottom = [nid(i, 0) for i in range(nx + 1)]
    top = [nid(i, ny) for i in range(nx + 1)]
    return nodes, quads, bottom, top


def make_body(formulation="corotational", **kw):
    nodes, quads, bottom, top = block()
    body = fem.PassiveBody(nodes, quads, 12250.0, 0.49, 10.0, 1040.0, fixed_nodes=bottom,
                           formulation=formulation, alpha_per_s=20.0, beta_s=0.0, **kw)
    return body, top


def run(body, top, stepper, dt, t_end=0.06, ramp_s=0.02, f_total=-0.3):
    """Smooth ramp of a downward-and-forward load on the top edge, then hold."""
    n = int(round(t_end / dt))
    chunk = max(1, int(round(0.001 / dt)))
    out = []
    for k in range(0, n, chunk):
        t = k * dt
        s = min(1.0, t / ramp_s)
        ramp = s * s * (3 - 2 * s)
        body.f_ext[:] = 0.0
        body.f_ext[0, top, 1] = ramp * f_total / len(top)
        body.f_ext[0, top, 0] = ramp * 0.5 * f_total / len(top)
        (body.step_implicit if stepper == "implicit" else body.step_explicit)(chunk, dt)
        out.append(body.displacement_mm[0].copy())
    return np.array(out)


def test_implicit_and_explicit_agree_on_passive_run():
    body_e, top = make_body()
    dt_crit = body_e.critical_dt_explicit()
    dt_e = 0.5 * dt_crit
    chunk_dt = 0.001 / max(1, round(0.001 / dt_e))
    ue = run(body_e, top, "explicit", chunk_dt)
    body_i, _ = make_body()
    ui = run(body_i, top, "implicit", 1e-4)
    scale = np.abs(ue).max()
    assert scale > 0.5  # the load really moves the block (mm)
    assert np.abs(ui - ue).max() < 0.02 * scale
    # first-order implicit error shrinks with dt
    body_c, _ = make_body()
    uc = run(body_c, top, "implicit", 5e-4)
    assert np.abs(uc - ue).max() > np.abs(ui - ue).max()


def test_explicit_step_beyond_stability_limit_blows_up():
    body, top = make_body()
    dt = 1.5 * body.critical_dt_explicit()
    body.v[0, top, 1] = 1.0
    with pytest.raises(FloatingPointError, match="diverged"):
        body.step_explicit(2000, dt)


def test_implicit_step_conserves_nothing_but_settles_to_static_answer():
    nodes, quads, bottom, top = block()
    f = np.zeros((len(nodes), 2))
    f[top, 0] = 0.02
    u_static = fem.static_solve(nodes, quads, 12250.0, 0.49, 10.0, bottom, f)
    body = fem.PassiveBody(nodes, quads, 12250.0, 0.49, 10.0, 1040.0, fixed_nodes=bottom,
                           formulation="linear", alpha_per_s=60.0)
    body.f_ext[0] = f
    body.step_implicit(400, 2e-3)
    assert np.abs(body.displacement_mm[0] - u_static).max() < 1e-3 * np.abs(u_static).max()


def test_cg_matches_numpy_solve_on_spd_system():
    """The implicit step's CG against numpy.linalg.solve of the same (M + dt²K) system."""
    nodes, quads, bottom, top = block(4, 2)
    body = fem.PassiveBody(nodes, quads, 30000.0, 0.49, 10.0, 1040.0, fixed_nodes=bottom,
                           formulation="linear")
    dt = 5e-3
    rng = np.random.default_rng(4)
    body.f_ext[0] = rng.normal(size=body.f_ext[0].shape) * 0.01
    body.step_implicit(1, dt, cg_tol=1e-13)
    K = fem.assemble_stiffness(nodes, quads, 30000.0, 0.49, 10.0)
    M = np.diag(np.repeat(body.mesh.mass, 2))
    free = body.mesh.free.reshape(-1) > 0
    A = (M + dt * dt * K)[np.ix_(free, free)]
    dv = np.zeros(free.size)
    dv[free] = np.linalg.solve(A, dt * body.f_ext[0].reshape(-1)[free])
    assert np.allclose(body.v[0].reshape(-1), dv, rtol=1e-9, atol=1e-12 * np.abs(dv).max())
    assert np.linalg.eigvalsh(A).min() > 0  # the system really is SPD


def test_floor_support_is_one_sided():
    nodes, quads, bottom, top = block()
    body = fem.PassiveBody(nodes, quads, 12250.0, 0.49, 10.0, 1040.0, fixed_nodes=[0],
                           floor_nodes=bottom[1:], formulation="linear", alpha_per_s=60.0,
                           k_floor_n_per_mm=50.0)
    body.f_ext[0, top, 1] = -0.02  # push down: the floor holds
    body.step_implicit(300, 2e-3)
    sink = body.displacement_mm[0, bottom[1:], 1].min()
    assert -0.01 < sink < 0
    body.f_ext[0, top, 1] = +0.02  # pull up: the floor lets go
    body.step_implicit(300, 2e-3)
    assert body.displacement_mm[0, bottom[1:], 1].min() > 0.01


@pytest.mark.parametrize("integrator, lo, hi", [("bdf2", 0.15, 0.35), ("backward_euler", 0.45, 1.0)])
def test_convergence_order_of_the_integrators(integrator, lo, hi):
    """Halving dt (1 → 0.5 → 0.25 ms) on a smooth run (short [aka], no palate, tight Newton):
    the change shrinks ≈ 4× with BDF2 (second order), ≤ 2× with backward Euler (first order,
    still pre-asymptotic here)."""
    import tongue_ti

    short = dict(hold=40, trans=30, k_hold=40)
    runs = [tongue_ti.simulate("aka", dt_s=dt, integrator=integrator, palate=False,
                               newton_tol_mm=1e-6, cg_tol=1e-9, timing_ms=short)
            for dt in (1e-3, 5e-4, 2.5e-4)]
    e1 = np.abs(runs[0].tracked_path_mm() - runs[1].tracked_path_mm()).max()
    e2 = np.abs(runs[1].tracked_path_mm() - runs[2].tracked_path_mm()).max()
    assert lo < e2 / e1 < hi


def test_modal_frequency_matches_free_vibration_and_damping_ratio_decay():
    # the lowest mode of the clamped block from fem.modal_damping against a free vibration
    # integrated by the explicit stepper: its period and (with mass damping) its decay
    nodes, quads, bottom, top = block()
    alpha = 20.0
    omega, zeta, modes = fem.modal_damping(nodes, quads, 12250.0, 0.49, 10.0, 1040.0, bottom,
                                           alpha, 0.0, n_modes=2)
    assert zeta[0] == pytest.approx(alpha / (2 * omega[0]))
    body = fem.PassiveBody(nodes, quads, 12250.0, 0.49, 10.0, 1040.0, fixed_nodes=bottom,
                           alpha_per_s=alpha, beta_s=0.0)
    shape = modes[0] / np.abs(modes[0]).max() * 0.01  # 0.01 mm: linear regime
    body.x[0] = nodes + shape
    dt = 0.25 * body.critical_dt_explicit()
    probe = int(np.argmax(np.abs(shape[:, 0])))
    period = 2 * np.pi / omega[0]
    n = int(round(2.5 * period / dt))
    trace = []
    for _ in range(n):
        body.step_explicit(1, dt)
        trace.append(body.x[0, probe, 0] - nodes[probe, 0])
    trace = np.array(trace)
    crossings = np.nonzero(np.diff(np.sign(trace)) != 0)[0]
    measured = 2 * np.mean(np.diff(crossings)) * dt  # two zero crossings per period
    omega_d = omega[0] * np.sqrt(1 - zeta[0] ** 2)
    assert measured == pytest.approx(2 * np.pi / omega_d, rel=0.02)
    peaks = [np.abs(trace[a:b]).max() for a, b in zip(crossings[:-1], crossings[1:])]
    decay = peaks[2] / peaks[0]  # one period apart
    assert decay == pytest.approx(np.exp(-zeta[0] * omega[0] * measured), rel=0.05)


def test_the_relaxed_tongues_lowest_mode_does_not_ring():
    # the relaxed tongue at rest (α's criterion before issue 26, now implied by the damping rule
    # of tests/test_damping_rule.py): with a whole tongue's mass (inertia width 35 mm), the
    # lowest rest mode -- the fore-aft rocking about the mandible insertion, which hardly changes
    # fibre lengths, so the reflex damping misses it -- is at least critically damped, α ≥ 2·ω₁
    import tongue_ti

    m = tongue_ti.TongueModel.default()
    p = m.params
    omega, zeta, modes = fem.modal_damping(m.mesh.nodes, m.mesh.quads, p.E_passive_pa, p.nu,
                                           p.thickness_mm, p.density_kg_m3, m.mesh.fixed_nodes,
                                           p.rayleigh_alpha_per_s, p.rayleigh_beta_s, n_modes=3,
                                           inertia_width_mm=p.inertia_width_mm)
    assert 5 < omega[0] < 10
    node3 = m.tracked_nodes[2]
    assert abs(modes[0, node3, 0]) > 2 * abs(modes[0, node3, 1])  # mostly fore-aft at the dorsum
    assert zeta[0] >= 1.0
    assert p.rayleigh_alpha_per_s >= 2 * omega[0]
