"""Speakers: five SPEECHart anatomies, their targets, and how the [k] loops vary.

The paper says the sliding amplitude "depends on speaker specific properties, at a control and
at a physical level" (§3.3.1.3) and could not measure it.  Here each speaker file
(:meth:`tongue_ti.TongueModel.from_speechart`) gets its five targets recalibrated with the
default model's posture goals placed relative to its own palate
(:func:`tongue_ti.studies.calibration.calibrate_speaker`), runs [aka], [uku], [iki] and [ika] with
Table I's timing, and gives one row per sequence: where the closure is (relative to that
speaker's hard palate–velum junction), node 3's slide and loop orientation, peak forces, and
whether the run folded or diverged (and where and when).  No V1-[k]-V2 outcome enters the
calibration: the table is what the model predicts for each anatomy.

The speaker files are GPL-3.0 data that this package does not ship: :func:`speaker_dir` finds
them in the folder named by ``$TONGUE_TI_SPEECHART`` (or, in the development checkout, in the
``shared/speechart`` folder beside the repository); nothing here copies them.  Without that folder
:func:`speaker_files` is empty and the reports say so.

Calibrated targets are cached (``$XDG_CACHE_HOME/tongue_ti/speaker_targets``), keyed by the
speaker file's bytes and the calibration's sources, so a report rerun reuses them.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from ..model.muscles import MUSCLES
from ..runtime import PACKAGE_DIR
from .speaker_files import (SPEAKER_DIR_ENV, speaker_dir, speaker_facts,  # noqa: F401
                            speaker_files)
from .speaker_flags import SHORT_CLOSURE_MS, TIP_COLUMN, calibration_summary, row_flags  # noqa: F401

__all__ = ["SPEAKER_DIR_ENV", "SEQUENCES", "MAIN_FORCES", "speaker_dir", "speaker_files",
           "speaker_targets", "closure_place", "sequence_row", "run_model", "spread",
           "row_flags", "calibration_summary", "SHORT_CLOSURE_MS", "TIP_COLUMN",
           "speaker_claims", "table_columns", "write_rows", "read_rows", "table_html",
           "speaker_facts"]

SEQUENCES = ("aka", "uku", "iki", "ika")  # Figures 6-9
NODE3 = 2  # index of tracked node 3
MAIN_FORCES = ("GGp", "GGa", "HG", "STY")  # the muscles the targets recruit


# --------------------------------------------------------------------------------------------
# targets
# --------------------------------------------------------------------------------------------
def _cache_key(path) -> str:
    here = PACKAGE_DIR
    h = hashlib.sha256(Path(path).read_bytes())
    for f in ("studies/calibration.py", "model/postures.py", "model/control.py",
              "model/speechart.py", "model/muscles.py", "model/params.py", "engine/simulator.py",
              "data/targets.json", "data/muscles.json"):
        h.update((here / f).read_bytes())
    for f in sorted(here.glob("kernels/*.py")):
        h.update(f.read_bytes())
    return h.hexdigest()[:24]


def speaker_targets(path, *, cache=True, verbose=False):
    """A speaker's five targets, calibrated on its own palate, computed once and cached.

    Parameters
    ----------
    path : str or pathlib.Path
        The speaker's ``*_model.xml`` file.
    cache : bool
        Use the cache (``$XDG_CACHE_HOME/tongue_ti/speaker_targets``, keyed by the file's
        bytes and the calibration's sources); False recalibrates.
        ``TONGUE_TI_EQUILIBRIUM_CACHE=0`` switches the cache off as for the settled postures.
    verbose : bool
        Print the calibration's progress.

    Returns
    -------
    path : pathlib.Path
        The targets file (:func:`tongue_ti.studies.calibration.calibrate_speaker`'s output; the
        layout of ``tongue_ti/data/targets.json``).
    document : dict
        Its contents, with the criteria each target meets.
    """
    from .calibration import calibrate_speaker
    from ..engine.equilibrium_cache import folder as eq_folder

    root = eq_folder()
    if root is None or not cache:
        import tempfile

        out = Path(tempfile.mkdtemp(prefix="tongue_ti_speaker_")) / f"{Path(path).stem}.json"
        return out, calibrate_speaker(path, out, verbose=verbose)
    out = root.parent / "speaker_targets" / f"{Path(path).stem}-{_cache_key(path)}.json"
    if out.is_file():
        try:
            return out, json.loads(out.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            pass  # a broken entry is recomputed
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(f".{os.getpid()}.tmp")
    doc = calibrate_speaker(path, tmp, verbose=verbose)
    tmp.replace(out)
    return out, doc


# --------------------------------------------------------------------------------------------
# measures of one run
# --------------------------------------------------------------------------------------------
def closure_place(result, model) -> dict:
    """Where a run's closure is.

    Parameters
    ----------
    result : SimulationResult
        The run.
    model : TongueModel
        Its tongue.

    Returns
    -------
    dict
        ``x_mm``, ``y_mm``: the contact-force weighted mean position of the dorsal nodes in
        contact over the closure (mm); ``behind_junction_mm``: that x minus the speaker's hard
        palate–velum junction's (+ behind it, on the velum); ``columns``: the dorsal columns
        that touched.  NaN (and no columns) without closure.
    """
    from .calibration import velopalatal_junction_mm

    idx = result.closure_index
    nan = {"x_mm": math.nan, "y_mm": math.nan, "behind_junction_mm": math.nan, "columns": []}
    if idx is None or result.contact_force_n is None:
        return nan
    a, z = idx
    dorsal = np.asarray(model.mesh.dorsal_nodes)
    cf = np.asarray(result.contact_force_n)[a: z + 1][:, dorsal]
    xy = np.asarray(result.nodes_mm)[a: z + 1][:, dorsal]
    w = np.clip(cf, 0.0, None)
    if w.sum() <= 0:
        return nan
    x = float((w * xy[..., 0]).sum() / w.sum())
    y = float((w * xy[..., 1]).sum() / w.sum())
    jx = float(velopalatal_junction_mm(model.vocal_tract)[0])
    return {"x_mm": x, "y_mm": y, "behind_junction_mm": x - jx,
            "columns": [int(c) for c in np.flatnonzero(w.sum(axis=0) > 0)]}


def sequence_row(speaker, sequence, result, model) -> dict:
    """The cross-speaker table's row of one run.

    Parameters
    ----------
    speaker : str
        The speaker's name ("default" for the shipped tongue).
    sequence : str
        The sequence.
    result : SimulationResult, SimulationDiverged or None
        The run, or what stopped it (None: it did not run).
    model : TongueModel
        The speaker's tongue.

    Returns
    -------
    dict
        ``status`` ("ok", "warning": folded or unconverged, "diverged") and ``problem`` (where
        and when), the closure's place (:func:`closure_place`) and duration (ms), node 3's
        forward slide (mm), vertical slide (mm) and loop, the peak muscle forces (N), the
        largest penetration (mm) and the worst Jacobian ratio.
    """
    from ..engine.simulate import SimulationDiverged

    row = {"speaker": speaker, "sequence": sequence}
    if isinstance(result, SimulationDiverged) or result is None:
        reason = "did not run" if result is None else " ".join(result.reason.split())
        row.update(status="diverged", problem=reason)
        return row
    problems = result.quality_warnings()
    row.update(status="ok" if result.ok else "warning", problem="; ".join(problems))
    place = closure_place(result, model)
    on, off = result.closure_s
    fwd = result.forward_slide_mm()
    row.update(closure_x_mm=place["x_mm"], closure_behind_junction_mm=place["behind_junction_mm"],
               closure_columns=place["columns"],
               closure_duration_ms=1e3 * (off - on) if math.isfinite(on) else math.nan,
               node3_forward_slide_mm=float(fwd[NODE3]),
               node3_slide_y_mm=float(result.slide_mm()[NODE3, 1]),
               node3_loop=result.loop_orientation()[NODE3],
               node3_loop_area_mm2=float(result.signed_loop_area_mm2()[NODE3]),
               max_penetration_mm=float(result.max_penetration_mm()),
               worst_jacobian_ratio=float(result.stats.get("worst_jacobian_ratio", math.nan)))
    peaks = result.peak_muscle_force_n()
    for m in MUSCLES:
        row[f"{m}_peak_force_n"] = peaks[m]
    row["strongest_peak_force_n"] = max(peaks.values())
    return row


def run_model(speaker, model, *, targets=None, sequences=SEQUENCES, quick=False, **kw) -> dict:
    """Run sequences on one tongue in one batch.

    Parameters
    ----------
    speaker : str
        The speaker's name, for the rows.
    model : TongueModel
        The tongue.
    targets : str, pathlib.Path, dict or None
        A targets file, a dict of targets, or None: the shipped targets (carried over as
        fractions of rest λ to a speaker).
    sequences : sequence of str
        The sequences (default [aka], [uku], [iki], [ika]).
    quick : bool
        Quick mode (:func:`tongue_ti.paper.run_options`).
    **kw
        Passed on to each run.

    Returns
    -------
    dict
        ``results``: {sequence: SimulationResult or the SimulationDiverged that stopped it};
        ``rows``: their :func:`sequence_row` rows.
    """
    from ..paper.experiments import run_options
    from ..engine.simulate import RunSpec, simulate_batch

    opts = run_options(quick, **kw)
    specs = [RunSpec.from_kwargs(s, model=model, targets=targets, **opts) for s in sequences]
    results = simulate_batch(specs, on_failure="return")
    return {"results": dict(zip(sequences, results)),
            "rows": [sequence_row(speaker, s, r, model) for s, r in zip(sequences, results)]}


# --------------------------------------------------------------------------------------------
# across speakers
# --------------------------------------------------------------------------------------------
SPREAD_COLUMNS = ("closure_behind_junction_mm", "closure_duration_ms", "node3_forward_slide_mm",
                  "node3_slide_y_mm", "strongest_peak_force_n", "GGp_peak_force_n",
                  "STY_peak_force_n", "HG_peak_force_n", "GGa_peak_force_n")


def spread(rows, sequences=SEQUENCES, exclude=("default",)) -> list:
    """How the speakers' rows vary, per sequence.

    Parameters
    ----------
    rows : list of dict
        :func:`sequence_row` rows.
    sequences : sequence of str
        The sequences.
    exclude : sequence of str
        Speakers left out (the default tongue).

    Returns
    -------
    list of dict
        Per sequence, over the runs that did not diverge: ``n_speakers``, ``n_diverged``, the
        count of node 3's loop orientations (``loops``) and, for each of
        :data:`SPREAD_COLUMNS`, its min, max, range, mean and count.
    """
    out = []
    for s in sequences:
        sel = [r for r in rows if r["sequence"] == s and r["speaker"] not in exclude
               and r["status"] != "diverged"]
        entry = {"sequence": s, "n_speakers": len(sel),
                 "n_diverged": sum(1 for r in rows if r["sequence"] == s
                                   and r["speaker"] not in exclude and r["status"] == "diverged"),
                 "loops": {o: sum(r["node3_loop"] == o for r in sel)
                           for o in ("counter-clockwise", "clockwise")}}
        for c in SPREAD_COLUMNS:
            v = np.array([r[c] for r in sel], float)
            v = v[np.isfinite(v)]
            entry[c] = ({"min": float(v.min()), "max": float(v.max()),
                         "range": float(v.max() - v.min()), "mean": float(v.mean()), "n": len(v)}
                        if len(v) else {"min": math.nan, "max": math.nan, "range": math.nan,
                                        "mean": math.nan, "n": 0})
        out.append(entry)
    return out


def table_columns():
    """The cross-speaker table's columns.

    Returns
    -------
    list of tuple
        (row key, heading) pairs.
    """
    return [("speaker", "speaker"), ("sequence", "sequence"), ("status", "run"),
            ("closure_behind_junction_mm", "closure behind junction (mm)"),
            ("closure_columns", "dorsal columns in contact (16 = tip)"),
            ("closure_duration_ms", "closure (ms)"),
            ("node3_forward_slide_mm", "node 3 slide (mm, + forward)"),
            ("node3_loop", "node 3 loop"),
            ("GGp_peak_force_n", "GGp peak (N)"), ("STY_peak_force_n", "STY peak (N)"),
            ("HG_peak_force_n", "HG peak (N)"), ("GGa_peak_force_n", "GGa peak (N)"),
            ("strongest_peak_force_n", "strongest peak (N)"),
            ("flags", "flags"), ("problem", "problem")]


def speaker_claims(rows, calibrations: dict, speakers_found: bool = True) -> list:
    """The "beyond the paper" rows of the claims page, on the SPEECHart speakers.

    Do the paper's qualitative predictions for [aka]/[uku] (forward loops), [iki] (backward)
    and [ika] (node 3 back 1–3 mm) hold in each speaker; do all speakers run without a fold or
    divergence; do their targets meet every calibration criterion.  A sequence no speaker ran
    (quick mode) leaves its claim not measured.

    Parameters
    ----------
    rows : list of dict
        :func:`sequence_row` rows of every speaker (and the default tongue).
    calibrations : dict
        {speaker: {"criteria": …}} (:func:`read_rows`).
    speakers_found : bool
        False when the speaker files were not found (one not-measured row says so).

    Returns
    -------
    list of tongue_ti.paper.claims.Claim
    """
    from .calibration import shortfall_text

    from ..paper.claims import Claim

    section = "beyond the paper: SPEECHart speakers"
    names = sorted({r["speaker"] for r in rows if r["speaker"] != "default"})
    if not speakers_found or not names:
        why = ("not measured: the SPEECHart speaker files were not found (folder "
               f"{speaker_dir()})") if not speakers_found else "not measured: no speaker ran"
        return [Claim("speakers_run", section, "the four VCVs run on every SPEECHart speaker",
                      measured=why)]
    by = {(r["speaker"], r["sequence"]): r for r in rows}
    ran = {r["sequence"] for r in rows if r["speaker"] != "default"}
    out = []
    mine = [r for r in rows if r["speaker"] != "default"]
    bad = [f"{r['speaker']} [{r['sequence']}]: {r['status']} ({r['problem']})" for r in mine
           if r["status"] != "ok"]
    out.append(Claim("speakers_run", section,
                     "every speaker runs [aka], [uku], [iki], [ika] without a fold or a "
                     "divergence", measured="; ".join(bad) if bad else
                     f"{len(names)} speakers, {len(mine)} runs "
                     f"({', '.join(f'[{s}]' for s in SEQUENCES if s in ran)}) ok",
                     tolerance="no folded element, no divergence, Newton converged",
                     holds=(not bad) if ran >= set(SEQUENCES) else (False if bad else None)))

    closed = [r for r in mine if r["status"] != "diverged"]
    open_ = [f"{r['speaker']} [{r['sequence']}]" for r in closed
             if not math.isfinite(r.get("closure_duration_ms", math.nan))]
    out.append(Claim("speakers_closure", section,
                     "every speaker's [k] closes against the palate (a dorsal node in contact) in "
                     "each sequence it ran", measured=("no closure in " + ", ".join(open_))
                     if open_ else f"closure in all {len(closed)} runs",
                     tolerance="a closure in every run", holds=not open_ if closed else None))

    def loop_cells(seqs, want):
        cells, ok = [], True
        for n in names:
            for s in seqs:
                r = by.get((n, s))
                o = r.get("node3_loop") if r and r["status"] != "diverged" else None
                ok &= o == want
                cells.append(f"{n} [{s}] {o or 'no run'}")
        return ", ".join(cells), bool(ok)

    for cid, seqs, want, statement in (
            ("speakers_aka_uku_forward", ("aka", "uku"), "counter-clockwise",
             "[aka] and [uku]: node 3 makes a forward (counter-clockwise) loop, as in the "
             "paper's Figures 6–7, in every speaker"),
            ("speakers_iki_backward", ("iki",), "clockwise",
             "[iki]: node 3 loops backward (clockwise), as in Figure 8, in every speaker")):
        if not set(seqs) <= ran:
            out.append(Claim(cid, section, statement, measured="not measured: "
                             + ", ".join(f"[{s}]" for s in seqs if s not in ran) + " not run"))
            continue
        measured, ok = loop_cells(seqs, want)
        out.append(Claim(cid, section, statement, measured=measured,
                         tolerance=f"node 3 {want} in all", holds=ok))
    statement = ("[ika]: node 3 slides 1–3 mm backward during the closure (Figure 9's ~2 mm) "
                 "in every speaker")
    if "ika" not in ran:
        out.append(Claim("speakers_ika_backward_1_3mm", section, statement,
                         measured="not measured: [ika] not run"))
    else:
        cells, ok = [], True
        for n in names:
            r = by.get((n, "ika"))
            back = -r["node3_forward_slide_mm"] if r and r["status"] != "diverged" else math.nan
            ok &= bool(1.0 <= back <= 3.0)
            cells.append(f"{n} {back:.2f} mm" if math.isfinite(back) else f"{n} no closure")
        out.append(Claim("speakers_ika_backward_1_3mm", section, statement,
                         measured=", ".join(cells), tolerance="1–3 mm backward", holds=bool(ok)))
    # the spread: what the paper could not measure (§3.3.1.3), a measured value, no verdict
    sp = {e["sequence"]: e for e in spread(rows)}
    cells = []
    for s in SEQUENCES:
        e = sp.get(s)
        if s not in ran or e is None:
            continue
        v = e["node3_forward_slide_mm"]
        no = e["n_speakers"] - v["n"]
        cells.append(f"[{s}] " + (f"{v['min']:+.2f} to {v['max']:+.2f} mm over {v['n']}"
                                  if v["n"] else "no closure")
                     + (f" ({no} without closure)" if v["n"] and no else ""))
    out.append(Claim("speakers_slide_spread", section,
                     "the sliding amplitude depends on speaker-specific properties (§3.3.1.3, "
                     "not measured in the paper): node 3's forward slide across the speakers",
                     measured="; ".join(cells), tolerance="reported, no threshold",
                     holds=None))
    for n in names:
        crit = (calibrations.get(n) or {}).get("criteria", {})
        failed = [f"{t}: level {r['level']} {r['criterion']} ({shortfall_text(r)})"
                  for t, rs in crit.items() for r in rs if not r["holds"]]
        out.append(Claim(f"speakers_targets_{n}", section,
                         f"speaker {n}: the five targets meet the default model's posture "
                         "criteria measured on this speaker's palate",
                         measured=("all hold" if not failed else "; ".join(failed))
                         if crit else "not measured: no criteria recorded",
                         tolerance="calibration.CRITERIA, levels 1-5",
                         holds=(not failed) if crit else None))
    return out


# --------------------------------------------------------------------------------------------
# between the report pages: each speaker page writes its rows, the summary page reads them
# --------------------------------------------------------------------------------------------
def write_rows(path, speaker, rows, calibration_doc=None, quick=False) -> Path:
    """Write one speaker's rows for the summary page.

    Parameters
    ----------
    path : str or pathlib.Path
        ``<claims_dir>/<report>.speaker.json``.
    speaker : str
        The speaker's name.
    rows : list of dict
        Its :func:`sequence_row` rows.
    calibration_doc : dict, optional
        Its targets document (:func:`speaker_targets`): the criteria and which targets were
        not calibrated are kept.
    quick : bool
        The mode, so that the summary ignores a stale file of the other mode.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    calib = calibration_summary(calibration_doc)
    path.write_text(json.dumps({"speaker": speaker, "quick": bool(quick), "rows": rows,
                                "calibration": calib}, indent=1), encoding="utf-8")
    return path


def read_rows(folder, quick=False) -> dict:
    """Read the rows the speaker pages wrote.

    Parameters
    ----------
    folder : str or pathlib.Path
        The folder of ``*.speaker.json`` files.
    quick : bool
        The mode; files of the other mode are ignored.

    Returns
    -------
    dict
        ``rows`` (all speakers'), ``calibrations`` ({speaker: {"criteria", "not_calibrated"}})
        and ``speakers`` (the names, in file order).
    """
    rows, calib, names = [], {}, []
    folder = Path(folder)
    for f in sorted(folder.glob("*.speaker.json")) if folder.is_dir() else []:
        try:
            doc = json.loads(f.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if bool(doc.get("quick")) != bool(quick):
            continue
        names.append(doc["speaker"])
        rows += doc["rows"]
        calib[doc["speaker"]] = doc.get("calibration", {})
    return {"rows": rows, "calibrations": calib, "speakers": names}


def _cell(value, key):
    if key == "closure_columns":
        return ",".join(map(str, value or []))
    if isinstance(value, float):
        if not math.isfinite(value):
            return "no closure" if key.startswith(("closure", "node3_forward")) else ""
        return f"{value:+.2f}" if key in ("closure_behind_junction_mm", "node3_forward_slide_mm") \
            else f"{value:.2f}"
    if key == "node3_loop" and value:
        return {"counter-clockwise": "ccw (forward)", "clockwise": "cw (backward)"}.get(value, value)
    return "" if value is None else str(value)


def table_html(rows, sequences=SEQUENCES, speakers_found=True, calibrations=None) -> str:
    """The cross-speaker table as HTML (template ``speakers_table.html.j2``).

    Per sequence the default model's row, each speaker's, and the spread over the speakers;
    then the calibration criteria per speaker.

    Parameters
    ----------
    rows : list of dict
        :func:`sequence_row` rows.
    sequences : sequence of str
        The sequences.
    speakers_found : bool
        False when the speaker files were not found (the page says where it looked).
    calibrations : dict, optional
        {speaker: {"criteria", "not_calibrated"}} (:func:`read_rows`).

    Returns
    -------
    str
    """
    from ..model.control import TARGET_NAMES
    from ..templating import render

    columns = table_columns()
    sp = {e["sequence"]: e for e in spread(rows, sequences)}
    names = sorted({r["speaker"] for r in rows if r["speaker"] != "default"})
    blocks = []
    for s in sequences:
        sel = [r for r in rows if r["sequence"] == s]
        sel.sort(key=lambda r: (r["speaker"] != "default", r["speaker"]))
        block = {"sequence": s, "rows": [], "spread": None}
        for r in sel:
            flags = row_flags(r, (calibrations or {}).get(r["speaker"]))
            cells = {k: _cell(r.get(k), k) for k, _ in columns}
            cells["flags"] = "; ".join(flags)
            block["rows"].append({"speaker": r["speaker"], "status": r["status"], "cells": cells,
                                  "flagged": bool(flags)})
        e = sp.get(s)
        if names and e and e["n_speakers"]:
            cells = {}
            for k, _ in columns:
                if k in SPREAD_COLUMNS and e[k]["n"]:
                    cells[k] = f"{e[k]['min']:.2f} – {e[k]['max']:.2f} ({e[k]['range']:.2f})"
                elif k == "node3_loop":
                    cells[k] = f"ccw {e['loops']['counter-clockwise']}, cw {e['loops']['clockwise']}"
                else:
                    cells[k] = ""
            block["spread"] = {"n_speakers": e["n_speakers"], "n_diverged": e["n_diverged"],
                               "cells": cells}
        blocks.append(block)
    return render("speakers_table.html.j2", columns=columns, blocks=blocks, names=names,
                  speakers_found=speakers_found, folder=str(speaker_dir()),
                  criteria=_criteria_cells(rows, calibrations), target_names=TARGET_NAMES)


def _criteria_cells(rows, calibrations):
    """[(speaker, [cell per target])] of the speakers in ``rows`` from ``calibrations``."""
    from ..model.control import TARGET_NAMES

    from .calibration import shortfall_text

    out = []
    for name in sorted({r["speaker"] for r in rows if r["speaker"] != "default"}):
        cal = (calibrations or {}).get(name)
        if not cal:
            continue
        cells = []
        for t in TARGET_NAMES:
            failed = [f"level {r['level']} {r['criterion']} ({shortfall_text(r)})"
                      for r in cal.get("criteria", {}).get(t, []) if not r["holds"]]
            note = "not calibrated; " if t in cal.get("not_calibrated", {}) else ""
            cells.append(note + ("FAILS: " + "; ".join(failed) if failed else "all hold"))
        out.append((name, cells))
    return out


def table_text(rows, sequences=SEQUENCES) -> str:
    """The cross-speaker table as Markdown text: per sequence the default model's row, each
    speaker's, then the spread over the speakers.

    Parameters
    ----------
    rows : list of dict
        :func:`sequence_row` rows.
    sequences : sequence of str
        The sequences.

    Returns
    -------
    str
    """
    cols = [("speaker", "speaker"), ("status", "run"),
            ("closure_behind_junction_mm", "closure − junction x (mm)"),
            ("closure_columns", "columns"), ("closure_duration_ms", "closure (ms)"),
            ("node3_forward_slide_mm", "node 3 slide (mm, + fwd)"), ("node3_loop", "node 3 loop"),
            ("GGp_peak_force_n", "GGp"), ("GGa_peak_force_n", "GGa"), ("HG_peak_force_n", "HG"),
            ("STY_peak_force_n", "STY (N)")]
    sp = {e["sequence"]: e for e in spread(rows, sequences)}
    lines = []
    for s in sequences:
        sel = sorted((r for r in rows if r["sequence"] == s),
                     key=lambda r: (r["speaker"] != "default", r["speaker"]))
        if not sel:
            continue
        lines += [f"[{s}]", "| " + " | ".join(h for _, h in cols) + " |",
                  "|" + "---|" * len(cols)]
        for r in sel:
            cells = [_cell(r.get(k), k) if k in r else "" for k, _ in cols]
            if r["status"] != "ok" and r.get("problem"):
                cells[1] += f" ({r['problem']})"
            lines.append("| " + " | ".join(cells) + " |")
        e = sp.get(s)
        if e and e["n_speakers"]:
            cells = [f"spread ({e['n_speakers']} speakers)", ""]
            for k, _ in cols[2:]:
                if k == "node3_loop":
                    cells.append(f"ccw {e['loops']['counter-clockwise']}, "
                                 f"cw {e['loops']['clockwise']}")
                elif k in SPREAD_COLUMNS and e[k]["n"]:
                    cells.append(f"{e[k]['min']:.2f}–{e[k]['max']:.2f} ({e[k]['range']:.2f})")
                else:
                    cells.append("")
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
