"""Where the SPEECHart speaker files are (:func:`speaker_dir`, :func:`speaker_files`) and what
a speaker's rest geometry measures (:func:`speaker_facts`)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..runtime import PACKAGE_DIR

SPEAKER_DIR_ENV = "TONGUE_TI_SPEECHART"


def speaker_dir() -> Path:
    """The folder of the SPEECHart speaker files.

    Returns
    -------
    pathlib.Path
        ``$TONGUE_TI_SPEECHART`` when set; else ``shared/speechart`` in the folder that holds
        the repository checkout (for a checkout at ``~/src/tongue_ti``:
        ``~/src/shared/speechart``).  The folder need not exist.
    """
    env = os.environ.get(SPEAKER_DIR_ENV)
    if env:
        return Path(env)
    return PACKAGE_DIR.parents[1] / "shared" / "speechart"


def speaker_files(folder=None) -> dict:
    """The SPEECHart speaker files of a folder.

    Parameters
    ----------
    folder : str or pathlib.Path, optional
        The folder (default :func:`speaker_dir`).

    Returns
    -------
    dict
        {speaker name: path} of the ``*_model.xml`` files (``av_model.xml`` is speaker
        "av"), sorted by name; empty when the folder is absent.
    """
    folder = Path(folder) if folder is not None else speaker_dir()
    if not folder.is_dir():
        return {}
    return {p.name[: -len("_model.xml")]: p for p in sorted(folder.glob("*_model.xml"))}


def _polyline_length_mm(poly) -> float:
    return float(np.sum(np.linalg.norm(np.diff(np.asarray(poly, float), axis=0), axis=1)))


def speaker_facts(path, params=None) -> dict:
    """Measures of one speaker's rest geometry.

    Parameters
    ----------
    path : str or pathlib.Path
        A SPEECHart ``*_model.xml`` file.
    params : ModelParams, optional
        The tissue's density and inertia width for the mass (default the model's).

    Returns
    -------
    dict
        ``area_mm2`` (midsagittal), ``mass_g`` (the simulator's lumped mass, the area ×
        inertia width × density), ``worst_jacobian_ratio`` (the smallest det J over the largest
        within an element, 2×2 Gauss points; 1 for a parallelogram) and ``worst_element``
        (column, row), ``min_det_j_mm2``, ``palate_length_mm``, ``hard_palate_length_mm``, the
        ``junction_mm`` ``hard_palate[-1]`` and its distance to ``xyPNS``.
    """
    from ..kernels.problem import prepare_mesh
    from ..model.geometry import gauss_point_jacobians, tongue_area_mm2
    from ..model.params import ModelParams
    from ..model.speechart import read_speechart

    p = params if params is not None else ModelParams()
    sp = read_speechart(path)
    mesh, vt = sp.mesh, sp.vocal_tract
    det = gauss_point_jacobians(mesh.nodes, mesh.quads)
    q = det.min(axis=1) / det.max(axis=1)
    e = int(np.argmin(q))
    mass = prepare_mesh(mesh.nodes, mesh.quads, p.nu, p.thickness_mm,
                        density_kg_m3=p.density_kg_m3, inertia_width_mm=p.inertia_width_mm).mass
    junction = np.asarray(vt.hard_palate[-1], float)
    return {
        "speaker": sp.name, "area_mm2": tongue_area_mm2(mesh.nodes, mesh),
        "mass_g": float(mass.sum()) * 1e6,  # N·s²/mm → g
        "worst_jacobian_ratio": float(q[e]),
        "worst_element": divmod(e, mesh.n_rows - 1),
        "min_det_j_mm2": float(det.min()),
        "palate_length_mm": _polyline_length_mm(vt.palate),
        "hard_palate_length_mm": _polyline_length_mm(vt.hard_palate),
        "junction_mm": tuple(float(v) for v in junction),
        "junction_to_pns_mm": float(np.linalg.norm(junction - sp.landmarks["xyPNS"])),
    }
