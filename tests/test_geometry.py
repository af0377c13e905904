"""Rest geometry: mesh layout, quality, boundary sets, vocal tract, data file (no Taichi)."""
import json
import subprocess
import sys

import numpy as np
import pytest

from tongue_ti.model import geometry as G


@pytest.fixture(scope="module")
def gen():
    return G.generate_mesh(), G.generate_vocal_tract()


@pytest.fixture(scope="module")
def mesh(gen):
    return gen[0]


@pytest.fixture(scope="module")
def vt(gen):
    return gen[1]


def test_counts_and_ids(mesh):
    assert mesh.nodes.shape == (221, 2) and mesh.nodes.dtype == np.float64
    assert mesh.quads.shape == (192, 4) and mesh.quads.dtype == np.int64
    assert (mesh.n_columns, mesh.n_rows) == (17, 13)
    assert mesh.node_id(0, 0) == 0 and mesh.node_id(16, 12) == 220
    assert mesh.node_id(3, 5) == 13 * 3 + 5
    assert mesh.element_id(15, 11) == 191 and mesh.element_id(2, 7) == 12 * 2 + 7
    with pytest.raises(IndexError):
        mesh.node_id(17, 0)
    with pytest.raises(IndexError):
        mesh.element_id(16, 0)
    for c in range(16):
        for r in range(12):
            q = set(mesh.quads[mesh.element_id(c, r)].tolist())
            assert q == {mesh.node_id(c, r), mesh.node_id(c + 1, r),
                         mesh.node_id(c + 1, r + 1), mesh.node_id(c, r + 1)}
    assert np.unique(mesh.quads).size == 221


def test_arrays_read_only(mesh, vt):
    with pytest.raises(ValueError):
        mesh.nodes[0, 0] = 1.0
    with pytest.raises(ValueError):
        vt.palate[0, 0] = 1.0


def test_quads_counter_clockwise(mesh):
    a = G.quad_signed_areas_mm2(mesh.nodes, mesh.quads)
    assert np.all(a > 0)
    # the same with an independent shoelace per quad
    for q in mesh.quads[::17]:
        assert G.polygon_area_mm2(mesh.nodes[q]) > 0


def test_jacobian_positive_at_gauss_points(mesh):
    J = G.gauss_point_jacobians(mesh.nodes, mesh.quads)
    assert J.shape == (192, 4)
    assert J.min() > 0
    # the 4 Gauss points (weight 1) integrate the area exactly
    np.testing.assert_allclose(J.sum(axis=1), G.quad_signed_areas_mm2(mesh.nodes, mesh.quads))
    assert np.min(J.min(axis=1) / J.mean(axis=1)) > 0.3  # no badly distorted element


def test_jacobian_ratio_finds_a_folded_element(mesh):
    # rest: 1 everywhere; a rigid motion keeps 1; pulling one corner of element 100 across its
    # diagonal folds it (negative det J at a Gauss point) while every other element stays valid
    assert np.allclose(G.jacobian_ratios(mesh.nodes, mesh), 1.0)
    c, s = np.cos(0.3), np.sin(0.3)
    moved = mesh.nodes @ np.array([[c, s], [-s, c]]) + [5.0, -2.0]
    assert np.allclose(G.jacobian_ratios(moved, mesh), 1.0)
    q = mesh.quads[100]
    folded = mesh.nodes.copy()
    folded[q[2]] = folded[q[0]] + 0.2 * (folded[q[2]] - folded[q[0]])  # corner 2 near corner 0
    folded[q[2]] += 1.5 * (folded[q[0]] - folded[q[2]])  # and past it
    w = G.worst_jacobian_ratio(np.array([mesh.nodes, folded]), mesh)
    assert w["ratio"] < 0 and w["frame"] == 1 and w["folded_frames"] == 1
    assert w["element"] in np.flatnonzero((mesh.quads == q[2]).any(axis=1))
    assert (w["column"], w["row"]) == divmod(w["element"], mesh.n_rows - 1)
    # the closed form of worst_jacobian_ratio against the 2×2 Gauss loop of jacobian_ratios
    rng = np.random.default_rng(1)
    frames = mesh.nodes + rng.normal(0.0, 0.8, (3,) + mesh.nodes.shape)
    w = G.worst_jacobian_ratio(frames, mesh)
    per_frame = [G.jacobian_ratios(x, mesh) for x in frames]
    assert w["ratio"] == pytest.approx(min(r.min() for r in per_frame), rel=1e-12)
    assert per_frame[w["frame"]].min(axis=1).argmin() == w["element"]
    assert w["folded_frames"] == sum(r.min() <= 0 for r in per_frame)


def test_aspect_ratio_bounded(mesh):
    assert G.element_aspect_ratios(mesh.nodes, mesh.quads).max() < 7.0  # thin dorsal row (grading)


def test_area_in_range(mesh):
    area = G.tongue_area_mm2(mesh.nodes, mesh)
    assert 2000.0 <= area <= 3200.0
    np.testing.assert_allclose(area, G.quad_signed_areas_mm2(mesh.nodes, mesh.quads).sum())
    # works for moved nodes: a uniform scaling by 1.1 scales the area by 1.21
    moved = mesh.nodes * 1.1
    np.testing.assert_allclose(G.tongue_area_mm2(moved, mesh), 1.21 * area)


def test_node_sets(mesh):
    row0 = [mesh.node_id(c, 0) for c in range(17)]
    assert mesh.mandible_nodes.tolist() == sorted(row0)
    col0 = mesh.column_nodes(0)
    assert set(mesh.hyoid_nodes) <= set(col0[-3:].tolist()) and len(mesh.hyoid_nodes) >= 2
    # mouth floor (column 0 between tubercle and hyoid) and sublingual floor (column 16, rows
    # 2-4; row 1 is held with the tubercle)
    assert mesh.floor_nodes.tolist() == list(range(1, 13 - len(mesh.hyoid_nodes))) + [210, 211, 212]
    assert np.intersect1d(mesh.floor_nodes, mesh.fixed_nodes).size == 0
    held = [mesh.node_id(16, 1)]
    assert mesh.fixed_nodes.tolist() == sorted(set(row0) | set(mesh.hyoid_nodes.tolist()) | set(held))
    for arr in (mesh.mandible_nodes, mesh.hyoid_nodes, mesh.fixed_nodes, mesh.floor_nodes):
        assert np.all(np.diff(arr) > 0)


def test_dorsal_nodes_back_to_front(mesh):
    assert mesh.dorsal_nodes.tolist() == [13 * c + 12 for c in range(17)]
    d = G.dorsal_contour(mesh.nodes, mesh)
    assert d.shape == (17, 2)
    assert d[0, 0] > 95 and d[-1, 0] < 52  # column 0 at the back, column 16 at the tip
    assert 49.0 <= d[-1, 0] <= 51.0 and 85.0 <= d[-1, 1] <= 90.0  # tongue tip
    assert 110.0 <= d[:, 1].max() <= 112.5  # top of the dorsum, 6-8 mm below the palate
    assert 78.0 <= d[np.argmax(d[:, 1]), 0] <= 92.0


def test_boundary_contour(mesh):
    b = mesh.boundary_contour
    assert len(b) == len(set(b.tolist())) == 2 * (17 + 13) - 4
    assert G.polygon_area_mm2(mesh.nodes[b]) > 0  # counter-clockwise
    ol = G.outline(mesh.nodes, mesh)
    assert np.array_equal(ol[0], ol[-1]) and len(ol) == len(b) + 1


def test_layout_positions(mesh, vt):
    n = mesh.nodes
    row0 = n[mesh.mandible_nodes]
    assert np.all((row0[:, 0] >= 57) & (row0[:, 0] <= 61))
    assert np.all((row0[:, 1] >= 61.5) & (row0[:, 1] <= 79.5))
    assert np.all(np.diff(row0[:, 1]) > 0)  # column 0 at the low end
    hy = n[mesh.hyoid_nodes]
    assert np.all((hy[:, 0] >= 87) & (hy[:, 0] <= 105) & (hy[:, 1] >= 49) & (hy[:, 1] <= 58))
    fl = n[[i for i in mesh.floor_nodes if i < 13]]  # the mouth floor proper (column 0)
    assert np.all(np.diff(fl[:, 0]) > 0)  # genial tubercle -> hyoid, backwards
    lo, hi = n.min(axis=0), n.max(axis=0)
    assert 48.5 <= lo[0] and hi[0] <= 110 and 50 <= lo[1] and hi[1] <= 112.5  # dorsum 6-8 mm below the palate
    # mesh nodes lie inside the fan: every node is behind the genial tubercle line or above it
    assert np.all(n[:, 1] >= 50)


def test_palate_ordered_front_to_back(vt):
    p = vt.palate
    assert 40 <= len(p) <= 80
    assert p[-1, 0] > p[0, 0] + 60
    assert np.all(np.diff(p[:, 0]) > 0)  # a graph over x: x increases monotonically
    np.testing.assert_allclose(p[0], G.LANDMARKS_MM["upper_incisor"])
    np.testing.assert_allclose(p[-1], G.LANDMARKS_MM["uvula"])
    assert np.array_equal(p, np.vstack([vt.hard_palate, vt.velum[1:]]))
    np.testing.assert_allclose(vt.hard_palate[-1], G.LANDMARKS_MM["pns"])
    top = vt.hard_palate[np.argmax(vt.hard_palate[:, 1])]
    assert 70 <= top[0] <= 80 and 118 <= top[1] <= 120
    # smooth: no sharp turns between consecutive segments
    seg = np.diff(p, axis=0)
    ang = np.arctan2(seg[:, 1], seg[:, 0])
    assert np.max(np.abs(np.diff(ang))) < np.radians(25)


def test_vocal_tract_landmarks(vt):
    np.testing.assert_allclose(vt.styloid_mm, G.LANDMARKS_MM["styloid"])
    np.testing.assert_allclose(vt.styloid[-1], vt.styloid_mm)
    np.testing.assert_allclose(vt.genial_tubercle_mm, [G.LANDMARKS_MM["genial_tubercle_low"],
                                                      G.LANDMARKS_MM["genial_tubercle_high"]])
    np.testing.assert_allclose(vt.hyoid[0], vt.hyoid[-1])  # closed
    assert 86 <= vt.hyoid[:, 0].min() and vt.hyoid[:, 0].max() <= 106
    assert 48.5 <= vt.hyoid[:, 1].min() and vt.hyoid[:, 1].max() <= 58
    np.testing.assert_allclose(vt.mandible[0], G.LANDMARKS_MM["lower_incisor"])
    wall = vt.pharynx[(vt.pharynx[:, 1] >= 60) & (vt.pharynx[:, 1] <= 110)]
    assert np.all((wall[:, 0] >= 122.5) & (wall[:, 0] <= 125.5))
    assert np.all(np.diff(vt.pharynx[:, 1]) < 0)  # top to bottom
    assert vt.upper_lip[:, 0].min() < 30 and vt.lower_lip[:, 0].min() < 30  # lips in front
    assert set(vt.lips) == {"upper", "lower"}


def test_gaps_to_palate(mesh, vt):
    gap = G.palate_gap_mm(mesh.nodes, mesh, vt)
    hard = G.palate_gap_mm(mesh.nodes, mesh, vt, "hard_palate")
    velum = G.palate_gap_mm(mesh.nodes, mesh, vt, "velum")
    assert gap.shape == (17,)
    assert np.all(np.isfinite(gap))  # the palate spans the whole dorsum
    assert np.nanmin(hard) >= 5.0
    assert np.nanmin(velum) >= 3.0
    # under the hard palate proper (behind the alveolar ridge, tip excluded: it rests
    # behind the lower incisors, below the alveolar ridge)
    assert np.nanmax(hard[:-1]) <= 20.0
    assert hard[-1] <= 26.0
    # the palate lies above the dorsum everywhere; nan where it is not above
    assert np.all(gap > 0)
    assert np.isnan(G.palate_gap_mm(mesh.nodes + [200.0, 0.0], mesh, vt)).all()


def test_every_node_below_palate(mesh, vt):
    p = vt.palate
    inside = (mesh.nodes[:, 0] >= p[0, 0]) & (mesh.nodes[:, 0] <= p[-1, 0])
    yp = np.interp(mesh.nodes[inside, 0], p[:, 0], p[:, 1])
    assert np.all(mesh.nodes[inside, 1] < yp - 3.0)


def test_root_in_front_of_pharynx(mesh, vt):
    d = G.dorsal_contour(mesh.nodes, mesh)
    root = d[(d[:, 1] >= 60) & (d[:, 1] <= 90) & (d[:, 0] > 90)]
    assert len(root) >= 3
    assert np.all((root[:, 0] >= 104) & (root[:, 0] <= 110))
    ph = vt.pharynx[::-1]  # increasing y for interp
    wall_x = np.interp(root[:, 1], ph[:, 1], ph[:, 0])
    gap = wall_x - root[:, 0]
    assert gap.min() >= 10.0 and gap.max() <= 18.0


# The generator's floats come from numpy's transcendental functions, whose SIMD code paths
# differ between CPUs in the last bit (4e-14 mm seen without AVX-512). The packaged file is what
# every machine simulates, so it must match the generator to far below any modelled length, not
# bit for bit: 1e-9 mm is 10^4 times the spread seen and 10^5 times below the contact's 0.1 mm.
ACROSS_MACHINES_MM = 1e-9


def _same_document(a, b, atol, where="doc"):
    """JSON documents equal in structure, strings and integers; floats within ``atol``."""
    assert type(a) is type(b) or {type(a), type(b)} <= {int, float}, where
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _same_document(a[k], b[k], atol, f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same_document(x, y, atol, f"{where}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert abs(a - b) <= atol, (where, a, b)
    else:
        assert a == b, where


def test_json_round_trip_equals_generator(mesh, vt, tmp_path):
    m0, v0 = G.load_default_geometry()
    assert m0.equals(mesh, atol_mm=ACROSS_MACHINES_MM)
    assert v0.equals(vt, atol_mm=ACROSS_MACHINES_MM)
    path = G.write_default_geometry(tmp_path / "g.json")
    m1, v1 = G.load_geometry(path)
    # within one machine the round trip through JSON is exact (repr of a float round-trips)
    assert m1.equals(mesh) and v1.equals(vt)
    # the packaged file is what the generator writes now, up to the last bits of another CPU
    _same_document(json.loads(path.read_text()),
                   json.loads(G.default_geometry_path().read_text()), ACROSS_MACHINES_MM)


def test_equals_tolerance():
    m, v = G.load_default_geometry()
    nodes = np.array(m.nodes)
    nodes[5, 0] += 1e-12
    import dataclasses

    nudged = dataclasses.replace(m, nodes=nodes)
    assert not nudged.equals(m) and nudged.equals(m, atol_mm=1e-9)
    nodes[5, 0] += 1e-6
    assert not dataclasses.replace(m, nodes=nodes).equals(m, atol_mm=1e-9)
    quads = np.array(m.quads)
    quads[0] = quads[0][::-1]
    assert not dataclasses.replace(m, quads=quads).equals(m, atol_mm=1.0)  # ids stay exact
    palate = np.array(v.palate)
    palate[0, 1] -= 1e-12
    assert dataclasses.replace(v, palate=palate).equals(v, atol_mm=1e-9)


def test_provenance(tmp_path):
    prov = G.load_provenance()
    assert prov["generator"] == "tongue_ti.model.geometry.generate_mesh / generate_vocal_tract"
    assert prov["parameters"] == G.GeometryParams().as_dict()
    assert prov["package_version"]
    doc = json.loads(G.default_geometry_path().read_text())
    assert doc["units"] == "mm"


def test_params_change_geometry():
    import dataclasses

    p = dataclasses.replace(G.GeometryParams(), grading_k=0.5)
    m = G.generate_mesh(p)
    assert not m.equals(G.generate_mesh())
    assert G.gauss_point_jacobians(m.nodes, m.quads).min() > 0


def test_model_contract():
    from tongue_ti.model import TongueModel

    model = TongueModel.default()
    assert isinstance(model.mesh, G.Mesh) and isinstance(model.vocal_tract, G.VocalTract)


def test_import_prints_nothing():
    out = subprocess.run([sys.executable, "-c", "import tongue_ti.model.geometry"],
                         capture_output=True, text=True, check=True)
    assert out.stdout == "" and out.stderr == ""
