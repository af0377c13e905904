"""The grid of a stability map (:mod:`tongue_ti.studies.stability`): its two axes, the [k]
target of each point, and what a map's orientations say over the ±5 % neighbourhood of the
shipped target (shares, nearest reversals)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, InputTypeError, check_real
from ..model.muscles import MUSCLES
from ..paper.judges_k_target import SMALL_SHIFT
from ..paper.judges_verdicts import EDGE_BAND

FULL_N, FULL_HALF_RANGE = 21, 0.25     # 21 x 21, ±25 % of rest λ, steps of 2.5 %
QUICK_N, QUICK_HALF_RANGE = 5, 0.10    # 5 x 5, ±10 %, steps of 5 %
NEIGHBOURHOOD = SMALL_SHIFT            # the ±5 % neighbourhood (judges.SMALL_SHIFT, 0.05)
OUTSIDE = "outside λ range"            # status of a point that is not run
GRID_TOL = 1e-9                       # grid values equal to 0 or ±0.05 up to float noise


def _check_axis(name, values):
    if isinstance(values, (str, bytes)) or np.ndim(values) != 1:
        raise InputTypeError(name, values, "a sequence of fractions of rest λ, e.g. "
                             "(-0.05, 0, 0.05)", "is not a 1-D sequence of numbers")
    vals = []
    for k, v in enumerate(values):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise InputTypeError(f"{name}[{k}]", v, "a number in (-1, 1) (fraction of rest λ)",
                                 f"is a {type(v).__name__}, not a number")
        if not math.isfinite(float(v)) or not -1.0 < float(v) < 1.0:
            raise InputError(f"{name}[{k}]", v, "a finite number in (-1, 1) (fraction of "
                             "rest λ)", "is not a finite number in (-1, 1)"
                             if not math.isfinite(float(v)) else "is out of range")
        vals.append(float(v))
    if not vals:
        raise InputError(name, values, "at least 1 value", "is empty")
    if any(b <= a for a, b in zip(vals, vals[1:])):
        raise InputError(name, values, "strictly increasing values", "is not increasing")
    return tuple(vals)


@dataclass(frozen=True)
class StabilityGrid:
    """The grid of a stability map (see the module's docstring for what its axes do to the
    target).

    Attributes
    ----------
    balance : tuple of float
        The balance values b (fractions of rest λ, strictly increasing, within (−1, 1)).
    strength : tuple of float
        The strength values s (likewise).

    Raises
    ------
    tongue_ti.errors.InputError
        On construction, for an axis that is empty, not increasing or out of range.
    """

    balance: tuple
    strength: tuple

    def __post_init__(self):
        object.__setattr__(self, "balance", _check_axis("balance", self.balance))
        object.__setattr__(self, "strength", _check_axis("strength", self.strength))

    @classmethod
    def centred(cls, n=FULL_N, half_range=FULL_HALF_RANGE, n_strength=None,
                half_range_strength=None) -> "StabilityGrid":
        """A grid centred on the shipped target.

        Parameters
        ----------
        n : int
            Balance values, evenly spaced over ±``half_range``; an odd count puts the shipped
            target (0, 0) on the grid, 1 is the shipped target alone.
        half_range : float
            The balance axis's half range (fraction of rest λ, in [0, 1)).
        n_strength : int, optional
            Strength values (default ``n``).
        half_range_strength : float, optional
            The strength axis's half range (default ``half_range``).

        Returns
        -------
        StabilityGrid
        """
        n_strength = n if n_strength is None else n_strength
        half_s = half_range if half_range_strength is None else half_range_strength
        axes = []
        for pname, count, half in (("n", n, half_range), ("n_strength", n_strength, half_s)):
            if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 1:
                raise InputError(pname, count, "a whole number >= 1 (grid points per axis)",
                                 "is not a whole number >= 1")
            hname = "half_range" if pname == "n" else "half_range_strength"
            check_real(hname, half, "a finite number in [0, 1) (fraction of rest λ)",
                       lo=0.0, hi=0.999)
            if count == 1:
                axes.append((0.0,))
            else:
                v = np.linspace(-float(half), float(half), int(count))
                if count % 2:
                    v[count // 2] = 0.0  # exactly
                axes.append(tuple(float(x) for x in v))
            if count > 1 and half == 0:
                raise InputError(hname, half, "more than 0 when the axis has several points",
                                 "gives repeated points")
        return cls(balance=axes[0], strength=axes[1])

    @property
    def shape(self) -> tuple:
        """(len(strength), len(balance)): maps are indexed [strength, balance]."""
        return (len(self.strength), len(self.balance))

    def points(self) -> list:
        """The grid points in run order (strength outer, balance inner).

        Returns
        -------
        list of tuple
            (balance, strength) pairs.
        """
        return [(b, s) for s in self.strength for b in self.balance]

    def index(self, balance, strength):
        """Where a point lies on the grid.

        Parameters
        ----------
        balance, strength : float
            The point.

        Returns
        -------
        tuple of int or None
            (i_strength, j_balance), or None when the point is not on the grid.
        """
        jb = [j for j, b in enumerate(self.balance) if abs(b - balance) <= GRID_TOL]
        js = [i for i, s in enumerate(self.strength) if abs(s - strength) <= GRID_TOL]
        return (js[0], jb[0]) if jb and js else None


def full_grid() -> StabilityGrid:
    """The full report's grid: 21 × 21, b and s over ±0.25 (steps of 0.025)."""
    return StabilityGrid.centred(FULL_N, FULL_HALF_RANGE)


def quick_grid() -> StabilityGrid:
    """Quick mode's grid: 5 × 5, b and s over ±0.10 (steps of 0.05)."""
    return StabilityGrid.centred(QUICK_N, QUICK_HALF_RANGE)


def recruited_muscles(target_lambda_mm, rest_lambda_mm) -> tuple:
    """The muscles a target recruits: λ below the rest λ (GGp, STY, IL for both [k] targets).

    Parameters
    ----------
    target_lambda_mm, rest_lambda_mm : array_like
        (7,) the target's and the rest λ (mm).

    Returns
    -------
    tuple of str
    """
    lam, rest = np.asarray(target_lambda_mm, float), np.asarray(rest_lambda_mm, float)
    return tuple(m for m, a, r in zip(MUSCLES, lam, rest) if a < r)


def _delta_mm(balance, strength, base_lambda_mm, rest_lambda_mm) -> np.ndarray:
    from ..model.control import shift_vector  # Figures 12-13's GGp/STY direction (shifted_target)

    rest = np.asarray(rest_lambda_mm, float)
    d = balance * rest[MUSCLES.index("GGp")] * shift_vector("backward")
    for m in recruited_muscles(base_lambda_mm, rest):
        k = MUSCLES.index(m)
        d[k] -= strength * rest[k]
    return d


def target_lambda_mm(balance, strength, base_lambda_mm, rest_lambda_mm) -> np.ndarray:
    """The [k] target of one grid point (see the module's docstring).

    Parameters
    ----------
    balance, strength : float
        The point (fractions of rest λ).
    base_lambda_mm, rest_lambda_mm : array_like
        (7,) the shipped target and the rest λ (mm).

    Returns
    -------
    numpy.ndarray
        (7,) λ (mm).
    """
    return np.asarray(base_lambda_mm, float) + _delta_mm(balance, strength, base_lambda_mm,
                                                         rest_lambda_mm)


def neighbourhood_share(grid, orientation, loop_area_mm2=None, *, half=NEIGHBOURHOOD,
                        edge_mm2=None) -> dict:
    """How much of the shipped target's neighbourhood keeps node 3's loop orientation.

    The neighbourhood is the grid points with −half ≤ b ≤ half and −half ≤ s ≤ half.

    Parameters
    ----------
    grid : StabilityGrid
        The grid; it must hold the shipped target (0, 0).
    orientation : array_like
        (n_strength, n_balance) +1 / −1 / 0 (0: not measured).
    loop_area_mm2 : array_like, optional
        (n_strength, n_balance) the signed loop areas (mm²), for the uncertain points.
    half : float
        The neighbourhood's half width (fraction of rest λ; 0.05).
    edge_mm2 : float, optional
        A loop whose area is at most this (default :data:`tongue_ti.paper.judges.EDGE_BAND`'s mm²)
        is uncertain: last-bit differences could flip its orientation.

    Returns
    -------
    dict
        ``points`` (in the neighbourhood), ``measured``, ``kept``, ``share`` (kept /
        measured; NaN when none is measured or the centre is not), ``centre`` (its
        orientation, +1 / −1 / 0), ``half`` and, with areas, ``uncertain`` (the measured
        points within the edge band), ``edge_mm2``, ``share_low`` / ``share_high`` (the share
        with all of them counted as reversed / kept).

    Raises
    ------
    tongue_ti.errors.InputError
        For an ``orientation`` of the wrong shape or a grid without the shipped target.
    """
    o = np.asarray(orientation)
    if o.shape != grid.shape:
        raise InputError("orientation", o.shape, f"an array of shape {grid.shape} (strength, "
                         "balance)", "has the wrong shape")
    centre = grid.index(0.0, 0.0)
    if centre is None:
        raise InputError("grid", grid, "a grid with balance 0 and strength 0 (the shipped "
                         "target) among its points", "misses the shipped target")
    check_real("half", half, "a finite number >= 0 (fraction of rest λ)", lo=0.0)
    ib = np.array([abs(b) <= half + GRID_TOL for b in grid.balance])
    js = np.array([abs(s) <= half + GRID_TOL for s in grid.strength])
    mask = js[:, None] & ib[None, :]
    c = int(o[centre])
    pts = int(mask.sum())
    meas = mask & (o != 0)
    out = {"points": pts, "measured": int(meas.sum()), "centre": c, "half": float(half),
           "kept": int((meas & (o == c)).sum()) if c else 0}
    out["share"] = out["kept"] / out["measured"] if c and out["measured"] else float("nan")
    if loop_area_mm2 is not None and c:
        band = EDGE_BAND["mm²"] if edge_mm2 is None else float(edge_mm2)
        a = np.abs(np.asarray(loop_area_mm2, float))
        unc = meas & (a <= band)
        n_unc = int(unc.sum())
        sure_kept = int((meas & (o == c) & ~unc).sum())
        out.update(uncertain=n_unc, edge_mm2=band,
                   share_low=sure_kept / out["measured"],
                   share_high=(sure_kept + n_unc) / out["measured"])
    return out


def nearest_reversals(grid, orientation) -> dict:
    """How far from the shipped target the loop first reverses, along each axis.

    Parameters
    ----------
    grid : StabilityGrid
        The grid; it must hold the shipped target (0, 0).
    orientation : array_like
        (n_strength, n_balance) +1 / −1 / 0 (0: not measured).

    Returns
    -------
    dict
        The distance (fraction of rest λ) to the nearest grid point whose orientation is the
        opposite of the centre's: ``backward`` (b > 0, s = 0), ``forward`` (b < 0),
        ``stronger`` (s > 0, b = 0), ``weaker`` (s < 0), None where no point of that half-axis
        reverses, with ``*_searched`` the furthest measured point of that half-axis and
        ``*_unmeasured`` the points left out (failed or not run); ``balance`` /
        ``strength`` the nearer of the two sides; ``anywhere`` (and ``anywhere_point``) the
        nearest reversed point of the whole map (Euclidean in (b, s)); ``centre``.
    """
    o = np.asarray(orientation)
    centre = grid.index(0.0, 0.0)
    if centre is None:
        raise InputError("grid", grid, "a grid with balance 0 and strength 0 among its points",
                         "misses the shipped target")
    i0, j0 = centre
    c = int(o[centre])
    out = {"centre": c}
    b, s = np.asarray(grid.balance), np.asarray(grid.strength)
    sides = {"backward": [(i0, j) for j in range(j0 + 1, len(b))],
             "forward": [(i0, j) for j in range(j0 - 1, -1, -1)],
             "stronger": [(i, j0) for i in range(i0 + 1, len(s))],
             "weaker": [(i, j0) for i in range(i0 - 1, -1, -1)]}
    for name, cells in sides.items():
        dist = (lambda ij: abs(b[ij[1]])) if name in ("backward", "forward") else \
            (lambda ij: abs(s[ij[0]]))
        found, searched, unmeasured = None, 0.0, 0
        for ij in cells:
            if o[ij] == 0:
                unmeasured += 1
                continue
            if c and o[ij] == -c:
                found = float(dist(ij))
                break
            searched = float(dist(ij))
        out[name] = found
        out[f"{name}_searched"] = searched
        out[f"{name}_unmeasured"] = unmeasured
    for axis, (a, z) in (("balance", ("backward", "forward")),
                         ("strength", ("stronger", "weaker"))):
        ds = [out[k] for k in (a, z) if out[k] is not None]
        out[axis] = min(ds) if ds else None
    rev = np.argwhere(o == -c) if c else np.empty((0, 2), int)
    if len(rev):
        d = [math.hypot(b[j], s[i]) for i, j in rev]
        k = int(np.argmin(d))
        out["anywhere"] = float(d[k])
        out["anywhere_point"] = (float(b[rev[k][1]]), float(s[rev[k][0]]))
    else:
        out["anywhere"], out["anywhere_point"] = None, None
    return out
