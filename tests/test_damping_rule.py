"""The damping rule (docs/model.md, Mass and damping; issue 26 item 5): the lowest damped mode of
every target posture has ζ ≥ 0.7 at the default parameters, and the checks of tongue_ti.engine.modes
against what it did not compute itself: the lumped mass, the step's Newton matrix, the Rayleigh
formula of fem.modal_damping, and a simulated free decay."""
import re
from pathlib import Path

import numpy as np
import pytest

import tongue_ti
from tongue_ti.model import fem
from tongue_ti.engine import modes
from tongue_ti.engine import Simulator
from tongue_ti.engine.simulate import Equilibrium


@pytest.fixture(scope="module")
def postures():
    """(model, {name: Equilibrium}, {name: Linearisation}) of the five targets at the defaults,
    computed once for the module (numpy arrays, in the session's Taichi runtime)."""
    tongue_ti.init("cpu")
    model = tongue_ti.TongueModel.default()
    eqs = modes.target_equilibria(model)
    # the fourth step size that checks the fit (a quarter of the cost) for one vowel and one [k]
    lins = {n: modes.linearise(model, e, palate=n in modes.CONSONANTS, target=n,
                               check_fit=n in ("a", "k_back"))
            for n, e in eqs.items()}
    return model, eqs, lins


def test_every_target_postures_lowest_mode_meets_the_damping_rule(postures):
    model, _, lins = postures
    table = modes.rule_table(lins)
    assert set(table) == set(modes.TARGETS)
    for name, pm in table.items():
        assert pm.alpha_per_s == model.params.rayleigh_alpha_per_s
        assert pm.lowest.zeta >= modes.ZETA_MIN, (name, pm.lowest)
    # the default is the smallest α that meets it, rounded up: not below it, not far above
    alpha_min = modes.smallest_alpha_for_rule(lins, tol_per_s=0.25)
    assert alpha_min <= model.params.rayleigh_alpha_per_s <= 1.5 * alpha_min + 10.0
    # and the function's answer is the threshold: just below it the rule fails
    assert modes.rule_margin(lins, alpha_min) >= 0.0
    assert modes.rule_margin(lins, alpha_min - 0.5) < 0.0


def test_the_split_gives_the_lumped_mass_a_symmetric_stiffness_and_a_dissipative_damping(postures):
    model, eqs, lins = postures
    for name, lin in lins.items():
        assert lin.mass_error < 1e-6, name  # the fit's M is the lumped mass, diagonal
        if name in ("a", "k_back"):  # J(h) is quadratic in h: the split is exact
            assert lin.fit_residual < 1e-8, name
        K, C = lin.stiffness, lin.damping
        assert np.linalg.norm(K - K.T) < 1e-5 * np.linalg.norm(K), name  # a potential's Hessian
        assert np.linalg.eigvalsh(0.5 * (C + C.T)).min() > 0.0, name  # C dissipates
        # α's part of C is α M: C − αM keeps the reflex, contact and β terms, ≥ 0
        rest = lin.with_alpha(0.0)
        assert np.linalg.eigvalsh(0.5 * (rest + rest.T)).min() > -1e-12 * np.abs(rest).max()
    # the contact: k_back's posture touches the palate and its contact is in K
    assert len(lins["k_back"].contact_nodes) >= 1 and len(lins["k_front"].contact_nodes) >= 1
    assert not lins["a"].contact_nodes


def test_the_split_agrees_with_the_steps_newton_matrix(postures):
    # the Newton matrix (system_matrices) is assembled by other code (the operator the CG
    # solves with): the same mass, the same damping without contact, and the stiffness up to
    # what it leaves out (the corotational rotation terms; the contact's chord slope pⁿ/p
    # where the tangent is n·pⁿ⁻¹)
    model, eqs, lins = postures
    for name in ("a", "k_back"):
        lin = lins[name]
        M, C, K = modes.kernel_matrices(model, eqs[name], palate=lin.palate)
        assert np.allclose(np.diag(M), lin.mass, rtol=1e-9)
        rel_k = np.linalg.norm(K - lin.stiffness) / np.linalg.norm(lin.stiffness)
        rel_c = np.linalg.norm(C - lin.damping) / np.linalg.norm(lin.damping)
        if name == "a":
            assert rel_k < 0.01 and rel_c < 1e-6
        else:
            assert rel_k < 0.15 and rel_c < 0.6
    # the dropped terms matter for the lowest mode: the Newton matrix puts k_back's at
    # 38.7 rad/s, the exact Jacobian at 30.8 (the free decay below decides)
    M, C, K = modes.kernel_matrices(model, eqs["k_back"], palate=True)
    s_newton = modes.quadratic_eigenvalues(np.diag(M), C, K, n_modes=4)[0]
    s_exact = modes.posture_modes(lins["k_back"]).lowest.s_per_s
    assert abs(s_newton) > 1.15 * abs(s_exact)


def _rest_equilibrium(model):
    n = model.mesh.nodes
    return Equilibrium(target="rest", lambda_mm=np.asarray(model.muscles.rest_lambda_mm(), float),
                       nodes_mm=np.asarray(n, float).copy(), muscle_force_n=np.zeros(7),
                       youngs_modulus_pa=np.full(model.mesh.n_elements, model.params.E_passive_pa),
                       penetration_mm=np.zeros(len(model.mesh.dorsal_nodes)), settle_time_s=0.0,
                       residual_speed_mm_s=0.0, palate=False)


def test_rayleigh_damping_at_rest_gives_fem_modal_damping():
    # C = αM + βK exactly (no muscle force at the rest λ, reflex off, palate off): the quadratic
    # eigenvalues are s = −ζω ± iω√(1 − ζ²) with ω and ζ = α/(2ω) + βω/2 of the undamped modes
    # (fem.modal_damping: its own stiffness assembly, lumped mass and symmetric eigensolver);
    # an overdamped mode (ζ > 1, the lowest at α = 15) has two real roots, s₁s₂ = ω²,
    # s₁ + s₂ = −2ζω.  The mouth-floor support is off: it holds the floor nodes at rest (the
    # kernel's floor is active there) and fem.modal_damping has no floor
    beta = 2e-4
    model = tongue_ti.TongueModel.default().with_params(
        rayleigh_alpha_per_s=5.0, rayleigh_beta_s=beta, mu_reflex_s=0.0,
        floor_stiffness_n_per_mm=0.0)
    p = model.params
    lin = modes.linearise(model, _rest_equilibrium(model), palate=False, target="rest",
                          check_fit=False)
    K = fem.assemble_stiffness(model.mesh.nodes, model.mesh.quads, p.E_passive_pa, p.nu,
                               p.thickness_mm)
    K = (K.toarray() if hasattr(K, "toarray") else K)[np.ix_(lin.free_dofs, lin.free_dofs)]
    assert np.abs(lin.stiffness - K).max() < 1e-6 * np.abs(K).max()
    # α = 5: the three lowest modes underdamped; α = 15: the lowest overdamped (ζ = 1.02)
    for alpha in (5.0, 15.0):
        omega, zeta, _ = fem.modal_damping(model.mesh.nodes, model.mesh.quads, p.E_passive_pa,
                                           p.nu, p.thickness_mm, p.density_kg_m3,
                                           model.mesh.fixed_nodes, alpha, beta, n_modes=3,
                                           inertia_width_mm=p.inertia_width_mm)
        C = lin.with_alpha(alpha)
        s = modes.quadratic_eigenvalues(lin.mass, C, lin.stiffness, n_modes=12)
        dense = modes.quadratic_eigenvalues(lin.mass, C, lin.stiffness, n_modes=12, dense=True)
        assert np.allclose(s, dense, rtol=1e-8)  # ARPACK's smallest |s| are LAPACK's
        for w, z in zip(omega, zeta):
            if z < 1.0:  # a conjugate pair at |s| = ω
                pair = s[np.argmin(np.abs(s - complex(-z * w, w * np.sqrt(1 - z * z))))]
                md = modes.Mode.of(pair)
                assert md.omega_rad_s == pytest.approx(w, rel=1e-5)
                assert md.zeta == pytest.approx(z, rel=1e-5)
            else:  # two real roots −ω(ζ ∓ √(ζ² − 1))
                for root in (-w * (z - np.sqrt(z * z - 1)), -w * (z + np.sqrt(z * z - 1))):
                    assert np.min(np.abs(s - root)) < 1e-5 * w
        # the rule's lowest mode is the first of them
        pm = modes.posture_modes(lin, alpha)
        if zeta[0] < 1.0:
            assert pm.lowest.omega_rad_s == pytest.approx(omega[0], rel=1e-5)
            assert pm.lowest.zeta == pytest.approx(zeta[0], rel=1e-5)
        else:
            assert not pm.lowest.oscillatory and pm.lowest.zeta == 1.0
    assert zeta[0] > 1.0  # (the α = 15 case did cover an overdamped mode)


def _free_decay(model, eq, palate, amplitude_mm, periods=2.6):
    """Kick ``eq`` along its lowest damped mode (x = Re φ, v = Re sφ, largest component
    ``amplitude_mm``) and simulate it beside an unkicked copy; returns (predicted Mode,
    the kicked minus the unkicked DOF of the mode's largest component over time, dt)."""
    lin = modes.linearise(model, eq, palate=palate, check_fit=False)
    s, V = modes.quadratic_eigenvalues(lin.mass, lin.damping, lin.stiffness, n_modes=4,
                                       vectors=True)
    s0, phi = s[0], V[:, 0]
    if s0.imag < 0:
        s0, phi = s0.conjugate(), phi.conjugate()
    j = int(np.argmax(np.abs(phi)))
    phi = phi / phi[j] * amplitude_mm
    x = eq.nodes_mm.copy().reshape(-1)
    v = np.zeros_like(x)
    x[lin.free_dofs] += phi.real
    v[lin.free_dofs] = (s0 * phi).real
    dt = model.params.dt_s
    n = int(periods * 2 * np.pi / abs(s0) / dt)
    sim = Simulator(model, batch=2, palate=palate, n_records=n + 1)
    for b in range(2):
        sim.set_schedule(b, [0.0], eq.lambda_mm[None])
        sim.state.E[b] = eq.youngs_modulus_pa
    sim.set_positions(0, x.reshape(-1, 2), v.reshape(-1, 2))
    sim.set_positions(1, eq.nodes_mm)
    sim.run(n, dt, rec_every=1)
    d = lin.free_dofs[j]
    y = sim.state.rec_x[0, :, d // 2, d % 2] - sim.state.rec_x[1, :, d // 2, d % 2]
    return modes.Mode.of(s0), y, dt


def test_a_kicked_k_back_decays_at_the_lowest_modes_rate(postures):
    # the rule's ζ against the simulator itself: k_back with the palate at α = 15 (where it
    # rings) kicked along its lowest mode by at most 1e-6 mm and a twentieth of its smallest
    # penetration (1.7e-5 mm on the targets of this test's writing: the contact stays linear),
    # integrated by the model's own implicit step beside an unkicked copy (their difference
    # removes the settle's residual drift).  The logarithmic decrement over one period gives ζ,
    # the extrema's spacing the damped period
    model, eqs, _ = postures
    m15 = model.with_params(rayleigh_alpha_per_s=15.0, newton_tol_mm=1e-10, cg_tol=1e-10)
    pen = eqs["k_back"].penetration_mm
    amplitude = min(1e-6, 0.05 * pen[pen > 0].min())
    mode, y, dt = _free_decay(m15, eqs["k_back"], True, amplitude)
    assert mode.oscillatory and mode.zeta < 0.4
    a = np.abs(y)
    ext = [k for k in range(1, len(y) - 1) if a[k] >= a[k - 1] and a[k] >= a[k + 1]
           and a[k] > 1e-3 * amplitude]
    assert len(ext) >= 4
    delta = np.log(a[ext[0]] / a[ext[2]])  # extrema 0 and 2: one period apart
    zeta = delta / np.sqrt(4 * np.pi ** 2 + delta ** 2)
    assert zeta == pytest.approx(mode.zeta, rel=0.1)
    period = (ext[2] - ext[0]) * dt
    omega_d = abs(mode.s_per_s.imag)
    assert period == pytest.approx(2 * np.pi / omega_d, rel=0.03)


SPEECHART_SRC = Path(__file__).resolve().parents[2] / "shared" / "speechart" / "src"


def _speechart_number(path, pattern):
    text = (SPEECHART_SRC / path).read_text(errors="replace")
    expr = re.search(pattern, text).group(1)
    assert re.fullmatch(r"[0-9./ ]+", expr)
    return eval(expr)  # a literal quotient such as 0.005/3.5079/2


@pytest.mark.skipif(not SPEECHART_SRC.is_dir(), reason="SPEECHart's source is not beside the checkout")
def test_speechart_nodal_friction_equals_alpha_37():
    # SPEECHart damps every DOF with the same friction f (udot3init_adapt.m: F = f·eye) and
    # lumps its total mass by nodal area over 17 × 13 nodes (SpeakerModel.m: 150 g per 35 mm):
    # equal dissipation in a translation gives α = f·N / Σm
    f = _speechart_number("code_simulate_movement/udot3init_adapt.m", r"\nf = ([0-9./ ]+);")
    total = _speechart_number("code_modelling/@SpeakerModel/SpeakerModel.m",
                              r"masse_totale = ([0-9./ ]+);")
    alpha = modes.speechart_equivalent_alpha_per_s(f, total, 17 * 13)
    assert alpha == pytest.approx(36.75, abs=0.01)


def test_settles_do_not_depend_on_the_models_damping():
    # a static posture is the damping's business only through the settle's speed: settles damp
    # with engine.SETTLE_ALPHA_PER_S whatever the model's α, so the targets are the same posture
    # at α = 15 and 55 1/s, bit for bit
    from tongue_ti.model.control import load_targets
    from tongue_ti.engine import SETTLE_ALPHA_PER_S
    from tongue_ti.kernels.layout import P_ALPHA
    from tongue_ti.engine.simulate import EQUILIBRIUM_DT_S, EQUILIBRIUM_TOL_MM_S

    lam = load_targets()["u"][None]
    out = []
    for alpha in (SETTLE_ALPHA_PER_S, 55.0):
        sim = Simulator(tongue_ti.TongueModel.default().with_params(rayleigh_alpha_per_s=alpha),
                        batch=1, palate=False)
        sim.settle(lam, dt_s=EQUILIBRIUM_DT_S, tol_mm_s=EQUILIBRIUM_TOL_MM_S)
        out.append(sim.state.x[0].copy())
        assert sim.state.par[0, P_ALPHA] == alpha  # the model's α is restored afterwards
    assert np.array_equal(out[0], out[1])
