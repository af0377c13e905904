"""V1-[k]-V2 runs on the default model (issue 3): four sequences run once, as one batch, plus a
half-dt [aka] and a no-palate [aka].

The paper's claims that this model does not reproduce yet are ``xfail(strict=True)``: they
document the gap and fail loudly the day the model starts to reproduce them (then remove the
marker).  The reports (``make report``) show the measured values.
"""
import numpy as np
import pytest

import tongue_ti
from tongue_ti.model.geometry import tongue_area_mm2
from tongue_ti.model.muscles import MUSCLES

SEQUENCES = ("aka", "uku", "iki", "ika")
NODE3 = 2  # index of tracked node 3 ("the second node from the back")
SLIDE_MIN_MM = 0.5  # a slide counts when it exceeds this (the paper's are 2–5 mm)


@pytest.fixture(scope="module")
def runs():
    tongue_ti.init("cpu")
    return dict(zip(SEQUENCES, tongue_ti.simulate_batch(list(SEQUENCES))))


@pytest.fixture(scope="module")
def model():
    return tongue_ti.TongueModel.default()


def test_result_arrays_have_the_documented_shapes(runs, model):
    r = runs["aka"]
    T = len(r.time_s)
    assert r.nodes_mm.shape == (T, 221, 2) and r.muscle_force_n.shape == (T, 7)
    assert r.contact_force_n.shape == (T, 221) and r.penetration_mm.shape == (T, 221)
    assert r.youngs_modulus_pa.shape == (T, 192)
    assert r.tracked_nodes == model.tracked_nodes and len(r.tracked_nodes) == 4
    assert r.time_s[-1] == pytest.approx(0.46)
    # the run starts from the settled V1 posture
    assert np.abs(r.nodes_mm[0] - tongue_ti.equilibrium("a").nodes_mm).max() < 1e-9


def test_recorded_moduli_are_the_activation_stiffened_moduli(runs, model):
    # every element between E_passive and E_max; elements of no muscle stay passive
    p = model.params
    in_muscle = np.zeros(model.mesh.n_elements, bool)
    for el in model.muscles.elements.values():
        in_muscle[np.asarray(el, int)] = True
    for s, r in runs.items():
        E = r.youngs_modulus_pa
        assert E.min() >= p.E_passive_pa * (1 - 1e-12) and E.max() <= p.E_max_pa * (1 + 1e-12), s
        assert np.all(E[:, ~in_muscle] == p.E_passive_pa), s


def test_recorded_moduli_follow_the_stiffening_law(runs, model):
    # NumPy reference: E = E_p + (E_max − E_p)·max over the element's muscles of
    # min(1, F/F_sat)^p, from the recorded forces (recorded at the same state as E)
    p = model.params
    share = np.zeros((model.mesh.n_elements, len(MUSCLES)), bool)
    for k, m in enumerate(MUSCLES):
        share[np.asarray(model.muscles.elements[m], int), k] = True
    for s in ("aka", "iki"):
        r = runs[s]
        ratio = np.minimum(1.0, r.muscle_force_n / np.asarray(p.F_sat_n))  # (T, 7)
        level = np.where(share[None], ratio[:, None, :], 0.0).max(axis=2) ** p.stiffening_exponent
        E = p.E_passive_pa + (p.E_max_pa - p.E_passive_pa) * level
        assert np.allclose(r.youngs_modulus_pa, E, rtol=1e-12, atol=1e-6), s


def test_every_sequence_touches_the_palate(runs):
    for s, r in runs.items():
        on, off = r.closure_s
        assert np.isfinite(on) and off > on, f"[{s}] no closure"
        assert r.penetration_mm[:, 90:].max() > 0  # the dorsum, not only a stray node


def test_penetration_and_contact_oscillation_below_a_tenth_of_mm(runs):
    for s, r in runs.items():
        assert r.max_penetration_mm() < 0.1, s
        assert r.penetration_oscillation_mm() < 0.1, s


def area_change(r, model):
    A0 = tongue_area_mm2(model.mesh.nodes, model.mesh)
    return max(abs(tongue_area_mm2(n, model.mesh) / A0 - 1) for n in r.nodes_mm[::5])


def test_area_is_nearly_conserved(runs, model):
    # ν = 0.49: 3.0-4.0 % at issue 26's [k] targets, whose GGp pulls 3-3.8 N (2.5 % before)
    for s, r in runs.items():
        assert area_change(r, model) < 0.045, s


@pytest.mark.xfail(strict=True, reason="[aka] 3.96 %, [iki]/[ika] 3.86 %, [uku] 2.98 %: issue 26's "
                   "[k] targets compress the tongue with GGp at 3-3.8 N, twice the paper's forces")
def test_area_change_below_3_percent(runs, model):
    # the paper's bound: 2.5 % in [iki]/[ika], 1.4 % in [aka]/[uku] (3.3 % with the 1 mm slice)
    assert max(area_change(r, model) for r in runs.values()) < 0.03


@pytest.fixture(scope="module")
def aka_half_dt(runs):
    return tongue_ti.simulate("aka", dt_s=runs["aka"].dt_s / 2)


def test_halving_dt_changes_tracked_nodes_by_less_than_half_a_mm(runs, aka_half_dt):
    coarse, fine = runs["aka"], aka_half_dt
    assert np.array_equal(coarse.time_s, fine.time_s)
    assert np.abs(coarse.tracked_path_mm() - fine.tracked_path_mm()).max() < 0.5


@pytest.mark.xfail(strict=True, reason="with a whole tongue's inertia the dorsum hits the palate at "
                   "0.2-0.5 m/s and bounces: in the 30 ms after the impact the tracked nodes at dt "
                   "and dt/2 differ by up to 0.32 mm (0.19 mm at dt/2 against dt/4), before it "
                   "and after the closure by <= 0.04 mm (research/model_research.md S17)")
def test_halving_dt_changes_tracked_nodes_by_less_than_005_mm(runs, aka_half_dt):
    # BDF2 (the default): 0.007 mm with the 1.4 g slice; backward Euler gives 0.06 mm
    assert np.abs(runs["aka"].tracked_path_mm() - aka_half_dt.tracked_path_mm()).max() < 0.05


def test_halving_dt_changes_node3s_slide_by_less_than_005_mm(runs, aka_half_dt):
    # the paper's measure, not only the trajectory: 0.003 mm, the closure onset by 0.01 ms (a
    # closure edge at whole records and 1 µm moved [aka]'s node 3 by 0.12 mm at dt/4; docs S13;
    # bounces shorter than 15 ms inside the closure moved it by 0.9 mm, S17; a first graze
    # within 10 µm or not by up to 5 mm, S21)
    assert abs(runs["aka"].forward_slide_mm()[NODE3] - aka_half_dt.forward_slide_mm()[NODE3]) < 0.05
    assert abs(runs["aka"].closure_s[0] - aka_half_dt.closure_s[0]) < 2e-4


@pytest.fixture(scope="module")
def iki_half_dt(runs):
    return tongue_ti.simulate("iki", dt_s=runs["iki"].dt_s / 2)


def test_halving_dt_changes_the_slides_by_less_than_005_mm(runs, aka_half_dt, iki_half_dt):
    # issue 26 item 6, every tracked node of a back- and a front-vowel context: [aka] 0.009 mm,
    # [iki] 0.004 mm (the nine VCVs: 0.011 mm, research/s21_dt_convergence.py)
    assert np.abs(runs["aka"].forward_slide_mm() - aka_half_dt.forward_slide_mm()).max() < 0.05
    assert np.abs(runs["iki"].forward_slide_mm() - iki_half_dt.forward_slide_mm()).max() < 0.05


@pytest.mark.xfail(strict=True, reason="[uku] at dt/4: tracked nodes 0.15 mm from the default after the "
                   "impact, closure onset 4 ms later, node 3's slide 0.56 mm smaller (S17)")
def test_quarter_dt_stays_within_005_mm_of_the_default(runs):
    # 0.003 mm; with only row 0 fixed at the tubercle and a Newton tolerance that did not scale
    # with dt (model.newton_tol_dt_s), [uku] at 0.125 ms once ended 0.12 mm from the default
    # and from a converged run
    fine = tongue_ti.simulate("uku", dt_s=runs["uku"].dt_s / 4)
    assert np.abs(runs["uku"].tracked_path_mm() - fine.tracked_path_mm()).max() < 0.05
    assert np.abs(runs["uku"].forward_slide_mm() - fine.forward_slide_mm()).max() < 0.05


@pytest.fixture(scope="module")
def aka_no_palate():
    return tongue_ti.simulate("aka", palate=False)


def test_without_palate_the_virtual_target_is_reached(model, aka_no_palate):
    # at α = 15 1/s the 100 g tongue was still 5.8 mm (node 1) from k_back's equilibrium at the
    # end of the 100 ms [k] hold (issue 15), ringing; at α = 55 1/s within 1.5 mm
    r = aka_no_palate
    eq = tongue_ti.equilibrium("k_back", palate=False)
    i = int(np.searchsorted(r.time_s, 0.28))  # end of the [k] hold
    tracked = list(model.tracked_nodes)
    assert np.abs(r.nodes_mm[i, tracked] - eq.nodes_mm[tracked]).max() < 1.5


def test_without_palate_the_tongue_goes_beyond_the_palate(model, aka_no_palate):
    # with no palate to stop it the dorsum crosses the palatal contour on its way to the virtual
    # target, which lies beyond it; nothing penetrates (there is no palate)
    from tongue_ti.model.geometry import palate_gap_mm

    r = aka_no_palate
    assert r.max_penetration_mm() == 0.0
    gaps = [np.nanmin(palate_gap_mm(x, model.mesh, model.vocal_tract)) for x in r.nodes_mm]
    assert min(gaps) < -1.0
    # k_back is virtual by at least the calibration's level-1 millimetre (its 3 mm of level 4
    # give way on this geometry: 2.2 mm, pinned in tests/test_calibration.py)
    from tongue_ti.studies.calibration import K_VIRTUAL_MM

    eq = tongue_ti.equilibrium("k_back", palate=False)
    assert np.nanmin(palate_gap_mm(eq.nodes_mm, model.mesh, model.vocal_tract)) <= -K_VIRTUAL_MM


def test_no_element_folds(runs, model):
    # every Gauss-point Jacobian above 0.02 of its rest value: the smallest, 0.034-0.086, in the
    # front of the floor (column 15, rows 2-4) and under STY's insertion (element 142), which
    # the [k] targets of issue 15 compress (0.18 with the weaker targets before); with only
    # row 0 fixed at the tubercle, element 180 folded (−1.2) in every i-context run
    from tongue_ti.model.geometry import worst_jacobian_ratio

    for s, r in runs.items():
        w = worst_jacobian_ratio(r.nodes_mm, model.mesh)
        assert w["ratio"] > 0.02, s
        assert r.stats["worst_jacobian_ratio"] == w["ratio"]  # recorded by simulate
        assert r.stats["worst_jacobian_element"] == w["element"]


def test_every_newton_step_converges(runs):
    # a step that stops at newton_iterations accepts a wrong iterate (it once moved single nodes by
    # 0.5 mm and spiked IL to 12 N); the default model must converge every step of every run
    for s, r in runs.items():
        assert r.stats["unconverged_steps"] == 0, s


# ---- the paper's claims ---------------------------------------------------------------------
def test_aka_slides_forward_more_than_uku(runs):
    # node 3: +5.43 mm in [aka], +2.84 mm in [uku] (paper ≈ 5 and 3 mm; issue 26's targets)
    aka, uku = runs["aka"].forward_slide_mm(), runs["uku"].forward_slide_mm()
    assert aka[NODE3] > uku[NODE3] > 0


def test_aka_slide_counts(runs):
    assert runs["aka"].forward_slide_mm()[NODE3] > SLIDE_MIN_MM


def test_uku_slides_forward(runs):
    assert runs["uku"].forward_slide_mm()[NODE3] > SLIDE_MIN_MM


def test_back_vowel_slides_are_forward_at_nodes_1_to_3(runs):
    for s in ("aka", "uku"):
        assert np.all(runs[s].forward_slide_mm()[:3] > 0), s


@pytest.mark.xfail(strict=True, reason="[uku]'s node 2 loops clockwise (−3.5 mm²; [aka]'s nodes "
                   "1-2 loop forward, +43 and +34 mm²): its path's return in V2 crosses below the "
                   "way in")
def test_back_vowel_loops_are_forward_at_the_front_nodes(runs):
    # tracked nodes 1–2 (under the back of the hard palate) loop counter-clockwise (forward)
    for s in ("aka", "uku"):
        assert runs[s].loop_orientation()[:2] == ["counter-clockwise"] * 2, s


@pytest.mark.xfail(strict=True, reason="nodes 3-4 loop clockwise in [aka] (−6.6, −41 mm²) and "
                   "nodes 2-4 in [uku] (−3.5 to −12.8 mm²) although every node slides forward "
                   "during the closure")
def test_back_vowel_loops_are_forward_at_all_four_nodes(runs):
    for s in ("aka", "uku"):
        assert runs[s].loop_orientation() == ["counter-clockwise"] * 4, s


def test_i_context_moves_backward_during_closure(runs):
    for s in ("iki", "ika"):
        assert np.all(runs[s].forward_slide_mm() < 0), s


def test_i_context_slides_backward(runs):
    # node 3: −1.53 mm in [iki], −1.70 mm in [ika] (paper ≈ 2 mm)
    assert runs["iki"].forward_slide_mm()[NODE3] < -SLIDE_MIN_MM
    assert runs["ika"].forward_slide_mm()[NODE3] < -SLIDE_MIN_MM


@pytest.mark.xfail(strict=True, reason="GGp peaks at 3.1-3.8 N and STY at 1.8-2.1 N, above the band "
                   "(issue 26's [k] targets: level 5 of the calibration gives way); GGa 0.33-0.40 N, "
                   "HG 0.09-1.0 N")
def test_main_muscle_forces_in_paper_band(runs):
    from tongue_ti.model.muscles import MUSCLES

    main = [MUSCLES.index(m) for m in ("GGp", "GGa", "STY", "HG")]
    peak = np.max([r.muscle_force_n.max(axis=0) for r in runs.values()], axis=0)
    assert np.all((peak[main] >= 0.5) & (peak[main] <= 1.5))


@pytest.mark.xfail(strict=True, reason="no GGp or GGa peak lies in the paper's 0.5-1.5 N: GGp "
                   "3.1-3.8 N (saturated, 100 kPa), GGa 0.33-0.40 N (40-43 kPa) with issue 26's "
                   "targets; the stiffening law's own 40-75 kPa over 0.5-1.5 N is "
                   "tests/test_package.py's")
def test_ggp_and_gga_moduli_in_paper_band(runs, model):
    # the paper's 40–75 kPa at the speech forces (0.5–1.5 N) wherever GGp's or GGa's peak lies
    # in that range
    from tongue_ti.paper import peak_forces_and_moduli

    seen = set()
    for s, r in runs.items():
        pm = peak_forces_and_moduli(r, model)
        for m in ("GGp", "GGa"):
            if 0.5 <= pm[m][0] <= 1.5:
                seen.add(m)
                assert 40e3 <= pm[m][1] <= 75e3, (s, m, pm[m])
    assert "GGp" in seen


@pytest.mark.xfail(strict=True, reason="HG at 0.97-1.0 N in the [a] contexts stiffens to 100 kPa: "
                   "the paper's F_sat = 0.8 N for HG saturates it before 1.5 N")
def test_main_muscle_moduli_in_paper_band(runs, model):
    from tongue_ti.paper import peak_forces_and_moduli

    for s, r in runs.items():
        pm = peak_forces_and_moduli(r, model)
        for m in ("GGp", "GGa", "STY", "HG"):
            if 0.5 <= pm[m][0] <= 1.5:
                assert 40e3 <= pm[m][1] <= 75e3, (s, m, pm[m])


def test_closing_kinematics_against_the_recorded_path(runs):
    # paper.closing_kinematics against a direct reading of the records: the closing phase's
    # peak speed is the largest central-difference speed in it (and at most the largest
    # one-sided one), its duration lies within the phase, its straight distance is at most the
    # path length
    from tongue_ti.paper import closing_kinematics, closing_phase_index

    r = runs["aka"]
    k = closing_kinematics(r)
    i0, i1 = closing_phase_index(r)
    p = r.tracked_path_mm()
    v = np.linalg.norm(np.diff(p, axis=0), axis=2) / np.diff(r.time_s)[:, None]
    assert np.all(k["peak_speed_mm_s"] > 0)
    assert np.allclose(k["peak_speed_mm_s"], r.tracked_speed_mm_s()[i0: i1 + 1].max(axis=0))
    assert np.all(k["peak_speed_mm_s"] <= 1.01 * v[max(i0 - 1, 0): i1 + 1].max(axis=0))
    assert np.all((k["duration_ms"] > 0) & (k["duration_ms"] <= 1e3 * (r.time_s[i1] - r.time_s[i0])))
    path_length = np.linalg.norm(np.diff(p[i0: i1 + 1], axis=0), axis=2).sum(axis=0)
    assert np.all((k["distance_mm"] > 0) & (k["distance_mm"] <= path_length + 1e-9))
    assert np.all(k["run_peak_speed_mm_s"] >= k["peak_speed_mm_s"])
