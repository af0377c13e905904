"""Sensitivity of the paper's claims to the tongue's mass and damping (no plotting).

The loops, slides and release directions depend on the inertia and the Rayleigh damping
(docs/model.md, Mass and damping).  :func:`mass_damping_sensitivity` runs the nine V1-[k]-V2
sequences for every combination of ``inertia_width_mm`` (the mass: area × width × density) and
``rayleigh_alpha_per_s`` (α of C = αM + βK), all nine of one combination in one
:func:`tongue_ti.simulate_batch`, and measures

* the claims that need only those runs (:data:`CLAIM_GROUPS`, through
  :func:`tongue_ti.paper.claims` with the combination's model);
* per sequence: node 3's forward slide during closure, closure onset and release, node 3's
  loop orientation and the peak speed of a tracked node.

:class:`SensitivityResult` gives the verdict table (one row per claim id, one column per
combination, and whether the verdict is the same in all of them) and the slide table, as rows
or as HTML.  A combination whose runs fail is recorded with the failure's message; the sweep
goes on.  The shipped default (:class:`tongue_ti.model.ModelParams`) is marked.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from ..paper import experiments as paper
from ..paper.claims import Claim

__all__ = ["WIDTHS_MM", "ALPHAS_PER_S", "QUICK_WIDTHS_MM", "QUICK_ALPHAS_PER_S",
           "CLAIM_GROUPS", "SLIDE_SEQUENCES", "Combination", "SequenceMeasure",
           "CombinationResult", "SensitivityResult", "sequence_measure", "peak_speed_mm_s",
           "mass_damping_sensitivity"]

# the ranges (docs/model.md, Mass and damping): widths 25–45 mm ≈ 71–129 g around the chosen
# 35 mm (100 g); α around the damping rule's 55 1/s: 37 (SPEECHart's nodal friction,
# 36.75; the rule's own threshold is 47.5), 55 (the default) and 110 1/s (twice it)
WIDTHS_MM = (25.0, 35.0, 45.0)
ALPHAS_PER_S = (37.0, 55.0, 110.0)
QUICK_WIDTHS_MM = (25.0, 35.0)
QUICK_ALPHAS_PER_S = (37.0, 55.0)
# the claim groups of paper.claims that need only VCV runs with the palate
CLAIM_GROUPS = ("vcv_loops", "ika", "slide_by_v1", "release", "fig11", "contact", "forces",
                "mesh")
SLIDE_SEQUENCES = ("aka", "uku", "iki", "ika")  # the columns of the slide table


@dataclass(frozen=True)
class Combination:
    """One (inertia width, Rayleigh α) point.

    Attributes
    ----------
    inertia_width_mm : float
        ``ModelParams.inertia_width_mm`` (mm).
    rayleigh_alpha_per_s : float
        ``ModelParams.rayleigh_alpha_per_s`` (1/s).
    mass_g : float
        The tongue's total mass with that width (g).
    default : bool
        True for the shipped :class:`tongue_ti.model.ModelParams` values.
    """

    inertia_width_mm: float
    rayleigh_alpha_per_s: float
    mass_g: float
    default: bool = False

    @property
    def label(self) -> str:
        """A short label: "35 mm (100 g), α 55/s (default)"."""
        return (f"{self.inertia_width_mm:g} mm ({self.mass_g:.0f} g), "
                f"α {self.rayleigh_alpha_per_s:g}/s" + (" (default)" if self.default else ""))


@dataclass(frozen=True)
class SequenceMeasure:
    """The measures of one sequence of one combination (:func:`sequence_measure`).

    Attributes
    ----------
    sequence : str
        The sequence.
    ok : bool
        False when the run failed: ``error`` says why and every measure is NaN or empty.
    error : str
        The failure's message.
    node3_forward_slide_mm : float
        Node 3's forward slide during the closure (mm; NaN without closure).
    closure_onset_ms, closure_release_ms : float
        The closure (ms; NaN without closure).
    node3_loop : str
        Node 3's loop orientation.
    peak_speed_mm_s : float
        :func:`peak_speed_mm_s` (mm/s).
    trusted : bool
        :attr:`tongue_ti.engine.results.SimulationResult.ok`: finished, no folded element, every
        Newton step converged.
    warnings : tuple of str
        The reasons otherwise (:meth:`tongue_ti.engine.results.SimulationResult.quality_warnings`).
    """

    sequence: str
    ok: bool
    error: str = ""
    node3_forward_slide_mm: float = float("nan")
    closure_onset_ms: float = float("nan")
    closure_release_ms: float = float("nan")
    node3_loop: str = ""
    peak_speed_mm_s: float = float("nan")
    trusted: bool = False
    warnings: tuple = ()


@dataclass
class CombinationResult:
    """The claims and per-sequence measures of one :class:`Combination`.

    Attributes
    ----------
    combination : Combination
        The point.
    claims : list of tongue_ti.paper.claims.Claim
        The claims of the chosen groups.
    measures : dict
        {sequence: SequenceMeasure}.
    seconds : float
        Wall time (s).
    error : str
        Non-empty when the combination could not be measured at all (its claims are then
        empty).
    """

    combination: Combination
    claims: list = field(default_factory=list)
    measures: dict = field(default_factory=dict)
    seconds: float = 0.0
    error: str = ""

    @property
    def failed_sequences(self) -> list:
        """The sequences whose run failed."""
        return [s for s, m in self.measures.items() if not m.ok]

    def claim(self, claim_id):
        """One claim of this combination.

        Parameters
        ----------
        claim_id : str
            The claim's id.

        Returns
        -------
        tongue_ti.paper.claims.Claim or None
        """
        return next((c for c in self.claims if c.id == claim_id), None)


def peak_speed_mm_s(result) -> float:
    """The largest speed of a tracked node over a run, the speed Figure 10's kinematics table
    reports.

    Parameters
    ----------
    result : SimulationResult
        The run.

    Returns
    -------
    float
        The maximum of :meth:`tongue_ti.engine.results.SimulationResult.tracked_speed_mm_s`
        (mm/s; central differences of the records, 1 ms apart); NaN for fewer than two
        records.
    """
    if len(result.time_s) < 2:
        return float("nan")
    return float(np.max(result.tracked_speed_mm_s()))


def sequence_measure(sequence, result) -> SequenceMeasure:
    """The measures of one run.

    Parameters
    ----------
    sequence : str
        The sequence.
    result : SimulationResult, BaseException or None
        The run, or the exception of a failed one.

    Returns
    -------
    SequenceMeasure
    """
    if isinstance(result, BaseException) or result is None:
        msg = "no result" if result is None else str(result) or type(result).__name__
        return SequenceMeasure(sequence, ok=False, error=msg)
    s = result.summary()
    return SequenceMeasure(
        sequence, ok=True, node3_forward_slide_mm=float(s["forward_slide_mm"][paper.NODE3]),
        closure_onset_ms=float(s["closure_onset_ms"]),
        closure_release_ms=float(s["closure_release_ms"]),
        node3_loop=s["loop_orientation"][paper.NODE3], peak_speed_mm_s=peak_speed_mm_s(result),
        trusted=bool(result.ok), warnings=tuple(result.quality_warnings()))


def _cell_status(c) -> str:
    return "not-measured" if c is None else c.status


@dataclass
class SensitivityResult:
    """Everything :func:`mass_damping_sensitivity` measured.

    Attributes
    ----------
    widths_mm : tuple of float
        The inertia widths (mm).
    alphas_per_s : tuple of float
        The Rayleigh α values (1/s).
    quick : bool
        Measured in quick mode.
    sequences : tuple of str
        The sequences run.
    combinations : list of CombinationResult
        One per (width, α), widths outer, α inner.
    seconds : float
        Wall time of the whole sweep (s).
    """

    widths_mm: tuple
    alphas_per_s: tuple
    quick: bool
    sequences: tuple
    combinations: list
    seconds: float = 0.0

    @property
    def default_index(self):
        """Index in ``combinations`` of the shipped default, or None when the grid misses it."""
        return next((k for k, c in enumerate(self.combinations) if c.combination.default), None)

    def claim_ids(self) -> list:
        """Every claim id measured, in the order of first appearance."""
        ids = []
        for c in self.combinations:
            for cl in c.claims:
                if cl.id not in ids:
                    ids.append(cl.id)
        return ids

    # -- tables -----------------------------------------------------------------------------
    def verdict_table(self) -> list:
        """The verdicts, one row per claim id.

        Returns
        -------
        list of dict
            ``{"id", "section", "statement", "cells": [Claim or None per combination],
            "verdicts": [status per combination], "robust": True / False / None}``.  ``robust``
            True: the same measured verdict (holds or fails) in every combination; None: measured
            in none; False otherwise (the verdict changes, or a combination did not measure it).
        """
        rows = []
        for cid in self.claim_ids():
            cells = [c.claim(cid) for c in self.combinations]
            first = next(cl for cl in cells if cl is not None)
            verdicts = [_cell_status(cl) for cl in cells]
            if all(v == "not-measured" for v in verdicts):
                robust = None
            else:
                robust = len(set(verdicts)) == 1
            rows.append({"id": cid, "section": first.section, "statement": first.paper_statement,
                         "cells": cells, "verdicts": verdicts, "robust": robust})
        return rows

    def slide_sequences(self, sequences=None) -> tuple:
        """The sequences of the slide table.

        Parameters
        ----------
        sequences : sequence of str, optional
            Returned as given; by default those of :data:`SLIDE_SEQUENCES` that were run (all run
            sequences when none of them was).

        Returns
        -------
        tuple of str
        """
        if sequences is None:
            sequences = [s for s in SLIDE_SEQUENCES if s in self.sequences] or self.sequences
        return tuple(sequences)

    def slide_table(self, sequences=None) -> list:
        """The slides, one row per combination.

        Parameters
        ----------
        sequences : sequence of str, optional
            The columns (default :meth:`slide_sequences`).

        Returns
        -------
        list of dict
            ``{"combination", "default", "inertia_width_mm", "mass_g", "rayleigh_alpha_per_s",
            "slides_mm": {sequence: node 3 forward slide (mm)}, "peak_speed_mm_s": {sequence:
            mm/s}, "failed": {sequence: message}, "untrusted": {sequence: its quality warnings},
            "error"}``; NaN for a failed run or no closure.
        """
        rows = []
        sequences = self.slide_sequences(sequences)
        for c in self.combinations:
            cb = c.combination
            ms = {s: c.measures.get(s) for s in sequences}
            rows.append({
                "combination": cb.label, "default": cb.default,
                "inertia_width_mm": cb.inertia_width_mm, "mass_g": cb.mass_g,
                "rayleigh_alpha_per_s": cb.rayleigh_alpha_per_s,
                "slides_mm": {s: (m.node3_forward_slide_mm if m else float("nan"))
                              for s, m in ms.items()},
                "peak_speed_mm_s": {s: (m.peak_speed_mm_s if m else float("nan"))
                                    for s, m in ms.items()},
                "failed": {s: (m.error if m else "not run") for s, m in ms.items()
                           if m is None or not m.ok},
                "untrusted": {s: "; ".join(m.warnings) for s, m in ms.items()
                              if m is not None and m.ok and not m.trusted},
                "error": c.error})
        return rows

    def slide_grid_mm(self, sequence) -> np.ndarray:
        """One sequence's slides over the grid.

        Parameters
        ----------
        sequence : str
            The sequence.

        Returns
        -------
        numpy.ndarray
            (len(widths), len(alphas)) node 3's forward slides (mm; NaN: failed or no closure).
        """
        out = np.full((len(self.widths_mm), len(self.alphas_per_s)), np.nan)
        for k, c in enumerate(self.combinations):
            m = c.measures.get(sequence)
            if m is not None:
                out[k // len(self.alphas_per_s), k % len(self.alphas_per_s)] = \
                    m.node3_forward_slide_mm
        return out

    def robust_counts(self) -> dict:
        """{"robust": n, "not robust": n, "never measured": n} over the verdict table's rows."""
        rows = self.verdict_table()
        return {"robust": sum(r["robust"] is True for r in rows),
                "not robust": sum(r["robust"] is False for r in rows),
                "never measured": sum(r["robust"] is None for r in rows)}

    def write_robustness(self, path):
        """Write the verdicts over the grid for the claims page's *fragile* marks
        (:func:`tongue_ti.paper.claims_table.robustness_to_json`,
        ``<claims_dir>/sensitivity.robustness.json``).

        Parameters
        ----------
        path : str or pathlib.Path
            The file.

        Returns
        -------
        pathlib.Path
        """
        from ..paper.claims_table import robustness_to_json

        rows = [{"id": r["id"], "section": r["section"], "paper_statement": r["statement"],
                 "verdicts": r["verdicts"]} for r in self.verdict_table()]
        label = "mass and damping" + (" (quick mode)" if self.quick else "")
        return robustness_to_json("sensitivity", label,
                                  [c.combination.label for c in self.combinations], rows, path)

    # -- HTML (templates/sensitivity_tables.html.j2) ---------------------------------------
    def verdict_html(self) -> str:
        """The verdict table as an HTML fragment (a style block and a table)."""
        from ..templating import render

        header = [dict(label=c.combination.label, default=c.combination.default,
                       width_mm=c.combination.inertia_width_mm, mass_g=c.combination.mass_g,
                       alpha_per_s=c.combination.rayleigh_alpha_per_s)
                  for c in self.combinations]
        rows = []
        for r in self.verdict_table():
            cells = [dict(verdict=v, label=_LABEL[v], default=c.combination.default,
                          tip="" if cl is None else cl.measured
                          + (f" | margin {cl.margin}" if cl.margin else ""),
                          near_edge=cl is not None and cl.near_edge,
                          margin=cl.margin if cl is not None else "")
                     for c, cl, v in zip(self.combinations, r["cells"], r["verdicts"])]
            rows.append(dict(id=r["id"], section=r["section"], statement=r["statement"],
                             cells=cells,
                             robust={True: "yes", False: "no", None: "never measured"}[r["robust"]]))
        return render("sensitivity_tables.html.j2", table="verdicts", header=header, rows=rows)

    def slide_html(self, sequences=None) -> str:
        """The slide table as an HTML fragment: per combination, node 3's forward slide (mm,
        + forward) and the peak tracked-node speed (mm/s) of each sequence.

        Parameters
        ----------
        sequences : sequence of str, optional
            The columns (default :meth:`slide_sequences`).

        Returns
        -------
        str
        """
        from ..templating import render

        sequences = self.slide_sequences(sequences)
        return render("sensitivity_tables.html.j2", table="slides", sequences=sequences,
                      rows=self.slide_table(sequences))


_LABEL = {"holds": "holds", "fails": "fails", "not-measured": "not measured"}


def _combination(width, alpha, base):
    from ..model.params import ModelParams

    d = ModelParams()
    m = base.with_params(inertia_width_mm=float(width), rayleigh_alpha_per_s=float(alpha))
    return m, Combination(float(width), float(alpha), m.mass_g,
                          default=bool(float(width) == d.inertia_width_mm
                                       and float(alpha) == d.rayleigh_alpha_per_s
                                       and base.params.replace(
                                           inertia_width_mm=d.inertia_width_mm,
                                           rayleigh_alpha_per_s=d.rayleigh_alpha_per_s) == d))


def _run_combination(model, combo, quick, sequences, groups, dt_s) -> CombinationResult:
    from ..engine.simulate import RunSpec, simulate_batch

    t0 = time.perf_counter()
    opts = paper.run_options(quick, dt_s=dt_s)
    try:
        out = simulate_batch([RunSpec.from_kwargs(s, model=model, **opts) for s in sequences],
                             on_failure="return")
    except Exception as exc:  # the whole batch failed: every run of it is failed
        msg = f"{type(exc).__name__}: {exc}"
        return CombinationResult(combo, measures={s: SequenceMeasure(s, ok=False, error=msg)
                                                  for s in sequences},
                                 seconds=time.perf_counter() - t0, error=msg)
    measures = {s: sequence_measure(s, r) for s, r in zip(sequences, out)}
    results = {s: r for s, r in zip(sequences, out) if not isinstance(r, BaseException)
               and r is not None}
    try:
        claims = paper.claims(results, groups=groups, model=model)
        error = ""
    except Exception as exc:  # a measure that cannot be taken: recorded, the sweep goes on
        claims, error = [], f"claims: {type(exc).__name__}: {exc}"
    failed = [s for s, m in measures.items() if not m.ok]
    if failed:  # a claim left unmeasured by a failed run says so
        note = "; failed run(s): " + ", ".join(f"[{s}]" for s in failed)
        claims = [replace(c, measured=c.measured + note) if c.holds is None else c
                  for c in claims]
    return CombinationResult(combo, claims=claims, measures=measures,
                             seconds=time.perf_counter() - t0, error=error)


def mass_damping_sensitivity(widths_mm=WIDTHS_MM, alphas_per_s=ALPHAS_PER_S, *, quick=False,
                             sequences=paper.SEQUENCES, groups=CLAIM_GROUPS, model=None,
                             dt_s=None, progress=None) -> SensitivityResult:
    """The claims and slides for every (inertia width, Rayleigh α).

    All sequences of one combination run in one :func:`tongue_ti.simulate_batch`.  A failed
    run (or a failed combination) is recorded with its message, never raised.

    Parameters
    ----------
    widths_mm : sequence of float
        Values of ``ModelParams.inertia_width_mm`` (mm; the mass scales with it).
    alphas_per_s : sequence of float
        Values of ``ModelParams.rayleigh_alpha_per_s`` (1/s).
    quick : bool
        Run with :data:`tongue_ti.paper.QUICK_DT_S`.
    sequences : sequence of str
        The sequences (default the nine V1-[k]-V2).
    groups : sequence of str
        The claim groups (:data:`CLAIM_GROUPS`, those that need only VCV runs with the
        palate).
    model : TongueModel, optional
        The base model (default :meth:`tongue_ti.model.TongueModel.default`); its other
        parameters are kept.
    dt_s : float, optional
        The time step (s; overrides ``quick``'s).
    progress : callable, optional
        Called with each finished :class:`CombinationResult`.

    Returns
    -------
    SensitivityResult

    Raises
    ------
    ValueError
        For an unknown claim group (before anything runs).
    """
    from ..model.params import TongueModel

    base = model or TongueModel.default()
    sequences = tuple(sequences)
    groups = tuple(groups)
    unknown = [g for g in groups if g not in paper.CLAIM_GROUPS]
    if unknown:  # a caller's mistake, not a run's failure: raised before anything runs
        raise ValueError(f"unknown claim group(s) {unknown}; known: {list(paper.CLAIM_GROUPS)}")
    t0 = time.perf_counter()
    out = []
    for w in widths_mm:
        for a in alphas_per_s:
            try:
                m, combo = _combination(w, a, base)
            except (ValueError, TypeError) as exc:  # e.g. a width ≤ 0
                combo = Combination(float(w), float(a), float("nan"))
                msg = f"{type(exc).__name__}: {exc}"
                res = CombinationResult(combo, measures={s: SequenceMeasure(s, ok=False, error=msg)
                                                         for s in sequences}, error=msg)
            else:
                res = _run_combination(m, combo, quick, sequences, groups, dt_s)
            out.append(res)
            if progress is not None:
                progress(res)
    return SensitivityResult(widths_mm=tuple(float(w) for w in widths_mm),
                             alphas_per_s=tuple(float(a) for a in alphas_per_s), quick=bool(quick),
                             sequences=sequences, combinations=out,
                             seconds=time.perf_counter() - t0)
