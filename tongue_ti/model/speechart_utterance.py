"""SPEECHart utterance plans and results as data (issue 29 item 2).

SPEECHart (github.com/winkijeg/SPEECHart) drives its tongue with an ``UtterancePlan``: one entry
per target after the initial rest posture, read here from its source
(``code_modelling/@UtterancePlan/UtterancePlan.m``, ``code_simulate_movement/simul_tongue_adapt_jaw.m``
and ``comLambda_adapt_jaw.m``):

* ``durTransition`` (s): how long the command takes to move from the previous target (the rest
  posture for the first) to this one; ``durHold`` (s): how long it then holds.  Target ``k``
  starts at the sum of the earlier targets' transition + hold; the run ends after the last hold.
* ``deltaLambdaGGP`` … ``deltaLambdaIL`` (mm): each muscle's central command λ relative to its
  rest value, λ = L0_max + Δλ, L0_max the rest length of the muscle's longest fibre (negative:
  activation).  λ moves *linearly* over the transition and holds after it; each fibre gets
  λ·(L0_f / L0_max), its rest length over the longest (SPEECHart maps λ onto
  [``fiberMinLength``, ``(L0_max + Δ/2)·ratio``], which is the same scaling).
* ``jawRotation`` (degrees, positive opens), ``lipProtrusion`` (mm, positive protrudes),
  ``lipRotation`` (degrees, positive opens), ``hyoid_mov`` (mm, positive lowers): each is an
  *increment* from the preceding target's position, not from rest, moved over the target's
  transition and hold with an undamped second-order (bell-shaped velocity) profile.  The lips
  are contours only: they move no tongue node.

The muscles, SPEECHart's order and names (:data:`SPEECHART_MUSCLES`): GGP GGA HYO STY VER SL IL;
this project's are :data:`PROJECT_MUSCLE` of each (GGP→GGp, GGA→GGa, HYO→HG, STY→STY, VER→VERT,
SL→SL, IL→IL).

A result file (``Utterance.export_to_MAT``, ``.mat``; the ``.npz`` copies of
``reference/*_demo_ai.npz`` hold the same fields) has the plan under those field names,
``targetString`` (``'r'`` for the rest posture, then the targets), ``timeOfFrames`` (s, the
integrator's stored times: about every 8 ms, not uniform), ``tongue`` (T × 442: x0, y0, x1, …
in mm; the node order is this project's, node ``13·column + row``, frame 0 the rest mesh),
the moving contours and, per muscle, ``lambda*`` and ``activation*``.  SPEECHart's converter
stores those two *under shifted names* (its own columns are GGP GGA STY HYO SL IL VER): the
field ``lambdaHYO`` holds STY's λ, ``lambdaSTY`` HYO's, ``lambdaVER`` SL's, ``lambdaSL`` IL's and
``lambdaIL`` VER's (m1 'ai': ``lambdaHYO`` goes 92.3 → 77.3 mm when ``deltaLambdaSTY`` goes
0 → −15); :attr:`Utterance.lambda_mm` gives them by their true muscle.

NumPy only (SciPy for ``.mat`` files, imported when one is read): no Taichi.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, UnknownNameError

__all__ = ["SPEECHART_MUSCLES", "PROJECT_MUSCLE", "PLAN_FIELDS", "UtterancePlan", "Utterance",
           "read_utterance"]

SPEECHART_MUSCLES = ("GGP", "GGA", "HYO", "STY", "VER", "SL", "IL")
# SPEECHart's muscle -> this project's (tongue_ti.model.muscles.MUSCLES)
PROJECT_MUSCLE = {"GGP": "GGp", "GGA": "GGa", "HYO": "HG", "STY": "STY", "VER": "VERT",
                  "SL": "SL", "IL": "IL"}
# UtterancePlan attribute -> SPEECHart's field name (the deltaLambda* fields come per muscle)
PLAN_FIELDS = {"dur_transition_s": "durTransition", "dur_hold_s": "durHold",
               "jaw_rotation_deg": "jawRotation", "lip_protrusion_mm": "lipProtrusion",
               "lip_rotation_deg": "lipRotation", "hyoid_mm": "hyoid_mov"}
_ARTICULATORS = ("jaw_rotation_deg", "lip_protrusion_mm", "lip_rotation_deg", "hyoid_mm")
# the muscle whose λ / activation each shifted result field holds (see the module docstring)
_RESULT_FIELD_MUSCLE = {"GGP": "GGP", "GGA": "GGA", "HYO": "STY", "STY": "HYO", "VER": "SL",
                        "SL": "IL", "IL": "VER"}
N_NODES = 221


def _row(name, value, n=None) -> tuple:
    a = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
    if a.size == 0:
        raise InputError(name, value, "one number per target", "is empty")
    if n is not None and a.size != n:
        raise InputError(name, list(a), f"{n} numbers (one per target)", f"has {a.size}")
    if not np.all(np.isfinite(a)):
        raise InputError(name, list(a), "finite numbers", "has a non-finite value")
    return tuple(float(v) for v in a)


@dataclass(frozen=True)
class UtterancePlan:
    """A SPEECHart utterance plan: one entry per target after the rest posture.

    Parameters
    ----------
    dur_transition_s : sequence of float
        Each target's transition from the previous one (s, > 0) (``durTransition``).
    dur_hold_s : sequence of float
        Each target's hold after its transition (s, ≥ 0) (``durHold``).
    delta_lambda_mm : dict
        {SPEECHart muscle (GGP GGA HYO STY VER SL IL): one Δλ per target (mm from rest)}
        (``deltaLambda*``); a muscle left out stays at rest (0).
    jaw_rotation_deg, lip_protrusion_mm, lip_rotation_deg, hyoid_mm : sequence of float, optional
        ``jawRotation``, ``lipProtrusion``, ``lipRotation``, ``hyoid_mov``: increments from the
        preceding target (default 0 for every target).
    targets : str
        The targets' labels, one letter each (SPEECHart's ``target``, e.g. ``"ai"``; default
        ``"x"`` per target).

    Raises
    ------
    InputError
        For entries of different lengths, non-finite values, a transition ≤ 0 or a hold < 0.
    UnknownNameError
        For a muscle that is none of SPEECHart's seven.
    """

    dur_transition_s: tuple
    dur_hold_s: tuple
    delta_lambda_mm: dict
    jaw_rotation_deg: tuple | None = None
    lip_protrusion_mm: tuple | None = None
    lip_rotation_deg: tuple | None = None
    hyoid_mm: tuple | None = None
    targets: str = ""
    n_targets: int = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        tr = _row("dur_transition_s", self.dur_transition_s)
        n = len(tr)
        hold = _row("dur_hold_s", self.dur_hold_s, n)
        if min(tr) <= 0:
            raise InputError("dur_transition_s", list(tr), "durations > 0 s", "has one <= 0")
        if min(hold) < 0:
            raise InputError("dur_hold_s", list(hold), "durations >= 0 s", "has one < 0")
        dl = dict(self.delta_lambda_mm or {})
        unknown = [k for k in dl if k not in SPEECHART_MUSCLES]
        if unknown:
            raise UnknownNameError("delta_lambda_mm", unknown[0], " ".join(SPEECHART_MUSCLES),
                                   "is not a SPEECHart muscle")
        dl = {m: _row(f"delta_lambda_mm[{m!r}]", dl[m] if m in dl else [0.0] * n, n)
              for m in SPEECHART_MUSCLES}
        set_ = object.__setattr__
        set_(self, "dur_transition_s", tr)
        set_(self, "dur_hold_s", hold)
        set_(self, "delta_lambda_mm", dl)
        for name in _ARTICULATORS:
            v = getattr(self, name)
            set_(self, name, (0.0,) * n if v is None else _row(name, v, n))
        labels = str(self.targets or "x" * n)
        if len(labels) != n:
            raise InputError("targets", labels, f"{n} letters (one per target)",
                             f"has {len(labels)}")
        set_(self, "targets", labels)
        set_(self, "n_targets", n)

    # -- timing ----------------------------------------------------------------------------------
    @property
    def duration_s(self) -> float:
        """The whole utterance (s): every transition and hold."""
        return float(sum(self.dur_transition_s) + sum(self.dur_hold_s))

    def knot_times_s(self) -> np.ndarray:
        """(2n + 1,) the command's knots (s): 0, then each target's end of transition and end of
        hold."""
        steps = np.ravel(np.column_stack([self.dur_transition_s, self.dur_hold_s]))
        return np.r_[0.0, np.cumsum(steps)]

    def delta_lambda_knots(self) -> np.ndarray:
        """(2n + 1, 7) Δλ (mm) at :meth:`knot_times_s`, SPEECHart's muscle order: 0 at rest, each
        target's Δλ at the end of its transition and of its hold (λ is linear between)."""
        d = np.array([self.delta_lambda_mm[m] for m in SPEECHART_MUSCLES]).T  # (n, 7)
        return np.vstack([np.zeros(len(SPEECHART_MUSCLES)), np.repeat(d, 2, axis=0)])

    def moves_articulators(self) -> dict:
        """{entry: increments} of the jaw, lip and hyoid entries that are not all 0."""
        return {k: getattr(self, k) for k in _ARTICULATORS if any(getattr(self, k))}

    def with_articulators_still(self) -> "UtterancePlan":
        """The same plan with the jaw, the lips and the hyoid still (every increment 0)."""
        return UtterancePlan(self.dur_transition_s, self.dur_hold_s, self.delta_lambda_mm,
                             targets=self.targets)

    # -- SPEECHart's field names -----------------------------------------------------------------
    def to_fields(self) -> dict:
        """The plan under SPEECHart's field names ({``durTransition``: (n,) array, …,
        ``deltaLambdaGGP``: …, ``hyoid_mov``: …}), as in its result files."""
        out = {PLAN_FIELDS[k]: np.array(getattr(self, k)) for k in ("dur_transition_s",
                                                                    "dur_hold_s")}
        out.update({f"deltaLambda{m}": np.array(self.delta_lambda_mm[m]) for m in SPEECHART_MUSCLES})
        out.update({PLAN_FIELDS[k]: np.array(getattr(self, k)) for k in _ARTICULATORS})
        return out

    @classmethod
    def from_fields(cls, fields, targets: str = "") -> "UtterancePlan":
        """The plan of a mapping with SPEECHart's field names (a result file, :meth:`to_fields`).

        Parameters
        ----------
        fields : mapping
            ``durTransition``, ``durHold`` and ``deltaLambda*`` required; the jaw, lip and
            hyoid fields optional (0).
        targets : str
            The targets' labels (default: ``targetString`` without its leading rest ``'r'``
            when the mapping has one).

        Raises
        ------
        InputError
            When a required field is missing (or the plan is not valid).
        """
        def get(name, required=True):
            if name not in fields:
                if required:
                    raise InputError("utterance plan", name, "SPEECHart's plan fields "
                                     "(durTransition, durHold, deltaLambdaGGP ... IL)", "is missing")
                return None
            return np.atleast_1d(np.asarray(fields[name], float)).ravel()

        if not targets and "targetString" in fields:
            s = str(np.asarray(fields["targetString"]).ravel()[0]) \
                if np.asarray(fields["targetString"]).size else ""
            targets = s[1:] if s.startswith("r") else s
        n = get("durTransition").size
        targets = targets if len(targets) == n else ""
        return cls(get("durTransition"), get("durHold"),
                   {m: get(f"deltaLambda{m}") for m in SPEECHART_MUSCLES},
                   **{k: get(PLAN_FIELDS[k], required=False) for k in _ARTICULATORS},
                   targets=targets)


@dataclass(frozen=True, eq=False)
class Utterance:
    """A SPEECHart result file read by :func:`read_utterance`.

    Attributes
    ----------
    plan : UtterancePlan
        The plan the file was computed from.
    time_s : numpy.ndarray
        (T,) ``timeOfFrames`` (s).
    nodes_mm : numpy.ndarray
        (T, 221, 2) the tongue's nodes (mm), node ``13·column + row`` (this project's order).
    model_name : str
        ``modelName`` (the speaker), "" when absent.
    path : pathlib.Path
        The file.
    fields : dict
        Every field of the file as an array.
    """

    plan: UtterancePlan
    time_s: np.ndarray
    nodes_mm: np.ndarray
    model_name: str
    path: Path
    fields: dict

    @property
    def lambda_mm(self) -> dict:
        """{SPEECHart muscle: (T,) λ (mm)} read from the shifted ``lambda*`` fields (see the
        module docstring); muscles whose field is absent are left out."""
        return {true: np.asarray(self.fields[f"lambda{f}"], float).ravel()
                for f, true in _RESULT_FIELD_MUSCLE.items() if f"lambda{f}" in self.fields}

    @property
    def wall_s(self) -> float | None:
        """The run's wall time (s) where the file records it (the Octave kit's ``wall_s``)."""
        w = self.fields.get("wall_s")
        return None if w is None else float(np.asarray(w).ravel()[0])


def _mat_fields(path) -> dict:
    try:
        from scipy.io import loadmat
    except ImportError:  # pragma: no cover - SciPy is a dev dependency
        raise InputError("path", str(path), "a .npz file, or SciPy installed to read .mat files",
                         "is a .mat file and SciPy is not installed") from None
    raw = loadmat(str(path), squeeze_me=True, chars_as_strings=True)
    return {k: v for k, v in raw.items() if not k.startswith("__")}


def read_utterance(path) -> Utterance:
    """Read a SPEECHart result file: ``.mat`` (SciPy) or an ``.npz`` copy with the same fields.

    Parameters
    ----------
    path : str or pathlib.Path
        The file.

    Returns
    -------
    Utterance
        Its plan, frame times and tongue nodes (T, 221, 2) in this project's node order.

    Raises
    ------
    InputError
        For another suffix, or a file without the plan, ``timeOfFrames`` or a T × 442
        ``tongue``.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npz":
        with np.load(path, allow_pickle=False) as d:
            fields = {k: d[k] for k in d.files}
    elif suffix == ".mat":
        fields = _mat_fields(path)
    else:
        raise InputError("path", str(path), "a SPEECHart result file (.mat or .npz)",
                         f"has the suffix {suffix!r}")
    for name in ("timeOfFrames", "tongue"):
        if name not in fields:
            raise InputError("path", str(path), "a SPEECHart utterance (timeOfFrames, tongue, "
                             "the plan)", f"has no field {name!r}")
    t = np.atleast_1d(np.asarray(fields["timeOfFrames"], float)).ravel()
    tongue = np.asarray(fields["tongue"], float).reshape(len(t), -1)
    if tongue.shape[1] != 2 * N_NODES:
        raise InputError("path", str(path), f"a tongue of T x {2 * N_NODES} values (x0, y0, ...)",
                         f"has {tongue.shape[1]} per frame")
    name = fields.get("modelName", "")
    name = str(np.asarray(name).ravel()[0]) if np.asarray(name).size else ""
    return Utterance(plan=UtterancePlan.from_fields(fields), time_s=t,
                     nodes_mm=tongue.reshape(len(t), N_NODES, 2), model_name=name, path=path,
                     fields=fields)
