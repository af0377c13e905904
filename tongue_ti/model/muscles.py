"""The seven tongue muscles: macro-fibres, element sets and Feldman's λ model.

A muscle is 1–7 *macro-fibres*, polylines through mesh nodes that may start at a bony point
(styloid process, hyoid).  For a central command λ (mm) a fibre of current length l and
lengthening rate l̇ has activation A = [l − λ_f + μ·l̇]⁺ with λ_f = λ·(L0_f / L0_max) its share of
the command (L0 the rest lengths, L0_max the muscle's longest fibre), and tension
T = ρ_f·(exp(c·A) − 1), capped at T_max,f.  ρ_f and T_max,f are the muscle's capacity ρ and
force cap split equally over its fibres (``fibre_share``).  The muscle force is the sum of its
fibre tensions.  The muscle's elements
stiffen with its force: E = E_passive + (E_max − E_passive)·min(1, F/F_sat)^p (p =
``ModelParams.stiffening_exponent``, 2/3; 1 is the linear law of docs/model.md).  With
``"insertion_elements": true`` in the layout file, a muscle's elements include every element
around a free end node of its fibres (:func:`_with_insertion_elements`).

Units: lengths mm, forces N, time s.  This module is NumPy only; ``to_kernel_arrays`` hands the
layout to the Taichi step.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..kernels.layout import SEG_EPS_MM
from ..runtime import DATA_DIR

MUSCLES = ("GGp", "GGa", "HG", "STY", "SL", "IL", "VERT")
MUSCLE_NAMES = {
    "GGp": "genioglossus posterior", "GGa": "genioglossus anterior", "HG": "hyoglossus",
    "STY": "styloglossus", "SL": "superior longitudinal", "IL": "inferior longitudinal",
    "VERT": "verticalis",
}
LAYOUT_PATH = DATA_DIR / "muscles.json"


@dataclass(frozen=True, eq=False)
class Fibre:
    """One macro-fibre: a polyline through mesh nodes and bony points.

    Attributes
    ----------
    muscle : str
        Its muscle's short name.
    nodes : numpy.ndarray
        (P,) mesh node ids of its points, −1 where a point is bony.
    bony_mm : numpy.ndarray
        (P, 2) the bony points' coordinates (mm; NaN at mesh points).
    """

    muscle: str
    nodes: np.ndarray
    bony_mm: np.ndarray

    def points_mm(self, nodes_mm):
        """The fibre's points in a posture.

        Parameters
        ----------
        nodes_mm : array_like
            (N, 2) node positions (mm).

        Returns
        -------
        numpy.ndarray
            (P, 2) positions (mm): the nodes' where the fibre runs through the mesh, the bony
            points' elsewhere.
        """
        pts = np.where(self.nodes[:, None] >= 0, np.asarray(nodes_mm)[np.maximum(self.nodes, 0)],
                       self.bony_mm)
        return pts

    def length_mm(self, nodes_mm, eps_mm=0.0):
        """The fibre's length in a posture.

        Parameters
        ----------
        nodes_mm : array_like
            (N, 2) node positions (mm).
        eps_mm : float
            With ε > 0 each segment's smoothed length √(|d|² + ε²) − ε (the force law's,
            :data:`SEGMENT_EPS_MM`).

        Returns
        -------
        float
            The polyline's length (mm).
        """
        d = np.diff(self.points_mm(nodes_mm), axis=0)
        return float(np.sum(np.sqrt(np.sum(d * d, axis=1) + eps_mm ** 2) - eps_mm))


@dataclass(frozen=True, eq=False)
class MuscleLayout:
    """The fibres and element sets of the seven muscles on one mesh (:func:`load_layout`).

    Attributes
    ----------
    fibres : tuple of Fibre
        All fibres, muscle by muscle.
    elements : dict
        {muscle: sorted element ids}: the tissue that stiffens with the muscle's force.
    cross_section_mm2 : dict
        {muscle: whole-muscle cross-section (mm²)}.
    rest_length_mm : numpy.ndarray
        (F,) the fibres' rest lengths (mm).
    bony_points_mm : dict
        {name: (x, y) (mm)}: styloid process, hyoid points.
    """

    fibres: tuple
    elements: dict
    cross_section_mm2: dict
    rest_length_mm: np.ndarray
    bony_points_mm: dict

    def fibres_of(self, muscle):
        """One muscle's fibres.

        Parameters
        ----------
        muscle : str
            The muscle's short name.

        Returns
        -------
        list of Fibre
        """
        return [f for f in self.fibres if f.muscle == muscle]

    def rest_lambda_mm(self):
        """The rest λ: at which no muscle produces force at rest.

        Returns
        -------
        numpy.ndarray
            (7,) each muscle's longest fibre rest length (mm), GGp … VERT.
        """
        return np.array([max(self.rest_length_mm[i] for i, f in enumerate(self.fibres)
                             if f.muscle == m) for m in MUSCLES])

    def fibre_scale(self):
        """Each fibre's share of its muscle's command.

        Returns
        -------
        numpy.ndarray
            (F,) λ_f / λ: the fibre's rest length over its muscle's longest.
        """
        lam0 = dict(zip(MUSCLES, self.rest_lambda_mm()))
        return np.array([self.rest_length_mm[i] / lam0[f.muscle] for i, f in enumerate(self.fibres)])

    def fibre_share(self):
        """Each fibre's share of its muscle's capacity (an equal split).

        Returns
        -------
        numpy.ndarray
            (F,) 1 / the number of fibres of its muscle.
        """
        counts = {m: len(self.fibres_of(m)) for m in MUSCLES}
        return np.array([1.0 / counts[f.muscle] for f in self.fibres])

    def element_membership(self, n_elements):
        """Which muscles each element belongs to.

        Parameters
        ----------
        n_elements : int
            The mesh's elements.

        Returns
        -------
        numpy.ndarray
            (n_elements, 7) 1.0 where the element is in the muscle's set, else 0.0.
        """
        out = np.zeros((n_elements, len(MUSCLES)))
        for k, m in enumerate(MUSCLES):
            out[self.elements[m], k] = 1.0
        return out


def _expand_waypoints(waypoints, mesh, bony):
    """Waypoints → list of (node id or −1, bony xy)."""
    pts = []
    prev = None
    for wp in waypoints:
        if isinstance(wp, str):
            if wp not in bony:
                raise KeyError(f"unknown bony point {wp!r}; known: {sorted(bony)}")
            pts.append((-1, tuple(bony[wp])))
            prev = None
            continue
        c, r = int(wp[0]), int(wp[1])
        if prev is not None and (prev[0] == c or prev[1] == r):
            # run through every node of the shared column (or row)
            if prev[0] == c:
                step = 1 if r > prev[1] else -1
                run = [(c, rr) for rr in range(prev[1] + step, r + step, step)]
            else:
                step = 1 if c > prev[0] else -1
                run = [(cc, r) for cc in range(prev[0] + step, c + step, step)]
            pts.extend((mesh.node_id(cc, rr), (np.nan, np.nan)) for cc, rr in run)
        else:
            pts.append((mesh.node_id(c, r), (np.nan, np.nan)))
        prev = (c, r)
    return pts


def _elements_along(points_mm, nodes_mm, quads, samples_per_mm=2.0):
    """Elements containing the sample points along the polyline: for each point the first
    element (in index order) of which no CCW edge has the point on its right (convex or mildly
    non-convex quads), tested against all elements at once."""
    quad_xy = np.asarray(nodes_mm, float)[np.asarray(quads)]  # (E, 4, 2)
    a = quad_xy
    b = np.roll(quad_xy, -1, axis=1)
    ex = b[..., 0] - a[..., 0]
    ey = b[..., 1] - a[..., 1]
    hit = set()
    for pa, pb in zip(points_mm[:-1], points_mm[1:]):
        n = max(2, int(np.linalg.norm(pb - pa) * samples_per_mm))
        s = np.linspace(0.0, 1.0, n)[1:-1, None]
        if not len(s):
            continue
        p = (1 - s) * pa + s * pb  # (S, 2)
        cross = ex * (p[:, 1, None, None] - a[..., 1]) - ey * (p[:, 0, None, None] - a[..., 0])
        inside = ~(cross < 0).any(axis=2)  # (S, E)
        found = inside.any(axis=1)
        hit.update(np.argmax(inside, axis=1)[found].tolist())
    return sorted(hit)


def _with_insertion_elements(fibres, elements, mesh):
    """Each muscle's elements plus every element that holds a free end node of one of its fibres
    (the first or last mesh point of the fibre, when not fixed).

    A fibre's tension enters the tissue at its end nodes.  Left passive (12 kPa) around such a
    node, the tissue lets it plough through the mesh once the muscle stiffening is below
    saturation: with half the force per mm of thickness, STY's end node (11, 10), inside GGa and
    VERT elements, ran away within a step at 1 N of STY (research/model_research.md, S5).  The
    insertion is tissue of the muscle, so it stiffens with it."""
    fixed = set(np.asarray(mesh.fixed_nodes).tolist())
    quads = np.asarray(mesh.quads)
    out = {}
    for m in MUSCLES:
        ends = set()
        for fib in fibres:
            if fib.muscle != m:
                continue
            on_mesh = [int(n) for n in fib.nodes if n >= 0]
            ends.update(n for n in (on_mesh[0], on_mesh[-1]) if n not in fixed)
        touching = np.flatnonzero(np.isin(quads, sorted(ends)).any(axis=1))
        out[m] = np.union1d(elements[m], touching).astype(np.int64)
    return out


def load_layout(mesh, path=None, bony_points=None) -> MuscleLayout:
    """The muscle layout of a layout file, built on a mesh.

    Parameters
    ----------
    mesh : tongue_ti.model.geometry.Mesh
        The mesh (fibres and element sets are given by node and element index).
    path : str or pathlib.Path, optional
        The layout file (default the shipped ``tongue_ti/data/muscles.json``).
    bony_points : dict, optional
        {name: (x, y) (mm)} replacing the file's bony points of those names (a speaker's own
        styloid process and hyoid, :mod:`tongue_ti.model.speechart`).

    Returns
    -------
    MuscleLayout

    Raises
    ------
    tongue_ti.errors.UnknownNameError
        For a bony point the file does not have.
    ValueError
        For a bony point that is not a finite (x, y).
    """
    doc = json.loads(Path(path or LAYOUT_PATH).read_text())
    bony = {k: np.asarray(v, float) for k, v in doc["bony_points_mm"].items()}
    for k, v in (bony_points or {}).items():
        if k not in bony:
            from ..errors import UnknownNameError

            raise UnknownNameError("bony point", k, ", ".join(sorted(bony)),
                                   "is not a bony point of the muscle layout")
        xy = np.asarray(v, float)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise ValueError(f"bony point {k!r}={v!r} must be a finite (x, y) in mm")
        bony[k] = xy
    fibres, elements, csa = [], {}, {}
    nodes_mm, quads = mesh.nodes, mesh.quads
    for m in MUSCLES:
        spec = doc["muscles"][m]
        csa[m] = float(spec["cross_section_mm2"])
        mine = []
        for waypoints in spec["fibres"]:
            pts = _expand_waypoints(waypoints, mesh, bony)
            fib = Fibre(m, np.array([p[0] for p in pts], np.int64),
                        np.array([p[1] for p in pts], float))
            mine.append(fib)
        fibres.extend(mine)
        el = spec["elements"]
        if el.get("along_fibres"):
            ids = set()
            for fib in mine:
                ids.update(_elements_along(fib.points_mm(nodes_mm), nodes_mm, quads))
            elements[m] = np.array(sorted(ids), np.int64)
        else:
            (c0, c1), (r0, r1) = el["columns"], el["rows"]
            elements[m] = np.array([mesh.element_id(c, r) for c in range(c0, c1 + 1)
                                    for r in range(r0, r1 + 1)], np.int64)
    if doc.get("insertion_elements", False):
        elements = _with_insertion_elements(fibres, elements, mesh)
    rest = np.array([f.length_mm(nodes_mm) for f in fibres])
    return MuscleLayout(tuple(fibres), elements, csa, rest, {k: tuple(v) for k, v in bony.items()})


# --------------------------------------------------------------------------------------------
# NumPy reference of the λ model (tests compare the kernels with it)
# --------------------------------------------------------------------------------------------
def recruitment(A, onset_mm=0.0):
    """The recruitment ramp s(A).

    Parameters
    ----------
    A : array_like
        Activation (mm).
    onset_mm : float
        The ramp's length δ (mm); 0 gives the sharp [A]⁺.

    Returns
    -------
    numpy.ndarray
        0 for A ≤ 0, A²/(2δ) on 0 < A < δ, A − δ/2 beyond (C¹).
    """
    A = np.asarray(A, float)
    if onset_mm <= 0.0:
        return np.maximum(A, 0.0)
    return np.where(A <= 0.0, 0.0, np.where(A < onset_mm, 0.5 * A * A / onset_mm, A - 0.5 * onset_mm))


def fibre_tension_n(length_mm, rate_mm_s, lambda_f_mm, rho_n, cap_n, c_per_mm=0.112, mu_s=0.01,
                    onset_mm=0.0):
    """The λ model's fibre tension (NumPy reference of the kernels'; array-friendly).

    Parameters
    ----------
    length_mm, rate_mm_s : array_like
        The fibre's length l (mm) and lengthening rate l̇ (mm/s).
    lambda_f_mm : float
        The fibre's share of the command λ_f (mm).
    rho_n, cap_n : float
        The fibre's capacity ρ and force cap (N).
    c_per_mm : float
        The force–length slope c (1/mm).
    mu_s : float
        The reflex damping μ (s).
    onset_mm : float
        The recruitment ramp δ (mm; :func:`recruitment`).

    Returns
    -------
    numpy.ndarray
        T = min(cap, ρ (exp(c·s(A)) − 1)) with A = l − λ_f + μ l̇ (N).
    """
    A = np.asarray(length_mm) - lambda_f_mm + mu_s * np.asarray(rate_mm_s)
    return np.minimum(rho_n * np.expm1(c_per_mm * recruitment(A, onset_mm)), cap_n)


# A fibre segment's length is √(|d|² + ε²) − ε in the force law: smooth where an element edge
# crossed by a fibre is crushed to a point (its plain length has a kink there); rest lengths
# (λ at rest) keep |d|, from which this differs by ε²/2|d| ≈ 5e-7 mm for the shortest segment
SEGMENT_EPS_MM = SEG_EPS_MM


def _length_gradient(tangents):
    """(P, 2) ∂l/∂x at each point of a polyline from its segments' unit tangents (P − 1, 2):
    the tension pulls every point along its adjacent segments."""
    g = np.zeros((len(tangents) + 1, 2))
    g[1:] += tangents
    g[:-1] -= tangents
    return g


def muscle_forces_reference(layout, nodes_mm, velocities_mm_s, lambda_mm, rho_n, cap_n,
                            c_per_mm=0.112, mu_s=0.01, onset_mm=0.0):
    """The λ model's forces at one state, in NumPy (tests compare the kernels with it).

    Parameters
    ----------
    layout : MuscleLayout
        The muscles.
    nodes_mm : array_like
        (N, 2) node positions (mm).
    velocities_mm_s : array_like
        (N, 2) node velocities (mm/s).
    lambda_mm : array_like
        (7,) the command λ (mm).
    rho_n, cap_n : array_like
        (7,) each muscle's capacity and force cap (N).
    c_per_mm, mu_s, onset_mm : float
        As in :func:`fibre_tension_n`.

    Returns
    -------
    muscle_forces_n : numpy.ndarray
        (7,) each muscle's force: the sum of its fibres' tensions (N).
    nodal_forces_n : numpy.ndarray
        (N, 2) the forces on the nodes (N).
    """
    nodes_mm = np.asarray(nodes_mm, float)
    vel = np.asarray(velocities_mm_s, float)
    scale, share = layout.fibre_scale(), layout.fibre_share()
    forces = np.zeros(len(MUSCLES))
    f_nodes = np.zeros_like(nodes_mm)
    for i, fib in enumerate(layout.fibres):
        k = MUSCLES.index(fib.muscle)
        pts = fib.points_mm(nodes_mm)
        v = np.where(fib.nodes[:, None] >= 0, vel[np.maximum(fib.nodes, 0)], 0.0)
        d = np.diff(pts, axis=0)
        # the kernel's smoothed segment length √(|d|² + ε²) − ε (kernels.step.SEG_EPS_MM)
        rho_d = np.sqrt(np.sum(d * d, axis=1) + SEGMENT_EPS_MM ** 2)
        t = d / rho_d[:, None]
        length = float(np.sum(rho_d - SEGMENT_EPS_MM))
        rate = np.sum(t * np.diff(v, axis=0))
        T = fibre_tension_n(length, rate, lambda_mm[k] * scale[i], rho_n[k] * share[i],
                            cap_n[k] * share[i], c_per_mm, mu_s, onset_mm)
        forces[k] += T
        g = _length_gradient(t)
        for j, n in enumerate(fib.nodes):
            if n >= 0:
                f_nodes[n] -= T * g[j]
    return forces, f_nodes


def load_shares(layout, nodes_mm, fixed_nodes=()):
    """Where each muscle's load enters the tissue.

    For a muscle force of 1 N split over its fibres (``fibre_share``), the magnitude of the
    nodal force at every mesh node (the tension pulls each point along its adjacent segments;
    bony points and ``fixed_nodes`` take none), as a share of the muscle's sum.

    Parameters
    ----------
    layout : MuscleLayout
        The muscles.
    nodes_mm : array_like
        (N, 2) node positions (mm).
    fixed_nodes : sequence of int
        Nodes that take no load.

    Returns
    -------
    dict
        {muscle: (N,) shares summing to 1}.
    """
    nodes_mm = np.asarray(nodes_mm, float)
    fixed = set(np.asarray(fixed_nodes, int).tolist())
    share = layout.fibre_share()
    out = {}
    for m in MUSCLES:
        f = np.zeros_like(nodes_mm)
        for i, fib in enumerate(layout.fibres):
            if fib.muscle != m:
                continue
            pts = fib.points_mm(nodes_mm)
            d = np.diff(pts, axis=0)
            g = _length_gradient(d / np.linalg.norm(d, axis=1)[:, None])
            for j, n in enumerate(fib.nodes):
                if n >= 0 and int(n) not in fixed:
                    f[n] -= share[i] * g[j]
        mag = np.linalg.norm(f, axis=1)
        out[m] = mag / mag.sum()
    return out


def to_kernel_arrays(layout, n_elements):
    """The layout flattened for the Taichi step.

    Parameters
    ----------
    layout : MuscleLayout
        The muscles.
    n_elements : int
        The mesh's elements.

    Returns
    -------
    tongue_ti.kernels.problem.MuscleArrays
    """
    from ..kernels.problem import MuscleArrays

    starts, nodes, bony, which = [0], [], [], []
    for fib in layout.fibres:
        nodes.extend(fib.nodes.tolist())
        bony.extend(np.nan_to_num(fib.bony_mm).tolist())
        starts.append(len(nodes))
        which.append(MUSCLES.index(fib.muscle))
    return MuscleArrays(
        fib_start=np.array(starts, np.int32), pt_node=np.array(nodes, np.int32),
        pt_xy=np.array(bony, float), fib_muscle=np.array(which, np.int32),
        fib_scale=layout.fibre_scale(), fib_share=layout.fibre_share(),
        elem_muscle=layout.element_membership(n_elements))
