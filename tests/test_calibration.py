"""The posture measures (tongue_ti.model.postures) and the target calibration's order of criteria."""
from types import SimpleNamespace

import numpy as np
import pytest

import tongue_ti
from tongue_ti.studies import calibration as C
from tongue_ti.model import control
from tongue_ti.model import postures as P
from tongue_ti.model.muscles import MUSCLES


# ------------------------------------------------------------------------------------------
# measures on hand-made geometry (no Taichi)
# ------------------------------------------------------------------------------------------
def _flat_model(contour):
    """A stand-in model: a flat palate y = 10 mm from x = 0 to 20 (hard palate to x = 10, the
    junction), a pharyngeal wall x = 30 from y = 12 down to 0, and a dorsal contour through
    ``contour`` (its nodes)."""
    contour = np.asarray(contour, float)
    palate = np.array([[0.0, 10.0], [10.0, 10.0], [20.0, 10.0]])
    vt = SimpleNamespace(palate=palate, hard_palate=palate[:2], velum=palate[1:],
                         pharynx=np.array([[30.0, 12.0], [30.0, 0.0]]))
    mesh = SimpleNamespace(dorsal_nodes=np.arange(len(contour)))
    return SimpleNamespace(mesh=mesh, vocal_tract=vt), contour


def test_signed_distance_to_a_straight_wall():
    wall = np.array([[0.0, 0.0], [10.0, 0.0]])  # front to back: the tongue's side is below
    d, s = P.signed_distance_to_wall([[5.0, -2.0], [5.0, 1.0], [12.0, -4.0]], wall)
    np.testing.assert_allclose(d, [2.0, -1.0, np.hypot(2.0, 4.0)])
    np.testing.assert_allclose(s, [5.0, 5.0, 10.0])
    # a wall drawn top to bottom (the pharynx) has the tongue in front of it (smaller x)
    d, _ = P.signed_distance_to_wall([[27.0, 5.0]], [[30.0, 12.0], [30.0, 0.0]])
    assert d[0] == pytest.approx(3.0)


def test_contact_region_is_measured_along_the_contour():
    # a dorsum raised to 0.05 mm under the palate between x = 8 and 14 mm, with steep flanks:
    # within 0.1 mm from x = 7 + 4.9/4.95 to 14 + 0.05/4.95, i.e. -2.01 to +4.01 mm from the
    # junction at x = 10 -- not a whole number of nodes
    model, nodes = _flat_model([(-5, 5), (7, 5), (8, 9.95), (14, 9.95), (15, 5), (25, 5)])
    (region,) = P.contact_regions(nodes, model)
    assert region.front_mm == pytest.approx(-2.0 - 0.05 / 4.95, abs=0.06)
    assert region.back_mm == pytest.approx(4.0 + 0.05 / 4.95, abs=0.06)
    assert region.junction_distance_mm() == 0.0 and region.depth_mm == 0.0
    # lowered by 0.2 mm it is no longer in contact; raised through the palate it is, with depth
    assert P.contact_regions(nodes - [0.0, 0.2], model) == []
    (deep,) = P.contact_regions(nodes + [0.0, 0.55], model)
    assert deep.depth_mm == pytest.approx(0.5, abs=1e-9)


def test_constrictions_find_the_closest_approach_and_its_place():
    # the highest point (x = 16, 2 mm below the palate) is 6 mm behind the junction (velum)
    model, nodes = _flat_model([(-5, 5), (10, 7), (16, 8), (22, 6), (28, 3)])
    c = P.constrictions(nodes, model)
    assert c["palate"].gap_mm == pytest.approx(2.0) and c["palate"].place_mm == pytest.approx(6.0)
    assert c["velum"].place_mm == pytest.approx(6.0)
    # the hard palate's nearest point is its back end (10, 10): 2.96 mm from the contour just
    # behind x = 10 (u = 0.4865 minimises u² + (3 - u/6)²)
    assert c["hard_palate"].gap_mm == pytest.approx(2.959, abs=0.005)
    # the root's closest approach to the pharyngeal wall (x = 30): the node at x = 28
    assert c["pharynx"].gap_mm == pytest.approx(2.0) and c["pharynx"].place_mm == pytest.approx(3.0)


# ------------------------------------------------------------------------------------------
# the lexicographic choice on synthetic candidates
# ------------------------------------------------------------------------------------------
def _m(**kw):
    base = {"settled": True, "xmean": 90.0, "x1": 90.0, "x2": 90.0, "x3": 90.0, "x4": 90.0,
            "high_x": 90.0, "high_y": 110.0, "depth": -3.0, "palate_gap": 2.0,
            "palate_place": 0.0, "pharynx_gap": 10.0, "pharynx_nearer": 0.0}
    base.update({f"F_{m}": 0.0 for m in MUSCLES})
    for k, v in list(kw.items()):
        if k in ("x",):
            base.update(xmean=v, x1=v, x2=v, x3=v, x4=v)
            del kw[k]
    base.update(kw)
    base["strongest"] = max(base[f"F_{m}"] for m in MUSCLES)
    return base


def _cands(*measures):
    return C.Candidates(C.Grid(("GGp",), ((0.5,) * len(measures),)), [{}] * len(measures),
                        np.zeros((len(measures), 7)), list(measures))


def _k(**kw):
    return _m(**{"x": 90.0, "high_x": 90.0, "high_y": 119.0, "depth": 3.5, "contact_junction": 2.0,
                 "contact_front": -6.0, "F_STY": 1.0, "F_GGp": 1.0, **kw})


def test_selection_follows_the_order_of_criteria():
    k_best = _k()                                      # every criterion holds
    k_strong = _k(F_GGp=1.4)                           # holds too, but pulls more
    k_shallow = _k(depth=0.5, F_STY=0.6, F_GGp=0.6)    # the least force, but not virtual (level 1)
    k_front = _k(x=84.0, high_x=85.0, high_y=120.0, contact_front=-8.0)
    a_front = _m(x=80.0, high_y=105, palate_gap=6.0, palate_place=25.0, pharynx_nearer=5.0,
                 F_HG=1.0, F_GGa=1.0)                  # in front of every k: level 2 fails
    a_open = _m(x=95.0, high_y=105, palate_gap=6.0, palate_place=25.0, pharynx_nearer=1.0,
                F_HG=1.0, F_GGa=1.0)                   # its root 2 mm short of level 3
    u = _m(x=95.0, high_y=112.0, palate_gap=2.0, palate_place=8.0, F_STY=1.0, F_GGp=0.2)
    i = _m(x=82.0, high_y=116.0, palate_gap=2.0, palate_place=-10.0, F_GGp=1.0, F_STY=0.2)
    cands = {"k": _cands(k_strong, k_best, k_shallow, k_front), "a": _cands(a_front, a_open),
             "u": _cands(u), "i": _cands(i)}
    chosen, short = C.select_targets(cands)
    assert chosen == {"k_back": 1, "a": 1, "u": 0, "k_front": 3, "i": 0}
    # level 3 gave way for [a], by what its root misses; everything else holds
    assert short["levels"][3] == pytest.approx(2.0)
    assert all(v == 0.0 for lv, v in short["levels"].items() if lv != 3)
    missed = {c.text: s for c, s in short["criteria"] if s > 0}
    assert list(missed) == ["[a] root >= 3 mm nearer the lower pharynx than rest"]
    # without a contact region a [k] target misses level 4 (it cannot be measured)
    no_contact = _k(contact_junction=np.inf, contact_front=np.inf)
    chosen, short = C.select_targets({**cands, "k": _cands(no_contact)})
    assert chosen["k_back"] == 0 and short["levels"][4] >= C.NOT_MEASURED


# ------------------------------------------------------------------------------------------
# the shipped targets (the default model)
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def shipped_criteria():
    tongue_ti.init(arch="cpu")
    model = tongue_ti.TongueModel.default()
    rows = C.target_criteria(model, control.load_targets())
    return rows, control.target_document()


def test_shipped_targets_meet_levels_1_to_3(shipped_criteria):
    rows, _ = shipped_criteria
    for name, crit in rows.items():
        for r in crit:
            if r["level"] <= 3:
                assert r["holds"], (name, r)


def test_what_gives_way_is_pinned_by_the_targets_file(shipped_criteria):
    # the shortfalls the calibration recorded are what the shipped targets measure now (within
    # 0.05 mm or N: settles stop at a speed, not an exact equilibrium); levels 4 and 5 give way
    # on the default geometry (docs/model.md, Targets): k_back touches the hard palate 7 mm in
    # front of the junction, 2.2 mm beyond the palate
    rows, doc = shipped_criteria
    measured = {r["criterion"]: r["shortfall"] for crit in rows.values() for r in crit
                if r["level"] > 0}
    recorded = {c["criterion"]: c["shortfall"] for c in doc["shortfalls"]["criteria"]}
    assert set(recorded) <= set(measured)
    for text, s in recorded.items():
        assert measured[text] == pytest.approx(s, abs=0.05), text
    assert doc["shortfalls"]["levels"]["4"] > 0.0


def test_calibration_runs_end_to_end_on_a_coarse_grid():
    # two grid points per muscle: the whole procedure, settles to file, in seconds
    grids = {"k": C.Grid(("STY", "GGp"), ((0.55, 0.6), (0.5, 0.6)), C.K_FIXED),
             "a": C.Grid(("HG", "GGa"), ((0.75, 0.8), (0.95,))),
             "u": C.Grid(("STY", "GGp"), ((0.85, 0.9), (1.0,))),
             "i": C.Grid(("GGp", "STY"), ((0.7, 0.8), (0.95,)))}
    model = tongue_ti.TongueModel.default()
    doc = C.calibrate_targets(model, verbose=False, write=False, grids=grids)
    rest = model.muscles.rest_lambda_mm()
    assert set(doc["targets"]) == set(control.TARGET_NAMES)
    for name, e in doc["targets"].items():
        for mu, f in e["fractions_of_rest"].items():
            i = MUSCLES.index(mu)
            assert e["lambda_mm"][mu] == pytest.approx(f * rest[i], abs=1e-4)
        silent = set(MUSCLES) - set(e["fractions_of_rest"])
        for mu in silent:
            i = MUSCLES.index(mu)
            assert e["lambda_mm"][mu] == pytest.approx(control.SILENT_FRACTION * rest[i], abs=1e-4)
    levels = doc["shortfalls"]["levels"]
    assert set(levels) == {"1", "2", "3", "4", "5"}
    assert "gives way" in C.format_shortfalls(doc) or "every criterion holds" in C.format_shortfalls(doc)


def test_an_outline_that_crosses_itself_is_no_posture():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    mesh = SimpleNamespace(boundary_contour=np.arange(4))
    assert P.outline_crossings(square, mesh) == 0
    bow_tie = square[[0, 1, 3, 2]]  # two sides swapped: the outline crosses once
    assert P.outline_crossings(bow_tie, mesh) == 1
    model = tongue_ti.TongueModel.default()
    assert P.outline_crossings(model.mesh.nodes, model.mesh) == 0
