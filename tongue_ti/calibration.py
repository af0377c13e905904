"""Target calibration: search the λ of a target's recruited muscles for a requested shape.

The paper found its targets by trial and error (§3.1.3).  Here the procedure is code anyone can
rerun: for each target, the muscles the paper says it recruits get λ on a grid of fractions of
their rest λ, every other muscle is kept silent (λ = ``SILENT_FRACTION`` × rest, above any length
it reaches), all grid points settle in one batch, and the point whose dorsal nodes come closest
to the requested positions wins; a finer grid around it refines the answer.  Vowels settle with
the palate, consonant targets without it (they are virtual).

Run ``python -m tongue_ti.calibration [names...]`` to recompute ``data/targets.json`` (all
targets, or only the named ones).  The paper's [k] recruits "a little IL"; here IL stays silent in
the [k] targets.  In the 1 mm model of docs/model_research.md S3, IL held at its rest λ stopped
Newton unconverged in 13–80 of a VCV's 920 steps.  In the current model every step converges
with it, but IL then sits at its threshold all through the [k] (0.008 N) and the default [aka]
ends 0.010 mm from a converged run instead of 0.002 mm (S9); ``K_FIXED`` = {"IL": 1.0} puts it
back.
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass

import numpy as np

from .muscles import MUSCLES

SILENT_FRACTION = 1.1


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
    # "slightly posterior"): candidates with any tracked node (model.tracked_nodes) in front of
    # (posterior_to) or behind (anterior_to) the same node of the named target's equilibrium
    # (x grows backwards) are rejected; that target is calibrated first
    posterior_to: str = None
    anterior_to: str = None
    # the paper's main muscles work at 0.5–1.5 N in speech (§2.2.3): candidates whose equilibrium
    # asks more of any muscle than this (N) are rejected; None = no such constraint
    max_force_n: float = None

    def __post_init__(self):
        if self.posterior_to and self.anterior_to:
            raise ValueError(f"goal {self.target!r}: give posterior_to or anterior_to, not both")

    @property
    def reference(self):
        return self.posterior_to or self.anterior_to


# Requested shapes: docs/model.md, Targets and control, after the paper's Figures 4-5 (palate
# at y ≈ 119 mm at x 75, 117 mm at the PNS, x = 93; velum down to the uvula at (116, 102)).
# The vowels must stay at
# least 1–1.5 mm below the palate (they are not closures); [a] is low and back (its dorsum behind
# the rest position, the root towards the pharynx) and [u] high and back, so that both lie
# behind the [k] targets, as in the paper's Figures 4–5; the [k] targets lie 3–4 mm beyond the
# palate, the front one more anterior, and candidates less than 1 mm beyond it are rejected.
K_GRID = (0.40, 0.48, 0.56, 0.64, 0.72, 0.80, 0.88)
# the [k] targets are virtual: their equilibrium without palate must reach at least 1 mm beyond
# it (as the vowels stay at least 1 mm below it); without this the best-cost k_back of the
# 0.5 mm model stayed 1.4 mm below the palate (its goals are out of reach)
K_MAX_GAP_MM = -1.0
# muscles held at a fixed fraction of rest λ in the [k] targets: none ({"IL": 1.0} would be the
# paper's "a little IL", see the module docstring)
K_FIXED = None
# [u] needs little force (its equilibrium holds with a few hundredths of a newton): a finer grid
# near rest, where the candidates that lie behind k_back and below the palate are
U_GRID = (0.82, 0.85, 0.88, 0.91, 0.94, 0.97)
# no target may ask more of a muscle at equilibrium than the paper's speech forces (§2.2.3,
# 0.5–1.5 N): with the concave stiffening law the best-cost k_front needed GGp 2.65 N (S13)
MAX_FORCE_N = 1.5
# the [k] targets come first: the vowels' placement is checked against them
DEFAULT_GOALS = (
    ShapeGoal("k_back", ("STY", "GGp"), {7: (99.0, 116.0), 8: (91.0, 119.0)}, palate=False,
              grid=K_GRID, max_gap_mm=K_MAX_GAP_MM, fixed=K_FIXED, max_force_n=MAX_FORCE_N,
              description="back [k]: virtual target beyond the velo-palatal junction"),
    ShapeGoal("k_front", ("STY", "GGp"), {9: (80.0, 122.0), 10: (72.0, 120.0)}, palate=False,
              grid=K_GRID, max_gap_mm=K_MAX_GAP_MM, fixed=K_FIXED, max_force_n=MAX_FORCE_N,
              description="front [k]: virtual, higher and more anterior than the back one"),
    ShapeGoal("i", ("GGp", "STY"), {10: (70.0, 116.5), 12: (58.0, 112.0), 7: (95.0, 104.0)},
              palate=True, min_gap_mm=1.0, anterior_to="k_front", max_force_n=MAX_FORCE_N,
              description="[i]: high and front, close under the hard palate, in front of k_front"),
    ShapeGoal("a", ("HG", "GGa"), {8: (99.0, 103.0), 3: (114.0, 78.0)}, palate=True,
              min_gap_mm=1.5, grid=(0.70, 0.78, 0.86, 0.94, 1.02), posterior_to="k_back",
              max_force_n=MAX_FORCE_N,
              description="[a]: low and back, the root pushed towards the pharynx, behind k_back"),
    ShapeGoal("u", ("STY", "GGp"), {7: (105.0, 108.0), 10: (80.0, 106.0)}, palate=True,
              min_gap_mm=1.5, grid=U_GRID, posterior_to="k_back", max_force_n=MAX_FORCE_N,
              description="[u]: high and back, under the velum, behind k_back"),
)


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


def evaluate(goal: ShapeGoal, fractions_list, model, reference_nodes=None):
    """Settle every candidate (list of {muscle: fraction}) in one batch; returns costs
    (inf where the run failed or a constraint is not met) and the settled nodes.
    ``reference_nodes`` (221, 2): the equilibrium of ``goal.reference``, needed when it is set."""
    from .simulate import Simulator

    rest = model.muscles.rest_lambda_mm()
    lams = np.array([_lambda_for(rest, {**(goal.fixed or {}), **f}) for f in fractions_list])
    sim = Simulator(model, batch=len(lams), palate=goal.palate)
    sim.settle(lams, dt_s=1e-3, tol_mm_s=0.1, max_time_s=1.5, raise_on_failure=False)
    ok = sim.state.status[:, 0] == 0
    if goal.min_gap_mm is not None or goal.max_gap_mm is not None:
        from .geometry import palate_gap_mm

        gaps = np.array([np.nanmin(palate_gap_mm(sim.state.x[b], model.mesh, model.vocal_tract))
                         for b in range(len(lams))])
        if goal.min_gap_mm is not None:
            ok &= gaps >= goal.min_gap_mm
        if goal.max_gap_mm is not None:
            ok &= gaps <= goal.max_gap_mm
    if goal.reference is not None:
        if reference_nodes is None:
            raise ValueError(f"goal {goal.target!r} is placed relative to {goal.reference!r}: "
                             "pass reference_nodes (that target's equilibrium)")
        dx = sim.state.x[:, list(model.tracked_nodes), 0] - reference_nodes[list(model.tracked_nodes), 0]
        ok &= np.all(dx >= 0.0 if goal.posterior_to else dx <= 0.0, axis=1)
    if goal.max_force_n is not None:
        ok &= np.asarray(sim.state.mforce).max(axis=1) <= goal.max_force_n
    # a candidate that folds an element is not a posture (docs/model_research.md S9-S10)
    from .geometry import worst_jacobian_ratio

    ok &= np.array([worst_jacobian_ratio(sim.state.x[b], model.mesh)["ratio"] > 0
                    for b in range(len(lams))])
    costs = np.array([_cost(sim.state.x[b], model.mesh, goal.goals) if ok[b] else np.inf
                      for b in range(len(lams))])
    return costs, sim.state.x.copy(), lams


def calibrate(goal: ShapeGoal, model=None, refine=True, verbose=False, reference_nodes=None):
    """(best λ (7,), cost mm², fractions) for one goal; ``reference_nodes`` as in
    :func:`evaluate`.  Raises if no grid point meets the goal's constraints."""
    from .model import TongueModel

    model = model or TongueModel.default()
    grid = [dict(zip(goal.recruits, v)) for v in itertools.product(goal.grid, repeat=len(goal.recruits))]
    costs, _, lams = evaluate(goal, grid, model, reference_nodes)
    k = int(np.argmin(costs))
    best, best_cost, best_lam = grid[k], costs[k], lams[k]
    if not np.isfinite(best_cost):
        raise RuntimeError(f"calibration of {goal.target!r}: no point of the grid {goal.grid} "
                           "settles and meets the goal's constraints")
    if verbose:
        print(goal.target, "coarse", best, round(float(best_cost), 2))
    if refine:
        step = float(np.min(np.diff(goal.grid))) / 2.0
        fine = [dict(zip(goal.recruits, [best[m] + d for m, d in zip(goal.recruits, v)]))
                for v in itertools.product((-step, 0.0, step), repeat=len(goal.recruits))]
        costs, _, lams = evaluate(goal, fine, model, reference_nodes)
        k = int(np.argmin(costs))
        if costs[k] < best_cost:
            best, best_cost, best_lam = fine[k], costs[k], lams[k]
        if verbose:
            print(goal.target, "fine", best, round(float(best_cost), 2))
    return best_lam, float(best_cost), best


def calibrate_targets(goals=DEFAULT_GOALS, model=None, path=None, verbose=True, only=None):
    """Recompute the targets (all, or the names in ``only``, keeping the others) and write
    ``data/targets.json`` with its provenance."""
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
                         "recruited muscles' λ (fractions of rest λ), then a finer grid; cost = "
                         "squared distance of the requested dorsal nodes to their goals; "
                         "candidates that break a goal's palate-gap or placement constraint, "
                         "ask more than its max_force_n of a muscle, or fold an element, are "
                         "rejected",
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

    def settled(name):
        from .simulate import equilibria

        if name not in doc["targets"]:
            raise KeyError(f"target {name!r}, the reference of another goal, is neither "
                           "calibrated before it nor in the targets file")
        ref_goal = next((g for g in all_goals + list(DEFAULT_GOALS) if g.target == name), None)
        lam = [doc["targets"][name]["lambda_mm"][m] for m in MUSCLES]
        return equilibria([lam], palate=ref_goal.palate if ref_goal else False,
                          model=model)[0].nodes_mm

    for goal in goals:
        reference = settled(goal.reference) if goal.reference else None
        lam, cost, fractions = calibrate(goal, model, verbose=verbose, reference_nodes=reference)
        doc["targets"][goal.target] = {
            "lambda_mm": {m: round(float(lam[i]), 4) for i, m in enumerate(MUSCLES)},
            "recruits": list(goal.recruits) + list((goal.fixed or {}).keys()),
            "fractions_of_rest": {**(goal.fixed or {}), **{m: round(v, 4) for m, v in fractions.items()}},
            "goal_dorsal_nodes_mm": {str(c): list(xy) for c, xy in goal.goals.items()},
            "goal_cost_mm2": round(cost, 3),
            "min_gap_mm": goal.min_gap_mm,
            "max_gap_mm": goal.max_gap_mm,
            "posterior_to": goal.posterior_to,
            "anterior_to": goal.anterior_to,
            "max_force_n": goal.max_force_n,
            "settled_with_palate": goal.palate,
            "description": goal.description,
        }
    with open(path or TARGETS_PATH, "w") as fh:
        json.dump(doc, fh, indent=1)
    return doc


if __name__ == "__main__":  # pragma: no cover - a maintenance command
    import sys

    calibrate_targets(only=sys.argv[1:] or None)
