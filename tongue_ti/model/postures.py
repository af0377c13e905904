"""Measures of one tongue posture against the vocal tract: constrictions and contact regions.

Plain NumPy on node positions (mm); no Taichi.  The tongue's free surface is the dorsal contour
(row 12, column 0 at the root by the hyoid, up the back, over the dorsum to the tip at column 16),
taken as the polyline through its nodes (linear between nodes, as the elements are).  Each wall is
a polyline of the vocal tract:

* ``hard_palate`` from the upper incisor to the hard palate / velum junction (PNS), and ``velum``
  from the junction to the uvula, together ``palate`` (ordered front to back);
* the posterior pharyngeal wall below the uvula (``pharynx`` where y is at most the uvula's y):
  the oro- and laryngopharynx that the root of an [a] approaches.

Positions along the palate are arclengths (mm) from the junction: negative in front of it (on the
hard palate), positive behind it (on the velum).  Distances are signed: positive on the tongue's
side of a wall, negative beyond it (the tongue's contour has crossed it).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# the dorsal contour is sampled at this spacing (mm) between its nodes for the measures below
SAMPLE_MM = 0.05
# a point of the contour within this distance (mm) of the palate is in contact (the
# contact region is the part of the contour within 0.1 mm of the palate; the kernels' contact
# starts at 0 mm, this tolerance keeps a region from flickering with last-bit differences)
CONTACT_TOLERANCE_MM = 0.1


def _seg_arrays(poly):
    poly = np.asarray(poly, float)
    a, b = poly[:-1], poly[1:]
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    s0 = np.concatenate([[0.0], np.cumsum(length)])[:-1]
    return a, d, length, s0


def signed_distance_to_wall(points, wall):
    """Each point's signed distance to a wall and where along the wall it is nearest.

    Parameters
    ----------
    points : array_like
        (n, 2) points (mm).
    wall : array_like
        (m, 2) the wall polyline (mm).

    Returns
    -------
    distance_mm : numpy.ndarray
        (n,) signed distances (mm): positive on the right-hand side of the wall as it runs
        from its first point to its last (below a palate ordered front to back, in front of a
        pharyngeal wall ordered top to bottom, in the frame with x backward and y up: the
        tongue's side), negative on the other side.
    arclength_mm : numpy.ndarray
        (n,) the wall's arclength (mm from its first point) of the nearest wall point.
    """
    p = np.asarray(points, float)
    a, d, length, s0 = _seg_arrays(wall)
    ll = np.maximum(length, 1e-12)
    # projection of every point on every segment, clamped to the segment
    rel = p[:, None, :] - a[None, :, :]
    t = np.clip(np.einsum("nsk,sk->ns", rel, d) / ll[None, :] ** 2, 0.0, 1.0)
    foot = a[None, :, :] + t[..., None] * d[None, :, :]
    dist = np.linalg.norm(p[:, None, :] - foot, axis=2)
    j = np.argmin(dist, axis=1)
    n = np.arange(len(p))
    best = dist[n, j]
    # side: the left normal (-dy, dx) of the nearest segment points away from the tongue; at a
    # vertex shared by two segments the normal of either gives the same side except in a
    # reflex corner, where the distance to the vertex decides with the mean normal
    nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / ll[:, None]
    tj = t[n, j]
    side = np.einsum("nk,nk->n", p - foot[n, j], nrm[j])
    at_end = (tj >= 1.0) & (j + 1 < len(d))
    at_start = (tj <= 0.0) & (j > 0)
    for mask, other in ((at_end, j + 1), (at_start, j - 1)):
        if mask.any():
            mean = nrm[j[mask]] + nrm[other[mask]]
            side[mask] = np.einsum("nk,nk->n", p[mask] - foot[n[mask], j[mask]], mean)
    sign = np.where(side > 0, -1.0, 1.0)
    return sign * best, s0[j] + tj * length[j]


def dorsal_samples(nodes_mm, mesh, spacing_mm=SAMPLE_MM):
    """Points along the dorsal contour (linear between its nodes, root to tip).

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) node positions (mm).
    mesh : tongue_ti.model.geometry.Mesh
        The mesh.
    spacing_mm : float
        About this far apart (mm).

    Returns
    -------
    points : numpy.ndarray
        (k, 2) positions (mm).
    columns : numpy.ndarray
        (k,) each point's fractional dorsal column (0 root … 16 tip).
    """
    d = np.asarray(nodes_mm, float)[np.asarray(mesh.dorsal_nodes)]
    pts, cols = [], []
    for c in range(len(d) - 1):
        n = max(2, int(np.ceil(np.linalg.norm(d[c + 1] - d[c]) / spacing_mm)) + 1)
        t = np.linspace(0.0, 1.0, n)[:-1]
        pts.append(d[c] + t[:, None] * (d[c + 1] - d[c]))
        cols.append(c + t)
    pts.append(d[-1:])
    cols.append(np.array([len(d) - 1.0]))
    return np.concatenate(pts), np.concatenate(cols)


def junction_arclength_mm(vocal_tract):
    """Where the hard palate ends along the palate.

    Parameters
    ----------
    vocal_tract : tongue_ti.model.geometry.VocalTract
        The vocal tract.

    Returns
    -------
    float
        The arclength (mm) of the hard palate / velum junction along ``vocal_tract.palate``.
    """
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(vocal_tract.hard_palate, float),
                                               axis=0), axis=1)))


def lower_pharynx(vocal_tract):
    """The posterior pharyngeal wall below the uvula.

    Parameters
    ----------
    vocal_tract : tongue_ti.model.geometry.VocalTract
        The vocal tract.

    Returns
    -------
    numpy.ndarray
        (m, 2) the wall, top to bottom (mm); the whole wall when fewer than two of its points
        lie below the uvula.
    """
    ph = np.asarray(vocal_tract.pharynx, float)
    uvula_y = float(np.asarray(vocal_tract.velum, float)[-1, 1])
    keep = ph[:, 1] <= uvula_y
    return ph[keep] if keep.sum() >= 2 else ph


@dataclass(frozen=True)
class Approach:
    """The closest approach of the dorsal contour to one wall (:func:`constrictions`).

    Attributes
    ----------
    wall : str
        "palate", "hard_palate", "velum" or "pharynx".
    gap_mm : float
        The signed distance (mm): < 0 when the contour has crossed the wall.
    tongue_xy_mm : tuple of float
        The contour's point of closest approach (mm).
    wall_xy_mm : tuple of float
        The wall's nearest point (mm).
    column : float
        The tongue point's fractional dorsal column (0 root … 16 tip).
    place_mm : float
        Along the palate: mm from the hard palate / velum junction (< 0 in front of it); for
        the pharynx: the wall point's height y (mm).
    """

    wall: str
    gap_mm: float  # signed: < 0 when the contour has crossed the wall
    tongue_xy_mm: tuple  # the contour's point of closest approach
    wall_xy_mm: tuple  # the wall's nearest point
    column: float  # fractional dorsal column of the tongue point (0 root … 16 tip)
    # along the palate: mm from the hard palate / velum junction (< 0 in front of it); for the
    # pharynx: the wall point's height y (mm)
    place_mm: float


def _approach(name, pts, cols, wall, place):
    dist, s = signed_distance_to_wall(pts, wall)
    k = int(np.argmin(dist))
    a, d, length, s0 = _seg_arrays(wall)
    j = int(np.clip(np.searchsorted(s0, s[k], side="right") - 1, 0, len(d) - 1))
    wall_pt = a[j] + (s[k] - s0[j]) / max(length[j], 1e-12) * d[j]
    return Approach(name, float(dist[k]), tuple(float(v) for v in pts[k]),
                    tuple(float(v) for v in wall_pt), float(cols[k]), float(place(s[k], wall_pt)))


# the tongue body's contour for a vowel's constriction: dorsal columns 0 … 13, without the blade
# and tip (columns 14–16, the last 12 mm at rest), which lie behind the incisors and the alveolar
# ridge in every posture; a vowel's place of articulation is where the tongue body narrows the
# tract (Wood 1979)
BODY_LAST_COLUMN = 13


def constrictions(nodes_mm, model) -> dict:
    """The tongue body's closest approach to each wall (dorsal columns 0 … BODY_LAST_COLUMN).

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) node positions (mm).
    model : TongueModel
        The tongue and its vocal tract.

    Returns
    -------
    dict
        {"palate", "hard_palate", "velum", "pharynx"} → :class:`Approach`.  For the palate
        walls ``place_mm`` is the arclength from the junction (< 0 in front); for the (lower)
        pharynx the wall point's y.
    """
    vt = model.vocal_tract
    pts, cols = dorsal_samples(nodes_mm, model.mesh)
    body = cols <= BODY_LAST_COLUMN
    pts, cols = pts[body], cols[body]
    s_j = junction_arclength_mm(vt)
    out = {"palate": _approach("palate", pts, cols, vt.palate, lambda s, w: s - s_j),
           "hard_palate": _approach("hard_palate", pts, cols, vt.hard_palate,
                                    lambda s, w: s - s_j),
           "velum": _approach("velum", pts, cols, vt.velum, lambda s, w: s),
           "pharynx": _approach("pharynx", pts, cols, lower_pharynx(vt), lambda s, w: w[1])}
    return out


@dataclass(frozen=True)
class ContactRegion:
    """One stretch of the dorsal contour within ``CONTACT_TOLERANCE_MM`` of the palate (or beyond
    it).

    Attributes
    ----------
    front_mm, back_mm : float
        Its ends along the palate, mm from the junction (< 0 in front of it).
    front_xy_mm, back_xy_mm : tuple of float
        Its ends' positions (mm).
    columns : tuple of float
        (front, back) fractional dorsal columns.
    depth_mm : float
        The deepest crossing of the palate (mm; 0 when the contour only reaches it).
    """

    front_mm: float  # its front end along the palate, mm from the junction (< 0 in front)
    back_mm: float  # its back end, mm from the junction
    front_xy_mm: tuple
    back_xy_mm: tuple
    columns: tuple  # (front, back) fractional dorsal columns
    depth_mm: float  # deepest crossing of the palate (0 when the contour only reaches it)

    @property
    def length_mm(self) -> float:
        """Its length along the palate (mm)."""
        return self.back_mm - self.front_mm

    def junction_distance_mm(self) -> float:
        """How far the region lies from the hard palate / velum junction.

        Returns
        -------
        float
            The distance along the palate (mm); 0 when the region spans the junction.
        """
        if self.front_mm <= 0.0 <= self.back_mm:
            return 0.0
        return min(abs(self.front_mm), abs(self.back_mm))


def contact_regions(nodes_mm, model, tolerance_mm=CONTACT_TOLERANCE_MM) -> list:
    """The stretches of the dorsal contour within ``tolerance_mm`` of the palate (or beyond it).

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) node positions (mm).
    model : TongueModel
        The tongue and its vocal tract.
    tolerance_mm : float
        The contact distance (mm; :data:`CONTACT_TOLERANCE_MM`).

    Returns
    -------
    list of ContactRegion
        Longest first; empty without contact.
    """
    vt = model.vocal_tract
    pts, cols = dorsal_samples(nodes_mm, model.mesh)
    dist, s = signed_distance_to_wall(pts, vt.palate)
    s = s - junction_arclength_mm(vt)
    inside = dist <= tolerance_mm
    regions = []
    k = 0
    while k < len(pts):
        if not inside[k]:
            k += 1
            continue
        e = k
        while e + 1 < len(pts) and inside[e + 1]:
            e += 1
        idx = np.arange(k, e + 1)
        f, b = idx[np.argmin(s[idx])], idx[np.argmax(s[idx])]
        regions.append(ContactRegion(float(s[f]), float(s[b]), tuple(map(float, pts[f])),
                                     tuple(map(float, pts[b])), (float(cols[f]), float(cols[b])),
                                     float(max(0.0, -dist[idx].min()))))
        k = e + 1
    return sorted(regions, key=lambda r: -r.length_mm)


def tracked_x_mm(nodes_mm, model) -> np.ndarray:
    """The tracked nodes' x.

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) node positions (mm).
    model : TongueModel
        The tongue.

    Returns
    -------
    numpy.ndarray
        (4,) x (mm) of nodes 1–4, front to back.
    """
    return np.asarray(nodes_mm, float)[list(model.tracked_nodes), 0]


def highest_point_mm(nodes_mm, model) -> np.ndarray:
    """The highest dorsal node.

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) node positions (mm).
    model : TongueModel
        The tongue.

    Returns
    -------
    numpy.ndarray
        (2,) its (x, y) (mm).
    """
    d = np.asarray(nodes_mm, float)[np.asarray(model.mesh.dorsal_nodes)]
    return d[int(np.argmax(d[:, 1]))]


def virtual_depth_mm(nodes_mm, model) -> float:
    """How far a posture reaches beyond the palate.

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) node positions (mm).
    model : TongueModel
        The tongue and its vocal tract.

    Returns
    -------
    float
        The largest vertical crossing of the palate by a dorsal node (mm; < 0 when the posture
        stays below it).
    """
    from .vocal_tract import palate_gap_mm

    return -float(np.nanmin(palate_gap_mm(nodes_mm, model.mesh, model.vocal_tract)))


def outline_crossings(nodes_mm, mesh) -> int:
    """How often the tongue's outline crosses itself.

    A posture whose outline crosses itself (a tip curled through the tongue's own body) is no
    posture, even when every element keeps a positive Jacobian: the model has no
    self-contact.

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) node positions (mm).
    mesh : tongue_ti.model.geometry.Mesh
        The mesh.

    Returns
    -------
    int
        The pairs of non-adjacent outline segments that cross: 0 for a simple outline.
    """
    from .mesh import outline

    p = outline(nodes_mm, mesh)
    a, b = p[:-1], p[1:]
    n = len(a)

    def orient(p0, p1, q):
        return np.sign((p1[..., 0] - p0[..., 0]) * (q[..., 1] - p0[..., 1])
                       - (p1[..., 1] - p0[..., 1]) * (q[..., 0] - p0[..., 0]))

    A0, A1 = a[:, None, :], b[:, None, :]
    B0, B1 = a[None, :, :], b[None, :, :]
    cross = ((orient(A0, A1, B0) * orient(A0, A1, B1) < 0)
             & (orient(B0, B1, A0) * orient(B0, B1, A1) < 0))
    i, j = np.triu_indices(n, k=2)
    keep = ~((i == 0) & (j == n - 1))  # the closing segment meets the first one
    return int(cross[i[keep], j[keep]].sum())
