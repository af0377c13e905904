"""The tongue's rest mesh: the :class:`Mesh`, its generator and its measures (mm, mm²).

Pure NumPy (no Taichi), in the model frame (design §1): x posterior, y up, millimetres.

Mesh layout (design §1–2): 17 columns × 13 rows = 221 nodes, node id ``13*column + row``;
192 bilinear quadrilaterals, element id ``12*column + row`` for the quad whose "lower-left"
(lowest column, lowest row) corner is node (column, row); every quad is counter-clockwise.

The mesh is a fan radiating from the mandible insertion, like the genioglossus fibres:

* row 0 (all columns) lies along the genial tubercle of the mandible (column 0 at its low end,
  column 16 at its high end): these are the ``mandible_nodes`` (fixed);
* column 0 is the lower/posterior edge of the fan: from the genial tubercle back along the mouth
  floor (rows 1..9: ``floor_nodes``, one-sided support, they cannot move down) to the hyoid bone
  (rows 10..12: ``hyoid_nodes``, fixed);
* column 16 is the anterior edge, from the top of the genial tubercle to the tongue tip; its
  row 1 is held with the tubercle (fixed) and rows 2..4 rest on the sublingual floor, as
  ``floor_nodes`` too (one-sided);
* row 12 is the free dorsal surface, from the root by the hyoid (column 0) up the root facing
  the pharynx, over the dorsum and down the blade to the tip (column 16): ``dorsal_nodes``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from .curves import arrays_match, at_fraction, ray_hit, resample, read_only, signed_area, smooth
from .geometry_params import N_COLUMNS, N_ROWS, GeometryParams

__all__ = [
    "Mesh",
    "generate_mesh",
    "mesh_with_node_sets",
    "gauss_point_jacobians",
    "jacobian_ratios",
    "worst_jacobian_ratio",
    "element_aspect_ratios",
    "quad_signed_areas_mm2",
    "tongue_area_mm2",
    "tongue_centroid_mm",
    "dorsal_contour",
    "outline",
]


@dataclass(frozen=True, eq=False)
class Mesh:
    """The rest mesh (see the module docstring for the layout).

    ``nodes`` (221, 2) float mm; ``quads`` (192, 4) int64 node ids, counter-clockwise;
    node sets are sorted int64 arrays except ``dorsal_nodes`` (row 12, columns 0..16, i.e. from
    the back to the front) and ``boundary_contour`` (the closed outer contour, counter-clockwise,
    starting at node (0, 0): up column 0, along row 12, down column 16, back along row 0; the
    first node is not repeated).
    """

    nodes: np.ndarray
    quads: np.ndarray
    mandible_nodes: np.ndarray
    hyoid_nodes: np.ndarray
    fixed_nodes: np.ndarray
    floor_nodes: np.ndarray
    dorsal_nodes: np.ndarray
    boundary_contour: np.ndarray
    n_columns: int = N_COLUMNS
    n_rows: int = N_ROWS

    def __post_init__(self):
        object.__setattr__(self, "nodes", read_only(self.nodes, float))
        for name in ("quads", "mandible_nodes", "hyoid_nodes", "fixed_nodes", "floor_nodes",
                     "dorsal_nodes", "boundary_contour"):
            object.__setattr__(self, name, read_only(getattr(self, name), np.int64))
        object.__setattr__(self, "n_columns", int(self.n_columns))
        object.__setattr__(self, "n_rows", int(self.n_rows))

    def __repr__(self):
        return (f"Mesh({self.n_nodes} nodes, {self.n_elements} quads, "
                f"{self.n_columns} columns x {self.n_rows} rows, mm)")

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.quads.shape[0])

    def node_id(self, column: int, row: int) -> int:
        """Node id of (column, row): ``n_rows*column + row`` (= 13*column + row)."""
        if not (0 <= column < self.n_columns and 0 <= row < self.n_rows):
            raise IndexError(f"node (column={column}, row={row}) outside the "
                             f"{self.n_columns}x{self.n_rows} mesh")
        return self.n_rows * column + row

    def element_id(self, column: int, row: int) -> int:
        """Element id of the quad with lowest corner (column, row): ``(n_rows-1)*column + row``."""
        if not (0 <= column < self.n_columns - 1 and 0 <= row < self.n_rows - 1):
            raise IndexError(f"element (column={column}, row={row}) outside the mesh")
        return (self.n_rows - 1) * column + row

    def column_nodes(self, column: int) -> np.ndarray:
        """Node ids of a column, row 0 (deep insertion) to row 12 (dorsal surface)."""
        return np.arange(self.n_rows, dtype=np.int64) + self.n_rows * column

    def to_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        return {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in d.items()}

    def equals(self, other: "Mesh", atol_mm: float = 0.0) -> bool:
        """Same mesh: node sets, counts and connectivity exactly; node coordinates bit for bit
        by default (right within one machine) or within ``atol_mm`` (across machines)."""
        for f in fields(self):
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray):
                tol = atol_mm if a.dtype.kind == "f" else 0.0
                if not arrays_match(a, b, tol):
                    return False
            elif a != b:
                return False
        return True


# --------------------------------------------------------------------------------------------
# Generator
# --------------------------------------------------------------------------------------------
def genial_tubercle_curve(p: GeometryParams, n: int) -> np.ndarray:
    """n points equally spaced along the insertion curve, from its HIGH end down to its LOW end."""
    return resample(smooth(p.insertion_ctrl_mm, p.fine_samples_per_segment), n)[::-1]


def _grading(t, k: float) -> np.ndarray:
    t = np.asarray(t, float)
    if abs(k) < 1e-12:
        return t
    return np.expm1(k * t) / math.expm1(k)


def _winslow_smooth(x: np.ndarray, iterations: int, weight: float) -> np.ndarray:
    """Winslow (elliptic) smoothing of the interior nodes of a structured grid x[column, row].

    Boundary nodes stay put. The result is ``(1-weight)*x + weight*smoothed`` for the interior.
    """
    y = x.copy()
    for _ in range(iterations):
        xe = 0.5 * (y[2:, 1:-1] - y[:-2, 1:-1])  # d/d(column)
        xn = 0.5 * (y[1:-1, 2:] - y[1:-1, :-2])  # d/d(row)
        a = np.sum(xn * xn, axis=-1)[..., None]
        b = np.sum(xe * xn, axis=-1)[..., None]
        c = np.sum(xe * xe, axis=-1)[..., None]
        cross = y[2:, 2:] - y[:-2, 2:] - y[2:, :-2] + y[:-2, :-2]
        new = (a * (y[2:, 1:-1] + y[:-2, 1:-1]) + c * (y[1:-1, 2:] + y[1:-1, :-2])
               - 0.5 * b * cross) / (2.0 * (a + c))
        y[1:-1, 1:-1] = new
    out = x.copy()
    out[1:-1, 1:-1] = (1.0 - weight) * x[1:-1, 1:-1] + weight * y[1:-1, 1:-1]
    return out


def generate_mesh(params: GeometryParams | None = None) -> Mesh:
    """Build the rest mesh (mm) from :class:`GeometryParams` (layout: module docstring)."""
    p = params or GeometryParams()
    nc, nr = p.n_columns, p.n_rows
    if not 0 <= p.n_anterior_fixed_rows <= p.n_sublingual_rows:
        raise ValueError(f"n_anterior_fixed_rows={p.n_anterior_fixed_rows!r} must lie in "
                         f"[0, n_sublingual_rows={p.n_sublingual_rows}]")
    last = nr - 1
    g = _grading(np.arange(nr) / last, p.grading_k)

    # row 0: along the genial tubercle, column 0 at the low end
    row0 = genial_tubercle_curve(p, nc)[::-1]

    # column 0: mouth floor (rows 0..last-n_hyoid+1) then the hyoid top (the remaining rows)
    floor = smooth(p.floor_ctrl_mm, p.fine_samples_per_segment)
    hyoid_top = smooth(p.hyoid_top_ctrl_mm, p.fine_samples_per_segment)
    h0 = last - (p.n_hyoid_rows - 1)  # first row on the hyoid
    col0 = np.empty((nr, 2))
    col0[: h0 + 1] = at_fraction(floor, g[: h0 + 1] / g[h0])
    col0[h0:] = at_fraction(hyoid_top, (g[h0:] - g[h0]) / (1.0 - g[h0]))
    col0[0] = row0[0]

    # dorsal end-points: uniform in angle seen from the fan centre, between col 0 end and tip
    dorsum = smooth(p.dorsum_ctrl_mm, p.fine_samples_per_segment)
    c = np.asarray(p.fan_centre_mm, float)
    a_first = math.atan2(*(col0[-1] - c)[::-1])
    a_last = math.atan2(*(dorsum[-1] - c)[::-1])
    ends = np.empty((nc, 2))
    ends[0], ends[-1] = col0[-1], dorsum[-1]
    for j in range(1, nc - 1):
        a = a_first + (a_last - a_first) * j / (nc - 1)
        ends[j] = ray_hit(c, (math.cos(a), math.sin(a)), dorsum)

    nodes = np.empty((nc, nr, 2))
    nodes[0] = col0
    sag = col0 - (col0[0] + g[:, None] * (col0[-1] - col0[0]))  # floor deviation from its chord
    for j in range(1, nc):
        if j == nc - 1:  # anterior edge: leaves the insertion upwards, curves forward to the tip
            a0 = math.radians(p.anterior_edge_start_deg)
            chord = float(np.linalg.norm(ends[j] - row0[j]))
            q = row0[j] + p.anterior_edge_handle * chord * np.array([math.cos(a0), math.sin(a0)])
            t = g[:, None]
            nodes[j] = (1 - t) ** 2 * row0[j] + 2 * t * (1 - t) * q + t ** 2 * ends[j]
            continue
        straight = row0[j] + g[:, None] * (ends[j] - row0[j])
        w = max(0.0, 1.0 - j / p.n_floor_blend) ** p.floor_blend_power if p.n_floor_blend else 0.0
        nodes[j] = straight + w * sag
    if p.smoothing_iterations > 0:
        nodes = _winslow_smooth(nodes, p.smoothing_iterations, p.smoothing_weight)
    nodes = nodes.reshape(nc * nr, 2)

    def nid(j, r):
        return nr * j + r

    quads = np.empty(((nc - 1) * (nr - 1), 4), dtype=np.int64)
    for j in range(nc - 1):
        for r in range(nr - 1):
            q = [nid(j, r), nid(j + 1, r), nid(j + 1, r + 1), nid(j, r + 1)]
            if signed_area(nodes[q]) < 0:
                q = q[::-1]
                q = q[-1:] + q[:-1]  # keep node (j, r) first
            quads[(nr - 1) * j + r] = q

    return mesh_with_node_sets(nodes, quads, p)


def mesh_with_node_sets(nodes, quads, params: GeometryParams | None = None) -> Mesh:
    """A :class:`Mesh` of a 17 × 13 node grid (node id 13·column + row) with the default
    geometry's node sets: the mandible insertion (row 0) and the hyoid (the last
    ``n_hyoid_rows`` rows of column 0) fixed, with the ``n_anterior_fixed_rows`` above the
    tubercle on column 16; the mouth floor behind the tubercle (column 0) and the sublingual
    floor under the front of the tongue (column 16, lowest rows), which cannot move down into
    bone; the dorsal row; the outer contour.  Used by :func:`generate_mesh` and by the speaker
    loader (:mod:`tongue_ti.model.speechart`), so that every mesh follows the same rules."""
    p = params or GeometryParams()
    nc, nr = p.n_columns, p.n_rows
    last = nr - 1
    h0 = last - (p.n_hyoid_rows - 1)  # first row on the hyoid

    def nid(j, r):
        return nr * j + r

    mandible_nodes = np.array([nid(j, 0) for j in range(nc)], dtype=np.int64)
    hyoid_nodes = np.array([nid(0, r) for r in range(h0, nr)], dtype=np.int64)
    n_held = p.n_anterior_fixed_rows
    floor_nodes = np.array([nid(0, r) for r in range(1, h0)]
                           + [nid(nc - 1, r) for r in range(1 + n_held, p.n_sublingual_rows + 1)],
                           dtype=np.int64)
    held = np.array([nid(nc - 1, r) for r in range(1, 1 + n_held)], dtype=np.int64)
    fixed = np.union1d(np.union1d(mandible_nodes, hyoid_nodes), held)
    dorsal = np.array([nid(j, last) for j in range(nc)], dtype=np.int64)
    boundary = ([nid(0, r) for r in range(nr)] + [nid(j, last) for j in range(1, nc)]
                + [nid(nc - 1, r) for r in range(last - 1, -1, -1)]
                + [nid(j, 0) for j in range(nc - 2, 0, -1)])
    return Mesh(nodes=nodes, quads=np.asarray(quads, np.int64),
                mandible_nodes=np.sort(mandible_nodes), hyoid_nodes=np.sort(hyoid_nodes),
                fixed_nodes=fixed, floor_nodes=np.sort(floor_nodes), dorsal_nodes=dorsal,
                boundary_contour=np.array(boundary, dtype=np.int64), n_columns=nc, n_rows=nr)


# --------------------------------------------------------------------------------------------
# Measurements (all lengths mm, areas mm^2)
# --------------------------------------------------------------------------------------------
def quad_signed_areas_mm2(nodes, quads) -> np.ndarray:
    """Signed area (mm^2) of each quad (positive = counter-clockwise)."""
    x = np.asarray(nodes, float)[np.asarray(quads)]  # (ne, 4, 2)
    xs, ys = x[..., 0], x[..., 1]
    return 0.5 * np.sum(xs * np.roll(ys, -1, axis=1) - ys * np.roll(xs, -1, axis=1), axis=1)


_GP = 1.0 / math.sqrt(3.0)
GAUSS_POINTS_2X2 = np.array([[-_GP, -_GP], [_GP, -_GP], [_GP, _GP], [-_GP, _GP]])


def gauss_point_jacobians(nodes, quads) -> np.ndarray:
    """det(dx/dxi) of each bilinear quad at the 4 Gauss points of 2x2 integration, (ne, 4).

    Units mm^2 per unit reference area (the element area is the sum over the 4 points).
    """
    x = np.asarray(nodes, float)[np.asarray(quads)]  # (ne, 4, 2)
    xi_n = np.array([-1.0, 1.0, 1.0, -1.0])
    eta_n = np.array([-1.0, -1.0, 1.0, 1.0])
    out = np.empty((x.shape[0], 4))
    for k, (xi, eta) in enumerate(GAUSS_POINTS_2X2):
        dn_dxi = 0.25 * xi_n * (1 + eta_n * eta)
        dn_deta = 0.25 * eta_n * (1 + xi_n * xi)
        j11 = x[..., 0] @ dn_dxi
        j12 = x[..., 0] @ dn_deta
        j21 = x[..., 1] @ dn_dxi
        j22 = x[..., 1] @ dn_deta
        out[:, k] = j11 * j22 - j12 * j21
    return out


def jacobian_ratios(nodes, mesh: Mesh) -> np.ndarray:
    """det J of the deformed over the rest element at each 2×2 Gauss point, (E, 4); a value
    ≤ 0 is a folded element (part of it inverted) even when its area is still positive."""
    return gauss_point_jacobians(nodes, mesh.quads) / gauss_point_jacobians(mesh.nodes, mesh.quads)


def worst_jacobian_ratio(nodes_series, mesh: Mesh) -> dict:
    """The smallest :func:`jacobian_ratios` over a (T, N, 2) series of node positions (or one
    (N, 2) posture): {"ratio", "frame", "element", "column", "row", "folded_frames"}, the last
    the number of frames with a folded element."""
    series = np.asarray(nodes_series, float)
    series = series[None] if series.ndim == 2 else series
    q = np.asarray(mesh.quads)
    p1, p2, p3, p4 = (series[:, q[:, i]] for i in range(4))  # (T, E, 2) each
    # a bilinear quad's det J is c0 + c1 ξ + c2 η (the ξη term cancels), with
    # x_ξ = (A + η H)/4, x_η = (B + ξ H)/4
    A, B, H = -p1 + p2 + p3 - p4, -p1 - p2 + p3 + p4, p1 - p2 + p3 - p4

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    c0, c1, c2 = cross(A, B) / 16.0, cross(A, H) / 16.0, cross(H, B) / 16.0
    rest = gauss_point_jacobians(mesh.nodes, q)  # (E, 4)
    worst = np.full(c0.shape, np.inf)
    for k, (xi, eta) in enumerate(GAUSS_POINTS_2X2):
        worst = np.minimum(worst, (c0 + c1 * xi + c2 * eta) / rest[:, k])  # (T, E)
    frame, element = np.unravel_index(int(np.argmin(worst)), worst.shape)
    column, row = divmod(int(element), mesh.n_rows - 1)
    return {"ratio": float(worst[frame, element]), "frame": int(frame), "element": int(element),
            "column": column, "row": row, "folded_frames": int(np.sum(worst.min(axis=1) <= 0))}


def element_aspect_ratios(nodes, quads) -> np.ndarray:
    """Longest over shortest edge length of each quad."""
    x = np.asarray(nodes, float)[np.asarray(quads)]
    edges = np.linalg.norm(np.roll(x, -1, axis=1) - x, axis=2)
    return edges.max(axis=1) / edges.min(axis=1)


def outline(nodes, mesh: Mesh) -> np.ndarray:
    """Closed boundary polyline (first point repeated at the end) of the given node positions."""
    xy = np.asarray(nodes, float)[mesh.boundary_contour]
    return np.vstack([xy, xy[:1]])


def tongue_area_mm2(nodes, mesh: Mesh) -> float:
    """Midsagittal tongue area (mm^2) enclosed by the boundary contour of ``nodes``."""
    return abs(signed_area(np.asarray(nodes, float)[mesh.boundary_contour]))


def tongue_centroid_mm(nodes, mesh: Mesh) -> np.ndarray:
    """(x, y) mm: the area centroid of the tongue's midsagittal outline (the position of the
    tongue body, which the calibration's relative placement of targets compares)."""
    p = outline(nodes, mesh)
    x, y = p[:, 0], p[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    a = x * yn - xn * y
    area = a.sum() / 2.0
    return np.array([((x + xn) * a).sum(), ((y + yn) * a).sum()]) / (6.0 * area)


def dorsal_contour(nodes, mesh: Mesh) -> np.ndarray:
    """(17, 2) positions of the dorsal (row 12) nodes, column 0 (back) to 16 (tip)."""
    return np.asarray(nodes, float)[mesh.dorsal_nodes]
