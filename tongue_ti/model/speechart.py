"""SPEECHart speaker files: one speaker's tongue mesh and vocal tract (issue 16).

A SPEECHart model file (github.com/winkijeg/SPEECHart, XML, root ``modelData``) holds a 2D
tongue mesh of ``nMeshFibers`` × ``nSamplePointsPerMeshFiber`` = 17 × 13 nodes
(``tongue/xVal``, ``tongue/yVal``), the vocal-tract contours (``structures/*``, each a MATLAB
matrix ``[x1 x2 …;y1 y2 …]``) and landmarks (``landmarks/xy*``, ``[x;y]``), in mm, in this
project's frame (x posterior, y up, the face on the left).

Node order.  The 221 values are stored fibre by fibre: value ``k`` is sample point ``k % 13``
of fibre ``k // 13``.  Fibre 0 runs from the low end of the insertion (``xyTongInsL``) back
along the mouth floor to the hyoid; fibre 16 from the high end of the insertion
(``xyTongInsH``) up the anterior edge to the tip; sample 0 of every fibre lies on the insertion
along the genial tubercle (the lingual contour of ``lowerIncisor``) and sample 12 on the dorsal
surface.  That is this project's layout (``tongue_ti.model.geometry``) with column = fibre and row =
sample, so the file order *is* the node order: node id ``13·column + row`` = ``k``.  The quads,
the fixed node sets, the floor and the dorsal nodes are then built by the same rules as the
default geometry (:func:`tongue_ti.model.geometry.generate_mesh`).

Vocal tract (``VocalTract`` fields):

* ``hard_palate`` — ``upperIncisorPalate`` from its lowest point (the upper incisor edge) on,
  up the lingual face of the incisor and along the hard palate to its end, which is the
  hard-palate/velum junction (``hard_palate[-1]``); the labial face of the incisor (the points
  before the edge) is not part of the contact contour, whose oral side is below a front→back
  polyline.
* ``velum`` — ``velum`` from that junction to its lowest point (the uvula tip): a file whose
  velum goes on round the uvula up the nasal side (``ypm``) keeps that part for
  ``velum_nasal``; its first point is replaced by the junction when the two differ (``ypm``:
  0.2 mm), so that ``palate`` = ``hard_palate`` + ``velum`` holds the shared point once.
* ``pharynx`` = ``backPharyngealWall``; ``larynx`` = ``tongueLarynx`` from its point nearest
  the root end of the dorsum (node (0, 12)) on (the part before it traces the tongue);
  ``upper_lip``/``lower_lip`` = ``upperLip``/``lowerLip``; ``mandible`` = ``lowerIncisor`` from
  its highest point (the lower incisor edge) down its lingual face over the insertion, closed to
  its first point (the front of the symphysis); ``mandible_labial`` = ``lowerIncisor`` up to
  the incisor edge; ``lower_incisor`` = the whole ``lowerIncisor`` outline, closed;
  ``genial_tubercle_mm`` = (``xyTongInsL``, ``xyTongInsH``); ``styloid_mm`` =
  ``xyStyloidProcess``.

Stand-ins (the file has no such contour; drawn only, no part of the mechanics):
``upper_incisor`` — the labial face of ``upperIncisorPalate`` to the edge and as many points
up its lingual face, closed; ``maxilla`` — PNS → ANS → the first point of
``upperIncisorPalate``; ``velum_nasal`` (unless the file has it) — the oral velum raised along
its normal by 5 mm at the junction tapering to 0 at the uvula tip; ``hyoid`` — a closed ring
through ``xyHyoA``, ``xyHyoB``, ``xyHyoC`` and the same points 3 mm below their chord;
``styloid`` — the default geometry's styloid polyline moved so that it ends at the speaker's
``xyStyloidProcess``.  ``larynxArytenoid``, ``xyCondyle`` and ``xyOrigin`` are not used.

Bony points of the muscle layout (``tongue_ti/data/muscles.json``): ``styloid`` =
``xyStyloidProcess``; ``hyoid_IL`` = ``xyHyoA`` and ``hyoid_HG`` = ``xyHyoB``.  The default
geometry puts IL's origin at the front of the hyoid (88, 54), 1 mm behind its front end (87, 53),
and HG's at (97, 55), a little behind the middle of its 18 mm upper surface; the three SPEECHart
hyoid points run front (A) to back (C), 9.8 mm apart, so A is the front one and B the middle.

Utterance plans and result files (:class:`UtterancePlan`, :func:`read_utterance`) are in
:mod:`tongue_ti.model.speechart_utterance`, re-exported here.

NumPy and the standard library only: no Taichi.
"""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
# SPEECHart's utterance plans and result files (issue 29), kept in their own module
from .speechart_utterance import (PROJECT_MUSCLE, SPEECHART_MUSCLES, Utterance,  # noqa: F401
                                  UtterancePlan, read_utterance)

__all__ = ["SpeechartError", "SpeechartSpeaker", "load_speechart", "read_speechart",
           "REQUIRED_LANDMARKS", "REQUIRED_STRUCTURES", "BONY_POINT_LANDMARKS",
           "UtterancePlan", "Utterance", "read_utterance", "SPEECHART_MUSCLES", "PROJECT_MUSCLE"]

N_FIBRES = 17
N_SAMPLES = 13
REQUIRED_LANDMARKS = ("xyStyloidProcess", "xyANS", "xyPNS", "xyHyoA", "xyHyoB", "xyHyoC",
                      "xyTongInsL", "xyTongInsH")
REQUIRED_STRUCTURES = ("upperIncisorPalate", "velum", "backPharyngealWall", "tongueLarynx",
                       "lowerIncisor", "upperLip", "lowerLip")
# which speaker landmark stands for each bony point of the shipped muscle layout
BONY_POINT_LANDMARKS = {"styloid": "xyStyloidProcess", "hyoid_HG": "xyHyoB",
                        "hyoid_IL": "xyHyoA"}
# consecutive contour points closer than this are one point (a zero-length palate segment has
# no normal)
_DUPLICATE_MM = 1.0e-3
# the velum must start within this distance of the end of upperIncisorPalate
_JUNCTION_GAP_MM = 2.0


class SpeechartError(InputError):
    """A file that is not a SPEECHart speaker model this package can use: ``path`` (the file),
    ``field`` (the XML field, e.g. ``tongue/xVal``) and what is wrong with it."""

    def __init__(self, path, field: str, problem: str):
        self.path, self.field, self.problem = str(path), field, problem
        self.parameter, self.value = field, str(path)
        self.allowed = "a SPEECHart speaker model (modelData) with a 17 x 13 tongue mesh"
        ValueError.__init__(self, f"{path}: field {field!r} {problem}")


@dataclass(frozen=True, eq=False)
class SpeechartSpeaker:
    """One loaded speaker file: ``name`` (``modelName``), ``path``, ``landmarks`` (name → (2,)
    mm, every ``landmarks/xy*`` of the file), and the built ``mesh``, ``vocal_tract`` and
    ``bony_points`` (the muscle layout's, name → (x, y) mm)."""

    name: str
    path: Path
    landmarks: dict
    mesh: object
    vocal_tract: object
    bony_points: dict


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------
_NUMBER_SEP = re.compile(r"[\s,]+")


def _matrix(text, path, field) -> np.ndarray:
    """A MATLAB matrix literal ``[a b c;d e f]`` as a (rows, columns) float array."""
    t = (text or "").strip()
    if not (t.startswith("[") and t.endswith("]")):
        raise SpeechartError(path, field, f"is not a matrix '[x1 x2 ...;y1 y2 ...]' "
                                          f"(text {_excerpt(t)})")
    rows = [r.strip() for r in t[1:-1].split(";")]
    values = []
    for i, row in enumerate(rows):
        tokens = [s for s in _NUMBER_SEP.split(row) if s]
        try:
            values.append([float(s) for s in tokens])
        except ValueError:
            bad = next(s for s in tokens if not _is_float(s))
            raise SpeechartError(path, field, f"has a value that is not a number: {bad!r} "
                                              f"(row {i + 1})") from None
    lengths = {len(r) for r in values}
    if 0 in lengths or len(lengths) != 1:
        raise SpeechartError(path, field, f"is not a matrix: its rows hold "
                                          f"{[len(r) for r in values]} values")
    a = np.array(values, float)
    if not np.all(np.isfinite(a)):
        r, c = np.argwhere(~np.isfinite(a))[0]
        raise SpeechartError(path, field, f"has a non-finite value {float(a[r, c])!r} "
                                          f"(row {r + 1}, value {c + 1})")
    return a


def _is_float(s) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _excerpt(t: str, n: int = 40) -> str:
    return repr(t if len(t) <= n else t[:n] + "…")


def _find(root, field, path):
    e = root.find(field)
    if e is None:
        raise SpeechartError(path, f"modelData/{field}", "is missing")
    return e


def _xy_points(a, path, field) -> np.ndarray:
    """A (2, n) matrix as (n, 2) points, n ≥ 2."""
    if a.shape[0] != 2 or a.shape[1] < 2:
        raise SpeechartError(path, field, f"is a {a.shape[0]}x{a.shape[1]} matrix; expected "
                                          "2 rows (x;y) of at least 2 points")
    return a.T.copy()


def _dedupe(xy: np.ndarray) -> np.ndarray:
    keep = np.r_[True, np.linalg.norm(np.diff(xy, axis=0), axis=1) > _DUPLICATE_MM]
    return xy[keep]


def _whole_number(root, field, path) -> int:
    text = (_find(root, field, path).text or "").strip()
    try:
        value = float(text)
    except ValueError:
        raise SpeechartError(path, f"modelData/{field}",
                             f"is not a number: {_excerpt(text)}") from None
    if not value.is_integer():
        raise SpeechartError(path, f"modelData/{field}", f"is not a whole number: {text}")
    return int(value)


# --------------------------------------------------------------------------------------------
# The mesh
# --------------------------------------------------------------------------------------------
def _build_mesh(nodes: np.ndarray, path):
    """The Mesh of 17 × 13 nodes in this project's order, by the default geometry's rules."""
    from .geometry import GeometryParams, gauss_point_jacobians, mesh_with_node_sets

    p = GeometryParams()
    nc, nr = N_FIBRES, N_SAMPLES

    def nid(j, r):
        return nr * j + r

    # the default mesh's quads: node (j, r) first, counter-clockwise in this layout (row 0 runs
    # up the insertion, column 0 back along the floor)
    quads = np.array([[nid(j, r), nid(j, r + 1), nid(j + 1, r + 1), nid(j + 1, r)]
                      for j in range(nc - 1) for r in range(nr - 1)], dtype=np.int64)
    det = gauss_point_jacobians(nodes, quads)
    bad = np.flatnonzero(det.min(axis=1) <= 0.0)
    if len(bad):
        where = ", ".join(f"(column {e // (nr - 1)}, row {e % (nr - 1)})" for e in bad[:5])
        more = f" and {len(bad) - 5} more" if len(bad) > 5 else ""
        if len(bad) == len(quads):
            problem = ("gives a mesh that is inverted at rest in every element (clockwise): "
                       "not the fibre-by-fibre node order of a speaker in this frame (x posterior, "
                       "y up, face on the left)")
        else:
            problem = (f"gives elements inverted at rest (a Jacobian <= 0 at a Gauss point): "
                       f"{len(bad)} element(s), {where}{more}")
        raise SpeechartError(path, "modelData/tongue/xVal, yVal", problem)

    return mesh_with_node_sets(nodes, quads, p)


# --------------------------------------------------------------------------------------------
# The vocal tract
# --------------------------------------------------------------------------------------------
def _closed(xy):
    xy = np.asarray(xy, float)
    return xy if np.allclose(xy[0], xy[-1]) else np.vstack([xy, xy[:1]])


def _raised(poly, height_mm):
    """``poly`` (front→back) moved along its upward (nasal-side) normal by ``height_mm`` at its
    first point, tapering linearly in arc length to 0 at its last."""
    d = np.gradient(poly, axis=0)
    n = np.column_stack([-d[:, 1], d[:, 0]]) / np.linalg.norm(d, axis=1)[:, None]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(poly, axis=0), axis=1))]
    return poly + (height_mm * (1.0 - s / s[-1]))[:, None] * n


def _build_vocal_tract(s: dict, lm: dict, mesh, path):
    from .geometry import GeometryParams, VocalTract

    inc = s["upperIncisorPalate"]
    edge = int(np.argmin(inc[:, 1]))
    hard = inc[edge:]
    if len(hard) < 3 or hard[-1, 0] <= hard[0, 0]:
        raise SpeechartError(path, "modelData/structures/upperIncisorPalate",
                             "does not run from the upper incisor edge (its lowest point) back "
                             "along the hard palate (x growing)")
    vel_all = s["velum"]
    tip = int(np.argmin(vel_all[:, 1]))
    velum = vel_all[: tip + 1].copy()
    gap = float(np.linalg.norm(velum[0] - hard[-1]))
    if gap > _JUNCTION_GAP_MM:
        raise SpeechartError(path, "modelData/structures/velum",
                             f"does not start at the end of upperIncisorPalate (the hard "
                             f"palate/velum junction): {gap:.1f} mm apart")
    velum[0] = hard[-1]
    velum = _dedupe(velum)
    if len(velum) < 2 or velum[-1, 0] <= velum[0, 0]:
        raise SpeechartError(path, "modelData/structures/velum",
                             "does not run back from the junction to the uvula tip (x growing)")
    palate = np.vstack([hard, velum[1:]])
    if tip < len(vel_all) - 2:  # the file goes round the uvula up the nasal side
        velum_nasal = vel_all[tip:][::-1]
    else:
        velum_nasal = _raised(velum, 5.0)
    lo = s["lowerIncisor"]
    top = int(np.argmax(lo[:, 1]))
    upper_incisor = _closed(inc[: min(len(inc), 2 * edge + 1)]) if edge > 0 else _closed(inc[:3])
    tl = s["tongueLarynx"]
    root = mesh.nodes[mesh.node_id(0, mesh.n_rows - 1)]
    k = int(np.argmin(np.linalg.norm(tl - root, axis=1)))
    larynx = tl[k:] if len(tl) - k >= 2 else tl
    a, b, c = lm["xyHyoA"], lm["xyHyoB"], lm["xyHyoC"]
    chord = (c - a) / max(float(np.linalg.norm(c - a)), 1e-9)
    down = np.array([chord[1], -chord[0]])
    down = down if down[1] <= 0 else -down
    hyoid = _closed(np.array([a, b, c, c + 3.0 * down, b + 3.0 * down, a + 3.0 * down]))
    p = GeometryParams()
    sty_default = np.asarray(p.styloid_ctrl_mm, float)
    styloid = sty_default - sty_default[-1] + lm["xyStyloidProcess"]
    return VocalTract(
        palate=palate, hard_palate=hard, velum=velum, velum_nasal=velum_nasal,
        pharynx=s["backPharyngealWall"], larynx=larynx,
        mandible=np.vstack([lo[top:], lo[:1]]), mandible_labial=lo[: top + 1],
        lower_incisor=_closed(lo), upper_incisor=upper_incisor,
        maxilla=np.array([lm["xyPNS"], lm["xyANS"], inc[0]]),
        upper_lip=s["upperLip"], lower_lip=s["lowerLip"], hyoid=hyoid, styloid=styloid,
        styloid_mm=lm["xyStyloidProcess"],
        genial_tubercle_mm=np.array([lm["xyTongInsL"], lm["xyTongInsH"]]),
    )


# --------------------------------------------------------------------------------------------
# Public
# --------------------------------------------------------------------------------------------
def read_speechart(path) -> SpeechartSpeaker:
    """Read and check a SPEECHart speaker file; every field is checked before anything is
    returned (a bad file raises :class:`SpeechartError` naming the file and the field)."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise SpeechartError(path, "(XML)", f"is not well-formed XML: {exc}") from None
    if root.tag != "modelData":
        raise SpeechartError(path, "modelData", f"is missing: the root element is <{root.tag}>")
    name = (root.findtext("modelName") or path.stem).strip()
    n_fibres = _whole_number(root, "nMeshFibers", path)
    n_samples = _whole_number(root, "nSamplePointsPerMeshFiber", path)
    if (n_fibres, n_samples) != (N_FIBRES, N_SAMPLES):
        field = "nMeshFibers" if n_fibres != N_FIBRES else "nSamplePointsPerMeshFiber"
        raise SpeechartError(path, f"modelData/{field}",
                             f"gives a {n_fibres} x {n_samples} mesh; this model needs "
                             f"{N_FIBRES} fibres x {N_SAMPLES} sample points")
    xy = []
    for axis in ("xVal", "yVal"):
        field = f"modelData/tongue/{axis}"
        a = _matrix(_find(root, f"tongue/{axis}", path).text, path, field)
        if 1 not in a.shape:
            raise SpeechartError(path, field, f"is a {a.shape[0]}x{a.shape[1]} matrix; expected "
                                              f"a vector of {N_FIBRES * N_SAMPLES} values")
        if a.size != N_FIBRES * N_SAMPLES:
            raise SpeechartError(path, field, f"has {a.size} values; expected "
                                              f"{N_FIBRES * N_SAMPLES} ({N_FIBRES} fibres x "
                                              f"{N_SAMPLES} sample points)")
        xy.append(a.ravel())
    nodes = np.column_stack(xy)  # value k = sample k % 13 of fibre k // 13 = node (k//13, k%13)
    landmarks = {}
    found = _find(root, "landmarks", path)
    for e in found:
        if e.tag.startswith("xy"):
            field = f"modelData/landmarks/{e.tag}"
            a = _matrix(e.text, path, field)
            if a.size != 2:
                raise SpeechartError(path, field, f"is a {a.shape[0]}x{a.shape[1]} matrix; "
                                                  "expected one point [x;y]")
            landmarks[e.tag] = a.ravel()
    for tag in REQUIRED_LANDMARKS:
        if tag not in landmarks:
            raise SpeechartError(path, f"modelData/landmarks/{tag}", "is missing")
    structures = {}
    for tag in REQUIRED_STRUCTURES:
        field = f"modelData/structures/{tag}"
        structures[tag] = _dedupe(_xy_points(
            _matrix(_find(root, f"structures/{tag}", path).text, path, field), path, field))
        if len(structures[tag]) < 2:
            raise SpeechartError(path, field, "has fewer than 2 distinct points")
    mesh = _build_mesh(nodes, path)
    vocal_tract = _build_vocal_tract(structures, landmarks, mesh, path)
    bony = {k: tuple(float(v) for v in landmarks[tag]) for k, tag in BONY_POINT_LANDMARKS.items()}
    return SpeechartSpeaker(name=name, path=path, landmarks=landmarks, mesh=mesh,
                            vocal_tract=vocal_tract, bony_points=bony)


def load_speechart(path):
    """(Mesh, VocalTract, bony points) of a SPEECHart speaker file; see the module docstring
    for how each is made and :func:`read_speechart` for the checks."""
    sp = read_speechart(path)
    return sp.mesh, sp.vocal_tract, sp.bony_points
