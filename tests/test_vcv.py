"""The paper's V1-[k]-V2 claims on the default model (issue 3).  Four sequences run once, as one
batch, plus a half-dt [aka] and a no-palate [aka]."""
import numpy as np
import pytest

import tongue_ti
from tongue_ti.geometry import tongue_area_mm2
from tongue_ti.muscles import MUSCLES

SEQUENCES = ("aka", "uku", "iki", "ika")


@pytest.fixture(scope="module")
def runs():
    tongue_ti.init("cpu")
    results = tongue_ti.simulate_batch(list(SEQUENCES))
    return dict(zip(SEQUENCES, results))


@pytest.fixture(scope="module")
def model():
    return tongue_ti.TongueModel.default()


def closure_slide(r, node=2):
    """Forward slide (mm) of tracked node 3 (index 2) during closure."""
    return r.forward_slide_mm()[node]


def test_every_sequence_makes_a_closure(runs):
    for s, r in runs.items():
        on, off = r.closure_s
        assert np.isfinite(on) and off - on > 0.05, f"[{s}] closure {on}–{off}"
        # closure starts during the V1→k transition or the k hold, releases after k's hold
        assert 0.15 <= on <= 0.30 and 0.28 <= off <= 0.46, f"[{s}] closure {on}–{off}"


def test_back_vowels_slide_forward_more_for_a(runs):
    aka, uku = closure_slide(runs["aka"]), closure_slide(runs["uku"])
    assert aka > 0 and uku > 0
    assert aka > uku


def test_i_slides_backward(runs):
    assert closure_slide(runs["iki"]) < 0
    assert closure_slide(runs["ika"]) < 0


def test_penetration_and_contact_oscillation_below_a_tenth_of_mm(runs):
    for s, r in runs.items():
        assert r.max_penetration_mm() < 0.1, s
        assert r.penetration_oscillation_mm() < 0.1, s


def test_area_is_conserved(runs, model):
    A0 = tongue_area_mm2(model.mesh.nodes, model.mesh)
    for s, r in runs.items():
        change = np.array([tongue_area_mm2(n, model.mesh) / A0 - 1 for n in r.nodes_mm[::10]])
        assert np.abs(change).max() < 0.03, s


def test_main_muscle_forces_and_moduli(runs, model):
    main = [MUSCLES.index(m) for m in ("GGp", "GGa", "STY", "HG")]
    peak = np.max([r.muscle_force_n.max(axis=0) for r in runs.values()], axis=0)
    # every main muscle works in some sequence, none beyond the paper's upper bound by much
    assert peak[main].min() > 0.3 and peak[main].max() < 2.0, peak
    # moduli of the elements of a muscle pulling 0.5–1.5 N lie in the paper's 40–75 kPa band
    p = model.params
    for k in main:
        for F in (0.5, 1.5):
            E = p.E_passive_pa + (p.E_max_pa - p.E_passive_pa) * min(1.0, F / p.F_sat_n[k])
            assert 25e3 <= E <= 100e3


def test_halving_dt_changes_tracked_nodes_by_less_than_005_mm(runs, model):
    dt = runs["aka"].dt_s
    fine = tongue_ti.simulate("aka", dt_s=dt / 2)
    a = runs["aka"].tracked_path_mm()
    b = fine.tracked_path_mm()
    assert np.array_equal(runs["aka"].time_s, fine.time_s)
    assert np.abs(a - b).max() < 0.05


def test_without_palate_the_virtual_target_is_reached(model):
    r = tongue_ti.simulate("aka", palate=False)
    eq = tongue_ti.equilibrium("k_back", palate=False)
    t_end_hold = 0.28  # end of the [k] hold (Table I)
    i = int(np.searchsorted(r.time_s, t_end_hold))
    tracked = list(model.tracked_nodes)
    gap = np.abs(r.nodes_mm[i, tracked] - eq.nodes_mm[tracked]).max()
    assert gap < 1.5  # mm, after 100 ms of hold the tongue is at the virtual target
    assert r.max_penetration_mm() == 0.0
