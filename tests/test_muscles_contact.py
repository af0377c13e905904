"""Muscle and contact forces of the fused kernel against NumPy references of the same laws."""
import importlib

import numpy as np
import pytest

import tongue_ti
from tongue_ti.model import muscles as mu
from tongue_ti.kernels import layout
from tongue_ti.engine.simulate import Simulator


@pytest.fixture(scope="module")
def model():
    return tongue_ti.TongueModel.default()


def force_after_one_explicit_step(sim, dt=1e-7):
    """Total nodal force at the current state: one explicit step from v = 0 gives dt·f/m."""
    s = sim.state
    s.v[:] = 0.0
    x0 = s.x.copy()
    s.run(0, 1, dt, rec_every=1, implicit=False)
    f = s.v * sim.mesh_arrays.mass[None, :, None] / dt
    s.x[:] = x0
    s.v[:] = 0.0
    s.run(0, 0, dt, rec_every=1 << 30, implicit=False)  # pen, cstate, … of the state x0
    return f


def test_layout_matches_design(model):
    lay = model.muscles
    counts = {m: len(lay.fibres_of(m)) for m in mu.MUSCLES}
    assert counts == {"GGp": 7, "GGa": 6, "HG": 3, "STY": 2, "SL": 1, "IL": 1, "VERT": 6}
    # bony origins: STY at the styloid process, HG and IL at the hyoid
    for f in lay.fibres_of("STY"):
        assert f.nodes[0] == -1 and np.allclose(f.bony_mm[0], model.vocal_tract.styloid_mm)
    for m in ("HG", "IL"):
        for f in lay.fibres_of(m):
            assert f.nodes[0] == -1 and 85 <= f.bony_mm[0, 0] <= 106
    # genioglossus fibres start on the fixed mandible insertion (row 0)
    for m in ("GGp", "GGa"):
        for f in lay.fibres_of(m):
            assert f.nodes[0] in set(model.mesh.mandible_nodes.tolist())
    # GGp reaches further back than GGa
    back = lambda m: np.mean([model.mesh.nodes[f.nodes[-1], 0] for f in lay.fibres_of(m)])
    assert back("GGp") > back("GGa") + 15
    assert np.allclose(lay.fibre_scale().max(), 1.0)
    for m in mu.MUSCLES:
        assert len(lay.elements[m]) > 0


def test_each_muscle_force_is_spread_over_its_fibres_and_several_nodes(model):
    # paper §2.2.2.1: "one to seven macro-fibers, over which the global muscle force is
    # distributed" -- equal shares per fibre; and no muscle's load enters the tissue through a
    # single node: at least three nodes take more than 5 % of it and none more than 40 %
    lay = model.muscles
    share = lay.fibre_share()
    for m in mu.MUSCLES:
        mine = [i for i, f in enumerate(lay.fibres) if f.muscle == m]
        assert np.allclose(share[mine], 1.0 / len(mine)) and np.isclose(share[mine].sum(), 1.0)
    loads = mu.load_shares(lay, model.mesh.nodes, model.mesh.fixed_nodes)
    for m, s in loads.items():
        assert np.isclose(s.sum(), 1.0)
        assert (s > 0.05).sum() >= 3, (m, np.sort(s)[-4:])
        assert s.max() <= 0.40, (m, s.max())


def test_load_shares_of_a_single_straight_fibre_sit_at_its_ends(model):
    # an independent check of load_shares: a straight two-point fibre between free nodes puts
    # half its load on each end; a bony origin takes none
    from dataclasses import replace

    mesh = model.mesh
    a, b = mesh.node_id(8, 6), mesh.node_id(8, 9)
    straight = mu.Fibre("SL", np.array([a, mesh.node_id(8, 7), mesh.node_id(8, 8), b]),
                        np.full((4, 2), np.nan))
    nodes = mesh.nodes.copy()
    nodes[[mesh.node_id(8, 7), mesh.node_id(8, 8)]] = (np.linspace(0, 1, 4)[1:3, None]
                                                         * (nodes[b] - nodes[a]) + nodes[a])
    bony = mu.Fibre("IL", np.array([-1, b]), np.array([[90.0, 50.0], [np.nan, np.nan]]))
    lay = replace(model.muscles, fibres=tuple(f for f in model.muscles.fibres
                                              if f.muscle not in ("SL", "IL")) + (straight, bony))
    s = mu.load_shares(lay, nodes)
    assert s["SL"][a] == pytest.approx(0.5) and s["SL"][b] == pytest.approx(0.5)
    assert s["IL"][b] == pytest.approx(1.0)


def test_styloglossus_and_inferior_longitudinal_follow_the_paper(model):
    # §2.1.1 and Figure 2: STY enters from the styloid process at the upper back of the tongue
    # (two rows under the dorsum or higher) and runs forward towards the tip; IL is "a single
    # macro-fiber running from the hyoid bone to the tongue tip"
    mesh, lay = model.mesh, model.muscles
    rows = lambda f: [int(n) % 13 for n in f.nodes if n >= 0]
    cols = lambda f: [int(n) // 13 for n in f.nodes if n >= 0]
    for f in lay.fibres_of("STY"):
        assert min(rows(f)) >= 10
    longest = max(lay.fibres_of("STY"), key=lambda f: len(f.nodes))
    c = cols(longest)
    assert c == sorted(c) and c[-1] - c[0] >= 4  # forward, towards the tip (column 16)
    assert mesh.nodes[longest.nodes[-1], 0] < mesh.nodes[longest.nodes[1], 0] - 15
    (il,) = lay.fibres_of("IL")
    assert il.nodes[0] == -1 and int(il.nodes[-1]) // 13 == mesh.n_columns - 1


def test_the_tongue_has_a_whole_tongues_mass_and_a_slices_stiffness(model):
    # the inertia's width (35 mm: 100 g, a whole adult tongue, 70-150 g) is its own parameter;
    # the stiffness keeps the 0.5 mm slice's thickness
    from tongue_ti.engine import prepared_mesh

    p = model.params
    assert p.inertia_width_mm == 35.0 and p.thickness_mm == 0.5
    assert 95.0 < model.mass_g < 105.0
    area = tongue_ti.model.geometry.tongue_area_mm2(model.mesh.nodes, model.mesh)
    assert model.mass_g == pytest.approx(area * 35.0 * p.density_kg_m3 * 1e-6, rel=1e-9)
    wide = model.with_params(inertia_width_mm=70.0)
    assert wide.mass_g == pytest.approx(2 * model.mass_g)
    a, b = prepared_mesh(model.mesh, p), prepared_mesh(model.mesh, wide.params)
    assert np.array_equal(a.khat, b.khat) and np.allclose(b.mass, 2 * a.mass)
    with pytest.raises(ValueError, match="inertia_width_mm"):
        model.with_params(inertia_width_mm=0.0)


def test_no_force_at_rest(model):
    sim = Simulator(model, palate=True)
    sim.set_schedule(0, [0.0], model.muscles.rest_lambda_mm()[None])
    f = force_after_one_explicit_step(sim)
    assert np.abs(sim.state.rec_m[0, 0]).max() < 1e-12
    assert np.abs(f).max() < 1e-12


def kernel_and_reference_forces(model, lam, onset_mm):
    """(kernel muscle forces, kernel nodal forces, reference muscle forces, reference nodal
    forces, free-DOF mask) at the rest nodes under the commands ``lam``."""
    sim = Simulator(model, palate=False)
    sim.set_schedule(0, [0.0], lam[None])
    f = force_after_one_explicit_step(sim)
    forces, f_ref = mu.muscle_forces_reference(model.muscles, model.mesh.nodes,
                                               np.zeros_like(model.mesh.nodes), lam,
                                               np.array(model.rho_n()), np.array(model.force_cap_n()),
                                               onset_mm=onset_mm)
    return sim.state.rec_m[0, 0], f[0], forces, f_ref, sim.mesh_arrays.free > 0


def test_muscle_forces_match_numpy_reference(model):
    lam = model.muscles.rest_lambda_mm() * np.array([0.9, 0.95, 0.92, 0.9, 0.97, 0.93, 0.9])
    m, f, forces, f_ref, free = kernel_and_reference_forces(model, lam,
                                                            model.params.activation_onset_mm)
    assert np.allclose(m, forces, rtol=1e-12, atol=1e-14)  # state at step 0
    assert np.allclose(f[free], f_ref[free], rtol=1e-9, atol=1e-12)
    assert forces.min() > 0  # every muscle is active at these commands


def test_forces_inside_the_recruitment_ramp_match_numpy_reference(model):
    # λ δ/2 below rest: every fibre's activation lies inside the ramp (0 < A < δ)
    d = model.params.activation_onset_mm
    assert d > 0
    lam = model.muscles.rest_lambda_mm() - 0.5 * d
    m, f, forces, f_ref, free = kernel_and_reference_forces(model, lam, d)
    sharp, _ = mu.muscle_forces_reference(model.muscles, model.mesh.nodes,
                                          np.zeros_like(model.mesh.nodes), lam,
                                          np.array(model.rho_n()), np.array(model.force_cap_n()))
    assert np.allclose(m, forces, rtol=1e-12, atol=1e-15)
    assert np.allclose(f[free], f_ref[free], rtol=1e-9, atol=1e-14)
    assert np.all(forces > 0) and np.all(forces < 0.5 * sharp)  # softer than the kink near onset


def test_recruitment_ramp_is_c1_and_shifts_the_sharp_model_beyond_onset():
    d = 0.5
    A = np.linspace(-1.0, 2.0, 30001)
    T = mu.fibre_tension_n(A, 0.0, 0.0, 1.0, np.inf, onset_mm=d)
    dT = np.gradient(T, A)
    assert np.all(T[A <= 0] == 0.0) and np.all(np.diff(T) >= 0)
    assert np.abs(np.diff(dT)).max() < 1e-3  # no jump in the slope (the kink had 0.112)
    beyond = A > d
    assert np.allclose(T[beyond], np.expm1(0.112 * (A[beyond] - d / 2)))
    assert np.array_equal(mu.fibre_tension_n(A, 0.0, 0.0, 1.0, np.inf),
                          np.expm1(0.112 * np.maximum(A, 0.0)))  # δ = 0: the sharp λ model


def test_muscle_force_is_gradient_of_potential(model):
    """f = −T(l)∇l is conservative: compare with a finite difference of Φ = Σ ∫ T dl."""
    rest = model.muscles.rest_lambda_mm()
    lam = rest * 0.9
    rho, cap = np.array(model.rho_n()), np.array(model.force_cap_n()) * 100
    rng = np.random.default_rng(0)
    x = model.mesh.nodes + rng.normal(0, 0.3, model.mesh.nodes.shape)
    scale, share = model.muscles.fibre_scale(), model.muscles.fibre_share()

    def potential(nodes):
        total = 0.0
        for i, fib in enumerate(model.muscles.fibres):
            k = mu.MUSCLES.index(fib.muscle)
            A = max(fib.length_mm(nodes, mu.SEGMENT_EPS_MM) - lam[k] * scale[i], 0.0)
            r = rho[k] * share[i]
            total += r * (np.expm1(0.112 * A) / 0.112 - A)
        return total

    _, f = mu.muscle_forces_reference(model.muscles, x, np.zeros_like(x), lam, rho, cap)
    for node in (model.mesh.node_id(5, 10), model.mesh.node_id(9, 6), model.mesh.node_id(12, 12)):
        for k in range(2):
            xp, xm = x.copy(), x.copy()
            xp[node, k] += 1e-6
            xm[node, k] -= 1e-6
            fd = -(potential(xp) - potential(xm)) / 2e-6
            assert abs(fd - f[node, k]) < 1e-6 * max(1.0, abs(fd))


@pytest.mark.parametrize("exponent", [None, 1.0, 0.5])  # None: the default (2/3)
def test_activation_stiffening(model, exponent):
    if exponent is not None:
        model = model.with_params(stiffening_exponent=exponent)
    rest = model.muscles.rest_lambda_mm()
    lam = rest.copy()
    lam[0] *= 0.85  # GGp only
    sim = Simulator(model, palate=False)
    sim.set_schedule(0, [0.0], lam[None])
    sim.state.run(0, 0, 1e-4, rec_every=1)
    F = sim.state.mforce[0, 0]
    p = model.params
    expected = p.E_passive_pa + (p.E_max_pa - p.E_passive_pa) * min(1.0, F / p.F_sat_n[0]) ** (
        p.stiffening_exponent)
    E = sim.state.E[0]
    ggp = model.muscles.elements["GGp"]
    others = np.setdiff1d(np.arange(len(E)), np.concatenate([model.muscles.elements[m] for m in mu.MUSCLES]))
    assert 0 < F < p.F_sat_n[0]
    assert np.allclose(E[ggp], expected, rtol=1e-12)
    assert np.allclose(E[others], p.E_passive_pa)
    assert expected > p.E_passive_pa


def test_contact_force_matches_paper_equation(model):
    """Lift the whole tongue rigidly into the palate: only contact forces act, F = α p^n."""
    lift = 9.0
    sim = Simulator(model, palate=True)
    sim.set_schedule(0, [0.0], (model.muscles.rest_lambda_mm() * 1.5)[None])
    sim.state.x[0] = model.mesh.nodes + [0.0, lift]
    sim.state.par[0, layout.P_PENMAX] = 100.0  # the lift is far beyond the divergence watch
    f = force_after_one_explicit_step(sim)
    pen = sim.state.pen[0]
    assert pen.max() > 0.5  # some dorsal nodes are inside the palate
    palate = model.vocal_tract.palate
    p = model.params
    for d, node in enumerate(model.mesh.dorsal_nodes):
        x = model.mesh.nodes[node] + [0.0, lift]
        depth, n, at_vertex = true_penetration(palate, x)
        assert pen[d] == pytest.approx(depth, abs=1e-9)
        if depth > 0 and node not in set(model.mesh.fixed_nodes.tolist()):
            expected = p.contact_alpha * depth ** p.contact_n * n
            assert np.allclose(f[0, node], expected, rtol=1e-8, atol=1e-9)
            assert n[1] < 0  # the palate pushes down, into the mouth


def true_penetration(palate, x):
    """NumPy: (depth, unit direction of the contact force, nearest point is a vertex) of point
    x: the distance to the nearest point of the palate polyline, inside by the segment's
    normal or, at a vertex, by the mean of its two segments' normals; no contact beyond the
    palate's ends."""
    seg = []
    for s, (a, b) in enumerate(zip(palate[:-1], palate[1:])):
        e = b - a
        u_raw = np.dot(x - a, e) / np.dot(e, e)
        u = np.clip(u_raw, 0, 1)
        seg.append((np.linalg.norm(x - a - u * e), s, u, u_raw))
    dist, s, u, u_raw = min(seg, key=lambda r: r[0])
    S = len(palate) - 1
    if (s == 0 and u_raw < 0) or (s == S - 1 and u_raw > 1):
        return 0.0, None, False
    normal = lambda k: np.array([palate[k + 1, 1] - palate[k, 1], palate[k, 0] - palate[k + 1, 0]]) / np.linalg.norm(palate[k + 1] - palate[k])
    if 0 < u < 1:
        n = normal(s)
        return max(0.0, -np.dot(x - palate[s], n)), n, False
    v = s if u == 0 else s + 1
    pseudo = normal(v - 1) + normal(v)
    inside = np.dot(x - palate[v], pseudo) < 0
    if not inside:
        return 0.0, None, True
    return dist, (palate[v] - x) / dist, True


def test_palate_distance_is_continuous_across_a_vertex(model):
    """The penetration is the distance to the polyline: a node swept across a palate vertex's
    wedge (where the nearest segment switches) sees no jump in it (the nearest segment's
    normal distance jumped there, which no potential can do)."""
    sim = Simulator(model, palate=True)
    sim.set_schedule(0, [0.0], (model.muscles.rest_lambda_mm() * 1.5)[None])
    palate = model.vocal_tract.palate
    # a vertex where the palate turns: sweep a point 0.3 mm above it from one side to the other
    turn = [abs(np.arctan2(*(palate[i + 1] - palate[i])[::-1])
                - np.arctan2(*(palate[i] - palate[i - 1])[::-1])) for i in range(1, len(palate) - 1)]
    k = int(np.argmax(turn)) + 1
    d = sim.state.contact.con_node.tolist().index(model.mesh.dorsal_nodes[8])
    node = model.mesh.dorsal_nodes[8]
    depths, at_vertex = [], 0
    for t in np.linspace(-1.0, 1.0, 201):
        tang = palate[k + 1] - palate[k - 1]
        x = palate[k] + 0.3 * np.array([tang[1], -tang[0]]) / -np.linalg.norm(tang) + 0.05 * t * tang
        sim.state.x[0] = model.mesh.nodes
        sim.state.x[0, node] = x
        sim.state.v[0] = 0.0
        sim.state.run(0, 0, 1e-4, rec_every=1)
        depths.append(sim.state.pen[0, d])
        ref, _, vertex = true_penetration(palate, x)
        at_vertex += vertex
        assert sim.state.pen[0, d] == pytest.approx(ref, abs=1e-9)
    assert 10 < at_vertex < 190  # the sweep crosses the vertex's wedge
    assert min(depths) > 0.2
    steps = np.abs(np.diff(depths))
    assert steps.max() < 3 * np.median(steps)  # no jump: every step as smooth as the rest


def test_contact_is_frictionless_and_one_sided(model):
    sim = Simulator(model, palate=True)
    sim.set_schedule(0, [0.0], (model.muscles.rest_lambda_mm() * 1.5)[None])
    sim.state.x[0] = model.mesh.nodes + [0.0, 9.0]
    # moving fast away from the palate: the damping term would pull, the clamp keeps F >= 0
    sim.state.v[0] = [0.0, -1e4]
    sim.state.run(0, 0, 1e-4, rec_every=1)
    assert sim.state.cstate[0, :, layout.C_F].min() >= 0.0
    assert sim.state.pen[0].max() > 0
    assert (sim.state.cstate[0, sim.state.pen[0] > 0, layout.C_F] == 0).all()


def test_fibre_insertions_lie_in_their_muscle_tissue(model):
    # every element around a free end node of a fibre belongs to that fibre's muscle, so that the
    # insertion stiffens with the muscle (a passive insertion let STY's end node plough through
    # the mesh in the 0.5 mm slice, research/model_research.md S5)
    mesh, lay = model.mesh, model.muscles
    fixed = set(mesh.fixed_nodes.tolist())
    for fib in lay.fibres:
        on_mesh = [int(n) for n in fib.nodes if n >= 0]
        for n in {on_mesh[0], on_mesh[-1]} - fixed:
            around = np.flatnonzero((mesh.quads == n).any(axis=1))
            assert set(around.tolist()) <= set(lay.elements[fib.muscle].tolist()), (fib.muscle, n)


def test_figure3_falls_back_to_a_weaker_command_when_a_settle_fails(model, monkeypatch):
    # The fallback is tested with injected failures, not a real divergence: whether a marginal
    # settle (IL alone at 0.85 x rest) diverges depends on the CPU's last bits. Here IL "fails"
    # at 0.85 and at the first weaker fraction 0.88; the helper must move on to 0.91, keep every
    # other muscle's settle as it was, and report the fraction it used.
    from tongue_ti import paper

    S = importlib.import_module("tongue_ti.engine.simulate")  # the module, not the function

    il = mu.MUSCLES.index("IL")
    rest = model.muscles.rest_lambda_mm()
    real_equilibria = S.equilibria
    plain = S.single_muscle_equilibria(0.85, model=model)  # before anything is patched
    tried = []

    def single(fraction, *, model=None, palate=False):
        return {**plain, "IL": S.SimulationDiverged("injected: IL at 0.85")}

    def equilibria(lambdas_mm, **kw):
        f = round(float(np.asarray(lambdas_mm)[0][il] / rest[il]), 6)
        tried.append(f)
        if f == 0.88:
            return [S.SimulationDiverged("injected: IL at 0.88")]
        return real_equilibria(lambdas_mm, **kw)

    monkeypatch.setattr(S, "single_muscle_equilibria", single)
    monkeypatch.setattr(S, "equilibria", equilibria)
    safe = paper.single_muscle_equilibria_safe(0.85, model=model)
    assert tried == [0.88, 0.91]  # in order, stopping at the first that settles
    assert paper.recruited_fraction(safe["IL"], "IL", model) == pytest.approx(0.91)
    for m in mu.MUSCLES:
        if m != "IL":
            assert np.array_equal(safe[m].nodes_mm, plain[m].nodes_mm), m
    tip = model.mesh.column_nodes(model.mesh.n_columns - 1)
    assert (safe["IL"].nodes_mm[tip, 1] - model.mesh.nodes[tip, 1]).mean() < -0.2  # depressed


def test_figure3_reports_a_muscle_that_fails_at_every_fraction(model, monkeypatch):
    from tongue_ti import paper

    S = importlib.import_module("tongue_ti.engine.simulate")  # the module, not the function

    plain = S.single_muscle_equilibria(0.85, model=model)

    def single(fraction, *, model=None, palate=False):
        return {**plain, "IL": S.SimulationDiverged("injected")}

    monkeypatch.setattr(S, "single_muscle_equilibria", single)
    monkeypatch.setattr(S, "equilibria",
                        lambda lams, **kw: [S.SimulationDiverged("injected: still failing")])
    safe = paper.single_muscle_equilibria_safe(0.85, model=model)
    assert isinstance(safe["IL"], S.SimulationDiverged) and "still failing" in str(safe["IL"])
    assert not isinstance(safe["GGp"], BaseException)


def test_figure3_il_alone_settles_at_some_command(model):
    # the real IL settle at 0.85 x rest is marginal (it settles or diverges depending on the
    # CPU): whatever this machine gives, the helper returns a posture that has settled
    from tongue_ti import paper
    from tongue_ti.engine.simulate import EQUILIBRIUM_TOL_MM_S

    safe = paper.single_muscle_equilibria_safe(0.85, model=model)
    assert not isinstance(safe["IL"], BaseException)
    assert paper.recruited_fraction(safe["IL"], "IL", model) in [pytest.approx(f) for f in
                                                                (0.85, 0.88, 0.91, 0.94, 0.97)]
    assert safe["IL"].residual_speed_mm_s < EQUILIBRIUM_TOL_MM_S


def test_figure3_an_unsettled_run_counts_as_a_failure(model, monkeypatch):
    # a settle that ran out of time while still moving is not a posture: the helper moves on
    from dataclasses import replace

    from tongue_ti import paper

    S = importlib.import_module("tongue_ti.engine.simulate")
    real_single = S.single_muscle_equilibria

    def single(fraction, *, model=None, palate=False):
        out = real_single(fraction, model=model, palate=palate)
        out["IL"] = replace(out["GGp"], residual_speed_mm_s=137.0, settle_time_s=3.0)
        return out

    monkeypatch.setattr(S, "single_muscle_equilibria", single)
    safe = paper.single_muscle_equilibria_safe(0.85, model=model)
    assert paper.recruited_fraction(safe["IL"], "IL", model) > 0.85
    votes = paper.single_muscle_votes((0.85,), model=model)
    assert set(votes) == set(mu.MUSCLES) and all(list(v) == [0.85] for v in votes.values())
