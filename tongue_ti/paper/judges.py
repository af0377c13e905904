"""The paper's claims judged from the experiments' results (docs/model.md, Measured outcomes).

:func:`claims` turns the results of :mod:`tongue_ti.paper`'s experiments into
:class:`tongue_ti.paper.claims.Claim` rows, one group (:data:`CLAIM_GROUPS`) per row of the claims
table in docs/model.md, Measured outcomes; a group whose inputs were not run gives
``holds=None`` with the reason.  Each verdict carries its margin to the threshold and whether it
lies within :data:`EDGE_BAND` of it.  :mod:`tongue_ti.paper` re-exports :func:`claims`,
:func:`target_checks`, :data:`CLAIM_GROUPS` …, so ``paper.claims(...)`` keeps working.

The judges live beside this module, one per claim family, and are re-exported here:
:mod:`tongue_ti.judges_vcv` (the V1-[k]-V2 runs: loops, slides, release, Fig 11),
:mod:`tongue_ti.judges_k_target` (target shifts, Figs 12–13, and the stability maps),
:mod:`tongue_ti.judges_mechanics` (Fig 14, contact, mesh, forces, Fig 3, targets) and
:mod:`tongue_ti.judges_verdicts` (margins and the edge band).
"""
from __future__ import annotations

from .judges_k_target import (LARGE_SHIFT, SENSITIVE_SHARE, SMALL_SHIFT,  # noqa: F401
                              STABLE_SHARE, claims_reversal, claims_stability)
from .judges_mechanics import (claims_contact, claims_fig3, claims_fig14,  # noqa: F401
                               claims_forces, claims_mesh, target_checks)
from .judges_vcv import (claims_fig11, claims_ika, claims_release,  # noqa: F401
                         claims_slide_by_v1, claims_vcv_loops, closure_target_distances_mm)
from .judges_verdicts import EDGE_BAND, margin_of  # noqa: F401

__all__ = ["CLAIM_GROUPS", "EDGE_BAND", "LARGE_SHIFT", "SMALL_SHIFT", "STABLE_SHARE",
           "SENSITIVE_SHARE", "claims", "target_checks",
           "closure_target_distances_mm"]

CLAIM_GROUPS = ("vcv_loops", "ika", "slide_by_v1", "release", "fig11", "fig12", "fig13",
                "fig14", "contact", "forces", "fig3", "targets", "mesh", "stability")


def claims(results: dict | None = None, *, reversal_aka=None, reversal_iki=None,
           palate=None, muscle_actions_=None, vowel_eqs=None, consonant_eqs=None,
           stability_maps=None, groups=None, model=None, suffix="") -> list:
    """The paper's claims (docs/model.md, Measured outcomes) measured from whatever was run.

    ``results`` {sequence: SimulationResult} (VCV runs with palate); ``reversal_aka`` /
    ``reversal_iki`` :class:`ReversalSearch`; ``palate`` :class:`PalateComparison`;
    ``muscle_actions_`` the dict of :func:`muscle_actions`; ``vowel_eqs`` / ``consonant_eqs``
    {name: Equilibrium} for the ``targets`` group; ``stability_maps`` {sequence:
    :class:`tongue_ti.studies.stability.StabilityMap`} for the ``stability`` group (the abstract's and
    §3.3.2's "very stable" / "quite sensitive").
    ``groups`` selects rows (names in
    :data:`CLAIM_GROUPS`; default all): a group whose inputs are missing gives holds=None with
    the reason.  ``suffix`` is appended to every claim id (e.g. the sequence of a per-run
    report)."""
    results = {s: r for s, r in (results or {}).items() if r is not None}
    groups = CLAIM_GROUPS if groups is None else tuple(groups)
    unknown = [g for g in groups if g not in CLAIM_GROUPS]
    if unknown:
        raise ValueError(f"unknown claim group(s) {unknown}; known: {list(CLAIM_GROUPS)}")
    out = []
    for g in groups:
        if g == "vcv_loops":
            out += claims_vcv_loops(results)
        elif g == "ika":
            out += claims_ika(results)
        elif g == "slide_by_v1":
            out += claims_slide_by_v1(results)
        elif g == "release":
            out += claims_release(results)
        elif g == "fig11":
            out += claims_fig11(results, model)
        elif g == "fig12":
            out += claims_reversal(reversal_aka, "fig12", model)
        elif g == "fig13":
            out += claims_reversal(reversal_iki, "fig13", model)
        elif g == "fig14":
            out += claims_fig14(palate)
        elif g == "contact":
            out += claims_contact({s: r for s, r in results.items() if r.palate})
        elif g == "forces":
            out += claims_forces(results, model)
        elif g == "fig3":
            out += claims_fig3(muscle_actions_)
        elif g == "targets":
            out += target_checks(vowel_eqs, consonant_eqs, model)
        elif g == "mesh":
            out += claims_mesh(results, model)
        elif g == "stability":
            out += claims_stability(stability_maps)
    if suffix:
        from dataclasses import replace

        out = [replace(c, id=f"{c.id}_{suffix}") for c in out]
    return out
