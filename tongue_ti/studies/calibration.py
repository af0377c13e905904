"""Target calibration: the five targets' λ from posture specifications, in a stated order.

The paper found its targets by trial and error (§3.1.3).  Here the procedure is code anyone can
rerun.  Each target recruits the muscles the paper names (§3.1.3: [i] GGp and a little STY; [a]
HG and GGa; [u] STY and a little GGp; [k] STY, GGp and a little IL); their λ go over a grid of
fractions of rest λ, every other muscle is kept silent (λ = ``SILENT_FRACTION`` × rest, above any
length it reaches) and every grid point settles, the vowels and the [k] targets without the
palate (their virtual postures), the [k] targets also with it (their closures).  The postures are
measured with :mod:`tongue_ti.model.postures` and judged by criteria in this order of precedence
(design §4, issue 26):

1. the [k] targets are virtual: without the palate they reach at least 1 mm beyond it;
2. the paper's placement at the tracked nodes (§3.3.1, Figs 4–5, 11): k_back's virtual target at
   least 1 mm in front of both [a]'s and [u]'s (mean x of nodes 1–4, and each of nodes 1–3);
   k_front behind [i] by 0–4 mm ("slightly") at the same nodes; k_front's highest point higher and
   more anterior than k_back's;
3. the vowels' places of articulation: [i]'s closest approach on the hard palate, at least 5 mm
   in front of the hard palate / velum junction; [u]'s along the velum, at least 5 mm behind it,
   and [u] higher than [a]; [a]'s root markedly nearer the lower pharyngeal wall than at rest and
   its dorsum well below the palate, its root off the pharyngeal wall; every vowel off the
   palate (``VOWEL_GAP_MM``);
4. the [k] contact region, measured along the contour: k_back's reaches within 5 mm of the
   junction (velo-palatal), k_front's front end lies at least 1 mm further forward than
   k_back's; and both [k] targets 3 mm beyond the palate;
5. recruitment and force: each target's main muscles pull 0.5–1.5 N (§2.2.3), the muscles the
   paper recruits "a little" less than the main one;
6. least force: the smallest sum, over the targets chosen together, of each one's strongest
   muscle force.

Each criterion gives a shortfall (mm or N, 0 when it holds).  The back targets (k_back, [a],
[u]) are chosen together, over every combination of their grid points, lexicographically: the
combinations with the least level-1 shortfall, among them those with the least level-2
shortfall, and so on, then the least force; then k_front and [i] together, given k_back.  A
level that cannot hold with the ones above it thus gives way by the least amount, and that
amount is written into the targets file (``shortfalls``), printed by the command and pinned by a
test.

Only postures are goals.  No outcome of a V1-[k]-V2 run (slide, loop direction or area, release
motion) is a calibration goal or decides between candidates: those are what the model predicts.

Run ``python -m tongue_ti.studies.calibration`` to recompute ``data/targets.json``;
``--speaker FILE`` calibrates a SPEECHart speaker's targets on its own palate.
"""
from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field

import numpy as np

from ..model.control import SILENT_FRACTION
from ..model.muscles import MUSCLES

# ---------------------------------------------------------------------------------------------
# the criteria's numbers (docs/model.md, Targets and control)
# ---------------------------------------------------------------------------------------------
K_VIRTUAL_MM = 1.0  # level 1: a [k] target reaches at least this far beyond the palate
K_DEPTH_MM = 3.0  # level 4: ... and this far where the higher levels allow
K_IN_FRONT_MM = 1.0  # level 2: k_back's tracked nodes at least this far in front of [a]'s, [u]'s
K_FRONT_BEHIND_I_MM = (0.0, 4.0)  # level 2: k_front behind [i] by this much ("slightly")
PLACE_MM = 5.0  # level 3: [i] this far in front of the junction, [u] this far behind it
# level 3: the vowels' constriction gaps (shortest distance of the dorsal contour to the palate,
# mm): a narrow constriction, not a closure, for [i] and [u]; well below the palate for [a]
# (docs/model.md gives the midsagittal X-ray / MRI data they follow)
VOWEL_GAP_MM = {"i": (1.5, 4.0), "u": (1.5, 4.0), "a": (4.0, None)}
A_PHARYNX_NEARER_MM = 3.0  # level 3: [a]'s root this much nearer the lower pharynx than at rest
# level 3: ... but off the wall (the model has no pharyngeal contact): a constriction, not a closure
A_PHARYNX_GAP_MM = 1.5
K_JUNCTION_MM = 5.0  # level 4: k_back's contact reaches within this distance of the junction
K_FRONT_AHEAD_MM = 1.0  # level 4: k_front's contact front end this much further forward
FORCE_BAND_N = (0.5, 1.5)  # level 5: the paper's speech forces of the main muscles (§2.2.3)
# level 5, recruitment: the main muscles of each target (the others it recruits "a little")
MAIN_MUSCLES = {"i": ("GGp",), "a": ("HG", "GGa"), "u": ("STY",), "k_back": ("STY", "GGp"),
                "k_front": ("STY", "GGp")}
LITTLE_MUSCLES = {"i": ("STY",), "u": ("GGp",)}
# shortfall of a criterion that cannot be measured (no contact at all, a failed settle)
NOT_MEASURED = 1.0e3
LEVELS = {1: "the [k] targets are virtual", 2: "the paper's placement at the tracked nodes",
          3: "the vowels' places of articulation", 4: "the [k] contact region and depth",
          5: "recruitment and force", 6: "least force"}

# ---------------------------------------------------------------------------------------------
# grids: λ / rest λ of each recruited muscle
# ---------------------------------------------------------------------------------------------
def _grid(lo, hi, step):
    n = int(round((hi - lo) / step))
    return tuple(round(lo + step * i, 3) for i in range(n + 1))


@dataclass(frozen=True)
class Grid:
    """The candidates of one kind of target: the recruited muscles' fractions of rest λ."""

    recruits: tuple
    axes: tuple  # one tuple of fractions per recruited muscle
    fixed: dict = field(default_factory=dict)  # muscle -> fixed fraction (a little IL)

    def points(self):
        return [dict(zip(self.recruits, v)) for v in itertools.product(*self.axes)]


K_FIXED = {"IL": 0.95}  # the paper's "a little IL" (0.02–0.08 N at the [k] postures, S17)
DEFAULT_GRIDS = {
    # both [k] targets share their candidates (STY × GGp, a little IL)
    "k": Grid(("STY", "GGp"), (_grid(0.40, 1.00, 0.05), _grid(0.40, 1.00, 0.05)), K_FIXED),
    "a": Grid(("HG", "GGa"), (_grid(0.40, 1.00, 0.05), _grid(0.70, 1.10, 0.05))),
    "u": Grid(("STY", "GGp"), (_grid(0.60, 1.00, 0.025), _grid(0.85, 1.05, 0.025))),
    "i": Grid(("GGp", "STY"), (_grid(0.40, 0.90, 0.05), _grid(0.80, 1.10, 0.05))),
}
GRID_OF = {"k_back": "k", "k_front": "k", "a": "a", "u": "u", "i": "i"}


def _stored_mm(lam_mm, rest_mm, digits=4):
    """λ rounded to ``digits`` decimals for the targets file, kept inside the allowed range
    (``LAMBDA_RANGE_OF_REST`` × rest λ): a grid point on the range's edge (0.40 × rest) must not
    round out of it."""
    import math

    from ..model.control import LAMBDA_RANGE_OF_REST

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


def velopalatal_junction_mm(vocal_tract):
    """The junction of the hard palate and the velum (PNS), (x, y) mm."""
    return np.asarray(vocal_tract.hard_palate[-1], float)


# ---------------------------------------------------------------------------------------------
# measures of one posture (scalars, so that candidates broadcast against each other)
# ---------------------------------------------------------------------------------------------
def posture_measures(free, model, with_palate=None, rest_pharynx_gap_mm=None) -> dict:
    """The scalars the criteria read from one target: ``free`` its equilibrium without the
    palate (an :class:`~tongue_ti.engine.simulate.Equilibrium`, or None when it failed), ``with_palate``
    its equilibrium with the palate (the [k] targets).  Forces are those of the posture with the
    palate where there is one (a [k] closure), else of the free one."""
    from ..model.geometry import worst_jacobian_ratio
    from ..model import postures as P

    def good(eq):  # settled, no folded element, an outline that does not cross itself
        return eq is not None and not isinstance(eq, BaseException) \
            and worst_jacobian_ratio(eq.nodes_mm, model.mesh)["ratio"] > 0 \
            and P.outline_crossings(eq.nodes_mm, model.mesh) == 0

    out = {"settled": good(free) and (with_palate is None or good(with_palate))}
    if not out["settled"]:
        return out
    nodes = free.nodes_mm
    x = P.tracked_x_mm(nodes, model)
    out.update({f"x{i + 1}": float(v) for i, v in enumerate(x)})
    out["xmean"] = float(np.mean(x))
    hx, hy = P.highest_point_mm(nodes, model)
    out.update(high_x=float(hx), high_y=float(hy), depth=P.virtual_depth_mm(nodes, model))
    c = P.constrictions(nodes, model)
    out.update(palate_gap=c["palate"].gap_mm, palate_place=c["palate"].place_mm,
               pharynx_gap=c["pharynx"].gap_mm, pharynx_y=c["pharynx"].place_mm)
    if rest_pharynx_gap_mm is not None:
        out["pharynx_nearer"] = rest_pharynx_gap_mm - c["pharynx"].gap_mm
    force_eq = free
    if with_palate is not None:
        force_eq = with_palate
        regions = P.contact_regions(with_palate.nodes_mm, model)
        if regions:
            out.update(contact_junction=min(r.junction_distance_mm() for r in regions),
                       contact_front=min(r.front_mm for r in regions),
                       contact_back=max(r.back_mm for r in regions),
                       contact_length=sum(r.length_mm for r in regions),
                       contact_regions=[(round(r.front_mm, 2), round(r.back_mm, 2))
                                        for r in sorted(regions, key=lambda r: r.front_mm)])
        else:
            out.update(contact_junction=np.inf, contact_front=np.inf, contact_back=-np.inf,
                       contact_length=0.0, contact_regions=[])
    f = np.asarray(force_eq.muscle_force_n, float)
    out.update({f"F_{m}": float(f[i]) for i, m in enumerate(MUSCLES)})
    out["strongest"] = float(f.max())
    return out


# ---------------------------------------------------------------------------------------------
# the criteria: shortfalls (0 when a criterion holds) of broadcastable measures
# ---------------------------------------------------------------------------------------------
def _short(v):
    return np.maximum(0.0, v)


def _band(v, lo, hi):
    s = _short(lo - v) if lo is not None else 0.0
    return s + (_short(v - hi) if hi is not None else 0.0)


@dataclass(frozen=True)
class Criterion:
    level: int
    text: str
    targets: tuple  # the targets whose measures it reads, in the order of ``shortfall``'s args
    shortfall: object  # function of one measures dict per target → shortfall (mm or N)
    unit: str = "mm"


# level 2 compares the mean x of tracked nodes 1–4 and the x of each of nodes 1–3
PLACEMENT_MEASURES = ("xmean", "x1", "x2", "x3")


def _in_front(k, v):  # k at least K_IN_FRONT_MM in front of (smaller x than) v at every measure
    return sum(_short(k[n] - (v[n] - K_IN_FRONT_MM)) for n in PLACEMENT_MEASURES)


def _behind_by(k, v, lo, hi):  # k behind v by lo..hi mm at every measure
    return sum(_band(k[n] - v[n], lo, hi) for n in PLACEMENT_MEASURES)


def _forces(m, name):
    lo, hi = FORCE_BAND_N
    s = sum(_band(m[f"F_{mu}"], lo, hi) for mu in MAIN_MUSCLES[name])
    for little in LITTLE_MUSCLES.get(name, ()):
        s = s + _short(m[f"F_{little}"] - m[f"F_{MAIN_MUSCLES[name][0]}"])
    return s


def _criteria():
    lo_i, hi_i = VOWEL_GAP_MM["i"]
    lo_u, hi_u = VOWEL_GAP_MM["u"]
    lo_a, _ = VOWEL_GAP_MM["a"]
    fb, ff = K_FRONT_BEHIND_I_MM
    return (
        Criterion(1, f"k_back virtual: >= {K_VIRTUAL_MM:g} mm beyond the palate", ("k_back",),
                  lambda k: _short(K_VIRTUAL_MM - k["depth"])),
        Criterion(1, f"k_front virtual: >= {K_VIRTUAL_MM:g} mm beyond the palate", ("k_front",),
                  lambda k: _short(K_VIRTUAL_MM - k["depth"])),
        Criterion(2, f"k_back >= {K_IN_FRONT_MM:g} mm in front of [a] (nodes 1-4 mean, 1, 2, 3)",
                  ("k_back", "a"), _in_front),
        Criterion(2, f"k_back >= {K_IN_FRONT_MM:g} mm in front of [u] (nodes 1-4 mean, 1, 2, 3)",
                  ("k_back", "u"), _in_front),
        Criterion(2, f"k_front {fb:g}-{ff:g} mm behind [i] (nodes 1-4 mean, 1, 2, 3)",
                  ("k_front", "i"), lambda k, v: _behind_by(k, v, fb, ff)),
        Criterion(2, "k_front's highest point higher and more anterior than k_back's",
                  ("k_front", "k_back"),
                  lambda f, b: _short(b["high_y"] - f["high_y"]) + _short(f["high_x"] - b["high_x"])),
        Criterion(3, f"[i] closest to the palate >= {PLACE_MM:g} mm in front of the junction",
                  ("i",), lambda v: _short(v["palate_place"] + PLACE_MM)),
        Criterion(3, f"[i] gap to the palate {lo_i:g}-{hi_i:g} mm", ("i",),
                  lambda v: _band(v["palate_gap"], lo_i, hi_i)),
        Criterion(3, f"[u] closest to the palate >= {PLACE_MM:g} mm behind the junction (velum)",
                  ("u",), lambda v: _short(PLACE_MM - v["palate_place"])),
        Criterion(3, f"[u] gap to the palate {lo_u:g}-{hi_u:g} mm", ("u",),
                  lambda v: _band(v["palate_gap"], lo_u, hi_u)),
        Criterion(3, "[u] higher than [a] (highest dorsal point)", ("u", "a"),
                  lambda u, a: _short(a["high_y"] - u["high_y"])),
        Criterion(3, f"[a] root >= {A_PHARYNX_NEARER_MM:g} mm nearer the lower pharynx than rest",
                  ("a",), lambda v: _short(A_PHARYNX_NEARER_MM - v["pharynx_nearer"])),
        Criterion(3, f"[a] gap to the palate >= {lo_a:g} mm", ("a",),
                  lambda v: _short(lo_a - v["palate_gap"])),
        Criterion(3, f"[a] root off the pharyngeal wall: >= {A_PHARYNX_GAP_MM:g} mm", ("a",),
                  lambda v: _short(A_PHARYNX_GAP_MM - v["pharynx_gap"])),
        Criterion(4, f"k_back's contact within {K_JUNCTION_MM:g} mm of the junction", ("k_back",),
                  lambda k: np.minimum(NOT_MEASURED, _short(k["contact_junction"] - K_JUNCTION_MM))),
        Criterion(4, f"k_front's contact front end >= {K_FRONT_AHEAD_MM:g} mm ahead of k_back's",
                  ("k_front", "k_back"),
                  lambda f, b: np.minimum(NOT_MEASURED, _short(
                      f["contact_front"] - (b["contact_front"] - K_FRONT_AHEAD_MM)))),
        Criterion(4, f"k_back >= {K_DEPTH_MM:g} mm beyond the palate", ("k_back",),
                  lambda k: _short(K_DEPTH_MM - k["depth"])),
        Criterion(4, f"k_front >= {K_DEPTH_MM:g} mm beyond the palate", ("k_front",),
                  lambda k: _short(K_DEPTH_MM - k["depth"])),
        *(Criterion(5, f"[{n}] main muscles {'/'.join(MAIN_MUSCLES[n])} "
                       f"{FORCE_BAND_N[0]:g}-{FORCE_BAND_N[1]:g} N"
                       + (f", {'/'.join(LITTLE_MUSCLES[n])} less" if n in LITTLE_MUSCLES else ""),
                    (n,), (lambda name: lambda m: _forces(m, name))(n), unit="N")
          for n in ("k_back", "a", "u", "k_front", "i")),
    )


CRITERIA = _criteria()
BACK_GROUP = ("k_back", "a", "u")
FRONT_GROUP = ("k_front", "i")


# ---------------------------------------------------------------------------------------------
# candidates
# ---------------------------------------------------------------------------------------------
@dataclass
class Candidates:
    """The settled grid of one kind of target: fractions, λ and per-candidate measures."""

    grid: Grid
    fractions: list
    lambdas_mm: np.ndarray
    measures: list  # one dict per candidate (posture_measures)

    def column(self, key, default=np.nan):
        return np.array([m.get(key, default) if m["settled"] else default for m in self.measures],
                        float)

    @property
    def settled(self):
        return np.array([m["settled"] for m in self.measures])


def rest_pharynx_gap_mm(model):
    from ..model import postures as P

    return P.constrictions(model.mesh.nodes, model)["pharynx"].gap_mm


def settle_candidates(kind, model, grid=None) -> Candidates:
    """Settle every grid point of ``kind`` ("k", "a", "u" or "i") without the palate (and the
    [k] ones also with it), one batch each, and measure them."""
    from ..engine.simulate import equilibria

    grid = grid or DEFAULT_GRIDS[kind]
    rest = model.muscles.rest_lambda_mm()
    fractions = grid.points()
    lams = np.array([_lambda_for(rest, {**grid.fixed, **f}) for f in fractions])
    free = equilibria(lams, palate=False, model=model, raise_on_failure=False)
    pal = (equilibria(lams, palate=True, model=model, raise_on_failure=False) if kind == "k"
           else [None] * len(lams))
    gap0 = rest_pharynx_gap_mm(model)
    measures = [posture_measures(f, model, p, gap0) for f, p in zip(free, pal)]
    return Candidates(grid, fractions, lams, measures)


_VECTOR_KEYS = ("contact_regions",)
_SCALAR_KEYS = {"xmean", "x1", "x2", "x3", "x4", "high_x", "high_y", "depth", "palate_gap",
                "palate_place", "pharynx_gap", "pharynx_y", "pharynx_nearer", "strongest",
                *(f"F_{m}" for m in MUSCLES)}


def _broadcast(cands: Candidates, axis, ndim):
    """The candidates' scalar measures as arrays along ``axis`` of ``ndim`` dimensions."""
    shape = [1] * ndim
    shape[axis] = len(cands.measures)
    keys = _SCALAR_KEYS | {k for m in cands.measures for k in m
                           if k not in _VECTOR_KEYS and k != "settled"}
    out = {k: cands.column(k).reshape(shape) for k in keys}
    out["_unsettled"] = (~cands.settled).reshape(shape)
    return out


def _lexicographic(names, arrays, fixed=None):
    """Lexicographic choice over every combination of the candidates of ``names`` (arrays: one
    broadcast measures dict per name; ``fixed``: measures of targets already chosen, as 0-d).
    Returns (index tuple, {level: shortfall at the choice}, {criterion: shortfall})."""
    fixed = fixed or {}
    meas = {**arrays, **fixed}
    shape = np.broadcast_shapes(*(next(iter(a.values())).shape for a in arrays.values()))
    bad = np.zeros(shape, bool)
    for n in names:
        bad = bad | arrays[n]["_unsettled"]
    per_level, used = {}, []
    with np.errstate(invalid="ignore"):
        for c in CRITERIA:
            if not any(t in names for t in c.targets) or not all(t in meas for t in c.targets):
                continue
            s = np.nan_to_num(c.shortfall(*(meas[t] for t in c.targets)), nan=NOT_MEASURED)
            used.append(c)
            per_level[c.level] = per_level.get(c.level, 0.0) + np.broadcast_to(s, shape)
    force = sum(np.broadcast_to(arrays[n]["strongest"], shape) for n in names)
    keep = ~bad
    if not keep.any():
        raise RuntimeError(f"calibration of {names}: no candidate settles without a fold")
    for level in sorted(per_level):
        v = np.where(keep, per_level[level], np.inf)
        keep &= v <= v.min() + 1e-9
    k = np.unravel_index(int(np.argmin(np.where(keep, np.nan_to_num(force, nan=np.inf), np.inf))),
                         shape)
    # each criterion at the choice, from the chosen candidates' own measures
    at = {n: {key: np.broadcast_to(v, shape)[k].item() for key, v in arrays[n].items()}
          for n in names}
    at.update(fixed)
    with np.errstate(invalid="ignore"):
        crit = {c: float(np.nan_to_num(c.shortfall(*(at[t] for t in c.targets)), nan=NOT_MEASURED))
                for c in used}
    return (tuple(int(i) for i in k), {lv: float(per_level[lv][k]) for lv in per_level}, crit)


def select_targets(cands: dict) -> dict:
    """The lexicographic choice (module docstring) from settled candidates {kind: Candidates}:
    {name: candidate index}, and the shortfalls of the choice, {"levels": {level: shortfall},
    "criteria": [(Criterion, shortfall)]}."""
    back = {n: _broadcast(cands[GRID_OF[n]], i, len(BACK_GROUP)) for i, n in enumerate(BACK_GROUP)}
    ib, lev_b, crit_b = _lexicographic(BACK_GROUP, back)
    chosen = dict(zip(BACK_GROUP, ib))
    kb = {k: np.asarray(v).reshape(-1)[ib[0]] for k, v in back["k_back"].items()}
    front = {n: _broadcast(cands[GRID_OF[n]], i, len(FRONT_GROUP))
             for i, n in enumerate(FRONT_GROUP)}
    i_f, lev_f, crit_f = _lexicographic(FRONT_GROUP, front, {"k_back": kb})
    chosen.update(zip(FRONT_GROUP, i_f))
    levels = {lv: lev_b.get(lv, 0.0) + lev_f.get(lv, 0.0) for lv in set(lev_b) | set(lev_f)}
    return chosen, {"levels": levels, "criteria": list(crit_b.items()) + list(crit_f.items())}


# ---------------------------------------------------------------------------------------------
# the targets file
# ---------------------------------------------------------------------------------------------
def _measures_record(m):
    keys = ("depth", "xmean", "x1", "x2", "x3", "x4", "high_x", "high_y", "palate_gap",
            "palate_place", "pharynx_gap", "pharynx_nearer", "contact_junction", "contact_front",
            "contact_back", "strongest")
    rec = {k: round(float(m[k]), 3) for k in keys if k in m and np.isfinite(m[k])}
    if "contact_regions" in m:
        rec["contact_regions_mm"] = m["contact_regions"]
    rec["force_n"] = {mu: round(m[f"F_{mu}"], 3) for mu in MUSCLES}
    return rec


def calibrate_targets(model=None, path=None, verbose=True, write=True, grids=None) -> dict:
    """Recompute the five targets (module docstring) and write ``data/targets.json`` (or
    ``path``) with its provenance and the shortfall of every criterion; ``write=False`` only
    returns the document.  ``grids`` ({kind: Grid}) replaces the default grids (e.g. a coarse
    one for a quick check)."""
    import time

    from ..model.params import TongueModel

    t0 = time.perf_counter()
    model = model or TongueModel.default()
    grids = {**DEFAULT_GRIDS, **(grids or {})}
    rest = model.muscles.rest_lambda_mm()
    cands = {}
    for kind in ("k", "a", "u", "i"):
        cands[kind] = settle_candidates(kind, model, grids[kind])
        if verbose:
            print(f"{kind}: {len(cands[kind].fractions)} candidates settled "
                  f"({int(cands[kind].settled.sum())} without a fold)", flush=True)
    chosen, short = select_targets(cands)
    doc = {
        "description": "Targets: central commands λ (mm) per muscle (GGp, GGa, HG, STY, SL, IL, "
                       "VERT). A muscle at its rest λ (longest fibre at rest) makes force only "
                       "when stretched; 'silent' muscles sit at 1.1 × rest.",
        "provenance": {
            "procedure": "tongue_ti.studies.calibration.calibrate_targets(): every grid point of the "
                         "recruited muscles' λ (fractions of rest λ) settles without the palate "
                         "(the [k] ones also with it); the back targets (k_back, a, u) and then "
                         "the front ones (k_front, i) are chosen together, lexicographically by "
                         "the shortfalls of the criteria's levels 1-5, then by least force. "
                         "Postures only: no V1-[k]-V2 outcome is a goal",
            "levels": {str(k): v for k, v in LEVELS.items()},
            "grids": {k: {"recruits": list(g.recruits), "axes": [list(a) for a in g.axes],
                          "fixed": g.fixed} for k, g in grids.items()},
            "silent_fraction": SILENT_FRACTION,
            "model_params": {k: v for k, v in model.params.__dict__.items()
                             if isinstance(v, (int, float, str))},
        },
        "rest_lambda_mm": {m: round(float(rest[i]), 4) for i, m in enumerate(MUSCLES)},
        "targets": {},
        "shortfalls": {
            "levels": {str(lv): round(v, 3) for lv, v in sorted(short["levels"].items())},
            "criteria": [{"level": c.level, "criterion": c.text, "shortfall": round(s, 3),
                          "unit": c.unit} for c, s in short["criteria"]],
        },
    }
    for name in ("a", "i", "u", "k_front", "k_back"):
        c = cands[GRID_OF[name]]
        j = chosen[name]
        lam = c.lambdas_mm[j]
        doc["targets"][name] = {
            "lambda_mm": {m: _stored_mm(lam[i], rest[i]) for i, m in enumerate(MUSCLES)},
            "recruits": list(c.grid.recruits) + list(c.grid.fixed),
            "fractions_of_rest": {**c.grid.fixed, **c.fractions[j]},
            "measures": _measures_record(c.measures[j]),
        }
    doc["provenance"]["seconds"] = round(time.perf_counter() - t0, 1)
    if verbose:
        print(format_shortfalls(doc))
    if write:
        from ..model.control import TARGETS_PATH

        with open(path or TARGETS_PATH, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=1, ensure_ascii=False)
    return doc


def shortfall_text(row) -> str:
    """A criterion row's shortfall as words: "misses by 2.30 mm", or why it was not measured."""
    if row["shortfall"] >= NOT_MEASURED:
        return "not measured (no contact, or a posture that failed)"
    return f"misses by {row['shortfall']:.2f} {row['unit']}".rstrip()


def format_shortfalls(doc) -> str:
    """The chosen targets and every criterion that gives way, as text lines."""
    lines = []
    for name, e in doc["targets"].items():
        fr = ", ".join(f"{m} {v:.3f}" for m, v in e["fractions_of_rest"].items())
        lines.append(f"{name:8s} {fr}  (strongest muscle {e['measures']['strongest']:.2f} N)")
    missed = [c for c in doc["shortfalls"]["criteria"] if c["shortfall"] > 0]
    lines.append("every criterion holds" if not missed else "gives way:")
    for c in missed:
        lines.append(f"  level {c['level']}: {c['criterion']}: {shortfall_text(c)}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# the criteria of given targets (the speakers, tests, reports)
# ---------------------------------------------------------------------------------------------
def target_measures(model, targets) -> dict:
    """{name: posture_measures} of targets ({name: λ (7,)}), each settled without the palate (and
    the [k] ones with it), one batch each."""
    from ..engine.simulate import equilibria

    names = [n for n in ("a", "i", "u", "k_front", "k_back") if n in targets]
    lams = [np.asarray(targets[n], float) for n in names]
    free = equilibria(lams, palate=False, model=model, names=names, raise_on_failure=False)
    knames = [n for n in names if n.startswith("k")]
    pal = dict(zip(knames, equilibria([targets[n] for n in knames], palate=True, model=model,
                                      names=knames, raise_on_failure=False))) if knames else {}
    gap0 = rest_pharynx_gap_mm(model)
    return {n: posture_measures(f, model, pal.get(n), gap0) for n, f in zip(names, free)}


def target_criteria(model, targets) -> dict:
    """Which criteria the targets ({name: λ}) meet on ``model``: {name: [{"level", "criterion",
    "holds", "shortfall", "unit"}]}, each criterion listed under the first target it reads.  A
    posture that does not settle, folds an element or whose outline crosses itself fails level 0."""
    meas = target_measures(model, targets)
    out = {n: [] for n in meas}
    for n, m in meas.items():
        out[n].append({"level": 0, "criterion": "settles without a fold or a crossed outline", "holds": m["settled"],
                       "shortfall": 0.0 if m["settled"] else NOT_MEASURED, "unit": ""})
    for c in CRITERIA:
        if not all(t in meas for t in c.targets):
            continue
        if not all(meas[t]["settled"] for t in c.targets):
            s = NOT_MEASURED
        else:
            with np.errstate(invalid="ignore"):
                s = float(np.nan_to_num(c.shortfall(*(meas[t] for t in c.targets)),
                                        nan=NOT_MEASURED))
        s = round(min(s, NOT_MEASURED), 3)  # (a criterion holds when it misses by < 1 µm / mN)
        out[c.targets[0]].append({"level": c.level, "criterion": c.text, "holds": s <= 0.0,
                                  "shortfall": s, "unit": c.unit})
    return out


def format_criteria(doc) -> str:
    """The criteria of a calibrated targets document as text lines (what holds, what not)."""
    lines = []
    for name, rows in doc.get("criteria", {}).items():
        lines.append(name)
        for r in rows:
            miss = "" if r["holds"] else f" ({shortfall_text(r)})"
            lines.append(f"  {'holds' if r['holds'] else 'FAILS'}  level {r['level']}: "
                         f"{r['criterion']}{miss}")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Another speaker (issue 16): the same criteria, measured on that speaker's palate
# ---------------------------------------------------------------------------------------------
def calibrate_speaker(speaker_path, out=None, verbose=True, grids=None) -> dict:
    """Calibrate the five targets for a SPEECHart speaker (``TongueModel.from_speechart``) with
    the same criteria, measured on that speaker's own palate, junction and pharynx.  Writes
    ``out`` (JSON, the layout of ``data/targets.json``, plus ``speaker``, ``criteria`` per target
    and ``all_criteria_hold``) when given; returns the document.  ``simulate(...,
    targets=out, model=TongueModel.from_speechart(speaker_path))`` and ``tongue-ti simulate
    --speaker FILE --targets out`` read it.  ``grids``: as for :func:`calibrate_targets`."""
    import time
    from pathlib import Path

    from ..model.params import TongueModel
    from ..model.speechart import read_speechart

    t0 = time.perf_counter()
    sp = read_speechart(speaker_path)
    model = TongueModel.from_speechart(speaker_path)
    doc = calibrate_targets(model, verbose=verbose, write=False, grids=grids)
    targets = {n: [e["lambda_mm"][m] for m in MUSCLES] for n, e in doc["targets"].items()}
    criteria = target_criteria(model, targets)
    doc["speaker"] = {"name": sp.name, "file": str(Path(speaker_path)),
                      "junction_mm": [float(v) for v in velopalatal_junction_mm(model.vocal_tract)]}
    doc["criteria"] = criteria
    doc["all_criteria_hold"] = {n: all(r["holds"] for r in rows) for n, rows in criteria.items()}
    doc["provenance"]["speaker_procedure"] = (
        "tongue_ti.studies.calibration.calibrate_speaker(): the default criteria, measured on this "
        "speaker's palate, junction and pharyngeal wall")
    doc["provenance"]["seconds"] = round(time.perf_counter() - t0, 1)
    if out is not None:
        with open(out, "w", encoding="utf-8") as fh:
            json.dump(doc, fh, indent=1, ensure_ascii=False)
    return doc


def main(argv=None) -> int:
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m tongue_ti.studies.calibration",
                                 description="Recalibrate the five targets: the shipped ones "
                                 "(data/targets.json), or with --speaker those of a SPEECHart "
                                 "speaker, written to --out. Prints every criterion that gives "
                                 "way and by how much.")
    ap.add_argument("--speaker", metavar="FILE.xml", help="a SPEECHart speaker model file")
    ap.add_argument("--out", metavar="TARGETS.json",
                    help="where the targets go (default: data/targets.json; with --speaker "
                         "<speaker file stem>_targets.json)")
    args = ap.parse_args(argv)
    from pathlib import Path

    from ..errors import InputError

    if args.speaker is None:
        calibrate_targets(path=args.out)
        return 0
    out = Path(args.out) if args.out else Path(Path(args.speaker).stem + "_targets.json")
    if out.suffix.lower() != ".json":
        ap.error(f"--out {str(out)!r}: the targets file is JSON; give a name ending in .json")
    if not (out.parent if str(out.parent) else Path(".")).is_dir():
        ap.error(f"--out {str(out)!r}: directory {str(out.parent)!r} does not exist")
    try:
        doc = calibrate_speaker(args.speaker, out)
    except InputError as exc:
        print(f"python -m tongue_ti.studies.calibration: error: {exc}", file=sys.stderr)
        return 2
    print(format_criteria(doc))
    print(f"wrote {out} ({doc['provenance']['seconds']:.0f} s)")
    return 0


if __name__ == "__main__":  # pragma: no cover - a maintenance command
    import sys

    sys.exit(main())
