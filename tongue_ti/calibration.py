"""Target calibration: search the λ of a target's recruited muscles for a requested shape.

The paper found its targets by trial and error (§3.1.3).  Here the procedure is code anyone can
rerun: for each target, the muscles the paper says it recruits get λ on a grid of fractions of
their rest λ, every other muscle is kept silent (λ = ``SILENT_FRACTION`` × rest, above any length
it reaches), all grid points settle in one batch, and the point whose dorsal nodes come closest
to the requested positions wins; a finer grid around it refines the answer.  Vowels settle with
the palate, consonant targets without it (they are virtual).

The [k] targets are chosen, as the paper chose them (§3.1.3), for "the location and the size of
the contact region along the palate": both are virtual (their equilibrium without the palate lies
at least 3 mm beyond it); with the palate, k_back's posture touches it with at least two adjacent
dorsal nodes, one within 5 mm of the junction of the hard palate and the velum; k_front's highest
point is higher and more anterior than k_back's and its contact region reaches further forward.
They recruit STY and GGp on a grid and "a little" IL (a fixed 0.95 × rest λ), and among the
candidates that meet every criterion the one that asks the least force of its strongest muscle
wins (economy of effort).

Only postures are goals.  No outcome of a V1-[k]-V2 run (slide, loop direction or area, release
motion) is a calibration goal or a criterion for choosing between candidates: those are what the
model predicts.

Run ``python -m tongue_ti.calibration [names...]`` to recompute ``data/targets.json`` (all
targets, or only the named ones).
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass

import numpy as np

from .control import SILENT_FRACTION
from .muscles import MUSCLES


@dataclass(frozen=True)
class ShapeGoal:
    """Requested equilibrium positions (mm) of dorsal nodes, given by mesh column."""

    target: str
    recruits: tuple  # muscles whose λ is searched
    goals: dict  # column -> (x, y) requested position of that column's dorsal node
    palate: bool
    grid: tuple = (0.70, 0.76, 0.82, 0.88, 0.94)  # λ / rest λ of each recruited muscle
    fixed: dict = None  # muscle -> fixed fraction of rest λ (e.g. a little IL)
    description: str = ""
    # vowels sit below the palate: candidates whose equilibrium comes closer to it than this
    # (vertical gap of any dorsal node, mm) are rejected; None = no such constraint
    min_gap_mm: float = None
    # consonant targets are virtual: candidates whose deepest dorsal node (smallest vertical gap)
    # is not at least this far beyond the palate (gap <= max_gap_mm, mm) are rejected; None = no
    # such constraint
    max_gap_mm: float = None
    # the paper's relative placement of targets (§3.3.1, "the virtual target position of [k] is
    # located anterior to the vowel targets" for [a] and [u]; for [i] the [k] target is
    # "slightly posterior"): candidates whose tongue body (the area centroid of the outline,
    # geometry.tongue_centroid_mm) lies in front of (posterior_to) or behind (anterior_to) that
    # of the named target's equilibrium (x grows backwards) are rejected; that target is
    # calibrated first.  (Until issue 15 every tracked node was compared: the k_back of 3 mm
    # beyond the palate raises tracked node 2 against the velum, 5 mm behind rest, where only a
    # near-maximal HG puts an [a], docs/model_research.md S17)
    posterior_to: str = None
    anterior_to: str = None
    # the paper's main muscles work at 0.5–1.5 N in speech (§2.2.3): candidates whose equilibrium
    # asks more of any muscle than this (N) are rejected; None = no such constraint
    max_force_n: float = None
    # contact criteria, checked on each candidate's equilibrium WITH the palate (a virtual
    # target's posture when the palate stops it): at least ``contact_nodes`` adjacent dorsal nodes
    # touch it (p > 0), one of them within ``junction_mm`` of the junction of hard palate and
    # velum (PNS); with ``front_of``, the contact region's front edge lies further forward than
    # that target's and the highest point of the equilibrium without the palate is higher and more
    # anterior than that target's (§3.1.3).  None = no such criterion
    contact_nodes: int = None
    junction_mm: float = None
    front_of: str = None
    # "goals": the candidate closest to ``goals`` wins; "least_force": the one whose strongest
    # muscle pulls least (goals unused); "deepest": the one reaching furthest beyond the palate
    # (a virtual target's fallback when no candidate meets every criterion, calibrate_targets);
    # either way only candidates meeting every (remaining) criterion
    select: str = "goals"

    def __post_init__(self):
        if self.posterior_to and self.anterior_to:
            raise ValueError(f"goal {self.target!r}: give posterior_to or anterior_to, not both")
        if self.select not in ("goals", "least_force", "deepest"):
            raise ValueError(f"goal {self.target!r}: select={self.select!r}, allowed 'goals', "
                             "'least_force', 'deepest'")
        if self.front_of and self.reference and self.front_of != self.reference:
            raise ValueError(f"goal {self.target!r}: front_of and the placement reference must "
                             "name the same target")

    @property
    def reference(self):
        return self.posterior_to or self.anterior_to or self.front_of

    @property
    def needs_palate_posture(self):
        return self.contact_nodes is not None or self.junction_mm is not None or bool(self.front_of)


# Requested shapes: docs/model.md, Targets and control, after the paper's Figures 4-5 (palate
# at y ≈ 119 mm at x 75, 117 mm at the PNS, x = 93; velum down to the uvula at (116, 102)).
# The vowels must stay at
# least 1–1.5 mm below the palate (they are not closures); [a] is low and back (its dorsum behind
# the rest position, the root towards the pharynx) and [u] high and back, so that both lie
# behind the [k] targets, as in the paper's Figures 4–5; the [k] targets lie 3–4 mm beyond the
# palate, the front one more anterior, and candidates less than 1 mm beyond it are rejected.
K_GRID = tuple(round(0.40 + 0.05 * i, 2) for i in range(11))  # 0.40, 0.45, …, 0.90
# the [k] targets are virtual: their equilibrium without palate reaches at least 3 mm beyond it
# (issue 15; the paper's virtual targets "cannot be reached because [they are] beyond the surface
# of the palate"); the 1 mm of earlier versions left the [k] a one-node touch of the hard palate
K_MAX_GAP_MM = -3.0
# at least two adjacent dorsal nodes in contact, for k_back one within 5 mm of the PNS
K_CONTACT_NODES = 2
K_JUNCTION_MM = 5.0
# a [k] target may ask up to the force at which its muscles' elements saturate (F_sat of GGp and
# STY, 2.8 N; beyond it they are at E_max, a maximal contraction).  The paper's 0.5–1.5 N for
# speech is measured in the VCVs (claims), not imposed here: no candidate 3 mm beyond the palate
# with a two-node velo-palatal contact keeps STY under 1.8 N (docs/model_research.md S17)
K_MAX_FORCE_N = 2.8
# muscles held at a fixed fraction of rest λ in the [k] targets: the paper's "a little IL"
# (0.02–0.08 N at the [k] equilibria; 0.65 × rest gave 0.2–0.4 N and folded no element, but
# lowered the dorsum, docs/model_research.md S17)
K_FIXED = {"IL": 0.95}
# [u] needs little force (its equilibrium holds with a few hundredths of a newton): a finer grid
# near rest
U_GRID = (0.82, 0.85, 0.88, 0.91, 0.94, 0.97)
A_GRID = (0.70, 0.78, 0.86, 0.94, 1.02)
# no target may ask more of a muscle at equilibrium than the paper's speech forces (§2.2.3,
# 0.5–1.5 N): with the concave stiffening law the best-cost k_front needed GGp 2.65 N (S13)
MAX_FORCE_N = 1.5
# the [k] targets come first: the vowels' placement is checked against them
DEFAULT_GOALS = (
    ShapeGoal("k_back", ("STY", "GGp"), {}, palate=False, grid=K_GRID, max_gap_mm=K_MAX_GAP_MM,
              fixed=K_FIXED, max_force_n=K_MAX_FORCE_N, contact_nodes=K_CONTACT_NODES,
              junction_mm=K_JUNCTION_MM, select="least_force",
              description="back [k]: virtual, a velo-palatal closure of two or more dorsal nodes"),
    ShapeGoal("k_front", ("STY", "GGp"), {}, palate=False, grid=K_GRID, max_gap_mm=K_MAX_GAP_MM,
              fixed=K_FIXED, max_force_n=K_MAX_FORCE_N, contact_nodes=K_CONTACT_NODES,
              front_of="k_back", select="least_force",
              description="front [k]: virtual, higher and more anterior than k_back, its contact "
                          "region further forward"),
    ShapeGoal("i", ("GGp", "STY"), {10: (70.0, 116.5), 12: (58.0, 112.0), 7: (95.0, 104.0)},
              palate=True, min_gap_mm=1.0, anterior_to="k_front", max_force_n=MAX_FORCE_N,
              description="[i]: high and front, close under the hard palate, in front of k_front"),
    ShapeGoal("a", ("HG", "GGa"), {8: (99.0, 103.0), 3: (114.0, 78.0)}, palate=True,
              min_gap_mm=1.5, grid=A_GRID, posterior_to="k_back",
              max_force_n=MAX_FORCE_N,
              description="[a]: low and back, the root pushed towards the pharynx, behind k_back"),
    ShapeGoal("u", ("STY", "GGp"), {7: (105.0, 108.0), 10: (80.0, 106.0)}, palate=True,
              min_gap_mm=1.5, grid=U_GRID, max_force_n=MAX_FORCE_N,
              description="[u]: high and back, under the velum (not placed behind k_back: no [u] "
                          "1.5 mm below the palate lies behind it, docs/model_research.md S17)"),
)


def _stored_mm(lam_mm, rest_mm, digits=4):
    """λ rounded to ``digits`` decimals for the targets file, kept inside the allowed range
    (``LAMBDA_RANGE_OF_REST`` × rest λ): a grid point on the range's edge (0.40 × rest) must not
    round out of it."""
    import math

    from .control import LAMBDA_RANGE_OF_REST

    q = 10.0 ** digits
    lo, hi = (float(rest_mm) * f for f in LAMBDA_RANGE_OF_REST)
    v = round(float(lam_mm), digits)
    if v < lo:
        v = math.ceil(lo * q) / q
    elif v > hi:
        v = math.floor(hi * q) / q
    return v


def _lambda_for(rest, fractions: dict):
    lam = rest * SILENT_FRACTION
    for m, f in fractions.items():
        lam[MUSCLES.index(m)] = rest[MUSCLES.index(m)] * f
    return lam


def _cost(nodes, mesh, goals):
    c = 0.0
    for col, xy in goals.items():
        c += float(np.sum((nodes[mesh.node_id(col, 12)] - np.asarray(xy)) ** 2))
    return c


def velopalatal_junction_mm(vocal_tract):
    """The junction of the hard palate and the velum (PNS), (x, y) mm."""
    return np.asarray(vocal_tract.hard_palate[-1], float)


def contact_region(nodes_mm, penetration_mm, model):
    """The dorsal contact of one posture with the palate.

    ``penetration_mm``: per mesh node (221,) or per dorsal node (17,).  Returns a dict:
    ``columns`` the dorsal columns in contact (p > 0, back to front), ``run`` the longest run of
    adjacent ones, ``front_x_mm`` the x of its most anterior node (None without contact),
    ``junction_mm`` the distance of the nearest contact node to the hard palate–velum junction.
    """
    dorsal = np.asarray(model.mesh.dorsal_nodes)
    pen = np.asarray(penetration_mm, float)
    pen = pen[dorsal] if len(pen) != len(dorsal) else pen
    cols = [int(c) for c in np.flatnonzero(pen > 0)]
    runs, cur = [], []
    for c in cols:
        cur = cur + [c] if cur and c == cur[-1] + 1 else [c]
        runs.append(cur)
    run = max(runs, key=len) if runs else []
    xy = np.asarray(nodes_mm, float)[dorsal[cols]] if cols else np.zeros((0, 2))
    pns = velopalatal_junction_mm(model.vocal_tract)
    return {"columns": cols, "run": run,
            "front_x_mm": float(xy[:, 0].min()) if cols else None,
            "junction_mm": float(np.linalg.norm(xy - pns, axis=1).min()) if cols else None}


def highest_dorsal_point_mm(nodes_mm, model):
    """(x, y) of the highest dorsal node of a posture."""
    d = np.asarray(nodes_mm, float)[np.asarray(model.mesh.dorsal_nodes)]
    return d[int(np.argmax(d[:, 1]))]


def _meets_contact(goal, region, virtual_nodes, model, reference):
    if goal.contact_nodes is not None and len(region["run"]) < goal.contact_nodes:
        return False
    if goal.junction_mm is not None and (region["junction_mm"] is None
                                         or region["junction_mm"] > goal.junction_mm):
        return False
    if goal.front_of:
        ref_region, ref_virtual = reference["contact"], reference["virtual"]
        if region["front_x_mm"] is None or ref_region["front_x_mm"] is None \
                or region["front_x_mm"] >= ref_region["front_x_mm"]:
            return False
        hx, hy = highest_dorsal_point_mm(virtual_nodes, model)
        rx, ry = highest_dorsal_point_mm(ref_virtual, model)
        if not (hy > ry and hx < rx):
            return False
    return True


def _settle(model, lams, palate):
    from .engine import Simulator

    sim = Simulator(model, batch=len(lams), palate=palate)
    sim.settle(lams, dt_s=1e-3, tol_mm_s=0.1, max_time_s=1.5, raise_on_failure=False)
    return sim


def evaluate(goal: ShapeGoal, fractions_list, model, reference_nodes=None, reference=None):
    """Settle every candidate (list of {muscle: fraction}) in one batch; returns costs
    (inf where the run failed or a criterion is not met) and the settled nodes.
    ``reference_nodes`` (221, 2): the equilibrium of ``goal.reference`` (needed when it is set;
    for ``front_of``, its equilibrium without the palate); ``reference``: for ``front_of`` a dict
    with that target's ``"virtual"`` nodes and its ``"contact"`` (:func:`contact_region` of its
    posture with the palate)."""
    from .geometry import palate_gap_mm, worst_jacobian_ratio

    rest = model.muscles.rest_lambda_mm()
    lams = np.array([_lambda_for(rest, {**(goal.fixed or {}), **f}) for f in fractions_list])
    sim = _settle(model, lams, goal.palate)
    x = sim.state.x.copy()
    force = np.asarray(sim.state.mforce).copy()
    ok = sim.state.code == 0
    gaps = None
    if goal.min_gap_mm is not None or goal.max_gap_mm is not None or goal.select == "deepest":
        gaps = np.array([np.nanmin(palate_gap_mm(x[b], model.mesh, model.vocal_tract))
                         for b in range(len(lams))])
        if goal.min_gap_mm is not None:
            ok &= gaps >= goal.min_gap_mm
        if goal.max_gap_mm is not None:
            ok &= gaps <= goal.max_gap_mm
    if goal.reference is not None:
        if reference_nodes is None:
            raise ValueError(f"goal {goal.target!r} is placed relative to {goal.reference!r}: "
                             "pass reference_nodes (that target's equilibrium)")
        if goal.posterior_to or goal.anterior_to:
            from .geometry import tongue_centroid_mm

            ref_x = tongue_centroid_mm(reference_nodes, model.mesh)[0]
            dx = np.array([tongue_centroid_mm(x[b], model.mesh)[0] - ref_x
                           for b in range(len(lams))])
            ok &= dx >= 0.0 if goal.posterior_to else dx <= 0.0
    if goal.max_force_n is not None:
        ok &= force.max(axis=1) <= goal.max_force_n
    # a candidate that folds an element is not a posture (docs/model_research.md S9-S10)
    ok &= np.array([worst_jacobian_ratio(x[b], model.mesh)["ratio"] > 0 for b in range(len(lams))])
    if goal.needs_palate_posture and ok.any():
        if goal.front_of and reference is None:
            reference = {"virtual": reference_nodes, "contact": None}
        todo = np.flatnonzero(ok)
        psim = _settle(model, lams[todo], True)
        for j, b in enumerate(todo):
            xp = psim.state.x[j]
            good = (psim.state.code[j] == 0
                    and worst_jacobian_ratio(xp, model.mesh)["ratio"] > 0)
            if good:
                region = contact_region(xp, psim.state.pen[j], model)
                if goal.front_of and reference.get("contact") is None:
                    raise ValueError(f"goal {goal.target!r} is placed in front of "
                                     f"{goal.front_of!r}: pass reference with its contact")
                good = _meets_contact(goal, region, x[b], model, reference)
            ok[b] = good
    if goal.select == "least_force":
        costs = np.where(ok, force.max(axis=1), np.inf)
    elif goal.select == "deepest":
        costs = np.where(ok & np.isfinite(gaps), gaps, np.inf)
    else:
        costs = np.array([_cost(x[b], model.mesh, goal.goals) if ok[b] else np.inf
                          for b in range(len(lams))])
    return costs, x, lams


def calibrate(goal: ShapeGoal, model=None, refine=True, verbose=False, reference_nodes=None,
              reference=None):
    """(best λ (7,), cost, fractions) for one goal (cost: mm² from the goals, or N of the
    strongest muscle with ``select="least_force"``); ``reference_nodes`` and ``reference`` as in
    :func:`evaluate`.  Raises if no grid point meets the goal's constraints.  A least-force goal
    is not refined: a finer grid would move its pick onto the edge of its criteria."""
    from .model import TongueModel

    model = model or TongueModel.default()
    grid = [dict(zip(goal.recruits, v)) for v in itertools.product(goal.grid, repeat=len(goal.recruits))]
    costs, _, lams = evaluate(goal, grid, model, reference_nodes, reference)
    k = int(np.argmin(costs))
    best, best_cost, best_lam = grid[k], costs[k], lams[k]
    if not np.isfinite(best_cost):
        raise RuntimeError(f"calibration of {goal.target!r}: no point of the grid {goal.grid} "
                           "settles and meets the goal's constraints")
    if verbose:
        print(goal.target, "coarse", best, round(float(best_cost), 2))
    if refine and goal.select == "goals":  # (least_force and deepest stay on the grid)
        step = float(np.min(np.diff(goal.grid))) / 2.0
        fine = [dict(zip(goal.recruits, [best[m] + d for m, d in zip(goal.recruits, v)]))
                for v in itertools.product((-step, 0.0, step), repeat=len(goal.recruits))]
        costs, _, lams = evaluate(goal, fine, model, reference_nodes, reference)
        k = int(np.argmin(costs))
        if costs[k] < best_cost:
            best, best_cost, best_lam = fine[k], costs[k], lams[k]
        if verbose:
            print(goal.target, "fine", best, round(float(best_cost), 2))
    return best_lam, float(best_cost), best


def calibrate_targets(goals=DEFAULT_GOALS, model=None, path=None, verbose=True, only=None,
                      fallback=None, write=True):
    """Recompute the targets (all, or the names in ``only``, keeping the others) and write
    ``data/targets.json`` (or ``path``) with its provenance.  ``fallback`` ({name: λ}): a goal
    whose grid has no candidate meeting its criteria keeps that λ, marked ``"calibrated":
    false`` with the reason, instead of raising (a speaker, :func:`calibrate_speaker`);
    ``write=False`` only returns the document.  A virtual ([k]) goal with no such candidate
    first falls back to the grid point reaching furthest beyond the palate among those that
    settle without a fold within its force limit (``select="deepest"``; contact, junction and
    front-of criteria dropped), and only when even that fails to ``fallback``."""
    from .control import TARGETS_PATH
    from .model import TongueModel

    model = model or TongueModel.default()
    rest = model.muscles.rest_lambda_mm()
    doc = {
        "description": "Targets: central commands λ (mm) per muscle (GGp, GGa, HG, STY, SL, IL, "
                       "VERT). A muscle at its rest λ (longest fibre at rest) makes force only "
                       "when stretched; 'silent' muscles sit at 1.1 × rest.",
        "provenance": {
            "procedure": "tongue_ti.calibration.calibrate_targets(): batched grid search over the "
                         "recruited muscles' λ (fractions of rest λ); candidates that break a "
                         "goal's palate-gap, contact or placement criterion, ask more than its "
                         "max_force_n of a muscle, or fold an element, are rejected; of the "
                         "others the vowels take the one closest to their dorsal-node goals "
                         "(then a finer grid), the [k] targets the one whose strongest muscle "
                         "pulls least. Postures only: no V1-[k]-V2 outcome is a goal",
            "silent_fraction": SILENT_FRACTION,
            "model_params": {k: v for k, v in model.params.__dict__.items()
                             if isinstance(v, (int, float, str))},
        },
        "rest_lambda_mm": {m: round(float(rest[i]), 4) for i, m in enumerate(MUSCLES)},
        "targets": {},
    }
    all_goals = list(goals)
    if only is not None:
        import warnings

        previous = json.loads(open(path or TARGETS_PATH).read())["targets"]
        doc["targets"].update({k: v for k, v in previous.items() if k not in only})
        goals = [g for g in goals if g.target in only]
        stale = sorted({g.target for g in DEFAULT_GOALS
                        if g.reference in only and g.target not in only})
        if stale:
            warnings.warn(f"recalibrating {sorted(only)} without {stale}, whose placement is "
                          "checked against them: recalibrate those too", RuntimeWarning,
                          stacklevel=2)

    def lam_of(name):
        if name not in doc["targets"]:
            raise KeyError(f"target {name!r}, the reference of another goal, is neither "
                           "calibrated before it nor in the targets file")
        return [doc["targets"][name]["lambda_mm"][m] for m in MUSCLES]

    def settled(name, palate=None):
        from .simulate import equilibria

        ref_goal = next((g for g in all_goals + list(DEFAULT_GOALS) if g.target == name), None)
        if palate is None:
            palate = ref_goal.palate if ref_goal else False
        return equilibria([lam_of(name)], palate=palate, model=model)[0]

    for goal in goals:
        reference_nodes = settled(goal.reference).nodes_mm if goal.reference else None
        reference = None
        if goal.front_of:
            eq = settled(goal.front_of, palate=True)
            reference = {"virtual": settled(goal.front_of, palate=False).nodes_mm,
                         "contact": contact_region(eq.nodes_mm, eq.penetration_mm, model)}
        failure = None
        try:
            lam, cost, fractions = calibrate(goal, model, verbose=verbose,
                                             reference_nodes=reference_nodes, reference=reference)
        except RuntimeError as exc:
            if fallback is None or goal.target not in fallback:
                raise
            failure = str(exc)
            lam = None
            if goal.max_gap_mm is not None:
                from dataclasses import replace as _replace

                relaxed = _replace(goal, max_gap_mm=None, contact_nodes=None, junction_mm=None,
                                   front_of=None, select="deepest")
                try:
                    lam, _, fractions = calibrate(relaxed, model, refine=False, verbose=verbose)
                    failure += ("; kept the grid point reaching furthest beyond the palate "
                                "(contact, junction and front-of criteria dropped)")
                    cost = float("nan")
                except RuntimeError:
                    lam = None
            if lam is None:
                lam = np.asarray(fallback[goal.target], float)
                cost = float("nan")
                fractions = {m: float(lam[MUSCLES.index(m)] / rest[MUSCLES.index(m)])
                             for m in goal.recruits}
                failure += "; kept the first guess (the shipped target as fractions of rest λ)"
            if verbose:
                print(goal.target, "NOT calibrated:", failure)
        entry = {
            "lambda_mm": {m: _stored_mm(lam[i], rest[i]) for i, m in enumerate(MUSCLES)},
            "recruits": list(goal.recruits) + list((goal.fixed or {}).keys()),
            "fractions_of_rest": {**(goal.fixed or {}), **{m: round(v, 4) for m, v in fractions.items()}},
            "goal_dorsal_nodes_mm": {str(c): list(xy) for c, xy in goal.goals.items()},
            "selection": goal.select if failure is None else "fallback",
            ("strongest_force_n" if goal.select == "least_force" else "goal_cost_mm2"):
                round(cost, 3) if np.isfinite(cost) else None,
            "min_gap_mm": goal.min_gap_mm,
            "max_gap_mm": goal.max_gap_mm,
            "posterior_to": goal.posterior_to,
            "anterior_to": goal.anterior_to,
            "front_of": goal.front_of,
            "contact_nodes": goal.contact_nodes,
            "junction_mm": goal.junction_mm,
            "max_force_n": goal.max_force_n,
            "settled_with_palate": goal.palate,
            "description": goal.description,
        }
        if failure is not None:
            entry.update(calibrated=False, failure=failure)
        doc["targets"][goal.target] = entry
        if goal.needs_palate_posture:  # what the criteria measured, for the record
            eq = settled(goal.target, palate=True)
            region = contact_region(eq.nodes_mm, eq.penetration_mm, model)
            entry["contact_with_palate"] = {
                "columns": region["columns"],
                **{k: None if region[k] is None else round(region[k], 3)
                   for k in ("front_x_mm", "junction_mm")}}
            from .geometry import palate_gap_mm

            virtual = settled(goal.target, palate=False)
            entry["virtual_depth_mm"] = round(-float(np.nanmin(palate_gap_mm(
                virtual.nodes_mm, model.mesh, model.vocal_tract))), 3)
    if write:
        with open(path or TARGETS_PATH, "w") as fh:
            json.dump(doc, fh, indent=1)
    return doc


# --------------------------------------------------------------------------------------------
# Another speaker (issue 16): the same goals, placed relative to that speaker's palate
# --------------------------------------------------------------------------------------------
def palate_frame_mm(vocal_tract):
    """The two points the posture goals are placed by: the upper incisor edge (the palate's
    front end, ``hard_palate[0]``) and the hard palate–velum junction (``hard_palate[-1]``)."""
    return (np.asarray(vocal_tract.hard_palate[0], float),
            np.asarray(vocal_tract.hard_palate[-1], float))


def palate_transform(from_tract, to_tract):
    """The similarity (rotation, uniform scale, translation) that takes ``from_tract``'s incisor
    edge and palate junction onto ``to_tract``'s: returns (function of (…, 2) points, facts
    {"scale", "rotation_deg", "junction_shift_mm"})."""
    a0, a1 = palate_frame_mm(from_tract)
    b0, b1 = palate_frame_mm(to_tract)
    u, v = a1 - a0, b1 - b0
    za, zb = complex(*u), complex(*v)
    z = zb / za  # rotation and scale as one complex factor

    def apply(points):
        pts = np.asarray(points, float)
        w = (pts[..., 0] - a1[0]) + 1j * (pts[..., 1] - a1[1])
        w = w * z
        return np.stack([w.real + b1[0], w.imag + b1[1]], axis=-1)

    facts = {"scale": float(abs(z)), "rotation_deg": float(np.degrees(np.angle(z))),
             "junction_shift_mm": [float(x) for x in (b1 - a1)]}
    return apply, facts


def goals_for(model, goals=DEFAULT_GOALS, reference_model=None):
    """``goals`` (written for the default tongue) moved to ``model``'s vocal tract: every
    requested dorsal-node position goes through :func:`palate_transform` from the default
    palate's incisor edge and junction to ``model``'s.  The criteria (gaps, contact, junction
    distance, placement, forces) are measured on ``model``'s own palate anyway and stay as
    they are.  Returns (goals, transform facts)."""
    from dataclasses import replace

    from .model import TongueModel

    reference_model = reference_model or TongueModel.default()
    apply, facts = palate_transform(reference_model.vocal_tract, model.vocal_tract)
    moved = tuple(replace(g, goals={c: tuple(round(float(v), 3) for v in apply(xy))
                                    for c, xy in g.goals.items()})
                  for g in goals)
    return moved, facts


def target_criteria(model, targets, goals=DEFAULT_GOALS) -> dict:
    """Which of each goal's criteria the targets ``targets`` ({name: λ}) meet on ``model``:
    {name: [{"criterion", "holds", "value"}]}.  Settles every target with and without the
    palate (one batch each); a posture that does not settle or folds an element fails
    "settles without a fold"."""
    from .geometry import palate_gap_mm, tongue_centroid_mm, worst_jacobian_ratio
    from .simulate import SimulationDiverged, equilibria

    names = [g.target for g in goals if g.target in targets]
    lams = [np.asarray(targets[n], float) for n in names]
    eq = {True: dict(zip(names, equilibria(lams, palate=True, model=model, names=names,
                                           raise_on_failure=False))),
          False: dict(zip(names, equilibria(lams, palate=False, model=model, names=names,
                                            raise_on_failure=False)))}

    def good(e):
        return not isinstance(e, SimulationDiverged) \
            and worst_jacobian_ratio(e.nodes_mm, model.mesh)["ratio"] > 0

    out = {}
    for g in goals:
        if g.target not in targets:
            continue
        rows = []

        def add(criterion, holds, value):
            rows.append({"criterion": criterion, "holds": bool(holds), "value": value})

        own, pal, free = eq[g.palate][g.target], eq[True][g.target], eq[False][g.target]
        ok_own = good(own) and (not g.needs_palate_posture or good(pal))
        add("settles without a fold" + (" (with and without the palate)"
                                         if g.needs_palate_posture else ""), ok_own,
            "yes" if ok_own else "no")
        if not ok_own:
            out[g.target] = rows
            continue
        gaps = palate_gap_mm(own.nodes_mm, model.mesh, model.vocal_tract)
        if g.max_gap_mm is not None:
            depth = -float(np.nanmin(gaps))
            add(f"virtual: >= {-g.max_gap_mm:g} mm beyond the palate", depth >= -g.max_gap_mm,
                f"{depth:.2f} mm")
        if g.min_gap_mm is not None:
            gap = float(np.nanmin(gaps))
            add(f"off the palate: >= {g.min_gap_mm:g} mm below it", gap >= g.min_gap_mm,
                f"{gap:.2f} mm")
        if g.max_force_n is not None:
            f = float(np.max(own.muscle_force_n))
            add(f"strongest muscle <= {g.max_force_n:g} N", f <= g.max_force_n, f"{f:.2f} N")
        if g.needs_palate_posture:
            region = contact_region(pal.nodes_mm, pal.penetration_mm, model)
            if g.contact_nodes is not None:
                add(f">= {g.contact_nodes} adjacent dorsal nodes on the palate",
                    len(region["run"]) >= g.contact_nodes,
                    f"{len(region['run'])} (columns {region['columns']})")
            if g.junction_mm is not None:
                d = region["junction_mm"]
                add(f"contact within {g.junction_mm:g} mm of the hard palate–velum junction",
                    d is not None and d <= g.junction_mm,
                    "no contact" if d is None else f"{d:.2f} mm")
            if g.front_of and g.front_of in targets and good(eq[True][g.front_of]):
                ref = contact_region(eq[True][g.front_of].nodes_mm,
                                     eq[True][g.front_of].penetration_mm, model)
                fx, rx = region["front_x_mm"], ref["front_x_mm"]
                add(f"contact reaches further forward than {g.front_of}'s",
                    fx is not None and rx is not None and fx < rx,
                    f"front x {fx if fx is None else round(fx, 2)} vs {rx if rx is None else round(rx, 2)} mm")
                hx, hy = highest_dorsal_point_mm(free.nodes_mm, model)
                qx, qy = highest_dorsal_point_mm(eq[False][g.front_of].nodes_mm, model)
                add(f"highest point higher and more anterior than {g.front_of}'s",
                    hy > qy and hx < qx, f"({hx:.1f}, {hy:.1f}) vs ({qx:.1f}, {qy:.1f}) mm")
        ref_name = g.posterior_to or g.anterior_to
        if ref_name and ref_name in targets:
            ref_goal = next(r for r in goals if r.target == ref_name)
            ref_eq = eq[ref_goal.palate][ref_name]
            if good(ref_eq):
                dx = float(tongue_centroid_mm(own.nodes_mm, model.mesh)[0]
                           - tongue_centroid_mm(ref_eq.nodes_mm, model.mesh)[0])
                add(f"tongue body {'behind' if g.posterior_to else 'in front of'} {ref_name}'s",
                    dx >= 0 if g.posterior_to else dx <= 0, f"centroid dx {dx:+.2f} mm")
        out[g.target] = rows
    return out


def calibrate_speaker(speaker_path, out=None, verbose=True, goals=None) -> dict:
    """Calibrate the five targets for a SPEECHart speaker (``TongueModel.from_speechart``) with
    the default goals placed relative to that speaker's palate (:func:`goals_for`); a target
    whose grid has no candidate meeting its criteria keeps its first guess (the shipped target's
    λ as fractions of rest λ, ``control.targets_for_rest``) and says so.  Writes ``out`` (JSON,
    the layout of ``data/targets.json``, plus ``speaker``, ``criteria`` per target and
    ``all_criteria_hold``) when given; returns the document.  ``simulate(..., targets=out,
    model=TongueModel.from_speechart(speaker_path))`` and ``tongue-ti simulate --speaker FILE
    --targets out`` read it.  ``goals``: the goals already placed on this speaker (default
    :func:`goals_for` of ``DEFAULT_GOALS``; e.g. coarser grids for a quick check)."""
    import time
    from pathlib import Path

    from .control import targets_for_rest
    from .model import TongueModel
    from .speechart import read_speechart

    t0 = time.perf_counter()
    sp = read_speechart(speaker_path)
    model = TongueModel.from_speechart(speaker_path)
    moved, facts = goals_for(model)
    goals = moved if goals is None else tuple(goals)
    first_guess = targets_for_rest(model.muscles.rest_lambda_mm())
    doc = calibrate_targets(goals, model, verbose=verbose, fallback=first_guess, write=False)
    targets = {n: [e["lambda_mm"][m] for m in MUSCLES] for n, e in doc["targets"].items()}
    criteria = target_criteria(model, targets, goals)
    doc["speaker"] = {"name": sp.name, "file": str(Path(speaker_path)),
                      "goal_transform": facts,
                      "junction_mm": [float(v) for v in velopalatal_junction_mm(model.vocal_tract)]}
    doc["criteria"] = criteria
    doc["all_criteria_hold"] = {n: all(r["holds"] for r in rows) for n, rows in criteria.items()}
    doc["provenance"]["speaker_procedure"] = (
        "tongue_ti.calibration.calibrate_speaker(): the default goals with their dorsal-node "
        "positions moved by the similarity taking the default palate's incisor edge and "
        "hard palate-velum junction onto this speaker's; criteria measured on this speaker's "
        "palate; a goal with no candidate meeting its criteria keeps the shipped target as "
        "fractions of rest λ (calibrated: false)")
    doc["provenance"]["seconds"] = round(time.perf_counter() - t0, 1)
    if out is not None:
        with open(out, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=1)
    return doc


def format_criteria(doc) -> str:
    """The criteria of a calibrated targets document as text lines (what holds, what not)."""
    lines = []
    for name, rows in doc.get("criteria", {}).items():
        entry = doc["targets"][name]
        note = "" if entry.get("calibrated", True) else \
            f"  (NOT calibrated: {entry.get('failure', 'no grid point met every criterion')})"
        lines.append(f"{name}{note}")
        for r in rows:
            lines.append(f"  {'holds' if r['holds'] else 'FAILS'}  {r['criterion']}: {r['value']}")
    return "\n".join(lines)


def main(argv=None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m tongue_ti.calibration",
                                 description="Recalibrate the targets: the shipped ones "
                                 "(data/targets.json; all, or the NAMES given), or with --speaker "
                                 "those of a SPEECHart speaker, written to --out.")
    ap.add_argument("names", nargs="*", help="only these targets (default model only)")
    ap.add_argument("--speaker", metavar="FILE.xml", help="a SPEECHart speaker model file")
    ap.add_argument("--out", metavar="TARGETS.json",
                    help="where --speaker's targets go (default <speaker file stem>_targets.json)")
    args = ap.parse_args(argv)
    if args.speaker is None:
        if args.out:
            ap.error("--out goes with --speaker (the shipped targets live in data/targets.json)")
        calibrate_targets(only=args.names or None)
        return 0
    if args.names:
        ap.error("with --speaker all five targets are calibrated; give no names")
    from pathlib import Path

    from .errors import InputError

    out = Path(args.out) if args.out else Path(Path(args.speaker).stem + "_targets.json")
    if out.suffix.lower() != ".json":
        ap.error(f"--out {str(out)!r}: the targets file is JSON; give a name ending in .json")
    if not (out.parent if str(out.parent) else Path(".")).is_dir():
        ap.error(f"--out {str(out)!r}: directory {str(out.parent)!r} does not exist")
    try:
        doc = calibrate_speaker(args.speaker, out)
    except InputError as exc:
        print(f"python -m tongue_ti.calibration: error: {exc}", file=sys.stderr)
        return 2
    print(format_criteria(doc))
    print(f"wrote {out} ({doc['provenance']['seconds']:.0f} s)")
    return 0


if __name__ == "__main__":  # pragma: no cover - a maintenance command
    import sys

    sys.exit(main())
