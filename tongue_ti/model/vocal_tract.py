"""The vocal tract: the contours around the tongue (palate, velum, pharynx, mandible, lips,
hyoid, styloid), generated from :class:`tongue_ti.model.geometry_params.GeometryParams`, and the
tongue's vertical gap to the palate (mm)."""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .curves import arrays_match, catmull_rom, curve_y_above, resample, read_only, smooth
from .geometry_params import GeometryParams
from .mesh import Mesh, genial_tubercle_curve, dorsal_contour

__all__ = ["VocalTract", "generate_vocal_tract", "palate_gap_mm"]


@dataclass(frozen=True, eq=False)
class VocalTract:
    """Vocal-tract contours (mm, x posterior, y up), as read-only float arrays of shape (n, 2).

    ``palate`` is the palatal contour used for contact, ordered FRONT to BACK: upper incisor edge
    → lingual incisor / alveolar ridge → hard palate vault → PNS → velum (oral surface) → uvula.
    It is ``hard_palate`` followed by ``velum`` (their shared PNS point once).
    ``pharynx`` is the posterior pharyngeal wall top to bottom; ``larynx`` the epiglottis and
    laryngeal outline; ``mandible`` the lingual contour of the lower incisor and mandible, from
    the lower incisor edge down over the genial tubercle to the menton and along the lower border;
    ``hyoid`` a closed outline; ``styloid_mm`` (2,) the styloid tip (STY origin);
    ``genial_tubercle_mm`` (2, 2) its low and high ends (GG origins).
    """

    palate: np.ndarray
    hard_palate: np.ndarray
    velum: np.ndarray
    velum_nasal: np.ndarray
    pharynx: np.ndarray
    larynx: np.ndarray
    mandible: np.ndarray
    mandible_labial: np.ndarray
    lower_incisor: np.ndarray
    upper_incisor: np.ndarray
    maxilla: np.ndarray
    upper_lip: np.ndarray
    lower_lip: np.ndarray
    hyoid: np.ndarray
    styloid: np.ndarray
    styloid_mm: np.ndarray
    genial_tubercle_mm: np.ndarray

    def __post_init__(self):
        for f in fields(self):
            object.__setattr__(self, f.name, read_only(getattr(self, f.name)))

    def __repr__(self):
        return f"VocalTract(palate={len(self.palate)} points, mm)"

    @property
    def lips(self) -> dict[str, np.ndarray]:
        """Both lip outlines, {'upper': (n,2), 'lower': (n,2)} in mm."""
        return {"upper": self.upper_lip, "lower": self.lower_lip}

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name).tolist() for f in fields(self)}

    def equals(self, other: "VocalTract", atol_mm: float = 0.0) -> bool:
        """Same contours: bit for bit by default (right within one machine), or every
        coordinate within ``atol_mm`` (across machines, whose maths libraries may differ in
        the last bit)."""
        return all(arrays_match(getattr(self, f.name), getattr(other, f.name), atol_mm)
                   for f in fields(self))


def generate_vocal_tract(params: GeometryParams | None = None) -> VocalTract:
    """Build the vocal-tract contours (mm) from :class:`GeometryParams`."""
    p = params or GeometryParams()
    k = p.samples_per_segment
    hard = resample(smooth(p.hard_palate_ctrl_mm, p.fine_samples_per_segment), p.n_hard_palate)
    velum = resample(smooth(p.velum_ctrl_mm, p.fine_samples_per_segment), p.n_velum)
    velum[0] = hard[-1]
    palate = np.vstack([hard, velum[1:]])
    tub = genial_tubercle_curve(p, p.n_columns)
    mandible = np.vstack([
        smooth(p.lower_incisor_ctrl_mm[-4:][::-1], k),  # lingual incisor surface, edge -> down
        smooth(p.mandible_lingual_ctrl_mm, k)[1:],
        tub[1:],
        smooth(p.mandible_lower_ctrl_mm, k)[1:],
    ])
    return VocalTract(
        palate=palate,
        hard_palate=hard,
        velum=velum,
        velum_nasal=smooth(p.velum_nasal_ctrl_mm, k),
        pharynx=smooth(p.pharynx_ctrl_mm, k),
        larynx=smooth(p.larynx_ctrl_mm, k),
        mandible=mandible,
        mandible_labial=smooth(p.mandible_labial_ctrl_mm, k),
        lower_incisor=smooth(p.lower_incisor_ctrl_mm, k),
        upper_incisor=smooth(p.upper_incisor_ctrl_mm, k),
        maxilla=smooth(p.maxilla_ctrl_mm, k),
        upper_lip=smooth(p.upper_lip_ctrl_mm, k),
        lower_lip=smooth(p.lower_lip_ctrl_mm, k),
        hyoid=_hyoid_outline(p),
        styloid=smooth(p.styloid_ctrl_mm, k),
        styloid_mm=np.array(p.styloid_ctrl_mm[-1], float),
        genial_tubercle_mm=np.array([p.insertion_ctrl_mm[0], p.insertion_ctrl_mm[-1]], float),
    )


def _hyoid_outline(p: GeometryParams) -> np.ndarray:
    ring = np.asarray(p.hyoid_ctrl_mm, float)
    # smooth the closed ring with wrap-around control points, keep it exactly closed
    ext = np.vstack([ring[-2], ring, ring[1]])
    curve = catmull_rom(ext, p.samples_per_segment)
    n = p.samples_per_segment
    curve = curve[n:-n]
    curve[-1] = curve[0]
    return curve


def palate_gap_mm(nodes, mesh: Mesh, vocal_tract: VocalTract, part: str = "palate") -> np.ndarray:
    """Per dorsal node (column 0..16), the vertical distance (mm) up to the palatal contour.

    ``part`` selects the contour: 'palate' (hard palate + velum), 'hard_palate' or 'velum'.
    nan where that contour does not span the node's x; negative if the node is above it.
    """
    if part not in ("palate", "hard_palate", "velum"):
        raise ValueError(f"part={part!r}: allowed values are 'palate', 'hard_palate', 'velum'")
    poly = getattr(vocal_tract, part)
    d = dorsal_contour(nodes, mesh)
    return np.array([curve_y_above(poly, x, y) for x, y in d])
