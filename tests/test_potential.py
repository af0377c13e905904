"""The incremental-potential time step (ModelParams.step_solver = "incremental_potential") and the
barrier volumetric law: its potential's gradient and Hessian against finite differences, the
barrier's tangent at rest against the linear law's, and strong commands that the plain Newton
step cannot carry settling without a folded element."""
import importlib

import numpy as np
import pytest

import tongue_ti
from tongue_ti.engine import robustness
from tongue_ti.studies.calibration import SILENT_FRACTION
from tongue_ti.model.muscles import MUSCLES

S = importlib.import_module("tongue_ti.engine.simulate")
POTENTIAL = dict(step_solver="incremental_potential", volumetric_energy="log_barrier")


def strong_command(model, sty=0.5, ggp=0.6):
    rest = model.muscles.rest_lambda_mm()
    lam = rest * SILENT_FRACTION
    lam[MUSCLES.index("STY")] = sty * rest[MUSCLES.index("STY")]
    lam[MUSCLES.index("GGp")] = ggp * rest[MUSCLES.index("GGp")]
    return lam


@pytest.fixture(scope="module")
def loaded():
    """A simulator 80 ms into a strong STY + GGp command ramped from rest (its palate on),
    stepped by the incremental potential; returns (sim, t_s, dt_s)."""
    model = tongue_ti.TongueModel.default().with_params(**POTENTIAL)
    rest = model.muscles.rest_lambda_mm()
    sim = S.Simulator(model, batch=1, palate=True)
    lam = strong_command(model, 0.5, 0.6)
    sim.set_schedule(0, np.array([0.0, 0.05, 1.0]), np.array([rest, lam, lam]))
    dt = 1e-3
    sim.run(80, dt, rec_every=10 ** 6, chunk_steps=10 ** 6, raise_on_failure=True)
    return sim, 0.08 + dt, dt


def _matrices(sim, t_s, dt_s):
    return sim.state.system_matrices(t_s, dt_s)[1]


def test_potential_gradient_matches_finite_differences(loaded):
    # every term of Φ (inertia, tissue with the barriers, damping as dissipation, muscles with
    # the reflex as a difference, floor, contact) at a loaded state, in random directions
    sim, t, dt = loaded
    s, free = sim.state, sim.mesh_arrays.free
    x0, v0 = s.x[0].copy(), s.v[0].copy()
    rng = np.random.default_rng(3)
    v = v0 + rng.normal(0.0, 2.0, v0.shape) * free
    phi, j_centre, j_gauss, grad = s.step_potential(v, x0, v0, t, dt)
    assert np.isfinite(phi) and j_centre > 0 and j_gauss > 0
    for _ in range(3):
        d = rng.normal(0.0, 1.0, v0.shape) * free
        eps = 2e-4
        fd = (s.step_potential(v + eps * d, x0, v0, t, dt, set_base=False)[0]
              - s.step_potential(v - eps * d, x0, v0, t, dt, set_base=False)[0]) / (2 * eps)
        assert fd == pytest.approx(float((grad * d).sum()), rel=2e-5, abs=1e-12)


def test_step_matrix_is_the_potentials_hessian(loaded):
    # the Newton matrix of the step (the operator the CG solves with) against the difference of
    # the potential's gradient: equal up to what it leaves out or approximates (the rotation
    # terms of the corotational force, the chord slope of the contact's p^0.8, the barrier's
    # b'·∂²r): 8 % measured at this loaded, touching state; it must stay positive definite
    sim, t, dt = loaded
    s, free = sim.state, sim.mesh_arrays.free
    x0, v0 = s.x[0].copy(), s.v[0].copy()
    s.step_potential(np.zeros_like(v0), x0, v0, t, dt)
    A = _matrices(sim, t, dt)
    fr = free.reshape(-1) > 0
    rng = np.random.default_rng(4)
    for _ in range(2):
        d = rng.normal(0.0, 1.0, v0.shape) * free
        eps = 1e-4
        gp = s.step_potential(eps * d, x0, v0, t, dt, set_base=False)[3]
        gm = s.step_potential(-eps * d, x0, v0, t, dt, set_base=False)[3]
        Hd = ((gp - gm) / (2 * eps)).reshape(-1)[fr]
        Ad = (A @ d.reshape(-1))[fr]
        assert np.linalg.norm(Hd - Ad) < 0.15 * np.linalg.norm(Hd)
    eig = np.linalg.eigvalsh(0.5 * (A[np.ix_(fr, fr)] + A[np.ix_(fr, fr)].T))
    assert eig.min() > 0  # positive definite: every Newton direction lowers Φ


def test_barrier_law_has_the_linear_tangent_at_rest():
    # U(J) = J − 1 − ln J equals ½(J − 1)² to second order: at rest the two laws give the same
    # step matrix (to 1e-10), and the same forces for a small strain (to second order)
    mats = {}
    for law in ("quadratic", "log_barrier"):
        model = tongue_ti.TongueModel.default().with_params(
            step_solver="incremental_potential", volumetric_energy=law)
        sim = S.Simulator(model, batch=1, palate=False)
        rest = model.muscles.rest_lambda_mm()
        sim.set_schedule(0, np.array([0.0, 1.0]), np.array([rest, rest]))
        s = sim.state
        x0 = sim.mesh_arrays.X.copy()
        s.x[0] = x0
        s.step_potential(np.zeros_like(x0), x0, np.zeros_like(x0), 0.0, 1e-3)
        mats[law] = _matrices(sim, 0.0, 1e-3)
    a, b = mats["quadratic"], mats["log_barrier"]
    assert np.abs(a - b).max() <= 1e-10 * np.abs(a).max()


def test_quick_robustness_grid_settles_every_command_soundly():
    # the corners of the STY x GGp grid (0.40-0.72 x 0.40-0.90 x rest), GGp and HG alone at 0.5,
    # all seven at 0.6, each with and without the palate, and an [aka] with 1 ms transitions
    # (tongue_ti.engine.robustness; the full grid: benchmarks/robustness.py): every run finishes,
    # settles, folds no element, accepts no unconverged step, and no accepted Newton iterate
    # raised its step's incremental potential beyond round-off (1e-12 relative).  The plain
    # Newton step finished 3 of these 15 unfolded.
    model = tongue_ti.TongueModel.default()
    rows = robustness.grid(model, quick=True)
    assert len(rows) == 15
    unsound = [(r["command"], r["palate"], r["error"], r["worst_jacobian_ratio"],
                r["residual_speed_mm_s"], r.get("unconverged_steps"), r.get("potential_rise_rel"))
               for r in rows if not robustness.sound(r)]
    assert not unsound
    # the strong commands do lean on the line search: it is exercised, not idle
    assert sum(r.get("line_search_backtracks", 0) for r in rows) > 0


def test_robustness_rows_flag_an_unsound_run():
    ok = dict(finished=True, settled=True, worst_jacobian_ratio=0.2, unconverged_steps=0,
              potential_rise_rel=0.0)
    assert robustness.sound(ok)
    for bad in (dict(finished=False), dict(settled=False), dict(worst_jacobian_ratio=-0.01),
                dict(unconverged_steps=1), dict(potential_rise_rel=1e-9)):
        assert not robustness.sound({**ok, **bad})
