"""Arrays of one quad mesh prepared for the kernels (shared by every simulation of a batch).

Internal units: N, mm, s; so mass is in N·s²/mm (tonnes) and stiffness in N/mm.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .layout import N_MUSCLES, NO_FLOOR_MM

NO_FLOOR = NO_FLOOR_MM  # floor_y of nodes without the one-sided support


@dataclass
class MeshArrays:
    X: np.ndarray  # (N, 2) rest positions, mm
    quads: np.ndarray  # (E, 4) int32
    khat: np.ndarray  # (E, 8, 8) stiffness per Pa of Young's modulus, N/mm/Pa
    grad0: np.ndarray  # (E, 5, 2) centre shape gradients 1/mm; [e, 4, 0] volumetric coef
    detj_gauss: np.ndarray  # (E, 4) Jacobian determinants at the 2x2 Gauss points, mm²
    mass: np.ndarray  # (N,) lumped mass, N·s²/mm
    free: np.ndarray  # (N, 2) 1 free / 0 fixed
    floor_y: np.ndarray  # (N,) rest y of one-sided supported nodes, NO_FLOOR elsewhere
    nu: float
    thickness_mm: float

    @property
    def n_nodes(self):
        return len(self.X)

    @property
    def n_elements(self):
        return len(self.quads)


@dataclass
class MuscleArrays:
    """Macro-fibres flattened for the kernels (see ``step.py``)."""

    fib_start: np.ndarray
    pt_node: np.ndarray
    pt_xy: np.ndarray
    fib_muscle: np.ndarray
    fib_scale: np.ndarray
    fib_share: np.ndarray
    elem_muscle: np.ndarray

    @staticmethod
    def none(n_elements):
        return MuscleArrays(
            fib_start=np.zeros(1, np.int32), pt_node=np.full(1, -1, np.int32),
            pt_xy=np.zeros((1, 2)), fib_muscle=np.zeros(1, np.int32), fib_scale=np.ones(1),
            fib_share=np.ones(1), elem_muscle=np.zeros((n_elements, N_MUSCLES)))

    @property
    def n_fibres(self):
        return len(self.fib_start) - 1


_CORNERS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])  # (ξ, η), CCW


def _shape_gradients(Xe, xi, eta):
    """dN/dx (E, 4, 2) and detJ (E,) of every element (corners Xe (E, 4, 2)) at (ξ, η)."""
    sx, sy = _CORNERS[:, 0], _CORNERS[:, 1]
    g = 0.25 * np.stack([sx * (1.0 + sy * eta), sy * (1.0 + sx * xi)], axis=1)  # (4, 2) dN/dξ
    J = np.einsum("eik,il->ekl", Xe, g)  # J[e, k, l] = ∂x_k/∂ξ_l
    det = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    inv = np.stack([np.stack([J[:, 1, 1], -J[:, 0, 1]], -1),
                    np.stack([-J[:, 1, 0], J[:, 0, 0]], -1)], -2) / det[:, None, None]
    return np.einsum("il,elm->eim", g, inv), det


def element_setup(X, quads, nu, thickness_mm, selective=True):
    """Unit-modulus (E = 1 Pa) element matrices of every element: ``khat`` (E, 8, 8) the
    2×2-Gauss part (shear only when ``selective``, everything when fully integrated),
    ``grad0`` (E, 5, 2): rows 0–3 the centre gradients, ``grad0[e, 4, 0]`` the centre-point
    volumetric coefficient λ·t·A0 (0 when fully integrated), and ``detj`` (E, 4) the
    Gauss-point Jacobians.  Plain NumPy: a one-off computation that needs no kernel compile."""
    lam = nu / ((1.0 + nu) * (1.0 - 2.0 * nu)) * 1.0e-6  # N/mm² per Pa
    mu = 1.0 / (2.0 * (1.0 + nu)) * 1.0e-6
    gp = 1.0 / np.sqrt(3.0)
    Xe = X[quads]
    n_el = len(quads)
    khat = np.zeros((n_el, 8, 8))
    detj = np.zeros((n_el, 4))
    for k, (xi, eta) in enumerate(_CORNERS * gp):
        G, det = _shape_gradients(Xe, xi, eta)
        detj[:, k] = det
        # B (E, 3, 8) for interleaved DOFs, γxy engineering; K += t·det·Bᵀ D B
        B = np.zeros((n_el, 3, 8))
        B[:, 0, 0::2] = G[:, :, 0]
        B[:, 1, 1::2] = G[:, :, 1]
        B[:, 2, 0::2] = G[:, :, 1]
        B[:, 2, 1::2] = G[:, :, 0]
        D = mu * np.diag([2.0, 2.0, 1.0])
        if not selective:
            D = D + lam * np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
        khat += (thickness_mm * det)[:, None, None] * np.einsum("eai,ab,ebj->eij", B, D, B)
    G0, det0 = _shape_gradients(Xe, 0.0, 0.0)
    grad0 = np.zeros((n_el, 5, 2))
    grad0[:, :4] = G0
    if selective:
        grad0[:, 4, 0] = thickness_mm * 4.0 * det0 * lam
    return khat, grad0, detj


def prepare_mesh(nodes_mm, quads, nu, thickness_mm, *, fixed_nodes=(), floor_nodes=(),
                 density_kg_m3=1000.0, integration="selective",
                 inertia_width_mm=None) -> MeshArrays:
    """Element matrices (NumPy, once per mesh), lumped mass and supports.

    ``thickness_mm`` scales the stiffness; ``inertia_width_mm`` (default: the thickness) the
    mass, area · inertia width · density (the tongue model's whole-tongue inertia,
    ``ModelParams.inertia_width_mm``)."""
    X = np.ascontiguousarray(nodes_mm, dtype=np.float64)
    q = np.ascontiguousarray(quads, dtype=np.int32)
    if integration not in ("selective", "full"):
        raise ValueError(f"integration={integration!r}: allowed 'selective', 'full'")
    khat, grad0, detj = element_setup(X, q, float(nu), float(thickness_mm),
                                      integration == "selective")
    if np.any(detj <= 0):
        bad = np.unique(np.nonzero(detj <= 0)[0])
        raise ValueError(f"mesh has non-positive Jacobians in elements {bad[:10].tolist()}")
    # Lumped mass: each element's mass (area·inertia width·density) split equally over its corners.
    width_mm = thickness_mm if inertia_width_mm is None else inertia_width_mm
    area = detj.sum(axis=1)  # 2x2 Gauss weights are 1
    elem_mass = area * width_mm * density_kg_m3 * 1e-9 * 1e-3  # mm³ → m³, kg → N·s²/mm
    mass = np.zeros(len(X))
    np.add.at(mass, q.reshape(-1), np.repeat(elem_mass / 4.0, 4))
    free = np.ones((len(X), 2))
    fixed = np.asarray(fixed_nodes, dtype=np.int64)
    free[fixed] = 0.0
    floor_y = np.full(len(X), NO_FLOOR)
    floor = np.asarray(floor_nodes, dtype=np.int64)
    floor_y[floor] = X[floor, 1]
    return MeshArrays(X=X, quads=q, khat=khat, grad0=grad0, detj_gauss=detj, mass=mass,
                      free=free, floor_y=floor_y, nu=float(nu), thickness_mm=float(thickness_mm))
