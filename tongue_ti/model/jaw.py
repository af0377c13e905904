"""The jaw and the hyoid as moving supports of the tongue (pure NumPy): the condyle, which nodes
and bony fibre points each bone carries, and the rigid motion of the contours they carry.

Frame, units and signs (design §1): x posterior, y up, millimetres.  The jaw angle θ (degrees)
rotates the mandible about the condyle; **positive θ opens the jaw**: counter-clockwise in the
model frame (face on the left), so the lower incisor, in front of and below the condyle, moves
down and back.  The condyle glides with the rotation by ``glide_mm_per_deg`` per degree,
:data:`DEFAULT_GLIDE_MM_PER_DEG` (forward and down as the jaw opens) unless the rig says
otherwise.  The hyoid offset (dx, dy) (mm) translates the hyoid.  A point p carried with
weights (w_m, w_h) by the mandible and the hyoid moves by

    d(p) = w_m·((R(θ) − I)(p − c) + θ·g) + w_h·(dx, dy)

(what ``kernels.motion`` computes in the time step).

What each bone carries (:func:`node_weights`, :data:`BONY_CARRIERS`), by
``ModelParams.jaw_carries``:

* ``"tongue"`` (the default; SPEECHart's choice, which turns the tongue's whole rest shape, its
  fixed node at the hyoid included, with the jaw): the mandible carries every support of the
  tongue, weight 1: the insertion along the genial tubercle (row 0, the genioglossus origins),
  the node(s) held above it on column 16, the sublingual floor (column 16's floor nodes), the
  mouth floor (column 0) and the nodes on the hyoid (column 0, last rows), and the hyoid bony
  points of the fibres (HG, IL origins).  A jaw rotation alone then turns the tongue rigidly.
  The hyoid offset adds on the hyoid's own: its nodes (weight 1), its bony points, and the mouth
  floor by s, the node's rest arc length along column 0 from the insertion over that to the
  first hyoid node (the floor hangs between tubercle and hyoid).
* ``"mandible"`` (anatomical: the jaw carries only the mandible's attachments): the insertion,
  the held node(s) and the sublingual floor, weight 1; the mouth floor by 1 − s; the hyoid's
  nodes and bony points only by the hyoid offset.  A jaw opening with the hyoid still then
  swings the insertion back and crowds the root against the hyoid (docs/model.md, Jaw and
  hyoid).
* Drawing: the mandible carries the lower incisor, the mandible's contours and the lower lip;
  the hyoid the hyoid outline and the larynx; the lips' protrusion and rotation are drawn only.
* The skull: everything else (palate, velum, pharynx, upper incisor, styloid and its bony point).

The default tongue's condyle is :data:`DEFAULT_CONDYLE_MM`; a SPEECHart speaker's is its file's
``xyCondyle``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .curves import read_only

__all__ = ["DEFAULT_CONDYLE_MM", "DEFAULT_GLIDE_MM_PER_DEG", "BONY_CARRIERS", "JawRig", "jaw_rig",
           "node_weights", "bony_point_carriers", "jaw_contours", "lip_contours"]

# The condyle of the default tongue (mm): that of SPEECHart's speaker ypm (``xyCondyle``), the
# Payan–Perrier speaker whose landmarks the default geometry shares (styloid tip (140, 125),
# genial tubercle (58, 62)–(58, 79)); 8 mm above the styloid tip, as in every SPEECHart speaker.
DEFAULT_CONDYLE_MM = (140.0, 133.0)
# The condyle's glide per degree of opening (mm/deg): 6 mm forward and 2 mm down over 15°, the
# coupling SPEECHart takes from Vatikiotis-Bateson & Ostry (1995, J. Phonetics 23, 101–117)
# (``jaw_trans.m``: the condyle moves linearly with the jaw's absolute rotation).
DEFAULT_GLIDE_MM_PER_DEG = (-6.0 / 15.0, -2.0 / 15.0)
CARRIERS = ("skull", "mandible", "hyoid", "hyoid+mandible")
# the bone that carries each named bony point of the muscle layouts (others: the skull)
BONY_CARRIERS = {"styloid": "skull", "hyoid_HG": "hyoid", "hyoid_IL": "hyoid"}
# contours of the vocal tract carried by each moving bone (drawing)
JAW_CONTOURS = ("mandible", "mandible_labial", "lower_incisor", "lower_lip")
HYOID_CONTOURS = ("hyoid", "larynx")


def bony_carrier(name: str) -> str:
    """The bone that carries a named bony point: :data:`BONY_CARRIERS`, else by its name
    (``hyoid…``: the hyoid; ``genial…``, ``mandible…``, ``menton…``: the mandible), else the
    skull."""
    if name in BONY_CARRIERS:
        return BONY_CARRIERS[name]
    low = name.lower()
    if low.startswith("hyo"):
        return "hyoid"
    if low.startswith(("genial", "mandible", "menton", "jaw")):
        return "mandible"
    return "skull"


def node_weights(mesh, jaw_carries="tongue") -> np.ndarray:
    """(N, 2) the weights (mandible, hyoid) with which the bones carry each node (module
    docstring): non-zero on the fixed nodes and the floor nodes only.  ``jaw_carries``
    "tongue": the mandible carries every one of them with weight 1, the hyoid's offset adding
    on its own nodes and the back of the mouth floor; "mandible": its own attachments only."""
    w = np.zeros((mesh.n_nodes, 2))
    col = np.arange(mesh.n_nodes) // mesh.n_rows
    hyoid = np.asarray(mesh.hyoid_nodes)
    w[np.setdiff1d(mesh.fixed_nodes, hyoid), 0] = 1.0
    w[hyoid, 1] = 1.0
    floor = np.asarray(mesh.floor_nodes)
    front = floor[col[floor] != 0]
    w[front, 0] = 1.0
    back = floor[col[floor] == 0]
    if len(back) and len(hyoid):
        # arc length along column 0 from the insertion (row 0) to the first hyoid node
        c0 = np.asarray(mesh.nodes)[mesh.column_nodes(0)]
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c0, axis=0), axis=1))])
        rows = back % mesh.n_rows
        s = np.clip(arc[rows] / arc[int(hyoid.min()) % mesh.n_rows], 0.0, 1.0)
        w[back, 0], w[back, 1] = 1.0 - s, s
    if jaw_carries == "tongue":
        w[np.union1d(mesh.fixed_nodes, floor), 0] = 1.0
    return w


def bony_point_carriers(layout, jaw_carries="tongue") -> list:
    """The carrier (:data:`CARRIERS`) of each point of each fibre, flattened as
    :func:`tongue_ti.model.muscles.to_kernel_arrays` flattens them: None at a mesh node;
    ``jaw_carries="tongue"``: a hyoid point is ``"hyoid+mandible"`` (the jaw carries it too)."""
    names = {tuple(np.round(np.asarray(v, float), 9)): k for k, v in layout.bony_points_mm.items()}
    out = []
    for fib in layout.fibres:
        for node, xy in zip(fib.nodes, fib.bony_mm):
            if node >= 0:
                out.append(None)
            else:
                name = names.get(tuple(np.round(np.asarray(xy, float), 9)), "")
                carrier = bony_carrier(name) if name else "skull"
                if jaw_carries == "tongue" and carrier == "hyoid":
                    carrier = "hyoid+mandible"
                out.append(carrier)
    return out


@dataclass(frozen=True, eq=False)
class JawRig:
    """How the jaw and the hyoid carry a tongue (:func:`jaw_rig`).

    Attributes
    ----------
    condyle_mm : numpy.ndarray
        (2,) the jaw's centre of rotation at rest (mm).
    glide_mm_per_deg : numpy.ndarray
        (2,) the condyle's translation per degree of jaw rotation (mm/deg;
        :data:`DEFAULT_GLIDE_MM_PER_DEG`).
    node_weights : numpy.ndarray
        (N, 2) the weights (mandible, hyoid) of each node (:func:`node_weights`).
    point_carriers : tuple
        Per flattened fibre point, its carrying bone (:data:`CARRIERS`), None at a mesh node
        (:func:`bony_point_carriers`).
    jaw_carries : str
        "tongue" (the jaw carries the hyoid too, its outline in the figures included) or
        "mandible" (``ModelParams.jaw_carries``).
    """

    condyle_mm: np.ndarray
    node_weights: np.ndarray
    point_carriers: tuple
    glide_mm_per_deg: np.ndarray = field(
        default_factory=lambda: np.array(DEFAULT_GLIDE_MM_PER_DEG))
    jaw_carries: str = "tongue"

    def __post_init__(self):
        for name in ("condyle_mm", "node_weights", "glide_mm_per_deg"):
            object.__setattr__(self, name, read_only(getattr(self, name), float))
        object.__setattr__(self, "point_carriers", tuple(self.point_carriers))

    def displacement_mm(self, points_mm, jaw_deg=0.0, hyoid_mm=(0.0, 0.0), weights=(1.0, 0.0)):
        """d(p) of the module docstring for rest points (n, 2) with weights (mandible, hyoid):
        one pair for all, or (n, 2)."""
        p = np.asarray(points_mm, float)
        w = np.broadcast_to(np.asarray(weights, float), p.shape)
        th = np.radians(float(jaw_deg))
        cm1, s = -2.0 * np.sin(0.5 * th) ** 2, np.sin(th)
        r = p - self.condyle_mm
        glide = float(jaw_deg) * self.glide_mm_per_deg
        dm = np.stack([cm1 * r[..., 0] - s * r[..., 1], s * r[..., 0] + cm1 * r[..., 1]], -1)
        return w[..., :1] * (dm + glide) + w[..., 1:] * np.asarray(hyoid_mm, float)

    def jaw_points(self, points_mm, jaw_deg):
        """Points (n, 2) carried rigidly by the mandible at ``jaw_deg``."""
        return np.asarray(points_mm, float) + self.displacement_mm(points_mm, jaw_deg)

    def condyle_at(self, jaw_deg) -> np.ndarray:
        """(2,) the condyle at ``jaw_deg`` (it glides by ``glide_mm_per_deg`` per degree)."""
        return self.condyle_mm + float(jaw_deg) * self.glide_mm_per_deg

    def carried_nodes(self, nodes_mm, jaw_deg=0.0, hyoid_mm=(0.0, 0.0)):
        """The nodes (N, 2) displaced as their weights say (the fixed nodes' prescribed
        positions; the other nodes as given, unless they are floor nodes)."""
        p = np.asarray(nodes_mm, float)
        return p + self.displacement_mm(p, jaw_deg, hyoid_mm, self.node_weights)


def jaw_rig(model, condyle_mm=None, glide_mm_per_deg=DEFAULT_GLIDE_MM_PER_DEG,
            jaw_carries=None) -> JawRig:
    """The :class:`JawRig` of a TongueModel: its condyle (``condyle_mm``, else the SPEECHart
    speaker file's ``xyCondyle``, else :data:`DEFAULT_CONDYLE_MM`) and glide, its mesh's node
    weights and its muscle layout's bony point carriers, as ``jaw_carries`` (default its
    ``params.jaw_carries``) says."""
    if condyle_mm is None:
        condyle_mm = _speaker_condyle(model.source) if model.source else DEFAULT_CONDYLE_MM
    carries = jaw_carries or model.params.jaw_carries
    return JawRig(condyle_mm=np.asarray(condyle_mm, float),
                  node_weights=node_weights(model.mesh, carries),
                  point_carriers=bony_point_carriers(model.muscles, carries),
                  glide_mm_per_deg=np.asarray(glide_mm_per_deg, float), jaw_carries=carries)


@lru_cache(maxsize=16)
def _speaker_condyle(path):
    from .speechart import read_speechart

    landmarks = read_speechart(path).landmarks
    xy = landmarks.get("xyCondyle")
    return tuple(float(v) for v in xy) if xy is not None else DEFAULT_CONDYLE_MM


def lip_contours(vocal_tract, rig, jaw_deg=0.0, protrusion_mm=0.0, lip_rotation_deg=0.0):
    """The lips for drawing: {'upper': (n, 2), 'lower': (n, 2)} mm.  Protrusion moves both
    forward (−x) by ``protrusion_mm``; the lower lip turns by ``lip_rotation_deg`` about its
    last point (low on the chin, where it meets the mandible; positive counter-clockwise, as
    the jaw: its free edge turns forward, everted) and rides on the jaw."""
    upper = np.asarray(vocal_tract.upper_lip, float) - [protrusion_mm, 0.0]
    lower = np.asarray(vocal_tract.lower_lip, float)
    th = np.radians(float(lip_rotation_deg))
    pivot = lower[-1]
    r = lower - pivot
    lower = pivot + np.stack([np.cos(th) * r[:, 0] - np.sin(th) * r[:, 1],
                              np.sin(th) * r[:, 0] + np.cos(th) * r[:, 1]], -1)
    lower = rig.jaw_points(lower - [protrusion_mm, 0.0], jaw_deg)
    return {"upper": upper, "lower": lower}


def jaw_contours(vocal_tract, rig, jaw_deg=0.0, hyoid_mm=(0.0, 0.0), protrusion_mm=0.0,
                 lip_rotation_deg=0.0) -> dict:
    """{contour name: (n, 2) mm} of the vocal tract's contours that move: the mandible's
    (:data:`JAW_CONTOURS`, ``lower_lip`` with the lips' protrusion and rotation) rotated with
    the jaw, the hyoid's (:data:`HYOID_CONTOURS`) translated (and turned with the jaw first when
    the rig's jaw carries the hyoid), ``upper_lip`` protruded; every other contour stays where
    it is (the skull)."""
    out = {name: rig.jaw_points(getattr(vocal_tract, name), jaw_deg)
           for name in JAW_CONTOURS if name != "lower_lip"}
    for name in HYOID_CONTOURS:
        xy = np.asarray(getattr(vocal_tract, name), float)
        if rig.jaw_carries == "tongue":
            xy = rig.jaw_points(xy, jaw_deg)
        out[name] = xy + np.asarray(hyoid_mm, float)
    lips = lip_contours(vocal_tract, rig, jaw_deg, protrusion_mm, lip_rotation_deg)
    out["upper_lip"], out["lower_lip"] = lips["upper"], lips["lower"]
    return out
