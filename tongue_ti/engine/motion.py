"""Jaw and hyoid motion as inputs of a run: :class:`Motion` (a schedule of jaw angle, hyoid
offset and, for drawing, lip protrusion and rotation), built from ``simulate``'s ``jaw_deg``,
``hyoid_mm``, ``lip_protrusion_mm``, ``lip_rotation_deg`` or ``motion_knots``, and written
into the kernels' schedule (``lam_v`` columns ``LV_*``, ``par`` columns ``P_MOTION`` …).

What moves and the sign conventions: :mod:`tongue_ti.model.jaw` (positive jaw angle = opening,
counter-clockwise about the condyle in the model frame; hyoid offset (dx, dy) mm, x posterior,
y up).  A value per target of the V1-[k]-V2 sequence is held while its target is held and
ramps while λ ramps, between the same knots; a single value is held from the start (the start
posture settles with it).  ``motion_knots`` give the knots themselves.  Between two knots the
values move linearly (``ramp="linear"``, the default, as λ does) or along a half cosine
(``"cosine"``: SPEECHart's ramp of the jaw, ``jaw_trans.m``, with no jump of velocity at either
end, which the kernels follow by :data:`RAMP_PIECES` linear pieces).  The lips do not touch the
tongue: they are drawn.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Motion", "MOTION_KEYS", "MOTION_LIMITS", "sequence_motion", "knots_motion",
           "result_motion", "kernel_schedule", "SLOTS"]

# the keywords of simulate() that move a bone, their limits (a wider value is refused) and
# whether each value is a pair (the hyoid's (dx, dy))
MOTION_KEYS = ("jaw_deg", "hyoid_mm", "lip_protrusion_mm", "lip_rotation_deg")
MOTION_LIMITS = {"jaw_deg": (-20.0, 40.0), "hyoid_mm": (-20.0, 20.0),
                 "lip_protrusion_mm": (-20.0, 20.0), "lip_rotation_deg": (-45.0, 45.0)}
SLOTS = ("V1", "C", "V2")  # the targets of a sequence, by place (keys of a per-target dict)
RAMPS = ("cosine", "linear")
RAMP_PIECES = 12  # linear pieces of a half-cosine ramp in the kernels' schedule


@dataclass(frozen=True, eq=False)
class Motion:
    """A schedule of the bones: knot times (K,) s, and at each knot the jaw angle (deg,
    positive = opening), the hyoid offset (K, 2) mm, the lip protrusion (mm, forward) and the
    lower lip's rotation (deg); between the knots along a half cosine (``ramp="cosine"``) or
    linear (``"linear"``), held outside them."""

    times_s: np.ndarray
    jaw_deg: np.ndarray
    hyoid_mm: np.ndarray
    lip_protrusion_mm: np.ndarray
    lip_rotation_deg: np.ndarray
    ramp: str = "linear"

    @staticmethod
    def held(jaw_deg=0.0, hyoid_mm=(0.0, 0.0), lip_protrusion_mm=0.0, lip_rotation_deg=0.0):
        """The motion that holds these values from t = 0 on."""
        return Motion(np.zeros(1), np.array([float(jaw_deg)]),
                      np.asarray(hyoid_mm, float).reshape(1, 2),
                      np.array([float(lip_protrusion_mm)]), np.array([float(lip_rotation_deg)]))

    @property
    def moves_tongue(self) -> bool:
        """Whether the jaw or the hyoid leave their rest anywhere (the lips move no tongue)."""
        return bool(np.any(self.jaw_deg != 0.0) or np.any(self.hyoid_mm != 0.0))

    @property
    def is_rest(self) -> bool:
        """Nothing moves, the lips included."""
        return not (self.moves_tongue or np.any(self.lip_protrusion_mm != 0.0)
                    or np.any(self.lip_rotation_deg != 0.0))

    def at(self, t_s) -> dict:
        """{field: value at times ``t_s``}: ``jaw_deg`` (T,), ``hyoid_mm`` (T, 2),
        ``lip_protrusion_mm``, ``lip_rotation_deg`` (T,), as the kernels interpolate them."""
        t = np.atleast_1d(np.asarray(t_s, float))
        c = self.ramp == "cosine"
        return {"jaw_deg": interp_right(self.times_s, self.jaw_deg, t, c),
                "hyoid_mm": np.stack([interp_right(self.times_s, self.hyoid_mm[:, k], t, c)
                                      for k in range(2)], -1),
                "lip_protrusion_mm": interp_right(self.times_s, self.lip_protrusion_mm, t, c),
                "lip_rotation_deg": interp_right(self.times_s, self.lip_rotation_deg, t, c)}

    def kernel_times(self) -> np.ndarray:
        """The knot times the kernels' schedule needs to follow this motion: its knots, and
        :data:`RAMP_PIECES` − 1 more inside each half-cosine ramp."""
        t = self.times_s
        if self.ramp != "cosine" or len(t) < 2:
            return t.copy()
        v = np.column_stack([self.jaw_deg, self.hyoid_mm])
        out = [t[:1]]
        for i in range(len(t) - 1):
            if t[i + 1] > t[i] and np.any(v[i + 1] != v[i]):
                out.append(t[i] + (t[i + 1] - t[i]) * np.arange(1, RAMP_PIECES) / RAMP_PIECES)
            out.append(t[i + 1:i + 2])
        return np.concatenate(out)

    def start(self) -> tuple:
        """(jaw_deg, dx, dy) at t = 0: what the start posture settles with."""
        v = self.at(0.0)
        return (float(v["jaw_deg"][0]), float(v["hyoid_mm"][0, 0]), float(v["hyoid_mm"][0, 1]))

    def to_dict(self) -> dict:
        """The schedule as lists (a result's ``config["motion"]``, JSON and TOML friendly)."""
        return {"times_s": self.times_s.tolist(), "jaw_deg": self.jaw_deg.tolist(),
                "hyoid_mm": self.hyoid_mm.tolist(),
                "lip_protrusion_mm": self.lip_protrusion_mm.tolist(),
                "lip_rotation_deg": self.lip_rotation_deg.tolist(), "ramp": self.ramp}

    @staticmethod
    def from_dict(d) -> "Motion":
        """The inverse of :meth:`to_dict`."""
        t = np.asarray(d["times_s"], float)
        zeros = np.zeros(len(t))
        return Motion(t, np.asarray(d.get("jaw_deg", zeros), float),
                      np.asarray(d.get("hyoid_mm", np.zeros((len(t), 2))), float).reshape(-1, 2),
                      np.asarray(d.get("lip_protrusion_mm", zeros), float),
                      np.asarray(d.get("lip_rotation_deg", zeros), float),
                      str(d.get("ramp", "linear")))


def interp_right(times, values, t, cosine=False):
    """Values at t between the knots, linear as the kernels' schedule gives them
    (``lambda_at``), or along a half cosine (``cosine``): held before the first and after the
    last knot; at a repeated knot time the later value."""
    times, values = np.asarray(times, float), np.asarray(values, float)
    t = np.asarray(t, float)
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1)
    j = np.minimum(i + 1, len(times) - 1)
    span = times[j] - times[i]
    s = np.where(span > 0, (t - times[i]) / np.where(span > 0, span, 1.0), 0.0)
    if cosine:
        s = 0.5 * (1.0 - np.cos(np.pi * s))
    out = (1.0 - s) * values[i] + s * values[j]
    return np.where(t >= times[-1], values[-1], np.where(t <= times[0], values[0], out))


def _number(key, value, where):
    from ..errors import InputTypeError, check_real

    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputTypeError(where, value, f"a number ({_unit(key)})", f"is a {type(value).__name__}")
    lo, hi = MOTION_LIMITS[key]
    return check_real(where, value, f"a number in [{lo:g}, {hi:g}] {_unit(key)}", lo=lo, hi=hi)


def _unit(key):
    return key.rsplit("_", 1)[1]


def _value(key, value, where):
    """One target's value of ``key``: a number, or for the hyoid a pair (dx, dy) (a number is
    (0, value): vertical)."""
    if key != "hyoid_mm":
        return _number(key, value, where)
    if isinstance(value, (list, tuple, np.ndarray)):
        from ..errors import InputError

        if len(value) != 2:
            raise InputError(where, value, "a pair (dx, dy) of mm, or a number (dy)",
                             f"has {len(value)} values")
        return (_number(key, value[0], f"{where}[0]"), _number(key, value[1], f"{where}[1]"))
    return (0.0, _number(key, value, where))


def per_target(key, spec, seq) -> list:
    """The value of ``key`` at the sequence's V1, C and V2 from a spec: None (rest), one value
    (held from the start), or {target: value} by target name (``a``, ``k_back``, ``k`` for the
    [k] target whatever it is) or place (``V1``, ``C``, ``V2``, which win over a name); a
    target not named is at rest."""
    from ..errors import UnknownNameError

    rest = (0.0, 0.0) if key == "hyoid_mm" else 0.0
    if spec is None:
        return [rest] * 3
    if not isinstance(spec, dict):
        v = _value(key, spec, key)
        return [v] * 3
    names = (seq.v1, seq.consonant_target, seq.v2)
    valid = sorted(set(names) | {"k"} | set(SLOTS))
    out = [rest] * 3
    by_slot = {}
    for k, v in spec.items():
        if not isinstance(k, str):
            raise UnknownNameError(f"{key} target", k, ", ".join(valid), "is not a target name")
        if k.upper() in SLOTS:
            by_slot[SLOTS.index(k.upper())] = _value(key, v, f"{key}[{k!r}]")
            continue
        places = [i for i, n in enumerate(names) if n == k or (k == "k" and i == 1)]
        if not places:
            raise UnknownNameError(f"{key} target", k, ", ".join(valid),
                                   f"is not a target of [{seq.text}]")
        for i in places:
            out[i] = _value(key, v, f"{key}[{k!r}]")
    for i, v in by_slot.items():
        out[i] = v
    return out


def check_ramp(ramp) -> str:
    """``ramp`` checked: one of :data:`RAMPS`."""
    if ramp not in RAMPS:
        from ..errors import InputError

        raise InputError("motion_ramp", ramp, " or ".join(repr(r) for r in RAMPS))
    return ramp


def sequence_motion(seq, knots_s, ramp="linear", **specs):
    """The Motion of a V1-[k]-V2 run from :data:`MOTION_KEYS` specs (:func:`per_target`) on the
    λ knots of :func:`tongue_ti.model.control.sequence_schedule` (V1, V1, C, C, V2, V2), ramped
    as ``ramp`` says, or None when nothing moves."""
    from ..errors import UnknownNameError

    unknown = sorted(set(specs) - set(MOTION_KEYS))
    if unknown:
        raise UnknownNameError("motion", unknown[0], ", ".join(MOTION_KEYS), "is not a motion input")
    if all(specs.get(k) is None for k in MOTION_KEYS):
        return None
    vals = {k: per_target(k, specs.get(k), seq) for k in MOTION_KEYS}
    place = [0, 0, 1, 1, 2, 2]  # the target each λ knot belongs to
    m = Motion(np.asarray(knots_s, float).copy(),
               *(np.array([vals[k][i] for i in place], float) for k in MOTION_KEYS),
               ramp=check_ramp(ramp))
    return None if m.is_rest else m


def knots_motion(knots, ramp="linear") -> Motion:
    """A Motion from rows (time_s, jaw_deg, hyoid_dx_mm, hyoid_dy_mm[, lip_protrusion_mm,
    lip_rotation_deg]): times non-decreasing from 0 on, each value within
    :data:`MOTION_LIMITS`; between them as ``ramp`` says."""
    from ..errors import InputError

    if isinstance(knots, Motion):
        return knots
    try:
        a = np.asarray(knots, dtype=float)
    except (TypeError, ValueError):
        a = np.zeros((0, 0))
    if a.ndim != 2 or a.shape[1] not in (4, 6) or len(a) == 0:
        raise InputError("motion_knots", knots, "rows (time_s, jaw_deg, hyoid_dx_mm, "
                         "hyoid_dy_mm[, lip_protrusion_mm, lip_rotation_deg])",
                         f"has shape {a.shape}")
    t = a[:, 0]
    if not np.all(np.isfinite(t)) or t[0] < 0 or np.any(np.diff(t) < 0):
        raise InputError("motion_knots", t.tolist(), "finite, non-decreasing times from 0 s on",
                         "holds bad times")
    cols = {"jaw_deg": a[:, 1], "hyoid_mm": a[:, 2:4]}
    if a.shape[1] == 6:
        cols.update(lip_protrusion_mm=a[:, 4], lip_rotation_deg=a[:, 5])
    for key, v in cols.items():
        lo, hi = MOTION_LIMITS[key]
        if not (np.all(np.isfinite(v)) and np.all((v >= lo) & (v <= hi))):
            raise InputError(f"motion_knots ({key})", np.asarray(v).tolist(),
                             f"finite values in [{lo:g}, {hi:g}] {_unit(key)}", "holds one outside")
    zeros = np.zeros(len(t))
    return Motion(t.copy(), cols["jaw_deg"].copy(), cols["hyoid_mm"].copy(),
                  cols.get("lip_protrusion_mm", zeros).copy(),
                  cols.get("lip_rotation_deg", zeros).copy(), ramp=check_ramp(ramp))


def kernel_schedule(times_s, lambdas_mm, motion=None):
    """The kernels' schedule of one run: (times (K',), values (K', LAM_WIDTH)): the λ knots
    with the jaw angle (rad) and the hyoid offset (mm) beside them (layout.LV_*), at the union
    of the λ and the motion knots (each interpolated at the other's, :func:`interp_right`).
    Without a motion that moves the tongue: λ's own knots, the motion columns zero."""
    from ..kernels.layout import LAM_WIDTH, LV_HYOID_X, LV_HYOID_Y, LV_JAW, N_MUSCLES

    t = np.asarray(times_s, float)
    lam = np.asarray(lambdas_mm, float).reshape(len(t), N_MUSCLES)
    if motion is not None and motion.moves_tongue and not np.array_equal(motion.kernel_times(), t):
        extra = np.setdiff1d(motion.kernel_times(), t)
        merged = np.sort(np.concatenate([t, extra]), kind="stable")
        own = np.isin(merged, t)
        lam_m = np.empty((len(merged), N_MUSCLES))
        lam_m[own] = lam  # λ's own knots, repeated times included, in order
        lam_m[~own] = np.stack([interp_right(t, lam[:, k], merged[~own])
                                for k in range(N_MUSCLES)], -1)
        t, lam = merged, lam_m
    out = np.zeros((len(t), LAM_WIDTH))
    out[:, :N_MUSCLES] = lam
    if motion is not None and motion.moves_tongue:
        v = motion.at(t)
        out[:, LV_JAW] = np.radians(v["jaw_deg"])
        out[:, LV_HYOID_X] = v["hyoid_mm"][:, 0]
        out[:, LV_HYOID_Y] = v["hyoid_mm"][:, 1]
    return t, out


def result_motion(result):
    """The Motion a result ran with (its ``config["motion"]``), or None."""
    d = (getattr(result, "config", None) or {}).get("motion")
    return Motion.from_dict(d) if d else None


def result_condyle_mm(result):
    """(2,) the condyle of a result's run (its ``config["motion"]``), or None."""
    d = (getattr(result, "config", None) or {}).get("motion") or {}
    return np.asarray(d["condyle_mm"], float) if "condyle_mm" in d else None


def motion_key(motion_start, rig) -> tuple | None:
    """What a settled posture depends on of a held motion (jaw, dx, dy) and the rig, for the
    equilibrium caches; None when nothing moves (the keys of the postures at rest)."""
    if motion_start is None or not any(motion_start):
        return None
    return (tuple(round(float(v), 9) for v in motion_start),
            tuple(round(float(v), 9) for v in rig.condyle_mm),
            tuple(round(float(v), 9) for v in rig.glide_mm_per_deg))


def write_schedule(state, b, times_s, values):
    """Row ``b`` of the kernels' schedule (``state.lam_t``, ``state.lam_v``) from knots (K,)
    and values (K, LAM_WIDTH), held past its last knot; the arrays grow when K is longer than
    they are (the other rows held past their last knot too)."""
    t, v = np.asarray(times_s, float), np.asarray(values, float)
    K, K_old = len(t), state.lam_t.shape[1]
    if K_old < K:
        pad = np.arange(1, K - K_old + 1) * 1e-9
        state.lam_t = np.concatenate([state.lam_t, state.lam_t[:, -1:] + pad], axis=1)
        state.lam_v = np.concatenate([state.lam_v, np.repeat(state.lam_v[:, -1:], K - K_old,
                                                               axis=1)], axis=1)
    K_max = state.lam_t.shape[1]
    state.lam_t[b, :K] = t
    state.lam_v[b, :K] = v
    state.lam_t[b, K:] = t[-1] + np.arange(1, K_max - K + 1) * 1e-9
    state.lam_v[b, K:] = v[-1]


def set_rig(state, rig, rows=slice(None)):
    """The rig's part of the kernels' arrays: each node's weights (``support``), each bony
    point's bone (``pt_node`` < 0) and the condyle and its glide (``par``)."""
    from ..kernels import layout

    state.support[rows, :, layout.SUP_MANDIBLE] = rig.node_weights[:, 0]
    state.support[rows, :, layout.SUP_HYOID] = rig.node_weights[:, 1]
    codes = {"skull": layout.PT_SKULL, "mandible": layout.PT_MANDIBLE, "hyoid": layout.PT_HYOID,
             "hyoid+mandible": layout.PT_HYOID_JAW}
    pts = state.muscles.pt_node
    for j, carrier in enumerate(rig.point_carriers[:len(pts)]):
        if carrier is not None and pts[j] < 0:
            pts[j] = codes[carrier]
    state.par[rows, layout.P_CONDYLE_X] = rig.condyle_mm[0]
    state.par[rows, layout.P_CONDYLE_Y] = rig.condyle_mm[1]
    per_rad = 180.0 / np.pi
    state.par[rows, layout.P_GLIDE_X] = rig.glide_mm_per_deg[0] * per_rad
    state.par[rows, layout.P_GLIDE_Y] = rig.glide_mm_per_deg[1] * per_rad


def config_entry(motion, rig) -> dict:
    """A result's ``config["motion"]``: the schedule, the condyle, its glide and what the jaw
    carries."""
    return {**motion.to_dict(), "condyle_mm": rig.condyle_mm.tolist(),
            "glide_mm_per_deg": rig.glide_mm_per_deg.tolist(), "jaw_carries": rig.jaw_carries}


def ramped(held, ramp_s):
    """The Motion of a settle: from rest to ``held`` (jaw_deg, dx, dy) over ``ramp_s`` along a
    half cosine (held from the start when 0), or None when ``held`` is None or at rest."""
    if held is None or not any(held):
        return None
    jaw, dx, dy = (float(v) for v in held)
    if ramp_s <= 0:
        return Motion.held(jaw, (dx, dy))
    return Motion(np.array([0.0, ramp_s]), np.array([0.0, jaw]), np.array([[0.0, 0.0], [dx, dy]]),
                  np.zeros(2), np.zeros(2), ramp="cosine")


def held_values(jaw_deg=None, hyoid_mm=None):
    """(jaw_deg, dx, dy) of a held jaw and hyoid (each checked as :func:`per_target` checks
    one value), or None at rest."""
    jaw = 0.0 if jaw_deg is None else _value("jaw_deg", jaw_deg, "jaw_deg")
    dx, dy = (0.0, 0.0) if hyoid_mm is None else _value("hyoid_mm", hyoid_mm, "hyoid_mm")
    return (jaw, dx, dy) if (jaw, dx, dy) != (0.0, 0.0, 0.0) else None


# -- the [motion] table of a study file -------------------------------------------------------
CONFIG_KEYS = MOTION_KEYS + ("ramp", "knots")


def check_config_table(table, where="[motion]") -> dict:
    """A study file's ``[motion]`` table checked (its keys, each value's kind and range; the
    target names are checked against the sequence when the run is prepared): {key: value}.

    ``jaw_deg``, ``hyoid_mm``, ``lip_protrusion_mm``, ``lip_rotation_deg``: a number (for the
    hyoid a pair [dx, dy] or a number dy), held from the start, or a table {target: value};
    ``ramp``: "linear" or "cosine"; ``knots``: instead of those, rows [time_s, jaw_deg,
    hyoid_dx_mm, hyoid_dy_mm(, lip_protrusion_mm, lip_rotation_deg)]."""
    from .config_base import ConfigError, check_keys

    if not isinstance(table, dict):
        raise ConfigError(f"{where} must be a table (keys {', '.join(CONFIG_KEYS)})")
    check_keys(table, CONFIG_KEYS, where)
    try:
        if "ramp" in table:
            check_ramp(table["ramp"])
        if "knots" in table:
            given = [k for k in MOTION_KEYS if k in table]
            if given:
                raise ConfigError(f"{where}: knots and {', '.join(given)} both given; give "
                                  "either the knots or the per-target values")
            knots_motion(table["knots"])
        for key in MOTION_KEYS:
            if key not in table:
                continue
            spec = table[key]
            for name, v in spec.items() if isinstance(spec, dict) else [(None, spec)]:
                _value(key, v, f"{where} {key}" + (f".{name}" if name is not None else ""))
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(exc.args[0] if exc.args else str(exc)) from None
    return {k: (dict(v) if isinstance(v, dict) else v) for k, v in table.items()}


def config_kwargs(table) -> dict:
    """The :func:`tongue_ti.engine.simulate` keywords of a ``[motion]`` table."""
    kw = {k: table[k] for k in MOTION_KEYS if k in table}
    if "ramp" in table:
        kw["motion_ramp"] = table["ramp"]
    if "knots" in table:
        kw["motion_knots"] = [list(map(float, row)) for row in table["knots"]]
    return kw


def config_table_of_result(entry) -> dict:
    """The ``[motion]`` table that reruns a result's motion (its ``config["motion"]``): its
    knots and ramp."""
    m = Motion.from_dict(entry)
    rows = np.column_stack([m.times_s, m.jaw_deg, m.hyoid_mm, m.lip_protrusion_mm,
                            m.lip_rotation_deg])
    return {"knots": rows.tolist(), "ramp": m.ramp}
