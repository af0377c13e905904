"""Stability maps of the [k] target: node 3's slide and loop orientation over a 2-D grid of
changes of the shipped [k] target (the paper's abstract and §3.3.2: the forward loop
"is very stable" for V1 = [a], [u] and "quite sensitive" for V1 = [i]).  No plotting here:
:func:`tongue_ti.reports.figures.figure_stability_maps` draws a :class:`StabilityMap`.

The two axes, both in fractions of a muscle's rest λ (so 0.05 = 5 %, the "small" change of
:data:`tongue_ti.paper.judges.SMALL_SHIFT`), applied to the sequence's [k] target λ⁰ (k_back, or
k_front after V1 = [i]) with the muscles' rest λ r:

* **balance b** — Figures 12–13's direction, the GGp/STY balance of
  :func:`tongue_ti.model.control.shifted_target`: a shift of ``b · r_GGp`` mm per muscle,
  λ_GGp + b·r_GGp and λ_STY − b·r_GGp.  b > 0 is *backward* (more STY, less GGp: Figure 12's
  shift for [aka]), b < 0 *forward* (Figure 13's for [iki]).  |b| is the largest relative λ
  change the shift makes (GGp has the smaller rest λ), the measure the Figure 12–13 claims judge
  (:meth:`tongue_ti.paper.ReversalSearch.relative_lambda_change`).
* **strength s** — the overall strength of the command: every muscle the shipped target
  recruits (λ⁰ < r: GGp, STY and IL in both [k] targets) gets λ − s·r; s > 0 a stronger
  command (shorter λ), s < 0 a weaker one.  Each recruited λ changes by |s| of its rest λ.

A point's target is λ⁰ + b·r_GGp·(e_GGp − e_STY) − s·Σ_recruited r_m e_m.  The full grid
(:func:`full_grid`) is 21 × 21, b and s from −0.25 to +0.25 in steps of 0.025; quick mode
(:func:`quick_grid`) 5 × 5 from −0.10 to +0.10.  The ±5 % *neighbourhood* of the shipped
target is the grid points with |b| ≤ 0.05 and |s| ≤ 0.05 (5 × 5 = 25 points on the full
grid, 3 × 3 on the quick one).

A point whose λ leaves the model's range (0.4–1.6 × rest λ,
:data:`tongue_ti.model.control.LAMBDA_RANGE_OF_REST`; the strong, backward corner, where λ_STY
falls below 0.4 × rest) is not run: its row has status ``outside λ range`` and the reason.
Every other point runs through :func:`tongue_ti.studies.sweep`'s chunks (here, or on a Dask cluster
with ``client``); a run that fails keeps its row with status ``failed`` and the error.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, InputTypeError, check_real
from ..paper.judges_k_target import SENSITIVE_SHARE, SMALL_SHIFT, STABLE_SHARE  # noqa: F401
from ..paper.judges_verdicts import EDGE_BAND  # noqa: F401
from ..model.muscles import MUSCLES
from .stability_grid import (FULL_HALF_RANGE, FULL_N, NEIGHBOURHOOD, OUTSIDE,  # noqa: F401
                             QUICK_HALF_RANGE, QUICK_N, StabilityGrid, full_grid,
                             nearest_reversals, neighbourhood_share, quick_grid,
                             recruited_muscles, target_lambda_mm)

__all__ = ["failure_fields", "SEQUENCES", "FULL_N", "FULL_HALF_RANGE", "QUICK_N", "QUICK_HALF_RANGE",
           "NEIGHBOURHOOD", "STABLE_SHARE", "SENSITIVE_SHARE", "OUTSIDE", "StabilityGrid",
           "full_grid", "quick_grid", "recruited_muscles", "target_lambda_mm", "StabilityMap",
           "stability_map", "stability_maps", "neighbourhood_share", "nearest_reversals",
           "write_csv", "claims"]

SEQUENCES = ("aka", "uku", "iki")


def _sequence(sequence):
    from ..model.control import parse_sequence

    if not isinstance(sequence, str):
        raise InputTypeError("sequence", sequence, "a V1-k-V2 string such as 'aka', 'uku', 'iki'",
                             f"is a {type(sequence).__name__}")
    return parse_sequence(sequence)


@dataclass
class StabilityMap:
    """One sequence's stability map (:func:`stability_map`).

    Attributes
    ----------
    sequence, target_name : str
        The sequence and the [k] target varied.
    grid : StabilityGrid
        The grid.
    rows : list of dict
        One per grid point, in the run order of :meth:`StabilityGrid.points`: ``balance``,
        ``strength``, ``balance_shift_mm`` (the Figure 12–13 shift, mm per muscle, +
        backward), the target's λ (``lambda_<muscle>_mm``), ``status`` (ok, warning, failed,
        outside λ range), the sweep's summary measures (``node3_forward_slide_mm``,
        ``node3_loop``, ``node3_loop_area_mm2`` …) and ``error``.
    base_lambda_mm, rest_lambda_mm : numpy.ndarray
        (7,) the shipped target and the rest λ (mm).
    dt_s : float
        The time step (s).
    seconds : float
        Wall time of the runs (s; all maps made together).
    recruited : tuple of str
        The muscles the strength axis changes (:func:`recruited_muscles`).
    quick : bool
        Made in quick mode.
    extra : dict
        ``seconds``, ``runs_all``, ``batch_size``, ``runs_per_s`` and ``scheduler``.
    """

    sequence: str
    target_name: str
    grid: StabilityGrid
    rows: list
    base_lambda_mm: np.ndarray
    rest_lambda_mm: np.ndarray
    dt_s: float
    seconds: float = 0.0
    recruited: tuple = ()
    quick: bool = False
    extra: dict = field(default_factory=dict)

    def _grid_of(self, fn, fill=np.nan, dtype=float):
        out = np.full(self.grid.shape, fill, dtype=dtype)
        nb = len(self.grid.balance)
        for k, row in enumerate(self.rows):
            out[k // nb, k % nb] = fn(row)
        return out

    def values(self, column) -> np.ndarray:
        """One numeric column over the grid.

        Parameters
        ----------
        column : str
            A row key ("node3_forward_slide_mm").

        Returns
        -------
        numpy.ndarray
            (n_strength, n_balance); NaN where the row has none (a failed run, a point outside the
            λ range, no closure for a closure measure).
        """
        def get(row):
            v = row.get(column)
            return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else np.nan
        return self._grid_of(get)

    def status(self) -> np.ndarray:
        """(n_strength, n_balance) each point's status text."""
        return self._grid_of(lambda r: r["status"], fill="", dtype=object)

    def measured(self) -> np.ndarray:
        """(n_strength, n_balance) True where the run finished (status ok or warning)."""
        return self._grid_of(lambda r: r["status"] in ("ok", "warning"), fill=False, dtype=bool)

    def orientation(self) -> np.ndarray:
        """Node 3's loop over the grid.

        Returns
        -------
        numpy.ndarray
            (n_strength, n_balance) ints: +1 counter-clockwise (the paper's forward loop), −1
            clockwise, 0 not measured (failed run or not run); a loop too small to orient gets its
            area's sign.
        """
        def code(row):
            if row["status"] not in ("ok", "warning"):
                return 0
            loop = row.get("node3_loop")
            if loop == "none":  # too small a loop to orient (results.LOOP_MIN_AREA_MM2): its
                # area's sign, which neighbourhood_share counts as uncertain (edge band)
                area = float(row.get("node3_loop_area_mm2", 0.0) or 0.0)
                return int(np.sign(area))
            return {"counter-clockwise": 1, "clockwise": -1}.get(loop, 0)
        return self._grid_of(code, fill=0, dtype=int)

    def forward_slide_mm(self) -> np.ndarray:
        """(n_strength, n_balance) node 3's forward (−x) slide during closure (mm; NaN: no closure
        or not measured).
        """
        return self.values("node3_forward_slide_mm")

    def loop_area_mm2(self) -> np.ndarray:
        """(n_strength, n_balance) node 3's signed loop area (mm²; NaN: not measured)."""
        return self.values("node3_loop_area_mm2")

    @property
    def centre(self):
        """(i_strength, j_balance) of the shipped target, or None when the grid misses it."""
        return self.grid.index(0.0, 0.0)

    @property
    def runs(self) -> int:
        """The runs made (points outside the λ range are not runs)."""
        return sum(r["status"] != OUTSIDE for r in self.rows)

    def counts(self) -> dict:
        """{status: number of points}."""
        out = {}
        for r in self.rows:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    def failures(self) -> list:
        """[(balance, strength, error)] of the runs that failed."""
        return [(r["balance"], r["strength"], r["error"]) for r in self.rows
                if r["status"] == "failed"]

    def failure_rows(self) -> list:
        """The failed runs for a short table: [point, time, node or element, cause], the
        cause in a few words (:func:`failure_fields`)."""
        rows = []
        for b, st, err in self.failures():
            t, where, cause = failure_fields(err)
            rows.append([f"b = {100 * b:+.1f} %, s = {100 * st:+.1f} %", t, where, cause])
        return rows

    def share(self, half=NEIGHBOURHOOD, edge_mm2=None) -> dict:
        """:func:`neighbourhood_share` of this map.

        Parameters
        ----------
        half : float
            The neighbourhood's half width (fraction of rest λ; 0.05).
        edge_mm2 : float, optional
            Loops up to this area count as uncertain (default the edge band).

        Returns
        -------
        dict
        """
        return neighbourhood_share(self.grid, self.orientation(), self.loop_area_mm2(), half=half,
                                   edge_mm2=edge_mm2)

    def reversals(self) -> dict:
        """:func:`nearest_reversals` of this map (loop orientation and forward slide)."""
        return {"loop": nearest_reversals(self.grid, self.orientation()),
                "slide": nearest_reversals(self.grid, np.sign(np.nan_to_num(
                    self.forward_slide_mm(), nan=0.0)).astype(int))}

    def table(self) -> list:
        """The rows (one per grid point)."""
        return list(self.rows)


# --------------------------------------------------------------------------------------------
# running the maps
# --------------------------------------------------------------------------------------------
def _plan(sequence, grid, dt_s, model):
    """(StabilityMap without measures, [(row index, values, simulate kwargs)] to run)."""
    from ..engine.config import Config, ConfigError
    from ..model.control import check_lambda, load_targets
    from .sweep import expand

    seq = _sequence(sequence)
    rest = model.muscles.rest_lambda_mm()
    base = np.asarray(load_targets()[seq.consonant_target], float)
    recruited = recruited_muscles(base, rest)
    changed = [m for m in MUSCLES if m in ("GGp", "STY") or m in recruited]
    cfg = Config.from_dict({"sequence": seq.text, "solver": {"dt_s": float(dt_s)}},
                           source="the stability map")
    rows, variants, where = [], [], []
    for b, s in grid.points():
        lam = target_lambda_mm(b, s, base, rest)
        d = lam - base
        row = {"sequence": seq.text, "balance": b, "strength": s,
               "balance_shift_mm": float(b * rest[MUSCLES.index("GGp")]),
               **{f"lambda_{m}_mm": float(v) for m, v in zip(MUSCLES, lam)}}
        try:
            check_lambda(lam, rest, f"target {seq.consonant_target!r}")
        except ValueError as exc:
            row.update(status=OUTSIDE, error=str(exc))
        else:
            row.update(status="not run", error="not run (yet)")  # its run's row replaces it
            variants.append({f"{seq.consonant_target}.{m}": float(d[MUSCLES.index(m)])
                             for m in changed})
            where.append(len(rows))
        rows.append(row)
    try:
        runs = expand(cfg, variants) if variants else []
    except ConfigError as exc:  # a point the sweep refuses: a bug here, not the user's input
        raise RuntimeError(f"the stability map of [{seq.text}]: {exc}") from exc
    smap = StabilityMap(sequence=seq.text, target_name=seq.consonant_target, grid=grid,
                        rows=rows, base_lambda_mm=base, rest_lambda_mm=rest, dt_s=float(dt_s),
                        recruited=recruited)
    return smap, [(k, v, kw) for k, (v, kw) in zip(where, runs)]


_CAUSES = (("posture did not settle", "the starting posture did not settle"),
           ("non-finite", "non-finite state (diverged)"),
           ("a Newton step diverged", "a Newton step diverged"),
           ("find no step that lowers", "no descent step (Newton)"),
           ("crushed or inverted", "an element crushed or inverted"),
           ("penetration ran away", "palate penetration ran away"))


def failure_fields(message: str) -> tuple:
    """(time, node or element, cause) of a run's failure message, for a table.

    Parameters
    ----------
    message : str
        The run's error (``SimulationDiverged.reason``, as the sweep rows keep it).

    Returns
    -------
    tuple of str
        "183.50 ms" (or "—"), "node 129" / "element 181" (or "—"), the cause in a few words
        (the message's start when none of the engine's known causes matches).
    """
    import re

    m = re.search(r"t = ([0-9.]+) ms", message or "")
    t = f"{m.group(1)} ms" if m else "—"
    w = re.search(r"\b(node \d+|element \d+)", message or "")
    cause = next((c for key, c in _CAUSES if key in (message or "")), None)
    if cause is None:
        cause = " ".join((message or "unknown").split())[:80]
    return t, w.group(1) if w else "—", cause


def _merge(row, swept):
    """A map row completed with its sweep row (the sweep's own shift columns dropped)."""
    for c, v in swept.items():
        if c == "run" or c.endswith("_shift_mm") or c in ("sequence", "dt_s"):
            continue
        row[c] = v
    row.setdefault("error", "")
    return row


def stability_maps(sequences=SEQUENCES, grid=None, *, quick=False, dt_s=None, client=None,
                   batch_size=None, progress=None) -> dict:
    """The stability maps of several sequences, every run through :mod:`tongue_ti.studies.sweep`'s
    chunks.

    Parameters
    ----------
    sequences : str or sequence of str
        The sequences (default [aka], [uku], [iki]), each once.
    grid : StabilityGrid, optional
        The grid (default :func:`full_grid`; in quick mode :func:`quick_grid`).
    quick : bool
        Quick mode: the quick grid, ``dt_s = QUICK_DT_S``.
    dt_s : float, optional
        The time step (s; default the model's).
    client : dask.distributed.Client, optional
        Run the chunks on its Dask cluster (default: in this process).
    batch_size : int, optional
        Runs per chunk (default :data:`tongue_ti.studies.sweep.DEFAULT_BATCH_SIZE`).
    progress : callable, optional
        Called with (chunks done, chunks in all) as chunks finish.

    Returns
    -------
    dict
        {sequence: StabilityMap}; each map's ``extra["seconds"]`` and
        ``extra["runs_per_s"]`` are the wall time and throughput of all maps together.

    Raises
    ------
    tongue_ti.errors.InputError
        For no sequence, a repeated or unknown one, a grid that is not a StabilityGrid or a
        bad ``dt_s``.
    """
    from ..model.params import ModelParams, TongueModel
    from ..paper.experiments import QUICK_DT_S
    from .sweep import DEFAULT_BATCH_SIZE, chunks, iter_chunk_rows

    if isinstance(sequences, str):
        sequences = (sequences,)
    sequences = tuple(sequences)
    if not sequences:
        raise InputError("sequences", sequences, "one or more V1-k-V2 sequences, e.g. "
                         "('aka', 'uku', 'iki')", "is empty")
    for s in sequences:
        _sequence(s)  # unknown sequence: a clear error before anything runs
    if len(set(sequences)) != len(sequences):
        raise InputError("sequences", sequences, "each sequence once", "repeats a sequence")
    if grid is None:
        grid = quick_grid() if quick else full_grid()
    if not isinstance(grid, StabilityGrid):
        raise InputTypeError("grid", grid, "a StabilityGrid (e.g. stability.full_grid())",
                             f"is a {type(grid).__name__}")
    if dt_s is None:
        dt_s = QUICK_DT_S if quick else ModelParams().dt_s
    dt_s = check_real("dt_s", dt_s, "a finite time step > 0 s", lo=1e-9)
    batch_size = DEFAULT_BATCH_SIZE if batch_size is None else batch_size
    model = TongueModel.default()
    maps, todo = {}, []
    for s in sequences:
        smap, runs = _plan(s, grid, dt_s, model)
        smap.quick = bool(quick)
        maps[smap.sequence] = smap
        todo += [(smap.sequence, k, values, kw) for k, values, kw in runs]
    parts = chunks([(values, kw) for _, _, values, kw in todo], batch_size)
    t0 = time.perf_counter()
    done = 0
    for _, rows in iter_chunk_rows(parts, client=client):
        for swept in rows:
            seq, k, _, _ = todo[swept["run"]]
            _merge(maps[seq].rows[k], swept)
        done += 1
        if progress is not None:
            progress(done, len(parts))
    seconds = time.perf_counter() - t0
    n = len(todo)
    for smap in maps.values():
        smap.seconds = seconds
        smap.extra.update(seconds=seconds, runs_all=n, batch_size=batch_size,
                          runs_per_s=n / seconds if seconds > 0 else float("nan"),
                          scheduler="in-process" if client is None else "dask")
    return maps


def stability_map(sequence="aka", grid=None, **kw) -> StabilityMap:
    """The stability map of one sequence.

    Parameters
    ----------
    sequence : str
        The sequence ("aka").
    grid : StabilityGrid, optional
        The grid (see :func:`stability_maps`).
    **kw
        :func:`stability_maps`' other arguments.

    Returns
    -------
    StabilityMap
    """
    return stability_maps((sequence,), grid, **kw)[_sequence(sequence).text]


def write_csv(maps, path) -> None:
    """Write maps as one CSV file, a row per grid point.

    Floats are written exactly (as ``repr`` writes them); a failed run's error and a point
    outside the λ range's reason are in ``error``.

    Parameters
    ----------
    maps : dict
        {sequence: StabilityMap}.
    path : str or pathlib.Path
        The file.
    """
    import csv

    rows = [r for m in maps.values() for r in m.rows]
    cols = []
    for r in rows:
        cols += [c for c in r if c not in cols and c not in ("warning", "error")]
    cols += ["warning", "error"]
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({c: (repr(float(v)) if isinstance(v, float) else v) for c, v in r.items()})


# --------------------------------------------------------------------------------------------
# claims
# --------------------------------------------------------------------------------------------
def claims(maps) -> list:
    """The claim rows ``stability_aka``, ``stability_uku``, ``stability_iki``.

    Judged by :func:`tongue_ti.paper.judges.claims` (group ``stability``): the share of the ±5 %
    neighbourhood keeping node 3's loop orientation against :data:`STABLE_SHARE` /
    :data:`SENSITIVE_SHARE`, and the nearest reversals.

    Parameters
    ----------
    maps : dict
        {sequence: StabilityMap}.

    Returns
    -------
    list of tongue_ti.paper.claims.Claim
    """
    from ..paper.judges import claims as _claims

    return _claims(stability_maps=maps, groups=["stability"])
