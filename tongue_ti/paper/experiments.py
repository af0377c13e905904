"""The paper's experiments and claims, computed from simulations (no plotting).

Everything here *measures*: the functions run simulations through :func:`tongue_ti.engine.simulate`
/ :func:`tongue_ti.simulate_batch` / :func:`tongue_ti.engine.simulate.equilibria` and return data; the
notebooks plot it with :mod:`tongue_ti.reports.figures` and write :func:`claims` to the report.

Experiments (Perrier et al.):

* :func:`vcv` — one V1-[k]-V2 sequence (Figures 6–9);
* :func:`nine_sequences` — all nine V1-[k]-V2 in one batch (Figure 10, §3.3.1.3);
* :func:`loop_reversal_search` — shift the [k] target along the GGp/STY balance until node 3's
  closure-phase direction reverses (Figures 12–13, §3.3.2);
* :func:`palate_comparison` — [aka] with and without palate and the Figure 14 instants (§3.4);
* :func:`muscle_actions` — Figure 3 descriptors of each muscle's action alone (§2.1.1).

:func:`claims` turns those results into :class:`tongue_ti.paper.claims.Claim` rows, one group per row
of the claims table in docs/model.md, Measured outcomes; a group whose inputs were not run gives
``holds=None`` with the reason.

This module runs the experiments; the measurements they make (:mod:`tongue_ti.paper.measures`), the
claim judges (:mod:`tongue_ti.paper.judges`) and the target shifts (:mod:`tongue_ti.model.control`) live in
their own modules and are re-exported here, so every name of ``__all__`` below (``paper.claims``,
``paper.closing_kinematics`` …) keeps its place.

Conventions: x grows posteriorly, so *forward* is −x; the tracked nodes are numbered 1–4 from
front to back; "node 3" (index 2 of ``tracked_nodes``) is the paper's "second node from the back".
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..model.control import max_shift_mm, shifted_target  # noqa: F401  (re-exported)
from .judges import CLAIM_GROUPS, claims  # noqa: F401  (re-exported)
from .judges_k_target import LARGE_SHIFT, SMALL_SHIFT  # noqa: F401
from .judges_mechanics import claims_forces, target_checks  # noqa: F401
from .judges_vcv import closure_target_distances_mm, sequence_comparison  # noqa: F401
from .judges_verdicts import EDGE_BAND, margin_of  # noqa: F401
from .measures import (MAIN_MUSCLES, MUSCLE_ACTION_CLAIMS, NODE3, SEQUENCES,  # noqa: F401
                       V1_ORDER, model_or_default, closing_kinematics, closing_phase_index,
                       constriction_x_mm, detect_reversal, figure14_instants,
                       horizontal_direction_mm, knots_s, muscle_actions,
                       palate_crossings, palate_gap_series_mm, peak_forces_and_moduli,
                       recruited_fraction, forward_slide_by_v1_mm, forward_slides_mm,
                       node_measures, run_measures_table, solver_stats_table)
from ..model.muscles import MUSCLES

__all__ = [
    "QUICK_DT_S", "NODE3", "SEQUENCES", "V1_ORDER", "MAIN_MUSCLES",
    "run_options", "options_text", "vcv", "nine_sequences", "knots_s", "closing_phase_index",
    "closing_kinematics", "horizontal_direction_mm", "detect_reversal", "shifted_target", "max_shift_mm",
    "constriction_x_mm", "ReversalSearch", "loop_reversal_search",
    "palate_gap_series_mm", "palate_crossings", "figure14_instants", "PalateComparison",
    "palate_comparison", "forward_slides_mm", "forward_slide_by_v1_mm", "node_measures",
    "run_measures_table", "solver_stats_table",
    "single_muscle_equilibria_safe", "single_muscle_votes", "FIG3_VOTE_FRACTIONS",
    "recruited_fraction", "muscle_actions", "peak_forces_and_moduli",
    "closure_target_distances_mm", "sequence_comparison", "target_checks", "virtual_targets", "CLAIM_GROUPS", "claims",
]

QUICK_DT_S = 1e-3  # quick mode (notebook tests): twice the default step


def run_options(quick=False, **kw) -> dict:
    """Keyword arguments for :func:`tongue_ti.engine.simulate` in quick or full mode.

    Parameters
    ----------
    quick : bool
        Quick mode (the notebooks' tests): ``dt_s = QUICK_DT_S``.
    **kw
        Further arguments; they win (a ``dt_s`` of None is dropped).

    Returns
    -------
    dict
    """
    opts = {"dt_s": QUICK_DT_S} if quick else {}
    opts.update({k: v for k, v in kw.items() if not (k == "dt_s" and v is None)})
    return opts


# ============================================================================================
# VCV runs
# ============================================================================================
def options_text(opts: dict) -> str:
    """:func:`run_options`' result as a page shows it: "defaults" or "dt 1 ms, …"."""
    if not opts:
        return "defaults"
    parts = []
    for k, v in opts.items():
        if k == "dt_s":
            parts.append(f"dt {1e3 * float(v):g} ms" + (" (quick mode)" if v == QUICK_DT_S else ""))
        else:
            parts.append(f"{k} = {v}")
    return ", ".join(parts)


def vcv(sequence, *, quick=False, **kw):
    """One V1-[k]-V2 simulation (Figures 6–9).

    Parameters
    ----------
    sequence : str
        "aka", "iki", ….
    quick : bool
        Quick mode (:func:`run_options`).
    **kw
        Passed on to :func:`tongue_ti.engine.simulate`.

    Returns
    -------
    SimulationResult
    """
    from ..engine.simulate import simulate

    return simulate(sequence, **run_options(quick, **kw))


def nine_sequences(*, quick=False, sequences=SEQUENCES, **kw) -> dict:
    """Several V1-[k]-V2 sequences in one :func:`tongue_ti.simulate_batch` (Figure 10, §3.3.1.3).

    Parameters
    ----------
    quick : bool
        Quick mode (:func:`run_options`).
    sequences : sequence of str
        The sequences (default the nine of Figure 10, :data:`SEQUENCES`).
    **kw
        Passed on to each run.

    Returns
    -------
    dict
        {sequence: SimulationResult, or None for a run that failed}, in the order given.
    """
    opts = run_options(quick, **kw)
    results = _safe_batch([dict(sequence=s, **opts) for s in sequences])
    return dict(zip(sequences, results))


def _first_contact_x_mm(result):
    idx = result.closure_index
    if idx is None:
        return float("nan")
    # the first record of the closure with real contact (its onset record may be a graze)
    pen = result.penetration_mm[idx[0]: idx[1] + 1]
    j = idx[0] + int(np.argmax((pen > 0).any(axis=1)))
    return float(result.nodes_mm[j, int(np.argmax(result.penetration_mm[j])), 0])


def _safe_batch(specs):
    """simulate_batch in one launch; a run that fails (SimulationDiverged) is None."""
    from ..engine.simulate import SimulationDiverged, simulate_batch

    out = simulate_batch(specs, on_failure="return")
    return [None if isinstance(r, SimulationDiverged) else r for r in out]


def virtual_targets(names=("k_back", "k_front"), *, model=None) -> dict:
    """The [k] targets' postures without palate (their virtual equilibria, §3.1.3).

    Parameters
    ----------
    names : sequence of str
        The targets (default k_back, k_front).
    model : TongueModel, optional
        The tongue (default: the shipped one).

    Returns
    -------
    dict
        {name: Equilibrium, or None when its settle fails}.
    """
    from ..model.control import load_targets

    table = load_targets()
    return {n: _safe_equilibrium(table[n], model_or_default(model)) for n in names}


def _safe_equilibrium(lam, model):
    """The no-palate equilibrium of λ, or None when the settle fails."""
    from ..engine.simulate import SimulationDiverged, equilibria

    try:
        return equilibria([lam], palate=False, model=model)[0]
    except SimulationDiverged:
        return None


@dataclass
class ReversalSearch:
    """The result of :func:`loop_reversal_search` (Figures 12–13).

    Attributes
    ----------
    sequence, direction, target_name : str
        The sequence, the shift's direction ("backward" or "forward") and the [k] target
        shifted.
    shifts_mm : numpy.ndarray
        The λ shifts simulated (mm per muscle; 0 first).
    forward_mm : numpy.ndarray
        Node 3's forward movement during the closure for each (mm).
    basis : list of str
        Per run, "closure" or "k_hold" (:func:`horizontal_direction_mm`), or "failed".
    original_lambda_mm : numpy.ndarray
        (7,) the unshifted target (mm).
    boundary_index : int or None
        The first reversing shift; None when none reverses within the range.
    boundary_shift_mm : float
        Its shift (mm; NaN without one).
    boundary_lambda_mm : numpy.ndarray or None
        (7,) its [k] target (mm).
    constriction_x_mm, boundary_constriction_x_mm : float
        x (mm) of the no-palate constriction of the original and of the boundary target.
    constriction_shift_mm : float
        Their difference (mm; + backward).
    pns_x_mm : float
        x of the posterior nasal spine, the end of the hard palate (mm).
    results : list
        Every run (SimulationResult or None), in the order of ``shifts_mm``.
    target_nodes : tuple
        (original, boundary) no-palate equilibrium node positions, (N, 2) mm or None.
    """

    sequence: str
    direction: str
    target_name: str
    shifts_mm: np.ndarray
    forward_mm: np.ndarray
    basis: list
    original_lambda_mm: np.ndarray
    boundary_index: int | None
    boundary_shift_mm: float
    boundary_lambda_mm: np.ndarray | None
    constriction_x_mm: float
    boundary_constriction_x_mm: float
    constriction_shift_mm: float
    pns_x_mm: float
    results: list = field(repr=False, default_factory=list)
    target_nodes: tuple = field(repr=False, default=(None, None))

    @property
    def found(self) -> bool:
        """Whether a shift reversed the movement."""
        return self.boundary_index is not None

    @property
    def baseline(self):
        """The unshifted run."""
        return self.results[0]

    @property
    def boundary(self):
        """The first reversing run, or None."""
        return self.results[self.boundary_index] if self.found else None

    @property
    def lambda_shift_mm(self) -> np.ndarray:
        """(7,) boundary λ minus original λ (mm; NaN without a boundary)."""
        if not self.found:
            return np.full(len(MUSCLES), np.nan)
        return self.boundary_lambda_mm - self.original_lambda_mm

    def relative_lambda_change(self, rest_lambda_mm) -> float:
        """The largest relative λ change at the boundary.

        Parameters
        ----------
        rest_lambda_mm : array_like
            (7,) rest λ (mm).

        Returns
        -------
        float
            The largest absolute Δλ / rest λ over the muscles (NaN without a boundary).
        """
        return float(np.nanmax(np.abs(self.lambda_shift_mm) / np.asarray(rest_lambda_mm)))

    def outcome_text(self, rest_lambda_mm) -> str:
        """The search's outcome in one plain paragraph: the boundary it found, or that no shift
        in the λ range reverses node 3 (then there is no boundary target, and no boundary
        number is given).

        Parameters
        ----------
        rest_lambda_mm : array_like
            (7,) rest λ (mm), for the relative change.

        Returns
        -------
        str
        """
        rest = np.asarray(rest_lambda_mm, float)
        f0 = float(self.forward_mm[0])
        ran = [k for k, r in enumerate(self.results) if r is not None]
        n_failed = len(self.results) - len(ran)
        cx0 = (f"the original target's constriction lies at x = {self.constriction_x_mm:.1f} mm"
               if np.isfinite(self.constriction_x_mm) else
               "the original target's constriction could not be located")
        pns = f"the PNS (end of the hard palate) at x = {self.pns_x_mm:.1f} mm"
        failed = f" {n_failed} shifted run(s) failed." if n_failed else ""
        if self.found:
            k = self.boundary_index
            cxb = self.boundary_constriction_x_mm
            where = (f"its constriction at x = {cxb:.1f} mm, "
                     f"{'behind' if cxb > self.pns_x_mm else 'in front of'} {pns} ({cx0})"
                     if np.isfinite(cxb) else f"its constriction could not be located ({cx0})")
            return (f"[{self.sequence}]: a {self.direction} shift of λ by "
                    f"{self.boundary_shift_mm:.2f} mm per muscle (GGp "
                    f"{self.lambda_shift_mm[MUSCLES.index('GGp')]:+.2f}, STY "
                    f"{self.lambda_shift_mm[MUSCLES.index('STY')]:+.2f} mm; "
                    f"{100 * self.relative_lambda_change(rest):.0f} % of rest λ) reverses node 3's "
                    f"slide, {f0:+.2f} → {float(self.forward_mm[k]):+.2f} mm: the boundary target, "
                    f"{where}.{failed}")
        top = float(max(self.shifts_mm[k] for k in ran))
        j = max(ran, key=lambda k: self.shifts_mm[k])
        # the largest relative λ change of that shift (GGp and STY move by it)
        rel = 100 * top / min(rest[MUSCLES.index("GGp")], rest[MUSCLES.index("STY")])
        return (f"[{self.sequence}]: no {self.direction} shift within the λ range (up to {top:.2f} "
                f"mm per muscle, {rel:.0f} % of rest λ) reverses node 3's slide "
                f"({f0:+.2f} mm unshifted, {float(self.forward_mm[j]):+.2f} mm at the largest "
                f"shift that ran): there is no boundary target; {cx0}, {pns}.{failed}")

    def table(self) -> list:
        """The runs for display.

        Returns
        -------
        list of tuple
            (shift (mm), forward movement (mm), basis, node 3's loop orientation or "failed"),
            one per run.
        """
        rows = []
        for s, f, b, r in zip(self.shifts_mm, self.forward_mm, self.basis, self.results):
            rows.append((float(s), float(f), b,
                         "failed" if r is None else r.loop_orientation()[NODE3]))
        return rows


def loop_reversal_search(sequence="aka", direction=None, n=8, quick=False, *, max_shift=None,
                         refine=None, model=None, **kw) -> ReversalSearch:
    """Figures 12–13: the smallest shift of the [k] target along the GGp/STY balance that
    reverses node 3's horizontal direction during the closure.

    Parameters
    ----------
    sequence : str
        The sequence ("aka").
    direction : {"backward", "forward"}, optional
        "backward" is more STY, less GGp (λ_STY − s, λ_GGp + s).  By default the direction
        that can reverse the model's own movement: backward when the unshifted run's node 3
        moves forward during the closure (Figure 12's case), forward when it moves backward
        (Figure 13's), and the paper's choice for its V1 (backward for [a], [u]; forward for
        [i]) when the unshifted run has no horizontal direction.
    n : int
        Shifts evenly spaced up to ``max_shift``, run in one batch with the unshifted
        baseline (at most 4 in quick mode).
    quick : bool
        Quick mode: ``dt_s = QUICK_DT_S``, no refinement by default.
    max_shift : float, optional
        The largest shift (mm; default what the λ range allows, at most 12 mm).
    refine : int, optional
        Bisection steps that narrow the boundary (default 2, 0 when ``quick``).
    model : TongueModel, optional
        The tongue (default: the shipped one).
    **kw
        Passed on to each run (``targets``, ``k_target``, ``dt_s`` …).

    Returns
    -------
    ReversalSearch

    Raises
    ------
    RuntimeError
        When the unshifted run fails.
    """
    from ..model.control import load_targets, parse_sequence

    model = model_or_default(model)
    seq = parse_sequence(sequence, kw.pop("k_target", None))
    auto = direction is None
    if auto:  # decided below from the unshifted run
        direction = "forward" if seq.v1 == "i" else "backward"
    if quick:
        n = min(n, 4)
    refine = (0 if quick else 2) if refine is None else int(refine)
    opts = run_options(quick, **kw)
    base_targets = dict(opts.pop("targets", None) or {})
    table = load_targets()
    table.update({k: np.asarray(v, float) for k, v in base_targets.items()})
    lam0 = np.asarray(table[seq.consonant_target], float)
    rest = model.muscles.rest_lambda_mm()
    top = max_shift_mm(lam0, rest, direction)
    top = min(top, 12.0) if max_shift is None else min(float(max_shift), top)
    shifts = np.concatenate([[0.0], np.linspace(0.0, top, n + 1)[1:]])

    def run(svals):
        specs = []
        for s in svals:
            t = dict(base_targets)
            t[seq.consonant_target] = shifted_target(lam0, s, direction)
            specs.append(dict(sequence=sequence, targets=t, k_target=seq.consonant_target,
                              model=model, **opts))
        return _safe_batch(specs)

    if auto:
        baseline = run([0.0])[0]
        if baseline is None:
            raise RuntimeError(f"loop_reversal_search: the unshifted [{seq.text}] run failed")
        f0 = horizontal_direction_mm(baseline)[0]
        if np.isfinite(f0) and f0 != 0:
            direction = "backward" if f0 > 0 else "forward"
        top = max_shift_mm(lam0, rest, direction)
        top = min(top, 12.0) if max_shift is None else min(float(max_shift), top)
        shifts = np.concatenate([[0.0], np.linspace(0.0, top, n + 1)[1:]])
        results = [baseline] + run(shifts[1:])
    else:
        results = run(shifts)
    if results[0] is None:
        raise RuntimeError(f"loop_reversal_search: the unshifted [{seq.text}] run failed")
    dirs = [horizontal_direction_mm(r) if r is not None else (float("nan"), "failed")
            for r in results]
    fwd = [d[0] for d in dirs]
    basis = [d[1] for d in dirs]
    i = detect_reversal(fwd)
    shifts = list(shifts)
    if i is not None and refine > 0:
        lo, hi = shifts[i - 1], shifts[i]
        s0 = np.sign(fwd[0])
        for _ in range(refine):
            mid = 0.5 * (lo + hi)
            r = run([mid])[0]
            f, b = horizontal_direction_mm(r) if r is not None else (float("nan"), "failed")
            shifts.append(mid)
            fwd.append(f)
            basis.append(b)
            results.append(r)
            if np.isfinite(f) and np.sign(f) == -s0:
                hi = mid
            else:
                lo = mid
        order = np.argsort(shifts, kind="stable")
        shifts = [shifts[j] for j in order]
        fwd = [fwd[j] for j in order]
        basis = [basis[j] for j in order]
        results = [results[j] for j in order]
        i = detect_reversal(fwd)
    shifts = np.asarray(shifts)
    eq0 = _safe_equilibrium(lam0, model)
    cx0 = constriction_x_mm(eq0.nodes_mm, model) if eq0 is not None else float("nan")
    if i is not None:
        lam_b = shifted_target(lam0, shifts[i], direction)
        eqb = _safe_equilibrium(lam_b, model)
        if eqb is not None:
            cxb = constriction_x_mm(eqb.nodes_mm, model)
        else:  # the no-palate settle failed: the first contacting node of the boundary run
            cxb = _first_contact_x_mm(results[i])
        bshift = float(shifts[i])
    else:
        lam_b, eqb, cxb, bshift = None, None, float("nan"), float("nan")
    nodes = (None if eq0 is None else eq0.nodes_mm, None if eqb is None else eqb.nodes_mm)
    pns = float(model.vocal_tract.hard_palate[-1, 0])
    return ReversalSearch(sequence=seq.text, direction=direction,
                          target_name=seq.consonant_target, shifts_mm=shifts,
                          forward_mm=np.asarray(fwd, float), basis=basis,
                          original_lambda_mm=lam0, boundary_index=i, boundary_shift_mm=bshift,
                          boundary_lambda_mm=lam_b, constriction_x_mm=cx0,
                          boundary_constriction_x_mm=cxb, constriction_shift_mm=cxb - cx0,
                          pns_x_mm=pns, results=results, target_nodes=nodes)


# ============================================================================================
# Figure 14: with and without palate
# ============================================================================================
@dataclass
class PalateComparison:
    """A sequence with and without palate (Figure 14): :func:`palate_comparison`'s result.

    Attributes
    ----------
    sequence : str
        The sequence.
    with_palate, without_palate : SimulationResult
        The two runs.
    instants : dict
        Record indices of :func:`figure14_instants` in the run without palate.
    target_nodes : numpy.ndarray
        (N, 2) the [k] target's no-palate equilibrium (mm).
    first_contact_index : int or None
        Closure onset of the run with palate (record index).
    max_gap_before_mm, max_gap_after_mm : float
        The largest distance between the two runs' tracked nodes before and after first
        contact (mm).
    target_distance_mm : float
        RMS distance of the no-palate dorsum at the end of the [k] hold to the virtual
        target's dorsum (mm).
    loop_area_mm2 : tuple of float
        Node 3's signed loop area (mm²), with and without palate.
    """

    sequence: str
    with_palate: object
    without_palate: object
    instants: dict
    target_nodes: np.ndarray
    first_contact_index: int | None
    max_gap_before_mm: float
    max_gap_after_mm: float
    target_distance_mm: float
    loop_area_mm2: tuple

    def instant_times_ms(self) -> dict:
        """The Figure 14 instants as times.

        Returns
        -------
        dict
            {instant: time (ms) in the run without palate, or None}.
        """
        t = self.without_palate.time_s
        return {k: (None if v is None else 1e3 * float(t[v])) for k, v in self.instants.items()}


def palate_comparison(sequence="aka", *, quick=False, model=None, **kw) -> PalateComparison:
    """Figure 14: the same commands with and without palate.

    Parameters
    ----------
    sequence : str
        The sequence ("aka").
    quick : bool
        Quick mode (:func:`run_options`).
    model : TongueModel, optional
        The tongue (default: the shipped one).
    **kw
        Passed on to both runs.

    Returns
    -------
    PalateComparison
        The instants, the separation of the two runs before and after first contact and how
        close the run without palate gets to the virtual target.
    """
    from ..model.control import parse_sequence
    from ..model.mesh import dorsal_contour
    from ..engine.simulate import equilibrium, simulate_batch

    model = model_or_default(model)
    opts = run_options(quick, **kw)
    with_p, without_p = simulate_batch([dict(sequence=sequence, palate=True, model=model, **opts),
                                        dict(sequence=sequence, palate=False, model=model, **opts)])
    seq = parse_sequence(sequence, opts.get("k_target"))
    tgt = equilibrium(seq.consonant_target, palate=False, model=model,
                      targets=opts.get("targets"))
    instants = figure14_instants(without_p, model.vocal_tract.palate)
    idx = with_p.closure_index
    n = min(len(with_p.time_s), len(without_p.time_s))
    d = np.linalg.norm(with_p.tracked_path_mm()[:n] - without_p.tracked_path_mm()[:n], axis=2)
    d = d.max(axis=1)
    if idx is not None:
        before = float(d[: max(1, idx[0])].max())
        after = float(d[idx[0]:].max())
    else:
        before, after = float(d.max()), float("nan")
    k = knots_s(without_p)
    j = min(int(np.searchsorted(without_p.time_s, k[3] - 1e-12)), len(without_p.time_s) - 1)
    dors_run = dorsal_contour(without_p.nodes_mm[j], model.mesh)
    dors_tgt = dorsal_contour(tgt.nodes_mm, model.mesh)
    dist = float(np.sqrt(np.mean(np.sum((dors_run - dors_tgt) ** 2, axis=1))))
    areas = (float(with_p.signed_loop_area_mm2()[NODE3]),
             float(without_p.signed_loop_area_mm2()[NODE3]))
    return PalateComparison(sequence=seq.text, with_palate=with_p, without_palate=without_p,
                            instants=instants, target_nodes=tgt.nodes_mm,
                            first_contact_index=None if idx is None else int(idx[0]),
                            max_gap_before_mm=before, max_gap_after_mm=after,
                            target_distance_mm=dist, loop_area_mm2=areas)


# ============================================================================================
# Figure 3: each muscle alone
# ============================================================================================
# Figure 3's verdicts are votes over three command strengths fixed in advance: the settle of a
# single muscle near its strongest commands can depend on the CPU's last bits (IL alone at
# 0.85 × rest settles on one machine and diverges on another, and 0.86 never settles), so a
# verdict read from one command alone could flip between machines.
FIG3_VOTE_FRACTIONS = (0.85, 0.88, 0.91)


def _unsettled_as_failure(eq, muscle, fraction):
    """A settle that ran out of time above the equilibrium tolerance is not a posture."""
    from ..engine.simulate import EQUILIBRIUM_TOL_MM_S, SimulationDiverged

    if isinstance(eq, BaseException) or eq.residual_speed_mm_s < EQUILIBRIUM_TOL_MM_S:
        return eq
    return SimulationDiverged(
        f"{muscle} alone at λ = {fraction:.2f} × rest did not settle: nodes still move at "
        f"{eq.residual_speed_mm_s:.3g} mm/s after {eq.settle_time_s:.2f} s (tolerance "
        f"{EQUILIBRIUM_TOL_MM_S} mm/s)")


def single_muscle_equilibria_safe(fraction=0.85, *, model=None,
                                  weaker=(0.88, 0.91, 0.94, 0.97)) -> dict:
    """Each muscle alone, settled without palate (Figure 3), retried weaker where a settle fails.

    :func:`tongue_ti.engine.simulate.single_muscle_equilibria`, but a muscle whose settle fails
    (diverges, or does not settle in time) is settled again at the ``weaker`` fractions of its
    rest λ (those above ``fraction``, in order) and the first that settles is kept.  Whether IL
    alone at 0.85 × rest settles depends on the machine (research/model_research.md S13, S14);
    :func:`muscle_actions` reports the fraction each muscle used.

    Parameters
    ----------
    fraction : float
        The command: the muscle's λ as a fraction of its rest λ (the others silent).
    model : TongueModel, optional
        The tongue (default: the shipped one).
    weaker : sequence of float
        The fractions to retry at.

    Returns
    -------
    dict
        {muscle: Equilibrium, or the last exception when every fraction failed}.
    """
    from ..model.control import SILENT_FRACTION
    from ..engine.simulate import equilibria, single_muscle_equilibria

    model = model_or_default(model)
    out = single_muscle_equilibria(fraction, model=model)
    out = {m: _unsettled_as_failure(eq, m, fraction) for m, eq in out.items()}
    rest = model.muscles.rest_lambda_mm()
    for k, m in enumerate(MUSCLES):
        for f in [f for f in weaker if f > fraction]:
            if not isinstance(out[m], BaseException):
                break
            lam = rest * SILENT_FRACTION
            lam[k] = rest[k] * f
            out[m] = _unsettled_as_failure(
                equilibria([lam], palate=False, model=model, names=[m],
                           raise_on_failure=False)[0], m, f)
    return out


def single_muscle_votes(fractions=FIG3_VOTE_FRACTIONS, *, model=None) -> dict:
    """Each muscle alone at several commands, settled in one batch (Figure 3's votes).

    Parameters
    ----------
    fractions : sequence of float
        The commands, as fractions of the muscle's rest λ (the others silent).
    model : TongueModel, optional
        The tongue (default: the shipped one).

    Returns
    -------
    dict
        {muscle: {fraction: Equilibrium, or the exception of a settle that failed or did not
        settle}}.
    """
    from ..model.control import SILENT_FRACTION
    from ..engine.simulate import equilibria

    model = model_or_default(model)
    rest = model.muscles.rest_lambda_mm()
    lams, keys = [], []
    for k, m in enumerate(MUSCLES):
        for f in fractions:
            lam = rest * SILENT_FRACTION
            lam[k] = rest[k] * f
            lams.append(lam)
            keys.append((m, f))
    eqs = equilibria(lams, palate=False, model=model, names=[m for m, _ in keys],
                     raise_on_failure=False)
    out = {m: {} for m in MUSCLES}
    for (m, f), eq in zip(keys, eqs):
        out[m][f] = _unsettled_as_failure(eq, m, f)
    return out
