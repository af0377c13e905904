"""Arrays of one quad mesh prepared for the kernels (shared by every simulation of a batch).

Internal units: N, mm, s; so mass is in N·s²/mm (tonnes) and stiffness in N/mm.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..runtime import ensure_init

NO_FLOOR = -1.0e30  # floor_y of nodes without the one-sided support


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


def prepare_mesh(nodes_mm, quads, nu, thickness_mm, *, fixed_nodes=(), floor_nodes=(),
                 density_kg_m3=1000.0, integration="selective") -> MeshArrays:
    """Element matrices (computed by the Taichi set-up kernel), lumped mass and supports."""
    ensure_init()
    from . import fe

    X = np.ascontiguousarray(nodes_mm, dtype=np.float64)
    q = np.ascontiguousarray(quads, dtype=np.int32)
    n_el = len(q)
    khat = np.zeros((n_el, 8, 8))
    grad0 = np.zeros((n_el, 5, 2))
    detj = np.zeros((n_el, 4))
    if integration not in ("selective", "full"):
        raise ValueError(f"integration={integration!r}: allowed 'selective', 'full'")
    fe.element_setup(X, q, float(nu), float(thickness_mm), int(integration == "selective"),
                     khat, grad0, detj)
    if np.any(detj <= 0):
        bad = np.unique(np.nonzero(detj <= 0)[0])
        raise ValueError(f"mesh has non-positive Jacobians in elements {bad[:10].tolist()}")
    # Lumped mass: each element's mass (area·thickness·density) split equally over its corners.
    area = detj.sum(axis=1)  # 2x2 Gauss weights are 1
    elem_mass = area * thickness_mm * density_kg_m3 * 1e-9 * 1e-3  # mm³ → m³, kg → N·s²/mm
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


def element_stiffness_matrices(mesh: MeshArrays, E_pa) -> np.ndarray:
    """(E, 8, 8) element stiffness in N/mm for the given per-element moduli (Pa)."""
    E = np.broadcast_to(np.asarray(E_pa, float), (mesh.n_elements,))
    return mesh.khat * E[:, None, None]
