"""The table the rest geometry is generated from: landmarks and :class:`GeometryParams`.

Every number the generators of :mod:`tongue_ti.model.mesh` and :mod:`tongue_ti.model.vocal_tract` use, in the
model frame (design §1): midsagittal plane, **millimetres**; x grows towards the back of the head
(posterior), y grows upwards; the face is on the left of figures; *forward* means −x.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = ["N_COLUMNS", "N_ROWS", "LANDMARKS_MM", "GeometryParams"]

N_COLUMNS = 17
N_ROWS = 13

# --------------------------------------------------------------------------------------------
# Landmarks (mm, frame above). Anatomical proportions of a generic adult male speaker.
# --------------------------------------------------------------------------------------------
LANDMARKS_MM: dict[str, tuple[float, float]] = {
    "upper_incisor": (38.0, 103.0),  # upper incisor edge
    "lower_incisor": (40.5, 99.5),  # lower incisor edge (2.5 mm overjet, 3.5 mm overbite)
    "alveolar_ridge": (47.0, 111.8),
    "ans": (48.0, 127.0),  # anterior nasal spine
    "palate_top": (75.0, 118.9),  # highest point of the hard palate vault
    "pns": (93.0, 115.2),  # posterior nasal spine, end of the hard palate
    "uvula": (116.0, 100.0),  # velum end
    "pharynx_wall_mid": (124.5, 85.0),  # back pharyngeal wall
    "epiglottis_tip": (115.2, 76.5),
    "styloid": (140.0, 125.0),  # styloid process tip (STY origin)
    "hyoid_front": (87.0, 53.0),
    "hyoid_back": (105.0, 55.8),
    "genial_tubercle_low": (58.0, 62.0),
    "genial_tubercle_high": (58.0, 79.0),
    "menton": (46.0, 45.5),
    "tongue_tip": (49.5, 89.5),
}


def _pts(*xy):
    return tuple((float(x), float(y)) for x, y in xy)


@dataclass(frozen=True)
class GeometryParams:
    """Every number the geometry generator uses (lengths in mm, angles in degrees).

    Control points are smoothed by centripetal Catmull-Rom splines and resampled by arc length.
    """

    # --- mesh topology ---
    n_columns: int = N_COLUMNS
    n_rows: int = N_ROWS
    # --- mesh: deep insertion (row 0) along the genial tubercle ---
    # row 0 runs along this curve (low end -> high end): bulging posteriorly at the tubercle
    # (x up to ~60) and turning forward at its top, along the lingual symphysis
    insertion_ctrl_mm: tuple = _pts((58.0, 62.0), (59.6, 67.0), (60.3, 72.0), (59.8, 76.0),
                                    (58.0, 79.0))
    # anterior edge (column 16): quadratic Bezier from the tubercle top to the tip, leaving the
    # insertion at this angle (deg, from +x) with a handle of this fraction of the chord length
    anterior_edge_start_deg: float = 75.0
    anterior_edge_handle: float = 0.5
    fan_centre_mm: tuple = (58.5, 70.5)
    # --- mesh: mouth floor (column 0, genial tubercle -> hyoid front-top), control points ---
    floor_ctrl_mm: tuple = _pts((58.0, 62.0), (62.0, 58.0), (68.0, 54.6), (75.0, 52.7),
                                (82.0, 53.0), (88.6, 56.2))
    # upper surface of the hyoid where column 0's last rows lie (front -> back)
    hyoid_top_ctrl_mm: tuple = _pts((88.6, 56.2), (94.0, 57.4), (100.0, 57.4))
    n_hyoid_rows: int = 3  # column-0 nodes on the hyoid: rows 10, 11, 12
    n_sublingual_rows: int = 4  # column-16 nodes resting on the sublingual floor: rows 1..4
    # of these, the lowest ones are held with the tubercle (fixed): with row 0 alone fixed, the
    # [i] posture slid node (16, 1) 5 mm forward over it and folded the tip's lowest element
    # (element 180, 1.5 mm across; research/model_research.md S10)
    n_anterior_fixed_rows: int = 1
    # --- mesh: dorsal surface (row 12), from the hyoid/root bottom to the tip, control points ---
    dorsum_ctrl_mm: tuple = _pts(
        (100.0, 57.4), (104.2, 59.8), (107.0, 64.0), (108.6, 71.0), (109.2, 79.0),
        (109.2, 89.0), (107.4, 99.2), (103.6, 106.6), (96.8, 110.8), (88.0, 111.8),
        (80.0, 111.7), (73.0, 110.8), (66.5, 108.8), (60.5, 105.8), (55.5, 102.5),
        (52.0, 98.8), (50.2, 94.5), (49.5, 89.5),
    )
    # --- mesh: radial grading g(t) = (exp(k t) - 1) / (exp(k) - 1), t = row / 12 ---
    grading_k: float = -1.0
    # columns 1..n_floor_blend-1 partly follow the sag of the mouth floor (weight (1-j/n)^p)
    n_floor_blend: int = 6
    floor_blend_power: float = 2.0
    # Winslow smoothing of the interior nodes (iterations; blend weight 0..1 with the fan)
    smoothing_iterations: int = 300
    smoothing_weight: float = 1.0
    # --- vocal tract control points (front -> back, or top -> bottom) ---
    hard_palate_ctrl_mm: tuple = _pts(
        (38.0, 103.0), (40.0, 106.5), (43.0, 109.6), (47.0, 111.8), (52.0, 114.6),
        (58.0, 117.2), (66.0, 118.6), (75.0, 118.9), (84.0, 117.6), (93.0, 115.2),
    )
    velum_ctrl_mm: tuple = _pts((93.0, 115.2), (100.0, 112.8), (106.5, 109.8), (111.5, 106.2),
                                (114.6, 103.0), (116.0, 100.0))
    velum_nasal_ctrl_mm: tuple = _pts((93.0, 117.7), (101.0, 117.4), (108.5, 115.0),
                                      (114.0, 110.4), (117.4, 104.6), (116.0, 100.0))
    n_hard_palate: int = 36
    n_velum: int = 20
    pharynx_ctrl_mm: tuple = _pts((108.0, 131.0), (116.0, 127.5), (121.5, 119.0), (123.8, 108.0),
                                  (124.5, 95.0), (124.5, 80.0), (124.0, 65.0), (123.0, 50.0),
                                  (122.0, 38.0), (121.5, 28.0))
    larynx_ctrl_mm: tuple = _pts((106.0, 28.0), (106.5, 40.0), (105.5, 49.0), (107.0, 55.0),
                                 (110.3, 62.5), (113.0, 69.5), (115.2, 76.5), (116.8, 74.0),
                                 (115.2, 65.0), (112.8, 57.0), (112.0, 49.0), (115.0, 46.0),
                                 (119.0, 44.5), (119.5, 36.0), (119.0, 28.0))
    upper_incisor_ctrl_mm: tuple = _pts((38.0, 103.0), (36.4, 107.5), (36.6, 113.0), (39.5, 119.5),
                                        (44.0, 125.0), (46.5, 119.0), (46.2, 112.6), (43.0, 109.6),
                                        (40.0, 106.5), (38.0, 103.0))
    lower_incisor_ctrl_mm: tuple = _pts((40.5, 99.5), (39.0, 96.5), (38.4, 91.5), (39.0, 86.0),
                                        (41.5, 79.0), (46.0, 76.5), (46.5, 82.0), (45.4, 86.4),
                                        (43.8, 91.5), (42.2, 96.0), (40.5, 99.5))
    # lingual contour of the mandible below the incisor: alveolar crest -> tubercle top
    mandible_lingual_ctrl_mm: tuple = _pts((45.4, 86.4), (48.8, 82.6), (53.2, 80.0), (58.0, 79.0))
    # below the tubercle: -> menton -> lower border, running back
    mandible_lower_ctrl_mm: tuple = _pts((58.0, 62.0), (56.8, 56.0), (53.5, 49.5), (46.0, 45.5),
                                         (58.0, 44.2), (72.0, 44.4), (86.0, 45.6))
    # labial (outer) contour of the symphysis: menton -> lower incisor labial alveolus
    mandible_labial_ctrl_mm: tuple = _pts((46.0, 45.5), (39.5, 48.5), (35.8, 57.0), (35.0, 67.0),
                                          (36.5, 76.5), (39.0, 84.0))
    maxilla_ctrl_mm: tuple = _pts((93.0, 119.5), (80.0, 121.5), (65.0, 123.5), (52.0, 126.0),
                                  (48.0, 127.0), (45.0, 125.0), (41.0, 121.0), (37.5, 115.0))
    upper_lip_ctrl_mm: tuple = _pts((35.5, 121.0), (29.5, 121.5), (25.0, 116.5), (22.8, 110.0),
                                    (24.0, 104.5), (27.5, 101.6), (31.5, 102.0), (35.0, 104.0),
                                    (36.4, 108.0))
    lower_lip_ctrl_mm: tuple = _pts((38.8, 93.0), (35.0, 97.5), (31.0, 100.4), (27.5, 101.0),
                                    (24.2, 98.0), (23.0, 92.0), (25.5, 86.0), (30.5, 81.5),
                                    (32.5, 77.5), (31.0, 70.0))
    hyoid_ctrl_mm: tuple = _pts((87.0, 53.0), (88.6, 56.2), (94.0, 57.4), (100.0, 57.4),
                                (105.0, 55.8), (103.6, 54.0), (97.5, 53.6), (95.0, 50.6),
                                (91.0, 49.0), (88.0, 50.0), (87.0, 53.0))
    styloid_ctrl_mm: tuple = _pts((148.0, 143.0), (144.5, 134.5), (140.0, 125.0))
    # spline resolution for contours that are only drawn (points per control segment)
    samples_per_segment: int = 8
    # spline resolution for the contours the mesh and the palate are built on
    fine_samples_per_segment: int = 32

    def as_dict(self) -> dict:
        d = asdict(self)
        return {k: _to_lists(v) for k, v in d.items()}


def _to_lists(v):
    if isinstance(v, (tuple, list)):
        return [_to_lists(x) for x in v]
    return v
