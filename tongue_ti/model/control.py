"""Target-based control (paper §3.1): targets as λ vectors, sequence strings, Table I timing.

A *target* is one central command λ (mm) per muscle, in the order ``MUSCLES``.  Vowel targets
have equilibria below the palate; consonant targets are *virtual*: without a palate their
equilibrium lies beyond it.  A sequence ``"aka"`` is V1, [k], V2; λ moves at constant rate
between targets, all muscles synchronously, with Table I's timing.
"""
from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from os import PathLike
from pathlib import Path

import numpy as np

from ..errors import InputError, InputTypeError, UnknownNameError, check_real, distinct_format
from ..runtime import DATA_DIR
from .muscles import MUSCLES

TARGETS_PATH = DATA_DIR / "targets.json"
VOWELS = ("a", "i", "u")
CONSONANTS = ("k",)
TARGET_NAMES = ("a", "i", "u", "k_front", "k_back")
# λ must stay within this fraction of each muscle's rest λ (outside, the model is meaningless)
LAMBDA_RANGE_OF_REST = (0.4, 1.6)
# a muscle kept silent gets λ = SILENT_FRACTION × rest λ, above any length it reaches
# (single-muscle postures of Figure 3, target calibration)
SILENT_FRACTION = 1.1
MAX_TOTAL_MS = 60_000.0  # the longest sequence a run accepts (its records are kept in memory)


@dataclass(frozen=True)
class Timing:
    """The durations of a V1-[k]-V2 sequence (ms), Table I of the paper by default.

    λ is held at V1's target, moves at a constant rate to the [k] target, is held, and moves on
    to V2's target, all muscles together.  :meth:`from_any` builds one from a dict with short
    keys.

    Attributes
    ----------
    v1_hold_ms : float
        V1 held (150 ms).
    vc_transition_ms : float
        V1 → [k] (30 ms).
    k_hold_ms : float
        [k] held (100 ms).
    cv_transition_ms : float
        [k] → V2 (30 ms).
    v2_hold_ms : float
        V2 held (150 ms).

    Raises
    ------
    tongue_ti.errors.InputError
        On construction, for a duration that is not a finite number ≥ 0 ms or a total outside
        (0, 60 000] ms.
    """

    v1_hold_ms: float = 150.0
    vc_transition_ms: float = 30.0
    k_hold_ms: float = 100.0
    cv_transition_ms: float = 30.0
    v2_hold_ms: float = 150.0

    def __post_init__(self):
        for f in fields(self):
            check_real(f"timing {f.name}", getattr(self, f.name), "a finite duration >= 0 ms",
                       lo=0.0)
        if not 0 < self.total_ms <= MAX_TOTAL_MS:
            raise InputError("timing (total duration, ms)", self.total_ms,
                             f"more than 0 and at most {MAX_TOTAL_MS:g} ms (a minute of speech)")

    @property
    def total_ms(self) -> float:
        """The whole sequence's duration (ms)."""
        return (self.v1_hold_ms + self.vc_transition_ms + self.k_hold_ms
                + self.cv_transition_ms + self.v2_hold_ms)

    def knots_s(self):
        """The times of the six λ knots: V1, V1, k, k, V2, V2.

        Returns
        -------
        numpy.ndarray
            (6,) times (s) from the sequence's start.
        """
        edges = np.cumsum([0.0, self.v1_hold_ms, self.vc_transition_ms, self.k_hold_ms,
                           self.cv_transition_ms, self.v2_hold_ms])
        return edges * 1e-3

    @staticmethod
    def from_any(timing, base=None) -> "Timing":
        """A Timing from any of the forms the API accepts.

        Parameters
        ----------
        timing : None, Timing or dict
            None (``base``), a Timing (returned as it is), or a dict of Timing fields in ms;
            the short keys ``hold`` (both vowel holds), ``trans`` (both transitions) and
            ``k_hold`` (the consonant hold) set several fields at once.
        base : Timing, optional
            What the dict changes (default: Table I).

        Returns
        -------
        Timing

        Raises
        ------
        tongue_ti.errors.UnknownNameError
            For a key that is neither a field nor a short key.
        tongue_ti.errors.InputError
            For a duration that is not a finite number ≥ 0 ms, or a short key and a field it sets
            given different values (``{"hold": 100, "v1_hold_ms": 200}``; the message names both).
        tongue_ti.errors.InputTypeError
            When ``timing`` is none of the three forms.
        """
        if timing is None:
            return base or Timing()
        if isinstance(timing, Timing):
            return timing
        if not isinstance(timing, dict):
            raise InputTypeError("timing_ms", timing, "None, a Timing or a dict of durations in ms",
                                 f"is a {type(timing).__name__}")
        valid = [f.name for f in fields(Timing)]
        changes, source = {}, {}  # field -> value, and the key that set it
        for key, value in timing.items():
            if key not in TIMING_ALIASES and key not in valid:
                raise UnknownNameError("timing_ms key", key,
                                       ", ".join(valid + sorted(TIMING_ALIASES)),
                                       "is not a timing key")
            number = check_real(f"timing_ms[{key!r}]", value, "a finite duration >= 0 ms", lo=0.0)
            for name in TIMING_ALIASES.get(key, (key,)):
                if name in changes and changes[name] != number:
                    # whichever came last used to win without a word
                    raise InputError(f"timing_ms[{key!r}]", value,
                                     f"one value for {name}: give either {source[name]!r} or "
                                     f"{key!r}, or the same value to both",
                                     f"conflicts with timing_ms[{source[name]!r}]="
                                     f"{changes[name]:g}")
                changes[name], source[name] = number, key
        return replace(base or Timing(), **changes)


# the short timing keys and the Timing fields each sets
TIMING_ALIASES = {"hold": ("v1_hold_ms", "v2_hold_ms"),
                  "trans": ("vc_transition_ms", "cv_transition_ms"), "k_hold": ("k_hold_ms",)}


@dataclass(frozen=True)
class Sequence:
    """A parsed V1-[k]-V2 sequence (:func:`parse_sequence`).

    Attributes
    ----------
    v1, v2 : str
        The vowels' target names ("a", "i" or "u").
    consonant_target : str
        The [k] target: "k_front" or "k_back".
    text : str
        The sequence as given, lower case ("aka").
    """

    v1: str
    consonant_target: str
    v2: str
    text: str


def parse_sequence(sequence: str, k_target: str | None = None) -> Sequence:
    """Parse a V1-[k]-V2 sequence string.

    Parameters
    ----------
    sequence : str
        Three letters: a vowel (a, i, u), ``k``, a vowel; case and surrounding spaces are
        ignored.
    k_target : {"k_front", "k_back"}, optional
        The [k] target; by default the front one after V1 = [i] and the back one after any
        other V1.

    Returns
    -------
    Sequence

    Raises
    ------
    tongue_ti.errors.InputTypeError
        When ``sequence`` is not a string.
    ValueError
        For any other string (the message names an unknown phoneme) or ``k_target``.

    Examples
    --------
    >>> parse_sequence("aka")
    Sequence(v1='a', consonant_target='k_back', v2='a', text='aka')
    >>> parse_sequence("iku").consonant_target
    'k_front'
    """
    if not isinstance(sequence, str):
        raise InputTypeError("sequence", sequence, "a V1-k-V2 string like 'aka'",
                             f"is a {type(sequence).__name__}, not a string")
    s = sequence.strip().lower()
    if len(s) != 3 or s[0] not in VOWELS or s[1] not in CONSONANTS or s[2] not in VOWELS:
        bad = [c for c in s if c not in VOWELS + CONSONANTS]
        hint = f" (unknown phoneme {bad[0]!r})" if bad else ""
        raise ValueError(
            f"sequence {sequence!r}{hint}: expected V1-k-V2 with vowels {list(VOWELS)}, "
            "e.g. 'aka', 'iki', 'uka'")
    if k_target is None:
        k_target = "k_front" if s[0] == "i" else "k_back"
    if k_target not in ("k_front", "k_back"):
        raise ValueError(f"k_target={k_target!r}: allowed 'k_front', 'k_back'")
    return Sequence(v1=s[0], consonant_target=k_target, v2=s[2], text=s)


# --------------------------------------------------------------------------------------------
# Targets
# --------------------------------------------------------------------------------------------
# a targets file's λ apply as stored to a tongue whose rest λ are the file's within this (mm);
# to any other tongue they carry over as fractions of each muscle's rest λ
REST_MATCH_MM = 1e-3


def load_targets(path=None) -> dict:
    """The targets of a targets file.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        A targets file (JSON, the layout of ``tongue_ti/data/targets.json``, which is the
        default).

    Returns
    -------
    dict
        {target name: (7,) λ (mm), GGp … VERT}.

    Raises
    ------
    tongue_ti.errors.InputError
        When the file is not a targets file (:func:`target_document`).
    """
    doc = target_document(path)
    return {name: np.array([entry["lambda_mm"][m] for m in MUSCLES], float)
            for name, entry in doc["targets"].items()}


def target_document(path=None) -> dict:
    """A targets file, parsed and checked.

    Parameters
    ----------
    path : str or pathlib.Path, optional
        The file (default: the shipped ``tongue_ti/data/targets.json``); one written by
        ``python -m tongue_ti.studies.calibration --speaker`` has the same layout.

    Returns
    -------
    dict
        The JSON document: ``targets`` ({name: {"lambda_mm": {muscle: λ}}, …}),
        ``rest_lambda_mm`` ({muscle: rest λ}) and whatever else the file holds.

    Raises
    ------
    tongue_ti.errors.InputError
        When the file is missing, not JSON, or lacks a table (the message names the file and
        what is missing); :class:`tongue_ti.errors.UnknownNameError` for an unknown target
        name.
    """
    p = Path(path or TARGETS_PATH)
    what = f"targets file {str(p)!r}"
    if not p.is_file():
        raise InputError("targets", str(p), "a targets file (JSON, the layout of "
                         "tongue_ti/data/targets.json)", "is not a file")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError("targets", str(p), "a targets file (JSON, the layout of "
                         "tongue_ti/data/targets.json)", f"is not JSON ({exc})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("targets"), dict) \
            or not isinstance(doc.get("rest_lambda_mm"), dict):
        kind = {bool: "a boolean", int: "a number", float: "a number", str: "a string",
                list: "an array", type(None): "null"}
        if not isinstance(doc, dict):
            problem = f"holds {kind.get(type(doc), 'a value')}, not a JSON object"
        else:  # say which of the two tables is missing or not a table
            problem = "; ".join(f"its {k!r} is " + ("missing" if k not in doc else
                                                   f"{kind.get(type(doc[k]), 'a value')}, not "
                                                   "an object")
                                for k in ("targets", "rest_lambda_mm")
                                if not isinstance(doc.get(k), dict))
        raise InputError("targets", str(p), "a JSON object with 'targets' and 'rest_lambda_mm' "
                         "objects (the layout of tongue_ti/data/targets.json)", problem)
    for name, entry in doc["targets"].items():
        if name not in TARGET_NAMES:
            raise UnknownNameError("targets", name, ", ".join(TARGET_NAMES),
                                   f"in {what} names no target")
        lam = entry.get("lambda_mm") if isinstance(entry, dict) else None
        if not isinstance(lam, dict) or sorted(lam) != sorted(MUSCLES):
            raise InputError("targets", str(p), f"a lambda_mm table of {', '.join(MUSCLES)} for "
                             f"each target", f"{what}: target {name!r} has none")
        for m in MUSCLES:
            check_real(f"{what}: {name}.lambda_mm.{m}", lam[m], "a finite λ in mm", lo=0.0)
    if sorted(doc["rest_lambda_mm"]) != sorted(MUSCLES):
        raise InputError("targets", str(p), f"rest_lambda_mm of {', '.join(MUSCLES)}",
                         f"{what} has rest λ of {sorted(doc['rest_lambda_mm'])}")
    for m in MUSCLES:
        check_real(f"{what}: rest_lambda_mm.{m}", doc["rest_lambda_mm"][m],
                   "a finite rest λ > 0 mm", lo=1e-9)
    return doc


def target_fractions(path=None) -> dict:
    """How a targets file's targets carry over to a tongue with other rest lengths (a speaker,
    :meth:`tongue_ti.TongueModel.from_speechart`).

    Parameters
    ----------
    path : str or pathlib.Path, optional
        The targets file (default: the shipped one).

    Returns
    -------
    dict
        {target name: (7,) λ / rest λ}.
    """
    doc = target_document(path)
    rest = np.array([doc["rest_lambda_mm"][m] for m in MUSCLES], float)
    return {name: lam / rest for name, lam in load_targets(path).items()}


def targets_for_rest(rest_lambda_mm, path=None) -> dict:
    """A targets file's targets for a tongue with the given rest λ.

    The stored λ when the file was made for these rest lengths (within
    :data:`REST_MATCH_MM`), otherwise each λ as the same fraction of that muscle's rest λ
    (the first guess for a speaker: λ_file / rest_file × rest).

    Parameters
    ----------
    rest_lambda_mm : array_like
        (7,) the tongue's rest λ (mm).
    path : str or pathlib.Path, optional
        The targets file (default: the shipped one).

    Returns
    -------
    dict
        {target name: (7,) λ (mm)}.
    """
    doc = target_document(path)
    rest_file = np.array([doc["rest_lambda_mm"][m] for m in MUSCLES], float)
    rest = np.asarray(rest_lambda_mm, float)
    stored = {name: np.array([entry["lambda_mm"][m] for m in MUSCLES], float)
              for name, entry in doc["targets"].items()}
    if np.allclose(rest, rest_file, rtol=0.0, atol=REST_MATCH_MM):
        return stored
    lo, hi = LAMBDA_RANGE_OF_REST
    out = {}
    for name, lam in stored.items():
        f = lam / rest_file
        # a fraction on the range's edge (a grid point at 0.40 × rest) stays on it: the file's
        # 4-decimal rounding of λ and rest λ must not move it out
        f = np.where(np.abs(f - lo) < 1e-4, np.maximum(f, lo), f)
        f = np.where(np.abs(f - hi) < 1e-4, np.minimum(f, hi), f)
        out[name] = f * rest
    return out


def as_lambda_vector(value, name="target") -> np.ndarray:
    """A λ vector from either of its two forms.

    Parameters
    ----------
    value : array_like or dict
        7 numbers (GGp … VERT) or a {muscle: λ} dict naming every muscle.
    name : str
        What the value is, for error messages.

    Returns
    -------
    numpy.ndarray
        (7,) λ (mm).

    Raises
    ------
    tongue_ti.errors.InputError
        For a missing or unknown muscle, a wrong count or a value that is not a number
        (a string such as "30" is refused, not converted).
    """
    if isinstance(value, dict):
        unknown = sorted(set(value) - set(MUSCLES))
        if unknown:
            raise UnknownNameError(f"{name} muscle", unknown[0] if len(unknown) == 1 else unknown,
                                   ", ".join(MUSCLES), "is not a muscle")
        missing = [m for m in MUSCLES if m not in value]
        if missing:
            raise UnknownNameError(f"{name}", sorted(value), "a λ for each of " + ", ".join(MUSCLES),
                                   f"has no λ for {', '.join(missing)}")
        value = [value[m] for m in MUSCLES]
    if isinstance(value, (str, bytes)) or np.ndim(value) == 0:
        raise InputTypeError(name, value, f"{len(MUSCLES)} λ values in mm ({', '.join(MUSCLES)}) "
                             "or a {muscle: λ} dict", "is not a λ vector")
    flat = list(np.asarray(value, dtype=object).reshape(-1))
    if len(flat) != len(MUSCLES):
        raise InputError(name, value, f"{len(MUSCLES)} λ values ({', '.join(MUSCLES)})",
                         f"has {len(flat)} values")
    # each λ must be a number: a string such as '30' is refused, not converted
    return np.array([check_real(f"{name}: λ_{m}", v, "a number in mm", finite=False)
                     for m, v in zip(MUSCLES, flat)], float)


def check_lambda(lam, rest_lambda_mm, name="target"):
    """A λ vector checked against the allowed range.

    Parameters
    ----------
    lam : array_like or dict
        The λ vector (:func:`as_lambda_vector`'s forms).
    rest_lambda_mm : array_like
        (7,) the tongue's rest λ (mm).
    name : str
        What the value is, for error messages.

    Returns
    -------
    numpy.ndarray
        (7,) λ (mm).

    Raises
    ------
    ValueError
        For a non-finite λ or one outside :data:`LAMBDA_RANGE_OF_REST` × its rest λ (the
        message gives the range in mm).
    """
    lam = as_lambda_vector(lam, name)
    if not np.all(np.isfinite(lam)):
        bad = [MUSCLES[i] for i in np.nonzero(~np.isfinite(lam))[0]]
        raise ValueError(f"{name}: λ of {bad} is not a finite number")
    lo, hi = (np.asarray(rest_lambda_mm) * f for f in LAMBDA_RANGE_OF_REST)
    for i, m in enumerate(MUSCLES):
        if not lo[i] <= lam[i] <= hi[i]:
            v, a, b = distinct_format(lam[i], lo[i], hi[i])
            raise ValueError(f"{name}: λ_{m} = {v} mm is outside the allowed range "
                             f"[{a}, {b}] mm ({LAMBDA_RANGE_OF_REST[0]:g}–"
                             f"{LAMBDA_RANGE_OF_REST[1]:g} × its rest length)")
    return lam


def resolve_targets(targets, rest_lambda_mm) -> dict:
    """The five targets of a run, checked.

    Parameters
    ----------
    targets : None, dict, str or os.PathLike
        None (the shipped targets), a dict {target name: λ vector or {muscle: λ}} that
        updates them, or the path of a targets file (e.g. one written by
        ``python -m tongue_ti.studies.calibration --speaker``).
    rest_lambda_mm : array_like
        (7,) the tongue's rest λ (mm): the shipped targets are stored for the default
        tongue and carried over to any other as fractions of rest λ (:func:`targets_for_rest`).

    Returns
    -------
    dict
        {target name: (7,) λ (mm)} for "a", "i", "u", "k_front", "k_back".

    Raises
    ------
    tongue_ti.errors.InputError
        For an unknown target name, a file without all five targets, or a λ out of range
        (:func:`check_lambda`).
    """
    if isinstance(targets, (str, PathLike)):
        out = targets_for_rest(rest_lambda_mm, targets)
        missing = [n for n in TARGET_NAMES if n not in out]
        if missing:
            raise InputError("targets", str(targets), f"a file with the targets {list(TARGET_NAMES)}",
                             f"has no {missing}")
        return {name: check_lambda(lam, rest_lambda_mm, f"target {name!r} of {str(targets)!r}")
                for name, lam in out.items()}
    out = targets_for_rest(rest_lambda_mm)
    if targets is not None and not isinstance(targets, Mapping):
        raise InputTypeError("targets", targets, "None, a dict {target name: λ} or the path of a "
                             "targets file", f"is a {type(targets).__name__}")
    unknown = sorted(set(targets or {}) - set(out), key=str)
    if unknown:
        # a sequence only ever uses these names: an unknown one would be silently ignored
        raise InputError("targets", unknown, f"target names {sorted(out)}", "names no target")
    for name, value in (targets or {}).items():
        out[name] = as_lambda_vector(value, f"target {name!r}")
    for name, lam in out.items():
        out[name] = check_lambda(lam, rest_lambda_mm, f"target {name!r}")
    return out


def sequence_schedule(seq: Sequence, targets: dict, timing: Timing):
    """The λ knots of a sequence.

    Parameters
    ----------
    seq : Sequence
        The sequence (:func:`parse_sequence`).
    targets : dict
        {target name: (7,) λ (mm)} (:func:`resolve_targets`).
    timing : Timing
        The durations.

    Returns
    -------
    times_s : numpy.ndarray
        (6,) knot times (s).
    lambda_mm : numpy.ndarray
        (6, 7) λ at the knots (mm); λ moves linearly between them.
    """
    for name in (seq.v1, seq.consonant_target, seq.v2):
        if name not in targets:
            raise UnknownNameError("target", name, ", ".join(sorted(targets)), "is not a known target")
    lam = np.array([targets[seq.v1], targets[seq.v1], targets[seq.consonant_target],
                    targets[seq.consonant_target], targets[seq.v2], targets[seq.v2]])
    return timing.knots_s(), lam


# -- shifting a target along the GGp/STY balance (Figures 12-13, sweeps) ---------------------
def shift_vector(direction):
    """Unit λ change (mm) per mm of shift: backward = more STY (λ down), less GGp (λ up)."""
    d = np.zeros(len(MUSCLES))
    sgn = {"backward": 1.0, "forward": -1.0}[direction]
    d[MUSCLES.index("STY")] = -sgn
    d[MUSCLES.index("GGp")] = +sgn
    return d


def shifted_target(lam_mm, shift_mm, direction="backward"):
    """A target shifted along the GGp/STY balance (Figures 12–13, sweeps).

    Parameters
    ----------
    lam_mm : array_like
        (7,) the target's λ (mm).
    shift_mm : float
        The shift (mm).
    direction : {"backward", "forward"}
        "backward": λ_STY − shift, λ_GGp + shift (more STY, less GGp); "forward" the opposite.

    Returns
    -------
    numpy.ndarray
        (7,) the shifted λ (mm).
    """
    if direction not in ("backward", "forward"):
        raise ValueError(f"direction={direction!r}: allowed 'backward', 'forward'")
    return np.asarray(lam_mm, float) + shift_mm * shift_vector(direction)


def max_shift_mm(lam_mm, rest_lambda_mm, direction="backward", margin=0.02):
    """The largest shift of :func:`shifted_target` that keeps λ_GGp and λ_STY inside the allowed
    range.

    Parameters
    ----------
    lam_mm : array_like
        (7,) the target's λ (mm).
    rest_lambda_mm : array_like
        (7,) the rest λ (mm).
    direction : {"backward", "forward"}
        The shift's direction.
    margin : float
        Kept clear of the range's ends, as a fraction of rest λ (0.02).

    Returns
    -------
    float
        The shift (mm, ≥ 0).
    """
    lo = np.asarray(rest_lambda_mm) * (LAMBDA_RANGE_OF_REST[0] + margin)
    hi = np.asarray(rest_lambda_mm) * (LAMBDA_RANGE_OF_REST[1] - margin)
    d = shift_vector(direction)
    lam = np.asarray(lam_mm, float)
    room = []
    for k in np.nonzero(d)[0]:
        room.append((hi[k] - lam[k]) / d[k] if d[k] > 0 else (lo[k] - lam[k]) / d[k])
    return float(max(0.0, min(room)))
