"""Plotting helpers and the paper's figures (matplotlib, object API: headless-safe).

All coordinates are in mm in the model frame: x grows towards the back of the head (posterior),
y grows upwards; the face is on the left of every figure. Importing this module has no side
effects (no pyplot state, no backend selection).

The figures live beside this module and are re-exported here, so ``figures.figure1_mesh`` and
the rest keep working: :mod:`tongue_ti.figures_draw` (the drawing pieces, colours and views),
:mod:`tongue_ti.figures_postures` (rest mesh, muscles, targets: Figures 1–5),
:mod:`tongue_ti.figures_runs` (trajectories and loops: Figures 6–14, Table I),
:mod:`tongue_ti.figures_studies` (sensitivity, speakers, stability maps) and
:mod:`tongue_ti.figures_animation` (a run as an animation).
"""
from __future__ import annotations

from .figures_animation import (animate_sequence, offline_player_html,  # noqa: F401
                                sequence_animation, sequence_animation_html)
from .figures_draw import (MUSCLE_COLOURS, PALATAL_VIEW, SAGITTAL_VIEW,  # noqa: F401
                           TRACKED_COLOURS, VOCAL_TRACT_STYLE, draw_contour, draw_mesh,
                           draw_vocal_tract, palatal_view, set_sagittal_axes, vcv_view)
from .figures_postures import (figure1_mesh, figure2_muscles, figure3_muscle_actions,  # noqa: F401
                               figure4_vowel_targets, figure5_consonant_targets,
                               figure_shapes, figure_speaker_rest)
from .figures_runs import (V2_STYLES, figure10_node3_all_sequences,  # noqa: F401
                           figure11_closure_vs_target, figure12_13_reversal, figure14_no_palate,
                           figure_timing, figure_vcv_trajectories)
from .figures_studies import (figure_sensitivity, figure_speakers_slides,  # noqa: F401
                              figure_stability_maps)

__all__ = [
    "VOCAL_TRACT_STYLE",
    "set_sagittal_axes",
    "draw_vocal_tract",
    "draw_mesh",
    "draw_contour",
    "figure1_mesh",
    "figure2_muscles",
    "figure_shapes",
    "figure5_consonant_targets",
    "figure_vcv_trajectories",
    "figure11_closure_vs_target",
    "figure_stability_maps",
    "figure3_muscle_actions",
    "figure4_vowel_targets",
    "figure10_node3_all_sequences",
    "figure12_13_reversal",
    "figure14_no_palate",
    "figure_timing",
    "sequence_animation",
    "sequence_animation_html",
    "animate_sequence",
]
