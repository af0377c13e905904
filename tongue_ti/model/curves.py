"""Plane curves and point arrays (mm) for the geometry generators: splines through control
points, arc-length resampling, ray hits, shoelace areas, the vertical gap to a polyline, and the
read-only array copies the geometry's frozen dataclasses hold."""
from __future__ import annotations

import numpy as np

__all__ = ["polygon_area_mm2"]


def read_only(a, dtype=float) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.flags.writeable = False
    return arr


def arrays_match(a: np.ndarray, b: np.ndarray, atol: float) -> bool:
    """Same dtype and shape, and equal (``atol`` 0) or within ``atol`` element-wise."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if atol == 0.0:
        return bool(np.array_equal(a, b))
    return bool(np.all(np.abs(a - b) <= atol))


def catmull_rom(ctrl, per_segment: int = 16) -> np.ndarray:
    """Centripetal Catmull-Rom spline through the control points (passes through every one)."""
    p = np.asarray(ctrl, dtype=float)
    if len(p) < 3:
        t = np.linspace(0.0, 1.0, per_segment + 1)[:, None]
        return p[0] + t * (p[1] - p[0])
    ext = np.vstack([2 * p[0] - p[1], p, 2 * p[-1] - p[-2]])
    out = [p[:1]]
    for i in range(1, len(ext) - 2):
        p0, p1, p2, p3 = ext[i - 1], ext[i], ext[i + 1], ext[i + 2]
        t0 = 0.0
        t1 = t0 + max(np.linalg.norm(p1 - p0), 1e-9) ** 0.5
        t2 = t1 + max(np.linalg.norm(p2 - p1), 1e-9) ** 0.5
        t3 = t2 + max(np.linalg.norm(p3 - p2), 1e-9) ** 0.5
        t = np.linspace(t1, t2, per_segment + 1)[1:, None]
        a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1
        a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2
        a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3
        b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2
        b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3
        out.append((t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2)
    return np.vstack(out)


def _arclength(poly) -> np.ndarray:
    seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def at_fraction(poly, fractions) -> np.ndarray:
    """Points at the given arc-length fractions (0..1) of a polyline."""
    s = _arclength(poly)
    target = np.asarray(fractions, dtype=float) * s[-1]
    return np.column_stack([np.interp(target, s, poly[:, 0]), np.interp(target, s, poly[:, 1])])


def resample(poly, n: int) -> np.ndarray:
    return at_fraction(poly, np.linspace(0.0, 1.0, n))


def smooth(ctrl, per_segment: int) -> np.ndarray:
    return catmull_rom(ctrl, per_segment)


def ray_hit(origin, direction, poly) -> np.ndarray:
    """First intersection of the ray origin + t*direction (t > 0) with a polyline."""
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    a, b = poly[:-1], poly[1:]
    e = b - a
    denom = d[0] * e[:, 1] - d[1] * e[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        w = a - o
        t = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / denom
        s = (w[:, 0] * d[1] - w[:, 1] * d[0]) / denom
    ok = np.isfinite(t) & (t > 0) & (s >= -1e-12) & (s <= 1 + 1e-12)
    if not ok.any():
        raise ValueError("fan ray does not meet the dorsal contour; check GeometryParams")
    k = np.flatnonzero(ok)[np.argmin(t[ok])]
    return o + t[k] * d


def signed_area(xy) -> float:
    xy = np.asarray(xy, float)
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def polygon_area_mm2(xy) -> float:
    """Signed shoelace area (mm^2) of a closed polygon (positive if counter-clockwise).

    A repeated closing point is allowed.
    """
    return signed_area(xy)


def curve_y_above(poly, x, y) -> float:
    """Vertical gap (mm) from (x, y) to the crossing of the polyline at abscissa x.

    Among several crossings the one nearest in height is taken; nan if none.
    """
    a, b = poly[:-1], poly[1:]
    lo = np.minimum(a[:, 0], b[:, 0])
    hi = np.maximum(a[:, 0], b[:, 0])
    sel = (x >= lo) & (x <= hi) & (hi > lo)
    if not sel.any():
        return float("nan")
    a, b = a[sel], b[sel]
    t = (x - a[:, 0]) / (b[:, 0] - a[:, 0])
    yc = a[:, 1] + t * (b[:, 1] - a[:, 1])
    gaps = yc - y
    return float(gaps[np.argmin(np.abs(gaps))])
