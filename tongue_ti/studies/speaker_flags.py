"""What a reader must know before trusting a speaker's row (:mod:`tongue_ti.studies.speakers`):
a closure too short to be a [k], a closure made by the tongue tip, and [k] targets that were
not calibrated, from the row and the speaker's targets document."""
from __future__ import annotations

import math

__all__ = ["SHORT_CLOSURE_MS", "TIP_COLUMN", "row_flags", "calibration_summary"]

# a row's flags: a closure shorter than this is no [k] closure worth the name (ms); a closure made
# by the dorsal columns from TIP_COLUMN on (of 17, 16 the tip) is made by the tongue tip/blade
SHORT_CLOSURE_MS = 10.0
TIP_COLUMN = 14


def row_flags(row, calibration=None) -> list:
    """What a reader must know before trusting a row.

    Parameters
    ----------
    row : dict
        A :func:`sequence_row` row.
    calibration : dict, optional
        The speaker's {"not_calibrated", "identical_k"} (:func:`read_rows`).

    Returns
    -------
    list of str
        "closure lasts only X ms" (< :data:`SHORT_CLOSURE_MS`), "closed by the tongue tip"
        (columns from :data:`TIP_COLUMN`), "[k] target not calibrated", "front and back [k]
        targets identical"; empty when none applies.
    """
    flags = []
    d = row.get("closure_duration_ms")
    if isinstance(d, (int, float)) and math.isfinite(d) and d < SHORT_CLOSURE_MS:
        flags.append(f"closure lasts only {d:.1f} ms")
    cols = row.get("closure_columns") or []
    if cols and max(cols) >= TIP_COLUMN:
        flags.append(f"closed by the tongue tip (column {max(cols)})")
    cal = calibration or {}
    ks = [k for k in ("k_back", "k_front") if k in (cal.get("not_calibrated") or {})]
    if ks:
        flags.append(", ".join(ks) + " not calibrated")
    if cal.get("identical_k"):
        flags.append("front and back [k] targets identical (uncalibrated [k])")
    return flags


def calibration_summary(calibration_doc) -> dict:
    """What the summary page and the flags keep of a speaker's targets document
    (:func:`speaker_targets`): ``criteria``, ``not_calibrated`` ({target: why}) and
    ``identical_k`` (the front and back [k] targets have the same λ: the [k] targets were not
    told apart)."""
    doc = calibration_doc or {}
    targets = doc.get("targets", {})
    lam = [targets[k].get("lambda_mm") if isinstance(targets.get(k), dict) else None
           for k in ("k_front", "k_back")]
    return {"criteria": doc.get("criteria", {}),
            "not_calibrated": {n: e.get("failure", "") for n, e in targets.items()
                               if isinstance(e, dict) and e.get("calibrated") is False},
            "identical_k": lam[0] is not None and lam[0] == lam[1]}
