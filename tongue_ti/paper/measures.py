"""Measurements of the paper's quantities on simulation results and equilibria (no plotting).

Nothing here runs a simulation: the functions read :class:`tongue_ti.engine.results.SimulationResult`
records and :class:`tongue_ti.engine.simulate.Equilibrium` postures.  The experiments that run them
are in :mod:`tongue_ti.paper`, the claims judged from them in :mod:`tongue_ti.paper.judges`; both
re-export these names (``paper.closing_kinematics`` …).

Conventions: x grows posteriorly, so *forward* is −x; the tracked nodes are numbered 1–4 from
front to back; "node 3" (index 2 of ``tracked_nodes``) is the paper's "second node from the back".
"""
from __future__ import annotations

import numpy as np

from ..model.muscles import MUSCLES

__all__ = [
    "NODE3", "SEQUENCES", "V1_ORDER", "MAIN_MUSCLES", "knots_s", "closing_phase_index",
    "closing_kinematics", "horizontal_direction_mm", "detect_reversal", "constriction_x_mm",
    "palate_gap_series_mm", "palate_crossings", "figure14_instants", "forward_slides_mm",
    "forward_slide_by_v1_mm", "node_measures", "run_measures_table", "solver_stats_table",
    "peak_forces_and_moduli", "MUSCLE_ACTION_CLAIMS",
    "recruited_fraction", "muscle_actions",
]

NODE3 = 2  # index in tracked_nodes of the paper's "second node from the back" (node 3)
V1_ORDER = ("i", "a", "u")  # Figure 10's panels, top to bottom
SEQUENCES = tuple(f"{v1}k{v2}" for v1 in V1_ORDER for v2 in ("i", "a", "u"))
MAIN_MUSCLES = ("GGp", "GGa", "STY", "HG")  # paper §2.2.3


def model_or_default(model=None):
    from ..model.params import TongueModel

    return model or TongueModel.default()


# ============================================================================================
# Closing phase and loop direction (Figures 6-13)
# ============================================================================================
def knots_s(result) -> np.ndarray:
    """The six λ knot times of a result's sequence: V1, V1, k, k, V2, V2 (Table I or the run's
    own timing).

    Parameters
    ----------
    result : SimulationResult
        A V1-[k]-V2 run.

    Returns
    -------
    numpy.ndarray
        (6,) times (s).
    """
    from ..model.control import Timing

    return Timing.from_any((result.config or {}).get("timing_ms")).knots_s()


def closing_phase_index(result):
    """The closing phase: from the end of the V1 hold to closure onset, or to the end of the
    V1 → [k] transition when there is no closure.

    Parameters
    ----------
    result : SimulationResult
        A V1-[k]-V2 run.

    Returns
    -------
    tuple of int
        (start, end) record indices.
    """
    t = np.asarray(result.time_s)
    k = knots_s(result)
    i0 = int(np.searchsorted(t, k[1] - 1e-12))
    idx = result.closure_index
    i1 = idx[0] if idx is not None and idx[0] > i0 else int(np.searchsorted(t, k[2] - 1e-12))
    return i0, min(max(i1, i0 + 1), len(t) - 1)


def closing_kinematics(result, threshold=0.1) -> dict:
    """How the tongue moves to the closure, for a comparison with speech kinematics
    (docs/model.md, Mass and damping).

    Parameters
    ----------
    result : SimulationResult
        A V1-[k]-V2 run.
    threshold : float
        The movement starts at the first record faster than ``threshold`` × the peak speed.

    Returns
    -------
    dict
        Per tracked node ((4,) arrays), over the closing phase (:func:`closing_phase_index`):
        ``peak_speed_mm_s``; ``duration_ms`` from the movement's start to closure onset;
        ``distance_mm``, the straight displacement over that time; and
        ``run_peak_speed_mm_s``, the peak over the whole run.
    """
    i0, i1 = closing_phase_index(result)
    v = result.tracked_speed_mm_s()
    p = result.tracked_path_mm()
    t = np.asarray(result.time_s)
    peak = v[i0: i1 + 1].max(axis=0)
    out = {"peak_speed_mm_s": peak, "duration_ms": np.zeros(4), "distance_mm": np.zeros(4),
           "run_peak_speed_mm_s": v.max(axis=0)}
    for j in range(v.shape[1]):
        start = i0 + int(np.argmax(v[i0: i1 + 1, j] > threshold * peak[j]))
        out["duration_ms"][j] = 1e3 * (t[i1] - t[start])
        out["distance_mm"][j] = float(np.linalg.norm(p[i1, j] - p[start, j]))
    return out


def horizontal_direction_mm(result, node=NODE3, fallback=True):
    """A tracked node's forward movement during the closure.

    Parameters
    ----------
    result : SimulationResult
        A V1-[k]-V2 run.
    node : int
        Index in ``tracked_nodes`` (default node 3).
    fallback : bool
        Without closure, measure over the [k] command hold instead.

    Returns
    -------
    forward_mm : float
        −Δx (mm) from closure onset to release (or over the [k] hold); NaN when neither.
    basis : str
        "closure", "k_hold" or "no closure".
    """
    if result.closure_index is not None:
        return float(result.forward_slide_mm()[node]), "closure"
    if not fallback:
        return float("nan"), "no closure"
    k = knots_s(result)
    t = np.asarray(result.time_s)
    i0, i1 = (min(int(np.searchsorted(t, x - 1e-12)), len(t) - 1) for x in (k[2], k[3]))
    p = result.tracked_path_mm()[:, node]
    return float(-(p[i1, 0] - p[i0, 0])), "k_hold"


def detect_reversal(forward_mm, baseline_sign=None, tol_mm=0.0):
    """The first entry whose direction is opposite to the baseline's.

    Parameters
    ----------
    forward_mm : array_like
        Forward slides (mm); entry 0 is the unshifted baseline.
    baseline_sign : float, optional
        The baseline's direction (default: the sign of entry 0).
    tol_mm : float
        A reversed entry must exceed this in size (mm).

    Returns
    -------
    int or None
        Its index; None when none reverses or the baseline has no direction.
    """
    f = np.asarray(forward_mm, float)
    s0 = np.sign(f[0]) if baseline_sign is None else np.sign(baseline_sign)
    if not np.isfinite(s0) or s0 == 0:
        return None
    for i in range(1, len(f)):
        if np.isfinite(f[i]) and np.sign(f[i]) == -s0 and abs(f[i]) > tol_mm:
            return i
    return None


def constriction_x_mm(nodes_mm, model=None):
    """Where a (virtual) target shape constricts.

    Parameters
    ----------
    nodes_mm : array_like
        (N, 2) node positions (mm).
    model : TongueModel, optional
        The tongue (default: the shipped one).

    Returns
    -------
    float
        x (mm) of the dorsal node furthest beyond (or closest under) the palatal contour; of
        the highest dorsal node where no node lies under the palate.
    """
    from ..model.mesh import dorsal_contour
    from ..model.vocal_tract import palate_gap_mm

    model = model_or_default(model)
    gap = palate_gap_mm(nodes_mm, model.mesh, model.vocal_tract)
    d = dorsal_contour(nodes_mm, model.mesh)
    if np.isfinite(gap).any():
        return float(d[int(np.nanargmin(gap)), 0])
    return float(d[int(np.argmax(d[:, 1])), 0])


# ============================================================================================
# Figure 14: crossings of the palate line
# ============================================================================================
def palate_gap_series_mm(path_mm, palate_mm):
    """The vertical gap from a node's path up to the palate.

    Parameters
    ----------
    path_mm : array_like
        (T, 2) positions (mm).
    palate_mm : array_like
        (P, 2) the palatal polyline (mm).

    Returns
    -------
    numpy.ndarray
        (T,) gaps (mm): positive below the palate, negative beyond it, NaN where the palate
        does not span the node's x.
    """
    from ..model.curves import curve_y_above

    poly = np.asarray(palate_mm, float)
    return np.array([curve_y_above(poly, x, y) for x, y in np.asarray(path_mm, float)])


def palate_crossings(gap_mm):
    """Where a gap series crosses the palate line.

    Parameters
    ----------
    gap_mm : array_like
        (T,) gaps (:func:`palate_gap_series_mm`).

    Returns
    -------
    upward, downward : numpy.ndarray
        Record indices k of the crossings: upward where gap[k-1] > 0 >= gap[k] (the node
        passes up through the palate line), downward where gap[k-1] <= 0 < gap[k]; NaN
        samples break a crossing.
    """
    g = np.asarray(gap_mm, float)
    a, b = g[:-1], g[1:]
    ok = np.isfinite(a) & np.isfinite(b)
    up = np.nonzero(ok & (a > 0) & (b <= 0))[0] + 1
    down = np.nonzero(ok & (a <= 0) & (b > 0))[0] + 1
    return up, down


def figure14_instants(result_no_palate, palate_mm):
    """The instants of Figure 14 in a run without palate.

    Parameters
    ----------
    result_no_palate : SimulationResult
        The run.
    palate_mm : array_like
        (P, 2) the palatal polyline (mm).

    Returns
    -------
    dict
        Record indices, None where not found: ``node3_up`` node 3 passes upward through the
        palate line; ``node2_up`` node 2 does (the first time at or after ``node3_up`` when
        that exists); ``node3_down`` the record just before node 3 passes downward again.
    """
    p = result_no_palate.tracked_path_mm()
    g3 = palate_gap_series_mm(p[:, 2], palate_mm)
    g2 = palate_gap_series_mm(p[:, 1], palate_mm)
    up3, down3 = palate_crossings(g3)
    up2, _ = palate_crossings(g2)
    i3 = int(up3[0]) if len(up3) else None
    cand2 = up2 if i3 is None else up2[up2 >= i3]
    if not len(cand2) and len(up2):
        cand2 = up2
    i2 = int(cand2[0]) if len(cand2) else None
    later = down3 if i3 is None else down3[down3 > i3]
    d3 = int(later[0]) - 1 if len(later) else None
    return {"node3_up": i3, "node2_up": i2, "node3_down": d3}


# ============================================================================================
# Slides, forces, muscle actions
# ============================================================================================
def forward_slides_mm(results: dict, node=NODE3) -> dict:
    """One tracked node's slide in several runs.

    Parameters
    ----------
    results : dict
        {sequence: SimulationResult}.
    node : int
        Index in ``tracked_nodes`` (default node 3).

    Returns
    -------
    dict
        {sequence: the forward (−x) slide (mm) from closure onset to release,
        :meth:`tongue_ti.engine.results.SimulationResult.forward_slide_mm`}; NaN without closure.
    """
    return {s: float(r.forward_slide_mm()[node]) for s, r in results.items()}


def forward_slide_by_v1_mm(results: dict, node=NODE3) -> dict:
    """The mean slide by first vowel.

    Parameters
    ----------
    results : dict
        {sequence: SimulationResult}.
    node : int
        Index in ``tracked_nodes`` (default node 3).

    Returns
    -------
    dict
        {V1: mean forward slide (mm) over the sequences starting with V1}; NaN where none
        closed.
    """
    amp = forward_slides_mm(results, node)
    out = {}
    for v1 in V1_ORDER:
        vals = [a for s, a in amp.items() if s[0] == v1 and np.isfinite(a)]
        if any(s[0] == v1 for s in amp):
            out[v1] = float(np.mean(vals)) if vals else float("nan")
    return out


def node_measures(results: dict, node=NODE3) -> dict:
    """One tracked node's measures in several runs, as the claims page's slide table reads them.

    Parameters
    ----------
    results : dict
        {sequence: SimulationResult}.
    node : int
        Index in ``tracked_nodes`` (default node 3).

    Returns
    -------
    dict
        {sequence: {"forward_slide_mm", "slide_path_length_mm", "signed_loop_area_mm2",
        "loop_orientation"}} (the claims page's *slide*, *path length* and *loop area*).
    """
    out = {}
    for s, r in results.items():
        if r is None:
            continue
        out[s] = {"forward_slide_mm": float(r.forward_slide_mm()[node]),
                  "slide_path_length_mm": float(r.slide_path_length_mm()[node]),
                  "signed_loop_area_mm2": float(r.signed_loop_area_mm2()[node]),
                  "loop_orientation": r.loop_orientation()[node]}
    return out


def _mm(v, signed=True, nd=2):
    return "—" if not np.isfinite(v) else (f"{v:+.{nd}f}" if signed else f"{v:.{nd}f}")


def run_measures_table(result):
    """A run's measures per tracked node, for a table (``templating.html_table``).

    Parameters
    ----------
    result : SimulationResult

    Returns
    -------
    header : list of str
    rows : list of list of str
        Node 1–4: the slide (mm, + forward), the slide's (dx, dy) (mm, x + backward), the path
        length (mm), the loop area (mm², + counter-clockwise) and orientation, the first move
        after release (dx, dy mm).
    """
    fw, d, path = result.forward_slide_mm(), result.slide_mm(), result.slide_path_length_mm()
    area, orient = result.signed_loop_area_mm2(), result.loop_orientation()
    first = result.first_move_after_release_mm()
    header = ["node", "slide (mm, + forward)", "slide dx, dy (mm; x + backward)",
              "path length (mm)", "loop area (mm², + ccw)", "loop", "first move after release "
              "dx, dy (mm)"]
    rows = []
    for j in range(len(fw)):
        rows.append([f"node {j + 1}", _mm(fw[j]), f"{_mm(d[j, 0])}, {_mm(d[j, 1])}",
                     _mm(path[j], signed=False), _mm(area[j], nd=1), orient[j],
                     f"{_mm(first[j, 0])}, {_mm(first[j, 1])}"])
    return header, rows


_STATS = (("steps", "time steps", "{:d}"), ("newton_iterations", "Newton iterations", "{:d}"),
          ("cg_iterations", "CG iterations", "{:d}"), ("factorizations", "factorizations", "{:d}"),
          ("line_search_backtracks", "line-search backtracks", "{:d}"),
          ("split_steps", "split steps", "{:d}"), ("unconverged_steps", "unconverged steps", "{:d}"),
          ("worst_cg_residual", "worst CG residual", "{:.1e}"),
          ("worst_jacobian_ratio", "smallest det J / rest", "{:.3f}"))


def solver_stats_table(result):
    """The run's solver statistics as (header, rows) for a table: what each count is and its
    value (``result.stats``); a count the run did not record is left out."""
    rows = []
    for key, label, fmt in _STATS:
        v = (result.stats or {}).get(key)
        if v is None:
            continue
        try:
            text = fmt.format(int(v) if "d" in fmt else float(v))
        except (TypeError, ValueError):
            text = str(v)
        rows.append([label, text])
    t = (result.stats or {}).get("worst_jacobian_time_s")
    if t is not None and (result.stats or {}).get("worst_jacobian_element") is not None \
            and rows and rows[-1][0] == "smallest det J / rest":
        rows[-1][1] += f" (element {result.stats['worst_jacobian_element']}, {1e3 * float(t):.0f} ms)"
    return ["solver", "value"], rows


def peak_forces_and_moduli(result, model=None) -> dict:
    """Each muscle's peak force and the stiffness of its tissue then.

    Parameters
    ----------
    result : SimulationResult
        A run.
    model : TongueModel, optional
        Its tongue (default: the shipped one).

    Returns
    -------
    dict
        {muscle: (peak force (N), mean Young's modulus of its elements at that instant (Pa))}.
    """
    model = model_or_default(model)
    out = {}
    for k, m in enumerate(MUSCLES):
        j = int(np.argmax(result.muscle_force_n[:, k]))
        el = np.asarray(model.muscles.elements[m], int)
        E = float(result.youngs_modulus_pa[j, el].mean()) if len(el) else float("nan")
        out[m] = (float(result.muscle_force_n[j, k]), E)
    return out


# what §2.1.1 says each muscle does alone, as signs of measured displacements (mm):
# key -> list of (descriptor, sign) ; descriptors computed by muscle_actions()
MUSCLE_ACTION_CLAIMS = {
    "GGp": ("forward and upward movement of the tongue body",
            [("body_dx", -1), ("dorsum_dy", +1)]),
    "GGa": ("pulls the anterior portion of the tongue downward", [("front_dorsum_dy", -1)]),
    "STY": ("raises and retracts the tongue, bunching the dorsum in the velar region",
            [("body_dx", +1), ("velar_dorsum_dy", +1)]),
    "HG": ("retracts and lowers the tongue body", [("body_dx", +1), ("dorsum_dy", -1)]),
    "SL": ("shortens the tongue and bends its blade upwards", [("tip_dx", +1), ("tip_dy", +1)]),
    "IL": ("depresses the tip", [("tip_dy", -1)]),
    "VERT": ("depresses the tongue and flattens its surface", [("dorsum_dy", -1)]),
}


def recruited_fraction(equilibrium, muscle, model=None) -> float:
    """How far a muscle is recruited in a single-muscle equilibrium.

    Parameters
    ----------
    equilibrium : Equilibrium
        A settled posture.
    muscle : str
        The muscle's short name.
    model : TongueModel, optional
        Its tongue (default: the shipped one).

    Returns
    -------
    float
        λ / rest λ of ``muscle``.
    """
    model = model_or_default(model)
    k = MUSCLES.index(muscle)
    return float(np.asarray(equilibrium.lambda_mm)[k] / model.muscles.rest_lambda_mm()[k])


def muscle_actions(equilibria_by_muscle: dict, model=None, tol_mm=0.2, votes=None) -> dict:
    """Figure 3: what each muscle does alone, against §2.1.1's statements.

    Parameters
    ----------
    equilibria_by_muscle : dict
        {muscle: Equilibrium, or the exception of a failed settle}
        (:func:`tongue_ti.paper.single_muscle_equilibria_safe`).
    model : TongueModel, optional
        Their tongue (default: the shipped one).
    tol_mm : float
        A descriptor's sign holds when it exceeds this (mm).
    votes : dict, optional
        {muscle: {fraction: Equilibrium or exception}}
        (:func:`tongue_ti.paper.single_muscle_votes`): the same test at several commands,
        judged by majority.

    Returns
    -------
    dict
        {muscle: {descriptor: mm, …, "holds": bool or None, "statement": str, …}}.  The
        descriptors are displacements from rest (mm): ``body_dx`` the mean x of all free
        nodes, ``dorsum_dy`` the mean y of the dorsal nodes, ``front_dorsum_dy`` that of the
        front third of the dorsum, ``velar_dorsum_dy`` the largest rise of a dorsal node
        behind the PNS, ``tip_dx`` and ``tip_dy`` of the tip column.  A failed settle gives
        holds=None.
    """
    model = model_or_default(model)
    out = {}
    for m, (statement, signs) in MUSCLE_ACTION_CLAIMS.items():
        eq = equilibria_by_muscle.get(m)
        if eq is None or isinstance(eq, BaseException):
            out[m] = {"statement": statement, "holds": None,
                      "reason": f"no equilibrium ({eq!r})"}
            continue
        desc = _action_descriptors(eq.nodes_mm, model)
        ok = all(np.isfinite(desc[d]) and s * desc[d] > tol_mm for d, s in signs)
        out[m] = {**desc, "statement": statement, "holds": bool(ok), "signs": signs,
                  "fraction": recruited_fraction(eq, m, model)}
        if votes is not None and votes.get(m):
            out[m].update(_action_vote(votes[m], signs, tol_mm, model))
    return out


def _action_descriptors(nodes_mm, model) -> dict:
    mesh = model.mesh
    X0 = mesh.nodes
    free = np.setdiff1d(np.arange(mesh.n_nodes), mesh.fixed_nodes)
    dors = np.asarray(mesh.dorsal_nodes)  # column 0 (back) .. 16 (tip)
    front = dors[-6:]
    pns_x = float(model.vocal_tract.hard_palate[-1, 0])
    velar = dors[X0[dors, 0] > pns_x]
    tip = mesh.column_nodes(mesh.n_columns - 1)
    dX = np.asarray(nodes_mm) - X0
    return {"body_dx": float(dX[free, 0].mean()), "dorsum_dy": float(dX[dors, 1].mean()),
            "front_dorsum_dy": float(dX[front, 1].mean()),
            "velar_dorsum_dy": float(dX[velar, 1].max()) if len(velar) else float("nan"),
            "tip_dx": float(dX[tip, 0].mean()), "tip_dy": float(dX[tip, 1].mean())}


def _action_vote(by_fraction: dict, signs, tol_mm, model) -> dict:
    """The sign test at each command of {fraction: Equilibrium|exception}: the verdict is the
    majority of the commands that settled (None on a tie), its margin the median of their
    smallest signed distances to the ±tol_mm thresholds."""
    margins = {}
    for f, eq in sorted(by_fraction.items()):
        if isinstance(eq, BaseException):
            margins[f] = None
            continue
        d = _action_descriptors(eq.nodes_mm, model)
        margins[f] = min(s * d[k] - tol_mm for k, s in signs)
    settled = [v for v in margins.values() if v is not None and np.isfinite(v)]
    n_hold = sum(v > 0 for v in settled)
    n_fail = len(settled) - n_hold
    holds = None if n_hold == n_fail else n_hold > n_fail
    return {"vote_margins_mm": margins, "vote_holds": holds,
            "vote_median_mm": float(np.median(settled)) if settled else float("nan"),
            "vote_unanimous": bool(settled) and (n_hold == 0 or n_fail == 0)
            and len(settled) == len(margins)}
