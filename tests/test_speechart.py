"""SPEECHart speaker files (issue 16): the loader, its node-order mapping and its errors.

The speaker files are GPL-3.0 data kept beside the repository in ``../shared/speechart/``; they
are read from there and never copied in.  Broken files are written to ``tmp_path`` from a real
file's text edited in memory.  Without the folder every test here skips.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from tongue_ti.model import geometry
from tongue_ti.errors import InputError
from tongue_ti.model.muscles import MUSCLES
from tongue_ti.model.speechart import SpeechartError, load_speechart, read_speechart
from tongue_ti.studies.speaker_files import speaker_facts

SPEAKER_DIR = Path(__file__).resolve().parents[2] / "shared" / "speechart"
SPEAKERS = ("av", "cs", "f1", "m1", "ypm")

pytestmark = pytest.mark.skipif(not SPEAKER_DIR.is_dir(),
                                reason=f"no SPEECHart speaker files in {SPEAKER_DIR}")


def speaker_file(name: str) -> Path:
    return SPEAKER_DIR / f"{name}_model.xml"


def _segment_distance(p, poly):
    a, b = poly[:-1], poly[1:]
    e = b - a
    u = np.clip(np.sum((p - a) * e, axis=1) / np.sum(e * e, axis=1), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + u[:, None] * e - p, axis=1)))


@pytest.mark.parametrize("name", SPEAKERS)
def test_every_file_loads(name):
    mesh, vt, bony = load_speechart(speaker_file(name))
    assert mesh.nodes.shape == (221, 2) and mesh.quads.shape == (192, 4)
    assert np.all(np.isfinite(mesh.nodes))
    for field in ("palate", "hard_palate", "velum", "velum_nasal", "pharynx", "larynx", "mandible",
                  "mandible_labial", "lower_incisor", "upper_incisor", "maxilla", "upper_lip",
                  "lower_lip", "hyoid", "styloid"):
        xy = getattr(vt, field)
        assert xy.ndim == 2 and xy.shape[1] == 2 and len(xy) >= 2, field
        assert np.all(np.isfinite(xy)), field
    assert vt.styloid_mm.shape == (2,) and vt.genial_tubercle_mm.shape == (2, 2)
    assert set(bony) == {"styloid", "hyoid_HG", "hyoid_IL"}


@pytest.mark.parametrize("name", SPEAKERS)
def test_node_order_mapping(name):
    """The file's value k is node k = 13·column + row: row 0 on the insertion, row 12 the dorsal
    surface, column 0 back along the floor to the hyoid, column 16 the anterior edge to the tip."""
    sp = read_speechart(speaker_file(name))
    mesh, lm = sp.mesh, sp.landmarks
    grid = mesh.nodes.reshape(17, 13, 2)  # [column, row]
    default, _ = geometry.load_default_geometry()
    # the default geometry's connectivity and node sets, by index
    for field in ("quads", "mandible_nodes", "hyoid_nodes", "fixed_nodes", "floor_nodes",
                  "dorsal_nodes", "boundary_contour"):
        assert np.array_equal(getattr(mesh, field), getattr(default, field)), field
    assert mesh.node_id(3, 7) == 13 * 3 + 7 and np.array_equal(mesh.nodes[46], grid[3, 7])
    # row 0: the insertion, from xyTongInsL (column 0) to xyTongInsH (column 16), on the
    # lingual contour of the mandible
    assert np.linalg.norm(grid[0, 0] - lm["xyTongInsL"]) < 1.0
    assert np.linalg.norm(grid[16, 0] - lm["xyTongInsH"]) < 1.0
    assert max(_segment_distance(p, sp.vocal_tract.mandible) for p in grid[:, 0]) < 1.0
    # column 0: runs back (x growing) along the floor, the lowest column, ends by the hyoid
    assert np.all(np.diff(grid[0, :, 0]) > 0)
    assert int(np.argmin(grid[:, :, 1].mean(axis=1))) == 0
    hyoid_line = np.array([lm["xyHyoA"], lm["xyHyoC"]])
    assert _segment_distance(grid[0, 12], hyoid_line) < 8.0
    # rows grow outwards from the insertion along every column (a fan), row 12 the outer edge
    centre = 0.5 * (lm["xyTongInsL"] + lm["xyTongInsH"])
    assert np.all(np.diff(np.linalg.norm(grid - centre, axis=2), axis=1) > 0)
    # row 12 is the upper (dorsal) contour: the highest node is on it, under the palate
    column, row = np.unravel_index(np.argmax(grid[:, :, 1]), grid.shape[:2])
    assert row == 12
    gap = geometry.palate_gap_mm(mesh.nodes, mesh, sp.vocal_tract)
    assert np.all(gap[np.isfinite(gap)] > 0) and np.isfinite(gap).sum() >= 10
    # column 16 is the anterior edge: its dorsal node is the tip, the most anterior of row 12
    assert int(np.argmin(grid[:, 12, 0])) == 16
    assert np.all(grid[16, :, 0].mean() < grid[12:16, :, 0].mean(axis=1))


@pytest.mark.parametrize("name", SPEAKERS)
def test_every_element_positive_at_rest(name):
    mesh, _, _ = load_speechart(speaker_file(name))
    det = geometry.gauss_point_jacobians(mesh.nodes, mesh.quads)
    assert np.all(det > 0)
    assert np.all(geometry.quad_signed_areas_mm2(mesh.nodes, mesh.quads) > 0)
    assert geometry.polygon_area_mm2(mesh.nodes[mesh.boundary_contour]) > 0  # counter-clockwise
    assert np.all(geometry.jacobian_ratios(mesh.nodes, mesh) == 1.0)


@pytest.mark.parametrize("name", SPEAKERS)
def test_palate_front_to_back_with_the_junction(name):
    sp = read_speechart(speaker_file(name))
    vt = sp.vocal_tract
    seg = np.linalg.norm(np.diff(vt.palate, axis=0), axis=1)
    assert np.all(seg > 1e-3)  # no zero-length segment (the contact needs each one's normal)
    assert vt.palate[-1, 0] > vt.palate[0, 0]
    # it starts at the upper incisor edge, the lowest point of the file's upperIncisorPalate,
    # in front of the tongue's insertion, and ends at the file's upperIncisorPalate end
    raw = re.search(r"<upperIncisorPalate>\[(.*?)\]<", sp.path.read_text(), re.S).group(1)
    raw = np.array([r.split() for r in raw.split(";")], float).T
    assert np.array_equal(vt.hard_palate[0], raw[np.argmin(raw[:, 1])])
    assert np.array_equal(vt.hard_palate[-1], raw[-1])
    assert np.array_equal(vt.palate[0], vt.hard_palate[0])
    assert vt.palate[0, 0] < sp.landmarks["xyTongInsH"][0]
    # hard palate + velum with the junction once; the junction hard_palate[-1] is near the PNS
    n = len(vt.hard_palate)
    assert np.array_equal(vt.palate[:n], vt.hard_palate)
    assert np.array_equal(vt.palate[n - 1:], vt.velum)
    assert np.array_equal(vt.velum[0], vt.hard_palate[-1])
    assert np.linalg.norm(vt.hard_palate[-1] - sp.landmarks["xyPNS"]) < 12.0
    assert vt.velum[-1, 1] == pytest.approx(vt.velum[:, 1].min())  # ends at the uvula tip


@pytest.mark.parametrize("name", SPEAKERS)
def test_muscle_layout_on_the_speaker(name):
    from tongue_ti import TongueModel
    from tongue_ti.model.muscles import load_layout

    path = speaker_file(name)
    model = TongueModel.from_speechart(path)
    sp = read_speechart(path)
    default = load_layout(geometry.load_default_geometry()[0])
    bony = model.muscles.bony_points_mm
    assert np.allclose(bony["styloid"], sp.landmarks["xyStyloidProcess"])
    assert np.allclose(bony["hyoid_HG"], sp.landmarks["xyHyoB"])
    assert np.allclose(bony["hyoid_IL"], sp.landmarks["xyHyoA"])
    assert model.mesh is not None and model.mesh.equals(sp.mesh)
    # the same fibres, by node index, with the speaker's bony points
    assert len(model.muscles.fibres) == len(default.fibres)
    for fib, ref in zip(model.muscles.fibres, default.fibres):
        assert fib.muscle == ref.muscle and np.array_equal(fib.nodes, ref.nodes)
        pts = fib.points_mm(sp.mesh.nodes)
        on_mesh = fib.nodes >= 0
        assert np.array_equal(pts[on_mesh], sp.mesh.nodes[fib.nodes[on_mesh]])
        for xy in pts[~on_mesh]:
            assert any(np.allclose(xy, v) for v in bony.values())
    for m in MUSCLES:
        assert len(model.muscles.elements[m]) > 0, m
    assert np.all(model.muscles.rest_lambda_mm() > 0)
    assert model.vocal_tract.equals(sp.vocal_tract)


def test_speaker_facts():
    facts = {n: speaker_facts(speaker_file(n)) for n in SPEAKERS}
    for f in facts.values():
        assert 1500 < f["area_mm2"] < 3500
        assert f["mass_g"] == pytest.approx(f["area_mm2"] * 35 * 1.04e-3)
        assert 0 < f["worst_jacobian_ratio"] <= 1 and f["min_det_j_mm2"] > 0
        assert 60 < f["palate_length_mm"] < 130


# --------------------------------------------------------------------------------------------
# Broken files: each gives SpeechartError naming the field and the file
# --------------------------------------------------------------------------------------------
def _text():
    return speaker_file("av").read_text()


def _vector(text, axis):
    m = re.search(rf"<{axis}>\[(.*?)\]</{axis}>", text, re.S)
    return np.array(m.group(1).split(), float), m


def _set_vector(text, axis, values):
    _, m = _vector(text, axis)
    body = " ".join(repr(float(v)) for v in values)
    return text[:m.start(1)] + body + text[m.end(1):]


def _inverted(text):
    """Node (8, 6) moved beyond its neighbour (8, 8): the elements around it fold."""
    x, _ = _vector(text, "xVal")
    y, _ = _vector(text, "yVal")
    a, b = 13 * 8 + 6, 13 * 8 + 8
    x[a], y[a] = x[b] + 2.0 * (x[b] - x[a]), y[b] + 2.0 * (y[b] - y[a])
    return _set_vector(_set_vector(text, "xVal", x), "yVal", y)


def _mirrored(text):
    x, _ = _vector(text, "xVal")
    return _set_vector(text, "xVal", 200.0 - x)


def _nan_value(text):
    y, _ = _vector(text, "yVal")
    body = " ".join(repr(float(v)) for v in y).split()
    body[37] = "NaN"
    _, m = _vector(text, "yVal")
    return text[:m.start(1)] + " ".join(body) + text[m.end(1):]


BROKEN = {
    "missing structure": (lambda t: re.sub(r"<velum>.*?</velum>", "", t, flags=re.S),
                          "modelData/structures/velum", "is missing"),
    "missing landmark": (lambda t: re.sub(r"<xyStyloidProcess>.*?</xyStyloidProcess>", "", t),
                         "modelData/landmarks/xyStyloidProcess", "is missing"),
    "missing tongue": (lambda t: re.sub(r"<yVal>.*?</yVal>", "", t, flags=re.S),
                       "modelData/tongue/yVal", "is missing"),
    "wrong node count": (lambda t: _set_vector(t, "xVal", _vector(t, "xVal")[0][:-1]),
                         "modelData/tongue/xVal", "has 220 values; expected 221"),
    "wrong fibre count": (lambda t: t.replace("<nMeshFibers>17<", "<nMeshFibers>15<"),
                          "modelData/nMeshFibers", "15 x 13"),
    "non-finite value": (_nan_value, "modelData/tongue/yVal", "non-finite value nan"),
    "infinite landmark": (lambda t: re.sub(r"<xyPNS>\[[^;]*;", "<xyPNS>[Inf;", t),
                          "modelData/landmarks/xyPNS", "non-finite value inf"),
    "inverted element": (_inverted, "modelData/tongue/xVal, yVal", "inverted at rest"),
    "mirrored mesh": (_mirrored, "modelData/tongue/xVal, yVal", "every element"),
    "malformed matrix": (lambda t: re.sub(r"(<velum>\[[^\]]*)\]", r"\1", t),
                         "modelData/structures/velum", "is not a matrix"),
    "ragged matrix": (lambda t: re.sub(r"(<velum>\[)\S+ ", r"\1", t),
                      "modelData/structures/velum", "rows hold [7, 8] values"),
    "not a number": (lambda t: re.sub(r"(<lowerIncisor>\[)\S+ ", r"\g<1>4O.96 ", t),
                     "modelData/structures/lowerIncisor", "not a number: '4O.96'"),
    "landmark not a point": (lambda t: re.sub(r"<xyHyoA>\[[^\]]*\]", "<xyHyoA>[1 2 3]", t),
                             "modelData/landmarks/xyHyoA", "expected one point"),
    "velum off the palate": (lambda t: re.sub(r"(<velum>\[)\S+", r"\g<1>97.0", t),
                             "modelData/structures/velum", "does not start at the end"),
    "not a model": (lambda t: t.replace("modelData>", "otherData>"), "modelData",
                    "root element is <otherData>"),
    "not XML": (lambda t: t[: len(t) // 2], "(XML)", "not well-formed"),
}


@pytest.mark.parametrize("kind", sorted(BROKEN))
def test_broken_file_names_field_and_file(kind, tmp_path):
    from tongue_ti import TongueModel

    edit, field, problem = BROKEN[kind]
    text = _text()
    broken = edit(text)
    assert broken != text, "the edit changed nothing"
    path = tmp_path / f"broken_{kind.replace(' ', '_')}.xml"
    path.write_text(broken)
    with pytest.raises(SpeechartError) as info:
        TongueModel.from_speechart(path)
    err = info.value
    message = str(err)
    assert str(path) in message and field in message, message
    assert problem in message, message
    assert err.field == field and err.path == str(path)
    assert isinstance(err, InputError) and isinstance(err, ValueError)
    assert "\n" not in message


# --------------------------------------------------------------------------------------------
# One speaker settles a vowel target (Taichi)
# --------------------------------------------------------------------------------------------
def test_speaker_settles_vowel_a():
    """[a] of the default targets as fractions of each muscle's rest λ, on speaker m1, settled
    with the palate: no fold, no error (about 8 s, most of it the Taichi start)."""
    import tongue_ti
    from tongue_ti import TongueModel
    from tongue_ti.model.control import load_targets

    model = TongueModel.from_speechart(speaker_file("m1"))
    default = TongueModel.default()
    lam = model.muscles.rest_lambda_mm() * (load_targets()["a"]
                                            / default.muscles.rest_lambda_mm())
    eq = tongue_ti.equilibrium(lam, palate=True, model=model)
    assert np.all(np.isfinite(eq.nodes_mm))
    assert geometry.worst_jacobian_ratio(eq.nodes_mm, model.mesh)["ratio"] > 0
    assert np.all(eq.penetration_mm <= model.params.max_penetration_mm)
    fixed = model.mesh.fixed_nodes
    assert np.allclose(eq.nodes_mm[fixed], model.mesh.nodes[fixed])
