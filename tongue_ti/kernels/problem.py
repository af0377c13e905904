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
    """Element matrices (computed by the Taichi set-up kernel, or read back from the disk
    cache of its output), lumped mass and supports."""
    ensure_init()
    from . import fe

    X = np.ascontiguousarray(nodes_mm, dtype=np.float64)
    q = np.ascontiguousarray(quads, dtype=np.int32)
    n_el = len(q)
    if integration not in ("selective", "full"):
        raise ValueError(f"integration={integration!r}: allowed 'selective', 'full'")
    key = _setup_key(X, q, nu, thickness_mm, integration)
    cached = _load_setup(key)
    if cached is not None:
        khat, grad0, detj = cached
    else:
        khat = np.zeros((n_el, 8, 8))
        grad0 = np.zeros((n_el, 5, 2))
        detj = np.zeros((n_el, 4))
        fe.element_setup(X, q, float(nu), float(thickness_mm), int(integration == "selective"),
                         khat, grad0, detj)
        _save_setup(key, khat, grad0, detj)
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


# -- element set-up cached on disk -----------------------------------------------------------
# The set-up kernel costs ≈ 0.8 s to load from Taichi's offline cache (LLVM regenerates its code
# in every process) but its output is a few hundred kB: keep the output, in
# $XDG_CACHE_HOME/tongue_ti/mesh, keyed by the mesh, ν, thickness, integration, the kernel's
# source and the Taichi version and settings that compiled it (the arrays are bitwise those of
# the kernel).  TONGUE_TI_MESH_CACHE=0 switches it off.
_MESH_CACHE: dict = {}


def _setup_dir():
    import os

    from ..runtime import cache_dir

    if os.environ.get("TONGUE_TI_MESH_CACHE", "1") == "0":
        return None
    return cache_dir().parent / "mesh"


def _setup_key(X, q, nu, thickness_mm, integration):
    import hashlib
    from pathlib import Path

    import taichi as ti

    cfg = ti.lang.impl.current_cfg()
    h = hashlib.sha256()
    h.update((Path(__file__).resolve().parent / "fe.py").read_bytes())
    h.update(repr((ti.__version__, str(cfg.arch), cfg.fast_math, cfg.opt_level,
                   cfg.advanced_optimization, cfg.cfg_optimization, float(nu),
                   float(thickness_mm), integration, X.shape, q.shape)).encode())
    h.update(X.tobytes())
    h.update(q.tobytes())
    return h.hexdigest()[:32]


def _load_setup(key):
    if key in _MESH_CACHE:
        return tuple(a.copy() for a in _MESH_CACHE[key])
    folder = _setup_dir()
    if folder is None:
        return None
    path = folder / f"{key}.npz"
    if not path.exists():
        return None
    try:
        with np.load(path) as z:
            out = (z["khat"], z["grad0"], z["detj_gauss"])
    except (OSError, KeyError, ValueError):
        return None  # a damaged entry is recomputed
    _MESH_CACHE[key] = out
    return tuple(a.copy() for a in out)


def _save_setup(key, khat, grad0, detj):
    import os
    import tempfile

    _MESH_CACHE[key] = (khat.copy(), grad0.copy(), detj.copy())
    folder = _setup_dir()
    if folder is None:
        return
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".npz")
        with os.fdopen(fd, "wb") as f:
            np.savez(f, khat=khat, grad0=grad0, detj_gauss=detj)
        os.replace(tmp, folder / f"{key}.npz")
    except OSError:
        pass  # a read-only or full cache folder only costs the next process the kernel


def element_stiffness_matrices(mesh: MeshArrays, E_pa) -> np.ndarray:
    """(E, 8, 8) element stiffness in N/mm for the given per-element moduli (Pa)."""
    E = np.broadcast_to(np.asarray(E_pa, float), (mesh.n_elements,))
    return mesh.khat * E[:, None, None]
